#!/usr/bin/env python3
"""Writes the seed corpora of the fuzz targets (tests/fuzz/corpus/<target>/). The files are
committed; run this again only to change the seeds. Tokens are the fuzz harness's own."""
import json, os, struct, pathlib

here = pathlib.Path(__file__).resolve().parent
src = here.parent.parent
OP, OB = 'fuzz-operator-token-0123', 'fuzz-observer-token-0123'
high = json.loads((src / 'config/experiments/paper-high.json').read_text())
low = json.loads((src / 'config/experiments/paper-low.json').read_text())
inc = {'seq': 1, 'position': [0.26, 0.0, 0.4], 'velocity': 0.02, 'policy': 'blend'}


def write(target, name, data):
    d = here / 'corpus' / target
    d.mkdir(parents=True, exist_ok=True)
    (d / name).write_bytes(data if isinstance(data, bytes) else data.encode())


def req(method, path, body=None, headers=()):
    b = b'' if body is None else (body if isinstance(body, bytes) else json.dumps(body).encode())
    h = ''.join(f'{k}: {v}\r\n' for k, v in headers)
    return f'{method} {path} HTTP/1.1\r\nHost: localhost\r\n{h}Content-Length: {len(b)}\r\n\r\n'.encode() + b


bearer = [('Authorization', f'Bearer {OP}')]
write('http', 'health', req('GET', '/api/v1/health'))
write('http', 'login', req('POST', '/api/v1/login', {'token': OP}, [('Origin', 'https://127.0.0.1:8443')]))
write('http', 'state', req('GET', '/api/v1/state', None, [('Authorization', f'Bearer {OB}')]))
write('http', 'plan-high', req('POST', '/api/v1/plans', high, bearer))
write('http', 'plan-low', req('POST', '/api/v1/plans', low, bearer))
write('http', 'motion-high', req('POST', '/api/v1/motions', high, bearer))
write('http', 'increment', req('POST', '/api/v1/increments', inc, bearer))
write('http', 'lock', req('POST', '/api/v1/lock', {'lease_s': 30}, bearer) + req('DELETE', '/api/v1/lock', None, bearer))
write('http', 'estop-reset', req('POST', '/api/v1/estop', {}, bearer) + req('POST', '/api/v1/reset', {}, bearer))
write('http', 'stop', req('POST', '/api/v1/stop', {}, bearer))
write('http', 'motions', req('GET', '/api/v1/motions', None, bearer) + req('GET', '/api/v1/motions/m-000001/record.csv', None, bearer))
write('http', 'metrics', req('GET', '/metrics', None, bearer))
write('http', 'static', req('GET', '/') + req('GET', '/vendor/uplot/dist/uPlot.min.css'))
write('http', 'cookie-post', req('POST', '/api/v1/lock', {}, [('Cookie', 'telerobot_session=' + 'ab' * 32), ('Sec-Fetch-Site', 'same-origin')]))
write('http', 'upgrade', req('GET', '/api/v1/stream', None, bearer + [('Upgrade', 'websocket'), ('Connection', 'Upgrade'), ('Sec-WebSocket-Key', 'dGhlIHNhbXBsZSBub25jZQ=='), ('Sec-WebSocket-Version', '13')]))
write('http', 'chunked', b'POST /api/v1/plans HTTP/1.1\r\nHost: x\r\nAuthorization: Bearer ' + OP.encode() + b'\r\nTransfer-Encoding: chunked\r\n\r\n5\r\n{"mod\r\n0\r\n\r\n')

msgs = [{'type': 'subscribe', 'rate_hz': 100}, {'type': 'increment', **inc}, {'type': 'heartbeat'}, {'type': 'estop'}]
for i, m in enumerate(msgs):
    write('stream', f'op-{m["type"]}', b'\x01' + json.dumps(m).encode())
    write('stream', f'ob-{m["type"]}', b'\x00' + json.dumps(m).encode())
write('stream', 'several', b'\x01' + b'\x1e'.join(json.dumps(m).encode() for m in msgs))

write('motion', 'high', b'\x00' + json.dumps(high).encode())
write('motion', 'high-run', b'\x02' + json.dumps({**high, 'velocity': 0.1}).encode())
write('motion', 'low', b'\x00' + json.dumps(low).encode())
write('motion', 'low-blend', b'\x02' + json.dumps({**low, 'policy': 'blend', 'velocity': 0.1}).encode())
write('motion', 'limits', b'\x00' + json.dumps({**high, 'joint_acceleration_limit': [2, 2, 2]}).encode())
write('motion', 'increment', b'\x01' + json.dumps(inc).encode())


def frame(payload, opcode=1, fin=True, mask=b'\x11\x22\x33\x44'):
    b = bytes([(0x80 if fin else 0) | opcode])
    n = len(payload)
    if n < 126:
        b += bytes([0x80 | n])
    elif n < 65536:
        b += bytes([0x80 | 126]) + struct.pack('>H', n)
    else:
        b += bytes([0x80 | 127]) + struct.pack('>Q', n)
    return b + mask + bytes(c ^ mask[i % 4] for i, c in enumerate(payload))


for m in msgs:
    write('frames', m['type'], frame(json.dumps(m).encode()))
write('frames', 'binary', frame(b'\xff', opcode=2))
write('frames', 'ping-close', frame(b'hi', opcode=9) + frame(struct.pack('>H', 1000), opcode=8))
write('frames', 'fragmented', frame(b'{"type":', fin=False) + frame(b'"heartbeat"}', opcode=0))
write('frames', 'several', b''.join(frame(json.dumps(m).encode()) for m in msgs))

for name, text in [('index', '/index.html'), ('root', '/'), ('vendor', '/vendor/three/build/three.module.js'),
                   ('traversal', '/../config/robot.json'), ('encoded', '/%2e%2e/x'), ('cookie', 'a=b; telerobot_session=00ff'),
                   ('token', OP), ('modules', '/node_modules/uplot/package.json')]:
    write('paths', name, text)

#!/usr/bin/env bash
# Fan-out figure of issue 9: server CPU per delivered telemetry message with N observers, each
# subscribed at the full control rate and receiving a batch every 10 ms (stream.flush_interval_s
# 0.01, so 100 messages/s per client), for telerobotd and, in the same run, for a Node.js `ws`
# peer over TLS that broadcasts the same message shape at the same rate
# (tests/bench/fanout-peer.mjs), once serialising each batch once and once per client. The observers are one Node process (tests/bench/fanout-load.mjs)
# that checks seq and cycle continuity and counts drops; CPU is utime + stime of the server
# process alone, read at the start and end of the counting window. Deadline misses come from
# telerobotd's /metrics: over SECONDS with no observer, and over the counting window.
# Prints one JSON object.
#   scripts/bench-fanout.sh N SECONDS          (TELEROBOT_BUILD_DIR, default build)
# TELEROBOT_BENCH_SKIP_PEER=1 measures telerobotd only; TELEROBOT_BENCH_KEEP=1 keeps the temp dir.
set -euo pipefail
cd "$(dirname "$0")/.."
n=${1:?usage: scripts/bench-fanout.sh N SECONDS}
seconds=${2:-10}
build=${TELEROBOT_BUILD_DIR:-build}
telerobotd=${TELEROBOTD:-$build/bin/telerobotd}
# SCHED_FIFO for the loop as in production when we may (root); 0 otherwise.
rt_priority=${TELEROBOT_BENCH_RT_PRIORITY:-$([ "$(id -u)" = 0 ] && echo 80 || echo 0)}
tmp=$(mktemp -d)
pids=()
cleanup() {
  for p in "${pids[@]}"; do kill "$p" 2>/dev/null || true; done
  wait 2>/dev/null || true
  [ -n "${TELEROBOT_BENCH_KEEP:-}" ] || rm -rf "$tmp"
}
trap cleanup EXIT
[ -n "${TELEROBOT_BENCH_KEEP:-}" ] && echo "temp: $tmp" >&2

ticks() { awk '{print $14 + $15}' "/proc/$1/stat"; }
hz=$(getconf CLK_TCK)
wait_for_line() {  # FILE PATTERN PID
  for _ in $(seq 200); do
    grep -q "$2" "$1" 2>/dev/null && return 0
    kill -0 "$3" 2>/dev/null || { echo "bench-fanout: process $3 exited: $(cat "$1" "$1.err" 2>/dev/null)" >&2; exit 1; }
    sleep 0.1
  done
  echo "bench-fanout: no '$2' in $1" >&2
  exit 1
}

token=bench-observer-token-0123456789
# TELEROBOT_BENCH_IO_THREADS sets server.io_threads (default: the shipped config's).
io_threads=${TELEROBOT_BENCH_IO_THREADS:+, \"io_threads\": $TELEROBOT_BENCH_IO_THREADS}
# TELEROBOT_BENCH_BATCHED_SENDS=false sets stream.batched_sends (default: the shipped config's).
batched=${TELEROBOT_BENCH_BATCHED_SENDS:+, \"batched_sends\": $TELEROBOT_BENCH_BATCHED_SENDS}
cat > "$tmp/telerobot.json" <<JSON
{"paths": {"robot_config": "$(pwd)/config/robot.json", "web_root": "$(pwd)/web"},
 "limits": {"max_connections_per_address": $((n + 64)), "max_connections": $((n + 64))},
 "stream": {"flush_interval_s": 0.01$batched},
 "server": {"log_level": "warn"$io_threads},
 "realtime": {"priority": $rt_priority}}
JSON
TELEROBOT_OBSERVER_TOKEN=$token "$telerobotd" --config "$tmp/telerobot.json" --port 0 --data-dir "$tmp/data" \
  > "$tmp/telerobotd.out" 2> "$tmp/telerobotd.out.err" &
daemon=$!; pids+=("$daemon")
wait_for_line "$tmp/telerobotd.out" '^ca: ' "$daemon"
port=$(sed -n 's/^listening on https:\/\/[^:]*:\([0-9]*\)$/\1/p' "$tmp/telerobotd.out")
ca=$(sed -n 's/^ca: //p' "$tmp/telerobotd.out")
tls_dir=$(dirname "$ca")
metrics() {
  curl -s --cacert "$ca" -H "Authorization: Bearer $token" "https://127.0.0.1:$port/metrics" |
    awk '/^telerobot_control_deadline_misses_total / {print $2}'
}
sleep 2

# Idle: the loop and the hub running, nobody connected.
m0=$(metrics); c0=$(ticks "$daemon"); s0=$(date +%s.%N)
sleep "$seconds"
c1=$(ticks "$daemon"); s1=$(date +%s.%N); m1=$(metrics)
idle_pct=$(echo "$c0 $c1 $hz $s0 $s1" | awk '{printf "%.1f", ($2 - $1) * 100 / $3 / ($5 - $4)}')
idle_misses=$((m1 - m0))

# One real telemetry message, the peer's template.
node -e '
  const path = require("node:path");
  const WebSocket = require(path.resolve("tests/integration/node_modules/ws"));
  const [port, token, ca] = process.argv.slice(1);
  const ws = new WebSocket(`wss://127.0.0.1:${port}/api/v1/stream`,
    { headers: { authorization: `Bearer ${token}` }, ca: require("node:fs").readFileSync(ca) });
  ws.on("message", (d) => {
    const m = JSON.parse(d);
    if (m.type === "hello") ws.send(JSON.stringify({ type: "subscribe", rate_hz: m.control_rate_hz }));
    if (m.type === "telemetry" && m.seq > 2) { console.log(String(d)); process.exit(0); }
  });
  setTimeout(() => process.exit(1), 10000);
' "$port" "$token" "$ca" > "$tmp/template.json"

node tests/bench/fanout-load.mjs --port "$port" --token "$token" --ca "$ca" --n "$n" --seconds "$seconds" \
  --pid "$daemon" --metrics > "$tmp/ours.json"

# The peer, twice: the batch serialised once and shared (as telerobotd does), and serialised
# per client (JSON.stringify of each client's message, as rosbridge and most bridges do).
run_peer() {  # MODE → the load client's JSON
  node tests/bench/fanout-peer.mjs --cert "$tls_dir/server.crt" --key "$tls_dir/server.key" \
    --template "$tmp/template.json" --control-rate-hz 1000 --flush-interval-s 0.01 --serialise "$1" \
    > "$tmp/peer-$1.out" 2> "$tmp/peer-$1.out.err" &
  local peer=$!
  pids+=("$peer")
  wait_for_line "$tmp/peer-$1.out" '^listening on' "$peer"
  local peer_port
  peer_port=$(sed -n 's/^listening on https:\/\/[^:]*:\([0-9]*\)$/\1/p' "$tmp/peer-$1.out")
  node tests/bench/fanout-load.mjs --port "$peer_port" --ca "$ca" --n "$n" --seconds "$seconds" --pid "$peer"
  kill "$peer"
}
peer_shared=null
peer_per_client=null
if [ -z "${TELEROBOT_BENCH_SKIP_PEER:-}" ]; then
  peer_shared=$(run_peer shared)
  peer_per_client=$(run_peer per-client)
fi

node -e '
  const [n, seconds, cpus, idlePct, idleMisses, ours, shared, perClient] = process.argv.slice(1);
  const o = JSON.parse(ours), p = JSON.parse(shared), q = JSON.parse(perClient);
  const idleUs = Number(idlePct) * 1e4;  // µs of CPU per second with nobody connected
  o.idle_cpu_pct = Number(idlePct);
  o.cpu_us_per_message_above_idle = o.delivered ?
    Math.round(((o.server_cpu_s * 1e6 - idleUs * o.window_s) / o.delivered) * 100) / 100 : null;
  o.deadline_misses = { idle: Number(idleMisses), observers: o.deadline_misses };
  // ratio_*: the peer against the whole CPU of telerobotd, its idle loop and simulated arm
  // included (the peer has none); ratio_*_above_idle: against what the observers add to it.
  const ratio = (x, ours = o.cpu_us_per_message) =>
    (x && ours ? Math.round((x.cpu_us_per_message / ours) * 100) / 100 : null);
  const above = o.cpu_us_per_message_above_idle;
  console.log(JSON.stringify({ observers: Number(n), seconds: Number(seconds), cpus: Number(cpus),
    telerobotd: o, peer_shared: p, peer_per_client: q, ratio_shared: ratio(p), ratio_per_client: ratio(q),
    ratio_shared_above_idle: ratio(p, above), ratio_per_client_above_idle: ratio(q, above) }));
' "$n" "$seconds" "$(nproc)" "$idle_pct" "$idle_misses" "$(cat "$tmp/ours.json")" "$peer_shared" "$peer_per_client"

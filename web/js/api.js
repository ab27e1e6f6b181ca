// REST client for /api/v1. Same origin, session cookie only: the token never appears in a URL.

/** An error answer from the server, or a failure to reach it. */
export class ApiError extends Error {
  constructor(status, code, message, details) {
    super(message);
    this.name = 'ApiError';
    this.status = status;   // HTTP status, 0 when the server could not be reached
    this.code = code;       // the server's snake_case code
    this.details = details; // the whole error object, for fields such as an index
  }
}

async function parse_body(res) {
  const text = await res.text();
  if (!text) return null;
  try { return JSON.parse(text); } catch { return text; }
}

/** One JSON request. Resolves with the parsed answer, rejects with ApiError. */
export async function request(method, path, body, { timeout_ms = 15000 } = {}) {
  const opts = { method, credentials: 'same-origin', cache: 'no-store', headers: { Accept: 'application/json' } };
  if (body !== undefined) {
    opts.headers['Content-Type'] = 'application/json';
    opts.body = JSON.stringify(body);
  }
  const ctrl = new AbortController();
  const timer = setTimeout(() => ctrl.abort(), timeout_ms);
  opts.signal = ctrl.signal;
  let res;
  try {
    res = await fetch(path, opts);
  } catch (e) {
    const why = e.name === 'AbortError' ? 'no answer within ' + timeout_ms / 1000 + ' s' : e.message;
    throw new ApiError(0, 'network_error', 'The server could not be reached (' + why + ').');
  } finally {
    clearTimeout(timer);
  }
  const data = await parse_body(res);
  if (!res.ok) {
    const err = data && typeof data === 'object' ? data.error : null;
    throw new ApiError(res.status, err?.code ?? 'http_' + res.status,
      err?.message ?? 'HTTP ' + res.status + (res.statusText ? ' ' + res.statusText : ''), err ?? null);
  }
  return data;
}

/** A text resource (the CSV records). */
export async function get_text(path) {
  let res;
  try {
    res = await fetch(path, { credentials: 'same-origin', cache: 'no-store' });
  } catch (e) {
    throw new ApiError(0, 'network_error', 'The server could not be reached (' + e.message + ').');
  }
  if (!res.ok) {
    const data = await parse_body(res);
    const err = data && typeof data === 'object' ? data.error : null;
    throw new ApiError(res.status, err?.code ?? 'http_' + res.status, err?.message ?? 'HTTP ' + res.status, err);
  }
  return res.text();
}

export const api = {
  login: (token) => request('POST', '/api/v1/login', { token }),
  session: () => request('GET', '/api/v1/session'),
  health: () => request('GET', '/api/v1/health', undefined, { timeout_ms: 5000 }),
  robot: () => request('GET', '/api/v1/robot'),
  state: () => request('GET', '/api/v1/state', undefined, { timeout_ms: 5000 }),
  take_lock: (lease_s) => request('POST', '/api/v1/lock', { lease_s }),
  release_lock: () => request('DELETE', '/api/v1/lock'),
  plan: (req) => request('POST', '/api/v1/plans', req, { timeout_ms: 60000 }),
  execute: (req) => request('POST', '/api/v1/motions', req, { timeout_ms: 60000 }),
  motions: () => request('GET', '/api/v1/motions'),
  motion: (id) => request('GET', '/api/v1/motions/' + encodeURIComponent(id)),
  record_url: (id) => '/api/v1/motions/' + encodeURIComponent(id) + '/record.csv',
  increment: (body) => request('POST', '/api/v1/increments', body),
  stop: () => request('POST', '/api/v1/stop', {}),
  estop: () => request('POST', '/api/v1/estop', {}, { timeout_ms: 5000 }),
  reset: () => request('POST', '/api/v1/reset', {}),
};

// The WebSocket stream: telemetry and events in, increments and heartbeats out. The cookie
// authenticates the upgrade (same origin). It does not reconnect by itself: link.js decides when
// (with backoff, after checking that the server answers and the session still holds).

export class Stream {
  /**
   * handlers: on_state(state), on_closed(), on_telemetry(msg), on_event(msg), on_dropped(count),
   * on_gap(missing), on_reply(msg) for ack/error, on_hello(msg).
   */
  constructor(handlers) {
    this.h = handlers;
    this.ws = null;
    this.state = 'offline';
    this.rate_hz = 50;
    this.last_seq = null;
    this.messages = 0;
    this.last_message_ms = 0;  // performance.now() of the last message
  }

  url() {
    const proto = location.protocol === 'https:' ? 'wss:' : 'ws:';
    return proto + '//' + location.host + '/api/v1/stream';
  }

  open() {
    if (this.ws) return;
    this.set_state(this.messages ? 'reconnecting' : 'connecting');
    let ws;
    try { ws = new WebSocket(this.url()); } catch { this.set_state('offline'); this.h.on_closed?.(); return; }
    this.ws = ws;
    ws.onopen = () => {
      this.last_seq = null;
      this.last_message_ms = performance.now();
      this.set_state('connected');
      this.subscribe(this.rate_hz);
    };
    ws.onmessage = (ev) => this.dispatch(ev.data);
    ws.onclose = () => {
      if (this.ws !== ws) return; // an old socket
      this.ws = null;
      this.set_state('offline');
      this.h.on_closed?.();
    };
    ws.onerror = () => { /* onclose follows */ };
  }

  /** Closes on purpose (logout); no on_closed. */
  close() {
    const ws = this.ws;
    this.ws = null;
    if (ws) { ws.onclose = null; ws.close(); }
    this.set_state('offline');
  }

  /** Gives up on a socket that went quiet (a half-open connection): on_closed follows. */
  drop() {
    const ws = this.ws;
    if (!ws) return;
    this.ws = null;
    ws.onclose = null;
    try { ws.close(); } catch { /* already closing */ }
    this.set_state('offline');
    this.h.on_closed?.();
  }

  set_state(s) {
    this.state = s;
    this.h.on_state?.(s);
  }

  get is_open() { return this.ws !== null && this.ws.readyState === WebSocket.OPEN; }

  send(obj) {
    if (!this.is_open) return false;
    this.ws.send(JSON.stringify(obj));
    return true;
  }

  subscribe(rate_hz) {
    this.rate_hz = rate_hz;
    return this.send({ type: 'subscribe', rate_hz });
  }

  heartbeat() { return this.send({ type: 'heartbeat' }); }

  dispatch(text) {
    let msg;
    try { msg = JSON.parse(text); } catch { return; }
    this.messages++;
    this.last_message_ms = performance.now();
    switch (msg.type) {
      case 'telemetry':
        if (this.last_seq !== null && msg.seq > this.last_seq + 1) this.h.on_gap?.(msg.seq - this.last_seq - 1);
        this.last_seq = msg.seq;
        this.h.on_telemetry?.(msg);
        break;
      case 'event': this.h.on_event?.(msg); break;
      case 'hello': this.h.on_hello?.(msg); break;
      case 'dropped': this.h.on_dropped?.(msg.count); break;
      case 'ack':
      case 'error': this.h.on_reply?.(msg); break;
      default: break; // heartbeat echoes and future message types
    }
  }
}

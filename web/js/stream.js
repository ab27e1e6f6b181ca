// The WebSocket stream: telemetry and events in, increments and heartbeats out.
// Reconnects with backoff; the cookie authenticates the upgrade (same origin).

export class Stream {
  /**
   * handlers: on_state(state), on_telemetry(msg), on_event(msg), on_dropped(count),
   * on_gap(missing), on_reply(msg) for ack/error.
   */
  constructor(handlers) {
    this.h = handlers;
    this.ws = null;
    this.state = 'offline';
    this.rate_hz = 50;
    this.retry_ms = 500;
    this.want_open = false;
    this.last_seq = null;
    this.timer = null;
    this.messages = 0;
  }

  url() {
    const proto = location.protocol === 'https:' ? 'wss:' : 'ws:';
    return proto + '//' + location.host + '/api/v1/stream';
  }

  open() {
    this.want_open = true;
    if (this.ws) return;
    this.set_state(this.messages ? 'reconnecting' : 'connecting');
    let ws;
    try { ws = new WebSocket(this.url()); } catch { this.schedule(); return; }
    this.ws = ws;
    ws.onopen = () => {
      this.retry_ms = 500;
      this.last_seq = null;
      this.set_state('connected');
      this.subscribe(this.rate_hz);
    };
    ws.onmessage = (ev) => this.dispatch(ev.data);
    ws.onclose = () => {
      this.ws = null;
      this.set_state(this.want_open ? 'reconnecting' : 'offline');
      if (this.want_open) this.schedule();
    };
    ws.onerror = () => { /* onclose follows and reconnects */ };
  }

  close() {
    this.want_open = false;
    clearTimeout(this.timer);
    if (this.ws) this.ws.close();
  }

  schedule() {
    clearTimeout(this.timer);
    this.timer = setTimeout(() => this.open(), this.retry_ms);
    this.retry_ms = Math.min(this.retry_ms * 2, 5000);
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

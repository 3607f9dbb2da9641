// WebSocket /api/v1/stream with automatic reconnect (exponential backoff,
// 0.5 s doubling up to 10 s, reset after a hello). When the robot requires a
// token, a fresh ticket (POST /api/v1/auth/ticket) goes on the URL.

import {post} from './api.js';

export class Stream {
  constructor({topics, onMessage, onState, needTicket}) {
    this.topics = topics;
    this.onMessage = onMessage;
    this.onState = onState;
    this.needTicket = needTicket;  // () => bool
    this.delayMs = 500;
    this.ws = null;
    this.timer = null;
    this.closed = false;
    this.attempt = 0;
    this.generation = 0;
  }

  async connect() {
    if (this.closed) return;
    clearTimeout(this.timer);
    const generation = ++this.generation;
    if (this.ws) { const old = this.ws; this.ws = null; old.close(); }
    this.attempt += 1;
    this.onState('connecting', `connecting (attempt ${this.attempt})`);
    let url = `${location.protocol === 'https:' ? 'wss' : 'ws'}://${location.host}/api/v1/stream`;
    if (this.needTicket()) {
      try {
        const t = await post('/api/v1/auth/ticket');
        url += `?ticket=${encodeURIComponent(t.ticket)}`;
      } catch (e) {
        if (generation !== this.generation) return;
        this.onState('offline', `no stream ticket: ${e.message}`);
        this.retry();
        return;
      }
    }
    if (generation !== this.generation) return;  // a newer connect() won
    const ws = new WebSocket(url);
    this.ws = ws;
    ws.onmessage = (ev) => {
      let msg;
      try { msg = JSON.parse(ev.data); } catch { return; }
      if (msg.type === 'hello') {
        this.delayMs = 500;
        this.attempt = 0;
        this.onState('online', 'connected');
        const wanted = this.topics.filter((t) => (msg.topics || []).includes(t));
        ws.send(JSON.stringify({op: 'subscribe', topics: wanted}));
      }
      this.onMessage(msg);
    };
    ws.onclose = () => {
      if (this.ws !== ws) return;
      this.ws = null;
      this.retry();
    };
    ws.onerror = () => { /* onclose follows and retries */ };
  }

  retry() {
    if (this.closed) return;
    const s = Math.round(this.delayMs / 100) / 10;
    this.onState('offline', `disconnected, retrying in ${s} s`);
    this.timer = setTimeout(() => this.connect(), this.delayMs);
    this.delayMs = Math.min(this.delayMs * 2, 10000);
  }

  // Reconnect now (e.g. after a token was entered).
  restart() {
    this.delayMs = 500;
    this.connect();
  }
}

// Teleop by keyboard and by an on-screen pad. While a direction is held,
// POST /api/v1/teleop is renewed every 200 ms (the server lets a command
// expire after 0.5 s); on release one zero command stops the robot.

const RENEW_MS = 200;
const TURN_RADPS = 0.8;
const KEYS = {ArrowUp: 'up', ArrowDown: 'down', ArrowLeft: 'left', ArrowRight: 'right'};

export class Teleop {
  constructor({send, speed, onState}) {
    this.send = send;      // async ({linear_mps, angular_radps}) => void
    this.speed = speed;    // () => m/s
    this.onState = onState;
    this.held = new Set();
    this.timer = null;
    this.inflight = false;
  }

  command() {
    const v = this.speed();
    let linear = 0, angular = 0;
    if (this.held.has('up')) linear += v;
    if (this.held.has('down')) linear -= v;
    if (this.held.has('left')) angular += TURN_RADPS;
    if (this.held.has('right')) angular -= TURN_RADPS;
    return {linear_mps: linear, angular_radps: angular};
  }

  async tick() {
    if (this.inflight) return;
    this.inflight = true;
    try { await this.send(this.command()); } finally { this.inflight = false; }
  }

  press(dir) {
    if (this.held.has(dir)) return;
    this.held.add(dir);
    this.onState(`driving: ${[...this.held].join(' + ')}`);
    this.tick();
    if (!this.timer) this.timer = setInterval(() => this.tick(), RENEW_MS);
  }

  release(dir) {
    if (!this.held.delete(dir)) return;
    if (this.held.size) { this.tick(); return; }
    this.stop();
  }

  stop() {
    const wasDriving = this.timer !== null || this.held.size > 0;
    this.held.clear();
    clearInterval(this.timer);
    this.timer = null;
    this.onState('not driving');
    if (wasDriving) this.send({linear_mps: 0, angular_radps: 0});
  }

  // Arrow keys drive unless focus is in a field that uses them.
  attachKeyboard(target) {
    const usesArrows = (el) => el && (el.tagName === 'INPUT' || el.tagName === 'SELECT' ||
        el.tagName === 'TEXTAREA' || el.isContentEditable || el.closest('dialog[open]'));
    target.addEventListener('keydown', (e) => {
      const dir = KEYS[e.key];
      if (!dir || usesArrows(e.target) || e.altKey || e.ctrlKey || e.metaKey) return;
      e.preventDefault();
      if (!e.repeat) this.press(dir);
    });
    target.addEventListener('keyup', (e) => {
      const dir = KEYS[e.key];
      if (!dir) return;
      if (this.held.has(dir)) { e.preventDefault(); this.release(dir); }
    });
    window.addEventListener('blur', () => this.stop());
    document.addEventListener('visibilitychange', () => { if (document.hidden) this.stop(); });
  }

  attachPad(pad) {
    for (const button of pad.querySelectorAll('[data-drive]')) {
      const dir = button.dataset.drive;
      if (dir === 'stop') {
        button.addEventListener('click', () => this.stop());
        continue;
      }
      const down = (e) => { e.preventDefault(); button.setPointerCapture?.(e.pointerId); this.press(dir); };
      const up = () => this.release(dir);
      button.addEventListener('pointerdown', down);
      button.addEventListener('pointerup', up);
      button.addEventListener('pointercancel', up);
      button.addEventListener('lostpointercapture', up);
      // Keyboard on the pad: Space/Enter held on a focused pad button.
      button.addEventListener('keydown', (e) => {
        if ((e.key === ' ' || e.key === 'Enter') && !e.repeat) { e.preventDefault(); this.press(dir); }
      });
      button.addEventListener('keyup', (e) => {
        if (e.key === ' ' || e.key === 'Enter') { e.preventDefault(); this.release(dir); }
      });
    }
  }
}

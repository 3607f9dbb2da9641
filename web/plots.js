// Canvas drawings: the compass dial, the azimuth-over-time plot (paper
// Fig. 8), the landmark tree (Fig. 2), the top-down world plot (Fig. 6/7)
// and the bearing strip. Pure functions of their inputs; no network.

const TAU = 2 * Math.PI;
const COLORS = {
  ink: '#1d2330', grid: '#d5d9e0', faint: '#8a94a6', azimuth: '#1f5fbf',
  switch: '#c62828', block: 'rgba(60, 60, 60, 0.13)', arrival: '#1a7f37',
  homing: '#d9480f', robot: '#1f5fbf', taught: '#1d2330', repeat: '#1f5fbf',
  trimmed: '#c9ced8',
};

// Sizes the backing store to the element's CSS box and the pixel ratio.
export function prepare(canvas) {
  const ratio = window.devicePixelRatio || 1;
  const w = Math.max(1, Math.round(canvas.clientWidth));
  const h = Math.max(1, Math.round(canvas.clientHeight));
  if (canvas.width !== Math.round(w * ratio) || canvas.height !== Math.round(h * ratio)) {
    canvas.width = Math.round(w * ratio);
    canvas.height = Math.round(h * ratio);
  }
  const ctx = canvas.getContext('2d');
  ctx.setTransform(ratio, 0, 0, ratio, 0, 0);
  ctx.clearRect(0, 0, w, h);
  ctx.font = '12px system-ui, sans-serif';
  return {ctx, w, h};
}

export const wrapPi = (a) => Math.atan2(Math.sin(a), Math.cos(a));
export const deg = (a) => a * 180 / Math.PI;

function arrow(ctx, cx, cy, angle, len, color, width) {
  // angle: math convention (CCW from +x), screen y points down.
  const x = cx + Math.cos(angle) * len;
  const y = cy - Math.sin(angle) * len;
  ctx.strokeStyle = color; ctx.fillStyle = color; ctx.lineWidth = width;
  ctx.beginPath(); ctx.moveTo(cx, cy); ctx.lineTo(x, y); ctx.stroke();
  const head = Math.min(12, len * 0.25);
  ctx.beginPath();
  ctx.moveTo(x, y);
  ctx.lineTo(x - head * Math.cos(angle - 0.4), y + head * Math.sin(angle - 0.4));
  ctx.lineTo(x - head * Math.cos(angle + 0.4), y + head * Math.sin(angle + 0.4));
  ctx.closePath(); ctx.fill();
}

// World-fixed dial: +x of the world points right (0°), angles CCW. The
// robot heading and the homing direction (heading + body-frame azimuth).
export function drawCompass(canvas, {heading, homingAzimuth}) {
  const {ctx, w, h} = prepare(canvas);
  const cx = w / 2, cy = h / 2, r = Math.min(w, h) / 2 - 22;
  ctx.strokeStyle = COLORS.grid; ctx.lineWidth = 1;
  ctx.beginPath(); ctx.arc(cx, cy, r, 0, TAU); ctx.stroke();
  ctx.fillStyle = COLORS.faint; ctx.textAlign = 'center'; ctx.textBaseline = 'middle';
  for (let d = 0; d < 360; d += 30) {
    const a = d * Math.PI / 180;
    const inner = d % 90 === 0 ? r - 10 : r - 5;
    ctx.beginPath();
    ctx.moveTo(cx + Math.cos(a) * inner, cy - Math.sin(a) * inner);
    ctx.lineTo(cx + Math.cos(a) * r, cy - Math.sin(a) * r);
    ctx.stroke();
    if (d % 90 === 0) ctx.fillText(`${d}°`, cx + Math.cos(a) * (r + 11), cy - Math.sin(a) * (r + 9));
  }
  if (Number.isFinite(heading)) arrow(ctx, cx, cy, heading, r * 0.8, COLORS.robot, 4);
  if (Number.isFinite(heading) && Number.isFinite(homingAzimuth)) {
    ctx.setLineDash([6, 4]);
    arrow(ctx, cx, cy, heading + homingAzimuth, r * 0.95, COLORS.homing, 3);
    ctx.setLineDash([]);
  }
  ctx.fillStyle = COLORS.ink; ctx.beginPath(); ctx.arc(cx, cy, 4, 0, TAU); ctx.fill();
}

// Fig. 8. samples: [{t, az}] (az in rad, body frame, null = no direction);
// switches: [{t, reason}]; blocks: [[t0, t1|null]]; now: latest t.
export function drawAzimuthPlot(canvas, {samples, switches, blocks, now, windowS = 60}) {
  const {ctx, w, h} = prepare(canvas);
  const left = 44, right = 10, top = 10, bottom = 24;
  const pw = w - left - right, ph = h - top - bottom;
  const t1 = Number.isFinite(now) ? now : 0, t0 = t1 - windowS;
  const X = (t) => left + (t - t0) / windowS * pw;
  const Y = (d) => top + (180 - d) / 360 * ph;
  // The switching timeout: shaded bands.
  ctx.fillStyle = COLORS.block;
  for (const [b0, b1] of blocks) {
    const a = Math.max(b0, t0), b = Math.min(b1 ?? t1, t1);
    if (b > a) ctx.fillRect(X(a), top, X(b) - X(a), ph);
  }
  // Grid: every 45°, ±90° dashed (the turn-back criterion).
  ctx.lineWidth = 1; ctx.fillStyle = COLORS.faint;
  ctx.textAlign = 'right'; ctx.textBaseline = 'middle';
  for (let d = -180; d <= 180; d += 45) {
    ctx.strokeStyle = Math.abs(d) === 90 ? COLORS.ink : COLORS.grid;
    ctx.setLineDash(Math.abs(d) === 90 ? [5, 4] : []);
    ctx.beginPath(); ctx.moveTo(left, Y(d)); ctx.lineTo(left + pw, Y(d)); ctx.stroke();
    ctx.fillText(`${d}°`, left - 4, Y(d));
  }
  ctx.setLineDash([]);
  ctx.textAlign = 'center'; ctx.textBaseline = 'top';
  for (let s = 0; s <= windowS; s += 10) ctx.fillText(`${s - windowS} s`, X(t0 + s), top + ph + 6);
  // Viewframe switches: red verticals; δ_t arrivals: green asterisks.
  for (const s of switches) {
    if (s.t < t0 || s.t > t1) continue;
    ctx.strokeStyle = COLORS.switch; ctx.lineWidth = 1.5;
    ctx.beginPath(); ctx.moveTo(X(s.t), top); ctx.lineTo(X(s.t), top + ph); ctx.stroke();
    if (s.reason === 'similarity' || s.reason === 'at_reference' || s.reason === 'delta_t') {
      ctx.fillStyle = COLORS.arrival; ctx.font = 'bold 20px system-ui, sans-serif';
      ctx.fillText('*', X(s.t), Y(0) - 8);
      ctx.font = '12px system-ui, sans-serif'; ctx.fillStyle = COLORS.faint;
    }
  }
  // The azimuth: a blue line, broken where there was no direction or a wrap.
  ctx.strokeStyle = COLORS.azimuth; ctx.lineWidth = 2; ctx.beginPath();
  let pen = false, prev = null;
  for (const p of samples) {
    if (p.t < t0 || p.az === null || !Number.isFinite(p.az)) { pen = false; prev = null; continue; }
    const d = deg(wrapPi(p.az));
    if (prev !== null && Math.abs(d - prev) > 180) pen = false;
    if (pen) ctx.lineTo(X(p.t), Y(d)); else ctx.moveTo(X(p.t), Y(d));
    pen = true; prev = d;
  }
  ctx.stroke();
  ctx.strokeStyle = COLORS.grid; ctx.strokeRect(left, top, pw, ph);
  if (!samples.length) {
    ctx.fillStyle = COLORS.faint; ctx.textAlign = 'center'; ctx.textBaseline = 'middle';
    ctx.fillText('no homing direction yet: start a repeat', left + pw / 2, top + ph / 2 - 14);
  }
}

// Fig. 2: the tree, root on top, one row per level, the viewframes as
// branches ending in leaves. trim: levels that a prune would cut (drawn pale).
export function drawTree(canvas, tree, trim = 0) {
  const {ctx, w, h} = prepare(canvas);
  if (!tree || !Array.isArray(tree.nodes) || !tree.nodes.length) {
    ctx.fillStyle = COLORS.faint; ctx.textAlign = 'center';
    ctx.fillText('no tree to show', w / 2, h / 2);
    return;
  }
  const byId = new Map(tree.nodes.map((n) => [n.id, {...n, children: []}]));
  let maxDepth = 0;
  for (const n of byId.values()) {
    maxDepth = Math.max(maxDepth, n.depth ?? 0);
    if (n.parent !== null && n.parent !== undefined && byId.has(n.parent)) byId.get(n.parent).children.push(n);
  }
  const roots = [...byId.values()].filter((n) => n.parent === null || n.parent === undefined || !byId.has(n.parent));
  // Leaves in viewframe order when known.
  const leafOrder = new Map();
  (tree.viewframes || []).forEach((v, i) => { if (!leafOrder.has(v.node)) leafOrder.set(v.node, v.index ?? i); });
  const order = (n) => leafOrder.has(n.id) ? leafOrder.get(n.id) : Infinity;
  const minOrder = (n) => n.children.length ? Math.min(...n.children.map(minOrder)) : order(n);
  for (const n of byId.values()) n.children.sort((a, b) => minOrder(a) - minOrder(b));
  const leaves = [];
  const collect = (n) => { if (!n.children.length) leaves.push(n); else n.children.forEach(collect); };
  roots.sort((a, b) => minOrder(a) - minOrder(b)).forEach(collect);
  const top = 22, bottom = 30, left = 40, right = 16;
  const rowH = maxDepth ? (h - top - bottom) / maxDepth : 0;
  const colW = (w - left - right) / Math.max(1, leaves.length);
  leaves.forEach((n, i) => { n.x = left + colW * (i + 0.5); });
  const place = (n) => {
    n.children.forEach(place);
    if (n.children.length) n.x = n.children.reduce((s, c) => s + c.x, 0) / n.children.length;
    n.y = top + (n.depth ?? 0) * rowH;
  };
  roots.forEach(place);
  const cutDepth = maxDepth + 1 - trim;  // depths >= cutDepth go
  const cut = (n) => trim > 0 && (n.depth ?? 0) >= cutDepth;
  ctx.fillStyle = COLORS.faint; ctx.textAlign = 'right'; ctx.textBaseline = 'middle';
  for (let d = 0; d <= maxDepth; d++) ctx.fillText(`L${d}`, left - 10, top + d * rowH);
  for (const n of byId.values()) {
    for (const c of n.children) {
      ctx.strokeStyle = cut(c) ? COLORS.trimmed : COLORS.ink; ctx.lineWidth = 1.5;
      ctx.setLineDash(cut(c) ? [4, 3] : []);
      ctx.beginPath(); ctx.moveTo(n.x, n.y); ctx.lineTo(c.x, c.y); ctx.stroke();
    }
  }
  ctx.setLineDash([]);
  const radius = Math.max(3, Math.min(9, colW / 3));
  ctx.textAlign = 'center';
  for (const n of byId.values()) {
    ctx.fillStyle = cut(n) ? COLORS.trimmed : (n.landmarks > 0 ? COLORS.azimuth : '#fff');
    ctx.strokeStyle = cut(n) ? COLORS.trimmed : COLORS.ink; ctx.lineWidth = 1;
    ctx.beginPath(); ctx.arc(n.x, n.y, radius, 0, TAU); ctx.fill(); ctx.stroke();
    if (colW > 22 || n.children.length) {
      ctx.fillStyle = cut(n) ? COLORS.faint : COLORS.ink; ctx.textBaseline = 'bottom';
      ctx.fillText(String(n.landmarks ?? ''), n.x, n.y - radius - 1);
    }
  }
  ctx.textBaseline = 'top'; ctx.fillStyle = COLORS.switch;
  const step = Math.max(1, Math.ceil(28 / colW));
  (tree.viewframes || []).forEach((v, i) => {
    const leaf = byId.get(v.node);
    if (leaf && i % step === 0) ctx.fillText(`${v.index ?? i}`, leaf.x, h - bottom + 8);
  });
}

// Fig. 6/7: taught path, viewframe locations, repeat paths, the robot.
export function drawTopdown(canvas, {taught = [], viewframes = [], repeats = [], robot = null, live = []}) {
  const {ctx, w, h} = prepare(canvas);
  const pts = [...taught, ...viewframes, ...repeats.flat(), ...live];
  if (robot) pts.push(robot);
  if (!pts.length) {
    ctx.fillStyle = COLORS.faint; ctx.textAlign = 'center';
    ctx.fillText('no pose yet (the simulator publishes the topic truth)', w / 2, h / 2);
    return;
  }
  let x0 = Math.min(...pts.map((p) => p.x)), x1 = Math.max(...pts.map((p) => p.x));
  let y0 = Math.min(...pts.map((p) => p.y)), y1 = Math.max(...pts.map((p) => p.y));
  const span = Math.max(4, x1 - x0, y1 - y0) * 1.15;
  const cxw = (x0 + x1) / 2, cyw = (y0 + y1) / 2;
  const m = 24, s = Math.min(w - 2 * m, h - 2 * m) / span;
  const X = (x) => w / 2 + (x - cxw) * s, Y = (y) => h / 2 - (y - cyw) * s;
  // A 1 m grid.
  ctx.strokeStyle = COLORS.grid; ctx.lineWidth = 1;
  for (let gx = Math.floor(cxw - span); gx <= cxw + span; gx++) {
    ctx.beginPath(); ctx.moveTo(X(gx), 0); ctx.lineTo(X(gx), h); ctx.stroke();
  }
  for (let gy = Math.floor(cyw - span); gy <= cyw + span; gy++) {
    ctx.beginPath(); ctx.moveTo(0, Y(gy)); ctx.lineTo(w, Y(gy)); ctx.stroke();
  }
  ctx.fillStyle = COLORS.faint; ctx.textAlign = 'left'; ctx.textBaseline = 'top';
  ctx.fillText('grid 1 m, x right, y up', 6, 4);
  const line = (p, color, width, dash = []) => {
    if (p.length < 2) return;
    ctx.strokeStyle = color; ctx.lineWidth = width; ctx.setLineDash(dash);
    ctx.beginPath(); ctx.moveTo(X(p[0].x), Y(p[0].y));
    for (const q of p) ctx.lineTo(X(q.x), Y(q.y));
    ctx.stroke(); ctx.setLineDash([]);
  };
  line(taught, COLORS.taught, 2);
  repeats.forEach((r) => line(r, COLORS.repeat, 2, [5, 3]));
  line(live, COLORS.homing, 2);
  ctx.fillStyle = COLORS.switch; ctx.font = '11px system-ui, sans-serif';
  ctx.textAlign = 'left'; ctx.textBaseline = 'bottom';
  let lastLabel = null;
  viewframes.forEach((v, i) => {
    ctx.font = 'bold 16px system-ui, sans-serif';
    ctx.fillText('*', X(v.x) - 4, Y(v.y) + 8);
    ctx.font = '11px system-ui, sans-serif';
    const last = i === viewframes.length - 1;
    if (!lastLabel || Math.hypot(X(v.x) - lastLabel.x, Y(v.y) - lastLabel.y) > 22 || last) {
      ctx.fillText(String(v.index ?? i), X(v.x) + 5, Y(v.y) - 2);
      lastLabel = {x: X(v.x), y: Y(v.y)};
    }
  });
  if (robot) {
    const cx = X(robot.x), cy = Y(robot.y), a = robot.yaw || 0;
    ctx.fillStyle = COLORS.robot; ctx.strokeStyle = '#fff'; ctx.lineWidth = 1.5;
    ctx.beginPath();
    ctx.moveTo(cx + Math.cos(a) * 14, cy - Math.sin(a) * 14);
    ctx.lineTo(cx + Math.cos(a + 2.5) * 9, cy - Math.sin(a + 2.5) * 9);
    ctx.lineTo(cx + Math.cos(a - 2.5) * 9, cy - Math.sin(a - 2.5) * 9);
    ctx.closePath(); ctx.fill(); ctx.stroke();
  }
}

// Bearings as a strip: azimuth (body frame, −180..180°, 0 = ahead in the
// middle) × elevation. bearings: [{az, el}] in rad; homing: {az, el} | null.
export function drawBearingStrip(canvas, {bearings = [], homing = null}) {
  const {ctx, w, h} = prepare(canvas);
  const left = 40, right = 20, top = 10, bottom = 22;
  const pw = w - left - right, ph = h - top - bottom;
  const X = (az) => left + (180 - deg(wrapPi(az))) / 360 * pw;  // left = +az (CCW)
  const Y = (el) => top + (60 - deg(el)) / 120 * ph;
  ctx.fillStyle = '#11161f'; ctx.fillRect(left, top, pw, ph);
  ctx.strokeStyle = '#39424f'; ctx.lineWidth = 1; ctx.fillStyle = COLORS.faint;
  ctx.textAlign = 'center'; ctx.textBaseline = 'top';
  for (let d = -180; d <= 180; d += 45) {
    const x = left + (180 - d) / 360 * pw;
    ctx.beginPath(); ctx.moveTo(x, top); ctx.lineTo(x, top + ph); ctx.stroke();
    ctx.fillText(d === 0 ? 'ahead' : `${d}°`, x, top + ph + 5);
  }
  ctx.textAlign = 'right'; ctx.textBaseline = 'middle';
  for (let e = -60; e <= 60; e += 30) {
    ctx.beginPath(); ctx.moveTo(left, Y(e * Math.PI / 180)); ctx.lineTo(left + pw, Y(e * Math.PI / 180)); ctx.stroke();
    ctx.fillText(`${e}°`, left - 4, Y(e * Math.PI / 180));
  }
  ctx.fillStyle = '#ffd43b';
  for (const b of bearings) {
    ctx.beginPath(); ctx.arc(X(b.az), Y(b.el || 0), 2.5, 0, TAU); ctx.fill();
  }
  if (homing && Number.isFinite(homing.az)) {
    const x = X(homing.az), y = Y(homing.el || 0);
    ctx.strokeStyle = COLORS.homing; ctx.lineWidth = 3;
    ctx.beginPath(); ctx.moveTo(x, top); ctx.lineTo(x, top + ph); ctx.stroke();
    ctx.beginPath(); ctx.arc(x, y, 9, 0, TAU); ctx.stroke();
  }
}

// Marks over the panorama image (engine::Panorama's convention: azimuth
// +180° at the left edge, ahead in the middle, −180° at the right edge;
// 0.5°/px; elevation el_max at the top row, el_min at the bottom).
// bearings: [{az, el}] rad, every landmark of the frame; rotation: [{az, el}]
// rad, the ones Z∞'s rotation fit kept (Fig. 5 green); flow: [{az, el, daz,
// del}] rad, a landmark's translational flow, from where it is seen to where
// the viewframe saw it (Fig. 5 blue); homing: {az, el} | null.
export const PANORAMA_ELEVATION = {min: -30 * Math.PI / 180, max: 56 * Math.PI / 180};
export function panoramaXY(az, el, w, h) {
  const {min, max} = PANORAMA_ELEVATION;
  return {x: (Math.PI - wrapPi(az)) / TAU * w, y: (max - el) / (max - min) * h};
}
export const PANORAMA_COLORS = {seen: '#f1f3f5', rotation: '#37b24d', flow: '#1c7ed6'};
// Flow vectors are drawn this many times their length: near a viewframe they
// are often a few tenths of a degree, a pixel at 0.5°/px.
export const FLOW_SCALE = 2;
export function drawPanoramaOverlay(canvas, {bearings = [], rotation = [], flow = [], homing = null}) {
  const {ctx, w, h} = prepare(canvas);
  ctx.clearRect(0, 0, w, h);
  const dot = (b, r) => {
    const p = panoramaXY(b.az, b.el || 0, w, h);
    ctx.beginPath(); ctx.arc(p.x, p.y, r, 0, TAU); ctx.fill(); ctx.stroke();
  };
  ctx.strokeStyle = 'rgba(0, 0, 0, 0.6)'; ctx.lineWidth = 0.75;
  ctx.fillStyle = PANORAMA_COLORS.seen;
  for (const b of bearings) dot(b, 1.5);
  ctx.fillStyle = PANORAMA_COLORS.rotation;
  for (const b of rotation) dot(b, 3);
  ctx.strokeStyle = PANORAMA_COLORS.flow; ctx.fillStyle = PANORAMA_COLORS.flow; ctx.lineWidth = 2;
  for (const f of flow) {
    const a = panoramaXY(f.az, f.el || 0, w, h);
    const b = panoramaXY(f.az + FLOW_SCALE * f.daz, (f.el || 0) + FLOW_SCALE * f.del, w, h);
    if (Math.abs(b.x - a.x) > w / 2) continue;  // across the seam
    ctx.beginPath(); ctx.arc(a.x, a.y, 2, 0, TAU); ctx.fill();
    ctx.beginPath(); ctx.moveTo(a.x, a.y); ctx.lineTo(b.x, b.y); ctx.stroke();
  }
  if (homing && Number.isFinite(homing.az)) {
    const p = panoramaXY(homing.az, homing.el || 0, w, h);
    const y = Math.min(Math.max(p.y, 10), h - 10);
    ctx.strokeStyle = COLORS.homing; ctx.lineWidth = 3;
    ctx.beginPath(); ctx.moveTo(p.x, 0); ctx.lineTo(p.x, h); ctx.stroke();
    ctx.beginPath(); ctx.arc(p.x, y, 9, 0, TAU); ctx.stroke();
    ctx.fillStyle = COLORS.homing;  // an arrowhead at the top: "go this way"
    ctx.beginPath(); ctx.moveTo(p.x, 0); ctx.lineTo(p.x - 7, 12); ctx.lineTo(p.x + 7, 12); ctx.closePath(); ctx.fill();
  }
}

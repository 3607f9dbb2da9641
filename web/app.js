// The operators' dashboard. Speaks only the API in proto/ (REST under
// /api/v1 and the stream WebSocket). Features whose endpoints this robot's
// server lacks show "not available on this robot".

import {ApiError, del, get, getAll, ifMatch, patch, post, probeFeatures, request, setToken, token} from './api.js';
import {drawAzimuthPlot, drawBearingStrip, drawCompass, drawPanoramaOverlay, drawTopdown, drawTree, deg, wrapPi} from './plots.js';
import {Stream} from './stream.js';
import {Teleop} from './teleop.js';

const $ = (id) => document.getElementById(id);
const WINDOW_S = 60;
const STORE_PATHS = 'ltnav.paths';

const state = {
  features: {auth: false, library: false, operations: false},
  authRequired: false,
  status: null,
  statusUnavailable: false,     // status answered 503: no robot loop runs
  health: null,                 // the last GET /api/v1/health
  robotLoop: true,              // health.robot_loop: false with camera none
  telemetry: null,
  t: 0,                         // latest server time (s) from telemetry
  samples: [], switches: [], blocks: [],
  lastViewframe: null, blocked: false,
  truth: null,
  workspaces: [], routes: [], operations: [],
  selectedRoute: null, tree: null, pruneRows: null, pruneTrim: 0, undoVersion: null, undoFrom: null, pruneVersion: null,
  teachPath: null,              // truth samples while teaching
  teachViewframes: [],          // where the teach added viewframes (truth)
  repeatPath: null,             // truth samples while repeating
  repeatRouteId: null,
  teachOperation: null,
  lastMode: null,
  search: null,
};

// ---------- messages ----------

function message(text, kind = 'error', timeoutMs = 9000) {
  const box = $('messages');
  const item = document.createElement('div');
  item.className = `message ${kind}`;
  item.setAttribute('role', kind === 'error' ? 'alert' : 'status');
  const span = document.createElement('span');
  span.textContent = text;
  const close = document.createElement('button');
  close.type = 'button'; close.className = 'small'; close.textContent = 'Dismiss';
  close.setAttribute('aria-label', 'Dismiss message');
  close.addEventListener('click', () => item.remove());
  item.append(span, close);
  box.append(item);
  while (box.children.length > 4) box.firstChild.remove();
  if (timeoutMs) setTimeout(() => item.remove(), timeoutMs);
}

function reportError(e, what) {
  if (e instanceof ApiError && e.status === 401) askToken('The robot wants a token for that.');
  message(`${what}: ${e.message}`, 'error');
}

// Runs an action from a control; errors become messages.
async function act(what, fn) {
  try { return await fn(); } catch (e) { reportError(e, what); return undefined; }
}

// ---------- the dialog ----------

function ask(title, text, {input = null, ok = 'OK', value = '', secret = false} = {}) {
  const dialog = $('ask');
  $('ask-title').textContent = title;
  $('ask-text').textContent = text;
  $('ask-ok').textContent = ok;
  const field = $('ask-input');
  field.hidden = $('ask-label').hidden = !input;
  if (input) { $('ask-label').textContent = input; field.value = value; field.type = secret ? 'password' : 'text'; }
  dialog.returnValue = '';
  dialog.showModal();
  if (input) field.focus(); else $('ask-ok').focus();
  return new Promise((resolve) => {
    dialog.addEventListener('close', () => {
      resolve(dialog.returnValue === 'ok' ? (input ? field.value.trim() : true) : null);
    }, {once: true});
  });
}

async function askToken(reason) {
  if ($('ask').open) return;
  const value = await ask('Token', `${reason} Enter the robot's API token (kept for this browser tab only).`,
                          {input: 'Token', ok: 'Use token', value: token(), secret: true});
  if (value === null) return;
  setToken(value);
  if (streamStarted) stream.restart();
  message('token saved for this tab', 'info', 3000);
}

// ---------- tabs ----------

const TABS = ['live', 'map', 'camera', 'library'];
function showTab(name) {
  for (const t of TABS) {
    const selected = t === name;
    $(`tab-${t}`).setAttribute('aria-selected', String(selected));
    $(`tab-${t}`).tabIndex = selected ? 0 : -1;
    $(`view-${t}`).hidden = !selected;
  }
  if (name === 'map') refreshTree();
  if (name === 'library') refreshLibrary();
  if (name === 'camera') refreshPanorama();
  redraw();
}

// ---------- live state ----------

const num = (x, digits = 2) => (Number.isFinite(x) ? x.toFixed(digits) : '–');
const modeName = (m) => (m === 'e-stopped' ? 'estopped' : m || 'unknown');
const routeName = (id) => {
  const r = state.routes.find((x) => x.id === id);
  return r ? r.name : (id !== null && id !== undefined ? `route ${id}` : 'none');
};

function currentMode() {
  return modeName((state.telemetry && state.telemetry.mode) || (state.status && state.status.mode));
}

function onTelemetry(m) {
  state.telemetry = m;
  if (Number.isFinite(m.t_s)) state.t = m.t_s;
  const mode = modeName(m.mode);
  const navigating = mode === 'repeating' || mode === 'searching' || mode === 'paused';
  const direction = Number.isFinite(m.homing_azimuth_rad) && m.k !== 0;  // K = 0: no direction
  if (direction && navigating) {
    state.samples.push({t: state.t, az: m.homing_azimuth_rad});
  } else if (navigating) {
    state.samples.push({t: state.t, az: null});
  }
  if (Number.isInteger(m.viewframe)) {
    if (state.lastViewframe !== null && m.viewframe !== state.lastViewframe && navigating) {
      addSwitch(state.t, null);
    }
    state.lastViewframe = m.viewframe;
  }
  const blocked = !!m.turn_back_blocked;
  if (blocked && !state.blocked) state.blocks.push([state.t, null]);
  if (!blocked && state.blocked && state.blocks.length) state.blocks[state.blocks.length - 1][1] = state.t;
  state.blocked = blocked;
  state.search = m.search && m.search.active ? m.search : null;
  const cut = state.t - WINDOW_S - 5;
  while (state.samples.length && state.samples[0].t < cut) state.samples.shift();
  while (state.switches.length && state.switches[0].t < cut) state.switches.shift();
  while (state.blocks.length && state.blocks[0][1] !== null && state.blocks[0][1] < cut) state.blocks.shift();
  if (mode !== state.lastMode) onModeChange(state.lastMode, mode);
  state.lastMode = mode;
  renderLive();
}

function addSwitch(t, reason) {
  const last = state.switches[state.switches.length - 1];
  if (last && Math.abs(last.t - t) < 1.0) {
    if (reason && !last.reason) last.reason = reason;
    return;
  }
  state.switches.push({t, reason});
}

function onEvent(m) {
  switch (m.event) {
    case 'viewframe_switch':
      if (m.reason === 'teach_added') {
        if (state.teachPath && state.truth) {
          state.teachViewframes.push({x: state.truth.x, y: state.truth.y, index: m.to});
        }
      } else {
        addSwitch(state.t, m.reason || null);
      }
      break;
    case 'lost': message(`robot lost: ${m.reason || 'no homing direction'}`, 'error'); break;
    case 'reacquired': message('route reacquired', 'info', 4000); break;
    case 'goal_reached': message('goal reached', 'info', 6000); refreshSoon(); break;
    case 'fault': message(`fault: ${m.reason || m.detail || 'see the server log'}`, 'error'); break;
    case 'operation': case 'mission_progress': refreshSoon(); break;
    default: break;
  }
}

function onTruth(m) {
  const p = m.world_from_body || m;
  if (!Number.isFinite(p.x_m)) return;
  state.truth = {x: p.x_m, y: p.y_m, yaw: p.yaw_rad};
  const path = state.teachPath || state.repeatPath;
  if (path) {
    const last = path[path.length - 1];
    if (!last || Math.hypot(last.x - state.truth.x, last.y - state.truth.y) > 0.02) {
      path.push({x: state.truth.x, y: state.truth.y});
    }
  }
  if (!$('view-map').hidden) renderTopdown();
}

function onModeChange(from, to) {
  if (to === 'teaching' && !state.teachPath) {
    state.teachPath = state.truth ? [{...state.truth}] : [];
    state.teachViewframes = [];
  }
  if (to === 'repeating' && !state.repeatPath) {
    state.repeatPath = state.truth ? [{...state.truth}] : [];
    state.repeatRouteId = (state.telemetry && state.telemetry.route_id) ?? (state.status?.route?.id ?? state.repeatRouteId);
  }
  if ((from === 'repeating' || from === 'searching' || from === 'paused') &&
      !['repeating', 'searching', 'paused'].includes(to)) {
    finishRepeatPath();
  }
  updateControls();
}

function finishRepeatPath() {
  if (state.repeatPath && state.repeatPath.length > 1 && state.repeatRouteId !== null) {
    const paths = loadPaths(state.repeatRouteId);
    paths.repeats = [...(paths.repeats || []), state.repeatPath].slice(-5);
    savePaths(state.repeatRouteId, paths);
  }
  state.repeatPath = null;
}

function loadPaths(routeId) {
  try { return JSON.parse(localStorage.getItem(`${STORE_PATHS}.${routeId}`)) || {}; } catch { return {}; }
}
function savePaths(routeId, paths) {
  try { localStorage.setItem(`${STORE_PATHS}.${routeId}`, JSON.stringify(paths)); } catch { /* full */ }
}

function renderConnection(s, text) {
  const el = $('conn');
  el.dataset.state = s;
  el.textContent = `stream: ${text}`;
}

function renderLive() {
  const m = state.telemetry || {};
  const s = state.status || {};
  const mode = currentMode();
  const badge = $('mode-badge');
  badge.dataset.mode = mode;
  badge.textContent = `mode: ${mode}`;
  $('live-mode').textContent = mode;
  const routeId = m.route_id ?? (s.route ? s.route.id : null);
  $('live-route').textContent = s.route && s.route.name ? s.route.name : routeName(routeId);
  const i = m.viewframe ?? s.viewframe, n = m.viewframe_count ?? s.viewframe_count;
  $('live-viewframe').textContent = Number.isInteger(i) && Number.isInteger(n) ? `${i + 1} of ${n}` : '–';
  let progress = null;
  const op = state.operations.find((o) => o.id === s.operation_id);
  if (op && Number.isFinite(op.progress)) progress = op.progress;
  else if (Number.isInteger(m.step) && Number.isInteger(n) && n > 0) progress = Math.min(1, m.step / n);
  else if (Number.isInteger(i) && Number.isInteger(n) && n > 1) {
    const reverse = state.repeatDirection === 'reverse';
    progress = reverse ? (n - 1 - i) / (n - 1) : i / (n - 1);
  }
  const bar = $('live-progress');
  if (mode === 'teaching') {
    // A teach has no known length: an indeterminate bar and what is taught so far.
    bar.removeAttribute('value');
    const kb = Number.isFinite(m.memory_bytes) ? `, ${num(m.memory_bytes / 1024, 1)} kB of map` : '';
    $('live-progress-text').textContent = Number.isInteger(n) ? `taught ${n} viewframe${n === 1 ? '' : 's'}${kb}` : 'teaching';
  } else {
    bar.value = progress ?? 0;
    $('live-progress-text').textContent = progress === null ? '–' : `${Math.round(progress * 100)} %`;
  }
  $('live-k').textContent = m.k ?? '–';
  $('live-n').textContent = m.n ?? '–';
  $('live-v').textContent = num(m.speed_scale);
  $('live-delta').textContent = Number.isFinite(m.delta_t) ? m.delta_t.toExponential(2) : '–';
  const cmd = m.commanded || s.commanded;
  $('live-speed').textContent = cmd ? `${num(cmd.linear_mps)} m/s, ${num(deg(cmd.angular_radps), 0)} °/s` : '–';
  $('live-landmarks').textContent = m.landmarks ?? s.landmarks ?? '–';
  $('live-loop').textContent = `${num(m.loop_rate_hz ?? s.loop_rate_hz, 1)} Hz, frame ${m.frames ?? s.frames ?? '–'}`;
  $('strip-matches').textContent = m.matches ?? '–';

  const lost = mode === 'searching' || (state.search !== null) || m.lost === true;
  const banner = $('lost-banner');
  banner.hidden = !lost;
  if (lost) {
    banner.textContent = `LOST — searching for the route${state.search && state.search.phase ? ` (${state.search.phase})` : ''}. ` +
        'The robot is looking for a known viewframe; stop it or drive it back by hand.';
  }
  const latched = s.estop_latched || mode === 'estopped';
  $('estop-state').textContent = `emergency stop: ${latched ? 'LATCHED' : 'released'}`;
  document.body.classList.toggle('estopped', !!latched);
  $('estop-release').hidden = !latched;
  updateControls();
  if (!$('view-live').hidden || !$('view-camera').hidden) drawLive();
}

function heading() {
  const m = state.telemetry || {}, s = state.status || {};
  if (state.truth) return state.truth.yaw;  // the simulator: the world frame
  if (Number.isFinite(m.heading_rad)) return m.heading_rad;
  if (Number.isFinite(s.heading_rad)) return s.heading_rad;
  const odo = m.odometry || s.odometry;
  return odo ? odo.yaw_rad : NaN;
}

function homing() {
  const m = state.telemetry || {};
  const mode = currentMode();
  if (!Number.isFinite(m.homing_azimuth_rad) || m.k === 0 ||
      !['repeating', 'searching', 'paused'].includes(mode)) return null;
  return {az: m.homing_azimuth_rad, el: m.homing_elevation_rad || 0};
}

function drawLive() {
  const h = heading(), home = homing();
  $('heading-deg').textContent = Number.isFinite(h) ? `${num(deg(wrapPi(h)), 0)}°` : '–';
  $('homing-deg').textContent = home ? `${num(deg(home.az), 0)}° (robot frame)` : '–';
  if (!$('view-live').hidden) {
    drawCompass($('compass'), {heading: h, homingAzimuth: home ? home.az : NaN});
    $('azimuth').dataset.samples = String(state.samples.filter((x) => x.az !== null).length);
    $('azimuth').dataset.switches = String(state.switches.length);
    drawAzimuthPlot($('azimuth'), {samples: state.samples, switches: state.switches,
                                   blocks: state.blocks, now: state.t, windowS: WINDOW_S});
  }
  if (!$('view-camera').hidden) {
    const m = state.telemetry || {};
    const bearings = Array.isArray(m.bearings)
        ? m.bearings.map((b) => (Array.isArray(b) ? {az: b[0], el: b[1]} : {az: b.azimuth_rad, el: b.elevation_rad}))
        : [];
    $('strip-note').hidden = bearings.length > 0;
    drawBearingStrip($('strip'), {bearings, homing: home});
    const flow = Array.isArray(m.flow)
        ? m.flow.filter((f) => Array.isArray(f) && f.length >= 4).map((f) => ({az: f[0], el: f[1], daz: f[2], del: f[3]}))
        : [];
    const rotation = Array.isArray(m.rotation_landmarks)
        ? m.rotation_landmarks.filter((b) => Array.isArray(b) && b.length >= 2).map((b) => ({az: b[0], el: b[1]}))
        : [];
    $('pano-landmarks-key').hidden = bearings.length === 0;
    $('pano-used-key').hidden = rotation.length === 0 && flow.length === 0;
    if (!$('panorama').hidden) {
      const overlay = $('pano-overlay');
      overlay.dataset.rotation = String(rotation.length);
      overlay.dataset.flow = String(flow.length);
      drawPanoramaOverlay(overlay, {bearings, rotation, flow, homing: home});
    }
  }
}

// ---------- camera panorama ----------

// GET /api/v1/camera/panorama about once a second while the Camera tab is
// visible, but only when status says this robot has a panorama
// (camera.panorama: the simulator's, or a replay/capture camera's last
// frame) and its first camera frame has come: the browser logs every non-2xx
// answer as a console error, so the page makes no request it knows will
// fail. Otherwise the note says why there is no image; a request that fails
// anyway backs off quietly and retries.
const PANORAMA_PERIOD_MS = 800, PANORAMA_RETRY_MS = 10000;
let panoramaBusy = false, panoramaRetryAt = 0, panoramaUrl = null;

// true or false from status; null while status is not known yet. A robot
// whose status answers 503 (no robot loop, camera none) has no panorama.
function hasPanorama() {
  if (state.status) return state.status.camera?.panorama === true;
  return state.statusUnavailable ? false : null;
}

function hidePanorama(note) {
  $('panorama').hidden = true;
  const box = $('pano-note');
  box.textContent = note;
  box.hidden = false;
  const overlay = $('pano-overlay');
  overlay.getContext('2d').clearRect(0, 0, overlay.width, overlay.height);
}

async function refreshPanorama() {
  if ($('view-camera').hidden || panoramaBusy) return;
  const has = hasPanorama();
  if (has === false) { hidePanorama('no camera image on this robot'); return; }
  if (has === null) return;
  // Before the first camera frame there is no image yet.
  if (!(state.status.frames > 0)) { hidePanorama('no camera frame yet'); return; }
  if (Date.now() < panoramaRetryAt) return;
  panoramaBusy = true;
  try {
    const response = await fetch('/api/v1/camera/panorama', {cache: 'no-store'});
    if (!response.ok || !(response.headers.get('content-type') || '').startsWith('image/')) {
      throw new Error(`panorama: ${response.status}`);
    }
    const url = URL.createObjectURL(await response.blob());
    const img = $('panorama');
    await new Promise((resolve, reject) => { img.onload = resolve; img.onerror = reject; img.src = url; });
    if (panoramaUrl) URL.revokeObjectURL(panoramaUrl);
    panoramaUrl = url;
    img.hidden = false;
    $('pano-note').hidden = true;
    drawLive();
  } catch (e) {
    panoramaRetryAt = Date.now() + PANORAMA_RETRY_MS;
    hidePanorama('no camera image right now; retrying');
  } finally {
    panoramaBusy = false;
  }
}

function renderTopdown() {
  const paths = state.selectedRoute !== null ? loadPaths(state.selectedRoute) : {};
  const viewframes = state.tree && Array.isArray(state.tree.viewframes)
      ? state.tree.viewframes.filter((v) => Array.isArray(v.position_m))
          .map((v) => ({x: v.position_m[0], y: v.position_m[1], index: v.index}))
      : [];
  drawTopdown($('topdown'), {
    taught: paths.taught || (state.teachPath || []),
    // Where this browser saw the teach add them (simulator truth, the
    // frame of the other paths) first; the tree's positions are odometry.
    viewframes: state.teachPath ? state.teachViewframes
        : (paths.viewframes && paths.viewframes.length ? paths.viewframes : viewframes),
    repeats: paths.repeats || [],
    live: state.repeatPath || state.teachPath || [],
    robot: state.truth,
  });
}

function redraw() {
  drawLive();
  if (!$('view-map').hidden) { drawTree($('tree'), state.tree, state.pruneTrim); renderTopdown(); }
}

// ---------- status, health, operations ----------

async function refreshStatus() {
  if (!state.robotLoop) return;
  try {
    state.status = await get('/api/v1/status');
    state.statusUnavailable = false;
    if (state.status.truth && !state.truth) {
      const p = state.status.truth;
      state.truth = {x: p.x_m, y: p.y_m, yaw: p.yaw_rad};
    }
    if (!state.telemetry || state.telemetry.stale) {
      const mode = modeName(state.status.mode);
      if (mode !== state.lastMode) onModeChange(state.lastMode, mode);
      state.lastMode = mode;
    }
    renderLive();
  } catch (e) {
    if (e instanceof ApiError && e.status === 503) state.statusUnavailable = true;  // no robot loop
    if (!(e instanceof ApiError && e.status === 0)) reportError(e, 'status');
  }
}

async function refreshHealth() {
  const box = $('health');
  try {
    showHealth(await get('/api/v1/health'));
  } catch (e) {
    // A failing robot answers 503 with the health body (reasons and all).
    if (e instanceof ApiError && e.status === 503 && e.problem && e.problem.status) {
      showHealth(e.problem);
      return;
    }
    box.dataset.state = 'error';
    $('health-status').textContent = 'unreachable';
  }
}

function showHealth(h) {
  state.health = h;
  const reasons = (h.reasons || []).map((r) => r.detail || r.code);
  $('health-status').textContent = reasons.length ? `${h.status}: ${reasons.join('; ')}` : h.status;
  $('health-version').textContent = h.version;
  $('health').dataset.state = h.status === 'failing' ? 'error' : 'ok';
}

async function refreshOperations() {
  if (!state.features.operations) return;
  try {
    const body = await getAll('/api/v1/operations', 'operations');
    state.operations = body.operations || [];
    renderOperations();
    const teach = state.operations.find((o) => o.kind === 'teach' && o.state === 'running');
    state.teachOperation = teach || null;
    updateControls();
  } catch (e) {
    if (!(e instanceof ApiError && e.status === 0)) reportError(e, 'operations');
  }
}

async function refreshInterrupted() {
  if (!state.features.operations) return;
  let body;
  try { body = await get('/api/v1/teach/interrupted'); } catch { return; }
  const teaches = (body && body.teaches) || [];
  $('interrupted').hidden = teaches.length === 0;
  const list = $('interrupted-list');
  list.replaceChildren();
  for (const t of teaches) {
    const li = document.createElement('li');
    const title = document.createElement('div');
    title.textContent = `${t.name}: ${t.viewframes} viewframes, ${t.landmarks} landmarks` +
        (t.updated_unix_ms ? `, ${new Date(t.updated_unix_ms).toLocaleString()}` : '');
    li.append(title);
    const buttons = document.createElement('div');
    buttons.className = 'buttons';
    const button = (label, fn) => {
      const b = document.createElement('button');
      b.type = 'button'; b.className = 'small'; b.textContent = label;
      b.setAttribute('aria-label', `${label} the interrupted teach ${t.name}`);
      b.addEventListener('click', () => act(`${label.toLowerCase()} teach`, async () => {
        await fn(); refreshInterrupted(); refreshSoon();
      }));
      buttons.append(b);
    };
    button('Finish', () => post(`/api/v1/teach/interrupted/${t.id}/finish`));
    button('Resume', () => post(`/api/v1/teach/interrupted/${t.id}/resume`));
    button('Discard', async () => {
      if (await ask('Discard teach', `Discard the checkpoint of "${t.name}"?`, {ok: 'Discard'})) {
        await del(`/api/v1/teach/interrupted/${t.id}`);
      }
    });
    li.append(buttons);
    list.append(li);
  }
}

let soonTimer = null;
function refreshSoon() {
  clearTimeout(soonTimer);
  soonTimer = setTimeout(() => { refreshOperations(); refreshLibrary(); refreshStatus(); }, 300);
}

function renderOperations() {
  const list = $('operations');
  list.replaceChildren();
  if (!state.operations.length) {
    const li = document.createElement('li'); li.className = 'muted'; li.textContent = 'no operations yet';
    list.append(li);
  }
  for (const o of state.operations.slice(0, 10)) {
    const li = document.createElement('li');
    li.dataset.state = o.state;
    const title = document.createElement('div');
    const what = o.kind === 'mission' && Array.isArray(o.legs)
        ? `mission, leg ${(o.leg ?? 0) + 1} of ${o.legs.length}` : o.kind;
    title.textContent = `#${o.id} ${what}${o.route_id !== null && o.route_id !== undefined ? ` · ${routeName(o.route_id)}` : ''} — ${o.state}` +
        (o.message ? ` — ${o.message}` : '') + (o.error ? ` — ${o.error.title || ''} ${o.error.detail || ''}` : '');
    const bar = document.createElement('progress');
    bar.max = 1; bar.value = o.progress || 0;
    bar.setAttribute('aria-label', `progress of operation ${o.id}`);
    li.append(title, bar);
    if (o.state === 'running' || o.state === 'paused') {
      const cancel = document.createElement('button');
      cancel.type = 'button'; cancel.className = 'small'; cancel.textContent = 'Cancel';
      cancel.addEventListener('click', () => act('cancel', async () => {
        await del(`/api/v1/operations/${o.id}`); refreshSoon();
      }));
      li.append(cancel);
    }
    list.append(li);
  }
}

// ---------- controls ----------

function updateControls() {
  const mode = currentMode();
  const ops = state.features.operations;
  const teaching = mode === 'teaching';
  const navigating = ['repeating', 'searching', 'paused'].includes(mode);
  const latched = (state.status && state.status.estop_latched) || mode === 'estopped';
  $('teach-unavailable').hidden = ops;
  $('repeat-unavailable').hidden = ops;
  $('teach-start').disabled = !ops || teaching || navigating || latched;
  $('teach-stop').disabled = !ops || !teaching;
  $('teach-cancel').disabled = !ops || !teaching;
  const routeChosen = $('repeat-route').value !== '';
  $('repeat-forward').disabled = !ops || !routeChosen || teaching || navigating || latched;
  $('repeat-home').disabled = $('repeat-forward').disabled;
  $('repeat-pause').disabled = !ops || !navigating;
  $('repeat-pause').textContent = mode === 'paused' ? 'Resume' : 'Pause';
  $('repeat-stop').disabled = !ops || !navigating;
  for (const el of $('mission-form').elements) el.disabled = !ops || !state.features.library;
  $('missions-unavailable').hidden = ops;
  $('operations-unavailable').hidden = ops;
  $('operations').hidden = !ops;
}

async function teachStart(ev) {
  ev.preventDefault();
  const body = {name: $('teach-name').value.trim()};
  if ($('teach-from').value) body.from_workspace_id = Number($('teach-from').value);
  if ($('teach-to').value) body.to_workspace_id = Number($('teach-to').value);
  if ($('teach-budget').value) body.budget_bytes = Number($('teach-budget').value);
  await act('teach', async () => {
    const op = await post('/api/v1/teach', body);
    state.teachOperation = op;
    state.teachPath = state.truth ? [{...state.truth}] : [];
    state.teachViewframes = [];
    message(`teaching "${body.name}": drive the robot with the arrow keys or the pad, then stop and save`, 'info', 8000);
    await refreshStatus();
  });
}

async function teachStop() {
  await act('stop teaching', async () => {
    const op = await post('/api/v1/teach/stop');
    const result = op && op.result ? op.result : {};
    if (result.route_id !== undefined && state.teachPath) {
      savePaths(result.route_id, {taught: state.teachPath, viewframes: state.teachViewframes, repeats: []});
    }
    state.teachPath = null;
    message(`route saved${result.viewframes !== undefined ? `: ${result.viewframes} viewframes, ${result.landmarks} landmarks` : ''}`,
            'info', 6000);
    if (result.route_id !== undefined) {
      state.selectedRoute = result.route_id;
      if (!state.features.library && !state.routes.some((r) => r.id === result.route_id)) {
        // No library endpoints: remember the route so that it can be repeated.
        state.routes.push({id: result.route_id, name: op.name || $('teach-name').value.trim() || `route ${result.route_id}`,
                           statistics: {viewframes: result.viewframes, landmarks: result.landmarks, bytes: result.bytes}});
        for (const id of ['repeat-route', 'map-route']) {
          fillSelect($(id), state.routes, (r) => `${r.name} (${r.statistics.viewframes ?? '?'} viewframes)`);
          $(id).value = String(result.route_id);
        }
      }
    }
    await refreshLibrary();
    await refreshStatus();
  });
}

async function teachCancel() {
  if (!await ask('Cancel teaching', 'Discard the route being taught? Nothing is saved.', {ok: 'Discard'})) return;
  await act('cancel teaching', async () => {
    await post('/api/v1/teach/cancel');
    state.teachPath = null;
    await refreshStatus();
  });
}

async function repeat(direction) {
  const routeId = Number($('repeat-route').value);
  await act('repeat', async () => {
    await post('/api/v1/repeat', {route_id: routeId, direction});
    state.repeatRouteId = routeId;
    state.repeatDirection = direction;
    state.repeatPath = state.truth ? [{...state.truth}] : [];
    state.samples = []; state.switches = []; state.blocks = [];
    await refreshStatus();
  });
}

async function repeatPause() {
  const paused = currentMode() === 'paused';
  await act(paused ? 'resume' : 'pause', async () => {
    await post(paused ? '/api/v1/repeat/resume' : '/api/v1/repeat/pause');
    await refreshStatus();
  });
}

async function repeatStop() {
  await act('stop', async () => {
    await post('/api/v1/repeat/stop');
    finishRepeatPath();
    await refreshStatus();
  });
}

async function estop() {
  teleop.stop();
  await act('e-stop', async () => { await post('/api/v1/estop'); await refreshStatus(); });
}

async function estopRelease() {
  await act('release', async () => { await post('/api/v1/estop/release'); await refreshStatus(); });
}

let lastTeleopError = 0;
async function sendTeleop(cmd) {
  try {
    await post('/api/v1/teleop', cmd);
  } catch (e) {
    const now = Date.now();
    if (now - lastTeleopError > 3000) { lastTeleopError = now; reportError(e, 'drive'); }
  }
}

// ---------- library ----------

function fmtBytes(b) {
  if (!Number.isFinite(b)) return '–';
  if (b < 1024) return `${b} B`;
  if (b < 1024 * 1024) return `${(b / 1024).toFixed(1)} KiB`;
  return `${(b / 1024 / 1024).toFixed(2)} MiB`;
}
const wsName = (id) => {
  const w = state.workspaces.find((x) => x.id === id);
  return w ? w.name : (id !== null && id !== undefined ? `#${id}` : '—');
};

async function refreshLibrary() {
  if (!state.features.library) return;
  try {
    const [ws, rs] = await Promise.all([get('/api/v1/workspaces'), getAll('/api/v1/routes', 'routes')]);
    state.workspaces = ws.workspaces || [];
    state.routes = rs.routes || [];
    renderLibrary();
  } catch (e) {
    if (!(e instanceof ApiError && e.status === 0)) reportError(e, 'route library');
  }
}

function fillSelect(select, items, label, {empty = '—'} = {}) {
  const keep = select.value;
  select.replaceChildren();
  if (empty !== null) select.append(new Option(empty, ''));
  for (const it of items) select.append(new Option(label(it), String(it.id)));
  if ([...select.options].some((o) => o.value === keep)) select.value = keep;
}

function renderLibrary() {
  const wsList = $('workspaces');
  wsList.replaceChildren();
  for (const w of state.workspaces) {
    const li = document.createElement('li'); li.textContent = w.name; wsList.append(li);
  }
  if (!state.workspaces.length) {
    const li = document.createElement('li'); li.className = 'muted'; li.textContent = 'none yet'; wsList.append(li);
  }
  for (const id of ['teach-from', 'teach-to']) fillSelect($(id), state.workspaces, (w) => w.name);
  for (const id of ['mission-from', 'mission-to']) fillSelect($(id), state.workspaces, (w) => w.name, {empty: null});
  const routeLabel = (r) => `${r.name} (${r.statistics ? r.statistics.viewframes : '?'} viewframes)`;
  fillSelect($('repeat-route'), state.routes, routeLabel);
  fillSelect($('map-route'), state.routes, routeLabel);
  if (state.selectedRoute !== null && state.routes.some((r) => r.id === state.selectedRoute)) {
    $('repeat-route').value = $('map-route').value = String(state.selectedRoute);
  } else if (state.routes.length && $('map-route').value === '') {
    state.selectedRoute = state.routes[state.routes.length - 1].id;
    $('repeat-route').value = $('map-route').value = String(state.selectedRoute);
  }
  const body = $('routes').tBodies[0];
  body.replaceChildren();
  if (!state.routes.length) {
    const tr = body.insertRow(); const td = tr.insertCell();
    td.colSpan = 8; td.className = 'muted'; td.textContent = 'no routes yet: teach one';
  }
  for (const r of state.routes) {
    const tr = body.insertRow();
    tr.dataset.routeId = r.id;
    const st = r.statistics || {};
    const cells = [r.name, `${wsName(r.from_workspace_id)} → ${wsName(r.to_workspace_id)}`,
      st.viewframes ?? '–', st.landmarks ?? '–', fmtBytes(st.bytes),
      Number.isFinite(r.length_m) ? `${r.length_m.toFixed(1)} m` : '–',
      `v${r.current_version ?? '?'}${r.in_use_by ? ' (in use)' : ''}`];
    for (const c of cells) tr.insertCell().textContent = String(c);
    const actions = tr.insertCell();
    actions.className = 'actions';
    const button = (label, fn, aria) => {
      const b = document.createElement('button');
      b.type = 'button'; b.className = 'small'; b.textContent = label;
      b.setAttribute('aria-label', `${aria} ${r.name}`);
      b.addEventListener('click', fn);
      actions.append(b);
    };
    button('Map', () => { selectRoute(r.id); showTab('map'); }, 'Show the map of');
    button('Rename', () => renameRoute(r), 'Rename');
    button('Versions', () => showVersions(r), 'Versions of');
    const link = document.createElement('a');
    link.href = `/api/v1/routes/${r.id}/export`;
    link.setAttribute('download', `${r.name.replace(/[^\w.-]+/g, '_')}.ltroute`);
    link.className = 'button small'; link.textContent = 'Export';
    link.setAttribute('aria-label', `Export ${r.name}`);
    actions.append(link);
    button('Delete', () => deleteRoute(r), 'Delete');
  }
  updateControls();
  renderLive();
}

async function renameRoute(r) {
  const name = await ask('Rename route', `New name for "${r.name}"`, {input: 'Name', value: r.name, ok: 'Rename'});
  if (!name) return;
  await act('rename', async () => { await patch(`/api/v1/routes/${r.id}`, {name}); await refreshLibrary(); });
}

async function deleteRoute(r) {
  if (!await ask('Delete route', `Delete "${r.name}" and all its versions? This cannot be undone.`, {ok: 'Delete'})) return;
  await act('delete', async () => {
    await del(`/api/v1/routes/${r.id}`);
    if (state.selectedRoute === r.id) { state.selectedRoute = null; state.tree = null; }
    await refreshLibrary();
  });
}

async function showVersions(r) {
  await act('versions', async () => {
    const body = await get(`/api/v1/routes/${r.id}/versions`);
    $('versions-card').hidden = false;
    $('versions-title').textContent = `Versions of ${r.name}`;
    const tb = $('versions').tBodies[0];
    tb.replaceChildren();
    for (const v of body.versions || []) {
      const tr = tb.insertRow();
      const st = v.statistics || {};
      for (const c of [`v${v.version}${v.current ? ' (current)' : ''}`,
        v.created_unix_ms ? new Date(v.created_unix_ms).toLocaleString() : '–', v.origin || '–',
        st.viewframes ?? '–', fmtBytes(st.bytes)]) tr.insertCell().textContent = String(c);
      const cell = tr.insertCell();
      if (!v.current) {
        const b = document.createElement('button');
        b.type = 'button'; b.className = 'small'; b.textContent = 'Restore';
        b.setAttribute('aria-label', `Restore version ${v.version}`);
        b.addEventListener('click', () => act('restore', async () => {
          await post(`/api/v1/routes/${r.id}/versions/${v.version}/restore`);
          await refreshLibrary(); await showVersions(r);
          if (state.selectedRoute === r.id) refreshTree();
        }));
        cell.append(b);
      }
    }
    const runs = $('runs');
    runs.replaceChildren();
    let list = [];
    try { list = (await getAll(`/api/v1/routes/${r.id}/runs`, 'runs')).runs || []; } catch { /* older server */ }
    if (!list.length) {
      const li = document.createElement('li'); li.className = 'muted'; li.textContent = 'no runs yet'; runs.append(li);
    }
    for (const run of list.slice(-10).reverse()) {
      const li = document.createElement('li');
      const mt = run.metrics || {};
      const seconds = run.ended_unix_ms && run.started_unix_ms ? ((run.ended_unix_ms - run.started_unix_ms) / 1000).toFixed(0) : '?';
      li.textContent = `${new Date(run.started_unix_ms).toLocaleString()} · v${run.version} ` +
          `${run.reverse ? 'home (reverse)' : 'forward'}${run.trim_levels ? `, trim ${run.trim_levels}` : ''} · ` +
          `${run.outcome} · ${seconds} s${Number.isFinite(mt.distance_m) ? ` · ${mt.distance_m.toFixed(2)} m` : ''}`;
      if (run.trace_bytes > 0) {  // the run's samples, for a spreadsheet
        const a = document.createElement('a');
        a.href = `/api/v1/routes/${r.id}/runs/${run.id}/trace?format=csv`;
        a.download = `route-${r.id}-run-${run.id}-trace.csv`;
        a.textContent = 'trace (CSV)';
        li.append(' · ', a);
      }
      runs.append(li);
    }
    const plot = document.createElement('li');
    const a = document.createElement('a');
    a.href = `/api/v1/routes/${r.id}/plot.png`; a.target = '_blank'; a.rel = 'noopener';
    a.textContent = 'plot of the route and its last runs (PNG)';
    plot.append(a);
    runs.append(plot);
  });
}

async function addWorkspace(ev) {
  ev.preventDefault();
  const name = $('workspace-name').value.trim();
  await act('add workspace', async () => {
    await post('/api/v1/workspaces', {name});
    $('workspace-name').value = '';
    await refreshLibrary();
  });
}

async function importRoute(ev) {
  ev.preventDefault();
  const file = $('import-file').files[0];
  if (!file) { message('choose a route file first', 'error'); return; }
  await act('import', async () => {
    const r = await request('POST', '/api/v1/routes/import', await file.arrayBuffer());
    message(`imported "${r.name}"`, 'info', 5000);
    $('import-file').value = '';
    await refreshLibrary();
  });
}

async function startMission(ev) {
  ev.preventDefault();
  await act('mission', async () => {
    await post('/api/v1/missions', {from_workspace_id: Number($('mission-from').value),
      to_workspace_id: Number($('mission-to').value), by: $('mission-by').value});
    refreshSoon();
  });
}

// ---------- map and prune ----------

function selectRoute(id) {
  state.selectedRoute = id;
  $('map-route').value = $('repeat-route').value = id === null ? '' : String(id);
  state.undoVersion = null;
  $('prune-undo').disabled = true;
  refreshTree();
  updateControls();
}

async function refreshTree() {
  if (!state.features.library) {
    $('map-note').textContent = 'the route library is not available on this robot';
    state.tree = null; redraw(); return;
  }
  const id = state.selectedRoute;
  if (id === null) { state.tree = null; $('map-note').textContent = 'no route selected'; redraw(); return; }
  try {
    state.tree = await get(`/api/v1/routes/${id}/tree`);
    const r = state.routes.find((x) => x.id === id);
    $('map-note').textContent = `${state.tree.viewframes?.length ?? 0} viewframes, height ${state.tree.height}` +
        (r ? `, version ${r.current_version}` : '');
    const slider = $('prune-slider');
    if (pruneBy() === 'levels') {
      slider.min = 0; slider.max = Math.max(0, (state.tree.height || 1) - 1); slider.step = 1;
      if (Number(slider.value) > Number(slider.max)) slider.value = slider.max;
    } else {
      const bytes = r && r.statistics ? r.statistics.bytes : 0;
      slider.min = Math.max(1, Math.round(bytes * 0.05)); slider.max = Math.max(1, bytes);
      slider.step = Math.max(1, Math.round(bytes / 100));
      if (Number(slider.value) > bytes || Number(slider.value) < Number(slider.min)) slider.value = slider.max;
    }
    await previewPrune();
  } catch (e) {
    state.tree = null;
    $('map-note').textContent = e instanceof ApiError && e.missingEndpoint
        ? 'the route tree is not available on this robot' : e.message;
  }
  redraw();
}

const pruneBy = () => document.querySelector('input[name="prune-by"]:checked').value;

function pruneRequest(dryRun) {
  const v = Number($('prune-slider').value);
  return pruneBy() === 'levels' ? {levels: v, dry_run: dryRun} : {budget_bytes: v, dry_run: dryRun};
}

let previewSeq = 0;
async function previewPrune() {
  const id = state.selectedRoute;
  const v = Number($('prune-slider').value);
  $('prune-value').textContent = pruneBy() === 'levels' ? String(v) : fmtBytes(v);
  if (id === null || !state.tree) return;
  const seq = ++previewSeq;
  try {
    const asked = pruneRequest(true);
    const body = await post(`/api/v1/routes/${id}/prune`, asked);
    if (seq !== previewSeq) return;
    const row = Array.isArray(body.rows) ? body.rows[body.rows.length - 1] : body;
    state.pruneRows = body;
    state.pruneVersion = body.version;  // what the operator sees; the prune must match it
    $('prune-preview').dataset.for = JSON.stringify(asked);
    state.pruneTrim = row ? row.trim ?? (pruneBy() === 'levels' ? v : 0) : 0;
    const minimum = body.homing_min_landmarks;
    $('prune-memory').textContent = row ? `${num(row.memory_pct, 1)} % (${fmtBytes(row.bytes)}), height ${row.height}` : '–';
    const merged = row ? row.merged_viewframes : null;
    $('prune-merged').textContent = Array.isArray(merged) ? (merged.length ? merged.join(', ') : 'none')
        : merged ?? '–';
    const low = row && Number.isFinite(minimum) && row.min_viewframe_landmarks < minimum;
    $('prune-min').textContent = row ? `${row.min_viewframe_landmarks}` +
        (Number.isFinite(minimum) ? ` (homing needs ${minimum})${low ? ' — TOO FEW: homing may fail' : ' — ok'}` : '') : '–';
    $('prune-min').classList.toggle('warn', !!low);
    const predicted = row ? row.predicted_success : null;
    $('prune-followable').textContent = Number.isFinite(predicted)
        ? `${num(100 * predicted, 0)} % of repeats predicted to reach the goal` +
          (row.followable ? ' — ok' : ' — UNDER 90 %: repeats may fail')
        : '–';
    $('prune-followable').classList.toggle('warn', Number.isFinite(predicted) && !row.followable);
    $('prune-apply').disabled = state.pruneTrim === 0 && pruneBy() === 'levels';
  } catch (e) {
    if (seq !== previewSeq) return;
    state.pruneTrim = 0;
    $('prune-memory').textContent = e.message;
    $('prune-merged').textContent = $('prune-min').textContent = '–';
    $('prune-followable').textContent = '–';
    $('prune-apply').disabled = true;
  }
  drawTree($('tree'), state.tree, state.pruneTrim);
}

async function applyPrune() {
  const id = state.selectedRoute;
  const r = state.routes.find((x) => x.id === id);
  const what = pruneBy() === 'levels' ? `cut ${$('prune-slider').value} level(s)` : `fit ${fmtBytes(Number($('prune-slider').value))}`;
  const rows = state.pruneRows && Array.isArray(state.pruneRows.rows) ? state.pruneRows.rows : [];
  const shown = rows.length ? rows[rows.length - 1] : null;
  const warning = shown && shown.followable === false
      ? `WARNING: only ${num(100 * shown.predicted_success, 0)} % of repeats are predicted to reach the goal (under 90 %). `
      : '';
  const previewed = state.pruneVersion;  // the version the operator confirms below
  if (!await ask('Prune route', warning + `Prune "${r ? r.name : id}": ${what}; ${$('prune-memory').textContent}. ` +
      'The previous version stays and can be restored.', {ok: 'Prune'})) return;
  try {
    const before = previewed ?? (r ? r.current_version : null);
    // Only the version the preview showed: if someone pruned or restored the
    // route since, the server refuses (412) and nothing changes.
    const body = await post(`/api/v1/routes/${id}/prune`, pruneRequest(false),
                            before !== null && before !== undefined ? ifMatch(before) : undefined);
    state.undoVersion = before;
    state.undoFrom = body.version;
    $('prune-undo').disabled = before === null;
    message(`pruned to version ${body.version}`, 'info', 5000);
    $('prune-slider').value = 0;
    await refreshLibrary();
    await refreshTree();
  } catch (e) {
    if (e instanceof ApiError && e.status === 412) {
      message(`Not pruned: someone changed this route since your preview of version ${previewed}. ` +
              'The map and the preview now show its current version; check them and prune again.', 'error');
      state.undoVersion = null;
      $('prune-undo').disabled = true;
      await refreshLibrary();
      await refreshTree();
    } else {
      reportError(e, 'prune');
    }
  }
}

async function undoPrune() {
  const id = state.selectedRoute;
  if (id === null || state.undoVersion === null) return;
  await act('undo', async () => {
    await post(`/api/v1/routes/${id}/versions/${state.undoVersion}/restore`, undefined,
               state.undoFrom ? ifMatch(state.undoFrom) : undefined);
    const restored = state.undoVersion;
    state.undoVersion = null;
    $('prune-undo').disabled = true;
    await refreshLibrary();
    await refreshTree();
    message(`restored version ${restored}`, 'info', 5000);  // once the map shows it
  });
}

// ---------- start ----------

const teleop = new Teleop({
  send: sendTeleop,
  speed: () => Number($('drive-speed').value),
  onState: (t) => { $('drive-state').textContent = t; },
});

const stream = new Stream({
  topics: ['telemetry', 'truth', 'events'],
  needTicket: () => state.authRequired,
  onState: (s, text) => {
    renderConnection(s, text);
    if (s !== 'online' && state.telemetry) state.telemetry.stale = true;
  },
  onMessage: (m) => {
    if (m.type === 'telemetry') onTelemetry(m);
    else if (m.type === 'truth') onTruth(m);
    else if (m.type === 'event') onEvent(m);
    else if (m.type === 'error') message(`stream: ${m.detail}`, 'error');
  },
});

let streamStarted = false;

function wire() {
  for (const t of TABS) $(`tab-${t}`).addEventListener('click', () => showTab(t));
  $('view-live').parentElement.querySelector('.tabs').addEventListener('keydown', (e) => {
    if (e.key !== 'Home' && e.key !== 'End') return;
    e.preventDefault(); const t = e.key === 'Home' ? TABS[0] : TABS[TABS.length - 1];
    showTab(t); $(`tab-${t}`).focus();
  });
  $('estop').addEventListener('click', estop);
  $('estop-release').addEventListener('click', estopRelease);
  $('token-button').addEventListener('click', () => askToken('Change the token.'));
  $('teach-form').addEventListener('submit', teachStart);
  $('teach-stop').addEventListener('click', teachStop);
  $('teach-cancel').addEventListener('click', teachCancel);
  $('repeat-route').addEventListener('change', () => selectRoute($('repeat-route').value ? Number($('repeat-route').value) : null));
  $('map-route').addEventListener('change', () => selectRoute($('map-route').value ? Number($('map-route').value) : null));
  $('repeat-forward').addEventListener('click', () => repeat('forward'));
  $('repeat-home').addEventListener('click', () => repeat('reverse'));
  $('repeat-pause').addEventListener('click', repeatPause);
  $('repeat-stop').addEventListener('click', repeatStop);
  $('workspace-form').addEventListener('submit', addWorkspace);
  $('import-form').addEventListener('submit', importRoute);
  $('mission-form').addEventListener('submit', startMission);
  let debounce = null;
  $('prune-slider').addEventListener('input', () => {
    const v = Number($('prune-slider').value);
    $('prune-value').textContent = pruneBy() === 'levels' ? String(v) : fmtBytes(v);
    clearTimeout(debounce); debounce = setTimeout(previewPrune, 150);
  });
  for (const radio of document.querySelectorAll('input[name="prune-by"]')) {
    radio.addEventListener('change', () => {
      $('prune-slider-label').firstChild.textContent = pruneBy() === 'levels' ? 'Levels to cut: ' : 'Memory budget: ';
      $('prune-slider').value = pruneBy() === 'levels' ? 0 : $('prune-slider').max;
      refreshTree();
    });
  }
  $('prune-apply').addEventListener('click', applyPrune);
  $('prune-undo').addEventListener('click', undoPrune);
  $('drive-speed').addEventListener('input', () => { $('drive-speed-value').textContent = Number($('drive-speed').value).toFixed(2); });
  teleop.attachKeyboard(document);
  teleop.attachPad(document.querySelector('.pad'));
  window.addEventListener('resize', redraw);
}

async function start() {
  wire();
  showTab('live');
  await refreshHealth();
  // Without a robot loop (camera none) the robot endpoints answer 503: the
  // page says so once instead of asking them every second.
  state.robotLoop = !(state.health && state.health.robot_loop === false);
  state.statusUnavailable = !state.robotLoop;
  $('robot-unavailable').hidden = state.robotLoop;
  const {features, answers} = await probeFeatures(state.robotLoop ? [] : ['operations']);
  state.features = features;
  if (features.auth && answers.auth && typeof answers.auth === 'object' && !(answers.auth instanceof Error)) {
    state.authRequired = !!answers.auth.required;
  }
  $('token-button').hidden = !state.authRequired;
  updateControls();
  // The stream needs a ticket, and a ticket needs the token: ask first.
  if (state.authRequired && !token()) await askToken('This robot requires a token for commands and the live stream.');
  $('library-unavailable').hidden = features.library;
  $('library-body').hidden = !features.library;
  document.body.dataset.features = Object.entries(features).filter(([, v]) => v).map(([k]) => k).join(' ');
  document.body.dataset.ready = 'true';
  updateControls();
  streamStarted = true;
  stream.connect();
  await Promise.all([refreshStatus(), refreshLibrary(), refreshOperations(), refreshInterrupted()]);
  setInterval(refreshHealth, 5000);
  setInterval(refreshStatus, 1000);  // a no-op without a robot loop
  setInterval(refreshOperations, 1500);
  setInterval(() => { if (!$('view-library').hidden) refreshLibrary(); }, 5000);
  setInterval(drawLive, 250);
  setInterval(refreshPanorama, PANORAMA_PERIOD_MS);
}

start();

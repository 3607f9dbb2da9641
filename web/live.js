// The Live view and the stream that feeds every view: telemetry, events and
// the simulator's truth update `state`; the compass and the homing azimuth
// over time (the paper's Fig. 8) with its viewframe switches.

import {deg, drawAzimuthPlot, drawCompass, wrapPi} from './plots.js';
import {Stream} from './stream.js';
import {$, currentMode, loadPaths, modeName, num, routeName, savePaths, state, WINDOW_S} from './state.js';
import {message} from './ui.js';
import {drawCamera} from './camera.js';
import {renderTopdown} from './map.js';
import {refreshSoon, updateControls} from './panels.js';

export function onTelemetry(m) {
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

export function addSwitch(t, reason) {
  const last = state.switches[state.switches.length - 1];
  if (last && Math.abs(last.t - t) < 1.0) {
    if (reason && !last.reason) last.reason = reason;
    return;
  }
  state.switches.push({t, reason});
}

export function onEvent(m) {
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

export function onTruth(m) {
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

export function onModeChange(from, to) {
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

export function finishRepeatPath() {
  if (state.repeatPath && state.repeatPath.length > 1 && state.repeatRouteId !== null) {
    const paths = loadPaths(state.repeatRouteId);
    paths.repeats = [...(paths.repeats || []), state.repeatPath].slice(-5);
    savePaths(state.repeatRouteId, paths);
  }
  state.repeatPath = null;
}


export function renderConnection(s, text) {
  const el = $('conn');
  el.dataset.state = s;
  el.textContent = `stream: ${text}`;
}

export function renderLive() {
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

export function heading() {
  const m = state.telemetry || {}, s = state.status || {};
  if (state.truth) return state.truth.yaw;  // the simulator: the world frame
  if (Number.isFinite(m.heading_rad)) return m.heading_rad;
  if (Number.isFinite(s.heading_rad)) return s.heading_rad;
  const odo = m.odometry || s.odometry;
  return odo ? odo.yaw_rad : NaN;
}

export function homing() {
  const m = state.telemetry || {};
  const mode = currentMode();
  if (!Number.isFinite(m.homing_azimuth_rad) || m.k === 0 ||
      !['repeating', 'searching', 'paused'].includes(mode)) return null;
  return {az: m.homing_azimuth_rad, el: m.homing_elevation_rad || 0};
}

export function drawLive() {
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
  if (!$('view-camera').hidden) drawCamera(home);
}

export const stream = new Stream({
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

// Connects the stream once the page knows whether it needs a ticket.
export function startStream() {
  streamStarted = true;
  stream.connect();
}

// After a new token: a started stream reconnects with a fresh ticket.
export function restartStream() {
  if (streamStarted) stream.restart();
}

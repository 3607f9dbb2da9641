// The panels beside the views: status and health, Teach, Repeat, Drive
// (teleop and the e-stop), missions and the operations list.

import {ApiError, del, get, getAll, post} from './api.js';
import {Teleop} from './teleop.js';
import {$, currentMode, modeName, routeName, savePaths, state} from './state.js';
import {act, ask, message, reportError} from './ui.js';
import {finishRepeatPath, onModeChange, renderLive} from './live.js';
import {fillSelect, refreshLibrary} from './library.js';

// ---------- status, health, operations ----------

export async function refreshStatus() {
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

export async function refreshHealth() {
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

export function showHealth(h) {
  state.health = h;
  const reasons = (h.reasons || []).map((r) => r.detail || r.code);
  $('health-status').textContent = reasons.length ? `${h.status}: ${reasons.join('; ')}` : h.status;
  $('health-version').textContent = h.version;
  $('health').dataset.state = h.status === 'failing' ? 'error' : 'ok';
}

export async function refreshOperations() {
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

export async function refreshInterrupted() {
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
export function refreshSoon() {
  clearTimeout(soonTimer);
  soonTimer = setTimeout(() => { refreshOperations(); refreshLibrary(); refreshStatus(); }, 300);
}

export function renderOperations() {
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

export function updateControls() {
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

export async function teachStart(ev) {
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

export async function teachStop() {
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

export async function teachCancel() {
  if (!await ask('Cancel teaching', 'Discard the route being taught? Nothing is saved.', {ok: 'Discard'})) return;
  await act('cancel teaching', async () => {
    await post('/api/v1/teach/cancel');
    state.teachPath = null;
    await refreshStatus();
  });
}

export async function repeat(direction) {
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

export async function repeatPause() {
  const paused = currentMode() === 'paused';
  await act(paused ? 'resume' : 'pause', async () => {
    await post(paused ? '/api/v1/repeat/resume' : '/api/v1/repeat/pause');
    await refreshStatus();
  });
}

export async function repeatStop() {
  await act('stop', async () => {
    await post('/api/v1/repeat/stop');
    finishRepeatPath();
    await refreshStatus();
  });
}

export async function estop() {
  teleop.stop();
  await act('e-stop', async () => { await post('/api/v1/estop'); await refreshStatus(); });
}

export async function estopRelease() {
  await act('release', async () => { await post('/api/v1/estop/release'); await refreshStatus(); });
}

let lastTeleopError = 0;
export async function sendTeleop(cmd) {
  try {
    await post('/api/v1/teleop', cmd);
  } catch (e) {
    const now = Date.now();
    if (now - lastTeleopError > 3000) { lastTeleopError = now; reportError(e, 'drive'); }
  }
}

export async function startMission(ev) {
  ev.preventDefault();
  await act('mission', async () => {
    await post('/api/v1/missions', {from_workspace_id: Number($('mission-from').value),
      to_workspace_id: Number($('mission-to').value), by: $('mission-by').value});
    refreshSoon();
  });
}

export const teleop = new Teleop({
  send: sendTeleop,
  speed: () => Number($('drive-speed').value),
  onState: (t) => { $('drive-state').textContent = t; },
});

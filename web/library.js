// The Library view: workspaces, the routes table (rename, versions, export,
// delete), a route's versions and runs, adding workspaces and importing.

import {ApiError, del, get, getAll, patch, post, request} from './api.js';
import {$, fmtBytes, state} from './state.js';
import {act, ask, message, reportError} from './ui.js';
import {showTab} from './tabs.js';
import {renderLive} from './live.js';
import {refreshTree, selectRoute} from './map.js';
import {updateControls} from './panels.js';

export const wsName = (id) => {
  const w = state.workspaces.find((x) => x.id === id);
  return w ? w.name : (id !== null && id !== undefined ? `#${id}` : '—');
};

// A run log's outcome as the runs list shows it: the API's word, with what
// it means where the word alone does not say.
const OUTCOME_LABELS = {
  blocked: 'blocked (stalled against something twice)',
  lost: 'lost (gave up)',
};
export const outcomeLabel = (outcome) => OUTCOME_LABELS[outcome] || outcome;

export async function refreshLibrary() {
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

export function fillSelect(select, items, label, {empty = '—'} = {}) {
  const keep = select.value;
  select.replaceChildren();
  if (empty !== null) select.append(new Option(empty, ''));
  for (const it of items) select.append(new Option(label(it), String(it.id)));
  if ([...select.options].some((o) => o.value === keep)) select.value = keep;
}

export function renderLibrary() {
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

export async function renameRoute(r) {
  const name = await ask('Rename route', `New name for "${r.name}"`, {input: 'Name', value: r.name, ok: 'Rename'});
  if (!name) return;
  await act('rename', async () => { await patch(`/api/v1/routes/${r.id}`, {name}); await refreshLibrary(); });
}

export async function deleteRoute(r) {
  if (!await ask('Delete route', `Delete "${r.name}" and all its versions? This cannot be undone.`, {ok: 'Delete'})) return;
  await act('delete', async () => {
    await del(`/api/v1/routes/${r.id}`);
    if (state.selectedRoute === r.id) { state.selectedRoute = null; state.tree = null; }
    await refreshLibrary();
  });
}

export async function showVersions(r) {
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
          `${outcomeLabel(run.outcome)} · ${seconds} s${Number.isFinite(mt.distance_m) ? ` · ${mt.distance_m.toFixed(2)} m` : ''}`;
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

export async function addWorkspace(ev) {
  ev.preventDefault();
  const name = $('workspace-name').value.trim();
  await act('add workspace', async () => {
    await post('/api/v1/workspaces', {name});
    $('workspace-name').value = '';
    await refreshLibrary();
  });
}

export async function importRoute(ev) {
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

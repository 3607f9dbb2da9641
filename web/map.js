// The Map view: the selected route's Landmark-Tree, the top-down plot of
// the taught and repeated paths, and pruning (preview, prune, undo).

import {ApiError, get, ifMatch, post} from './api.js';
import {drawTopdown, drawTree} from './plots.js';
import {$, fmtBytes, loadPaths, num, state} from './state.js';
import {act, ask, message, reportError} from './ui.js';
import {drawLive} from './live.js';
import {refreshLibrary} from './library.js';
import {updateControls} from './panels.js';

export function renderTopdown() {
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

export function redraw() {
  drawLive();
  if (!$('view-map').hidden) { drawTree($('tree'), state.tree, state.pruneTrim); renderTopdown(); }
}

// ---------- prune ----------

export function selectRoute(id) {
  state.selectedRoute = id;
  $('map-route').value = $('repeat-route').value = id === null ? '' : String(id);
  state.undoVersion = null;
  $('prune-undo').disabled = true;
  refreshTree();
  updateControls();
}

export async function refreshTree() {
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

export const pruneBy = () => document.querySelector('input[name="prune-by"]:checked').value;

export function pruneRequest(dryRun) {
  const v = Number($('prune-slider').value);
  return pruneBy() === 'levels' ? {levels: v, dry_run: dryRun} : {budget_bytes: v, dry_run: dryRun};
}

let previewSeq = 0;
export async function previewPrune() {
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

export async function applyPrune() {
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

export async function undoPrune() {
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

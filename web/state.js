// What the dashboard's views share: the one state object every module reads
// and writes (explicitly: `state.x`, never a copy), the element lookup, and
// small formatting and storage helpers. Imports nothing.

export const $ = (id) => document.getElementById(id);
export const WINDOW_S = 60;
export const STORE_PATHS = 'ltnav.paths';

export const state = {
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
  repeatDirection: null,        // 'forward' or 'reverse' of the last repeat started here
  teachOperation: null,
  lastMode: null,
  search: null,
};

// ---------- formatting ----------

export const num = (x, digits = 2) => (Number.isFinite(x) ? x.toFixed(digits) : '–');
export const modeName = (m) => (m === 'e-stopped' ? 'estopped' : m || 'unknown');
export const routeName = (id) => {
  const r = state.routes.find((x) => x.id === id);
  return r ? r.name : (id !== null && id !== undefined ? `route ${id}` : 'none');
};

export function currentMode() {
  return modeName((state.telemetry && state.telemetry.mode) || (state.status && state.status.mode));
}

export function fmtBytes(b) {
  if (!Number.isFinite(b)) return '–';
  if (b < 1024) return `${b} B`;
  if (b < 1024 * 1024) return `${(b / 1024).toFixed(1)} KiB`;
  return `${(b / 1024 / 1024).toFixed(2)} MiB`;
}

// ---------- paths drawn on the Map view, kept per route ----------

export function loadPaths(routeId) {
  try { return JSON.parse(localStorage.getItem(`${STORE_PATHS}.${routeId}`)) || {}; } catch { return {}; }
}
export function savePaths(routeId, paths) {
  try { localStorage.setItem(`${STORE_PATHS}.${routeId}`, JSON.stringify(paths)); } catch { /* full */ }
}

// The operators' dashboard, the page's entry module (index.html). Speaks only
// the API in proto/ (REST under /api/v1 and the stream WebSocket). Features
// whose endpoints this robot's server lacks show "not available on this
// robot". The views are modules of their own (state.js holds what they
// share); this one wires the controls and starts the page.

import {probeFeatures, token} from './api.js';
import {$, fmtBytes, state} from './state.js';
import {askToken} from './ui.js';
import {showTab, TABS} from './tabs.js';
import {drawLive, startStream} from './live.js';
import {PANORAMA_PERIOD_MS, refreshPanorama} from './camera.js';
import {applyPrune, previewPrune, pruneBy, redraw, refreshTree, selectRoute, undoPrune} from './map.js';
import {addWorkspace, importRoute, refreshLibrary} from './library.js';
import {estop, estopRelease, refreshHealth, refreshInterrupted, refreshOperations, refreshStatus, repeat, repeatPause, repeatStop, startMission, teachCancel, teachStart, teachStop, teleop, updateControls} from './panels.js';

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
  startStream();
  await Promise.all([refreshStatus(), refreshLibrary(), refreshOperations(), refreshInterrupted()]);
  setInterval(refreshHealth, 5000);
  setInterval(refreshStatus, 1000);  // a no-op without a robot loop
  setInterval(refreshOperations, 1500);
  setInterval(() => { if (!$('view-library').hidden) refreshLibrary(); }, 5000);
  setInterval(drawLive, 250);
  setInterval(refreshPanorama, PANORAMA_PERIOD_MS);
}

start();

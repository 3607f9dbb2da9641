// The Camera view: the panorama image and, over it, the landmarks, those of
// the rotation estimate, the translational flow and the homing direction.

import {drawBearingStrip, drawPanoramaOverlay} from './plots.js';
import {$, state} from './state.js';
import {drawLive} from './live.js';

// GET /api/v1/camera/panorama about once a second while the Camera tab is
// visible, but only when status says this robot has a panorama
// (camera.panorama: the simulator's, or a replay/capture camera's last
// frame) and its first camera frame has come: the browser logs every non-2xx
// answer as a console error, so the page makes no request it knows will
// fail. Otherwise the note says why there is no image; a request that fails
// anyway backs off quietly and retries.
export const PANORAMA_PERIOD_MS = 800, PANORAMA_RETRY_MS = 10000;
let panoramaBusy = false, panoramaRetryAt = 0, panoramaUrl = null;

// true or false from status; null while status is not known yet. A robot
// whose status answers 503 (no robot loop, camera none) has no panorama.
export function hasPanorama() {
  if (state.status) return state.status.camera?.panorama === true;
  return state.statusUnavailable ? false : null;
}

export function hidePanorama(note) {
  $('panorama').hidden = true;
  const box = $('pano-note');
  box.textContent = note;
  box.hidden = false;
  const overlay = $('pano-overlay');
  overlay.getContext('2d').clearRect(0, 0, overlay.width, overlay.height);
}

export async function refreshPanorama() {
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

// The Camera view's drawings: the bearing strip and the panorama overlay
// (landmarks, the rotation estimate's, the translational flow, `home`).
export function drawCamera(home) {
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

// Browser test of the dashboard: the real `ltnav serve` (simulator, port 0,
// a temporary data dir) and Debian's headless chromium driven by
// playwright-core. Teaches a route by holding the arrow keys, finds it in the
// library, previews and applies a prune, repeats it while the azimuth plot
// and the robot marker move, e-stops and checks that the robot stops; with a
// replay camera the Camera view shows its panorama, with camera none it
// never asks for one. Screenshots of each view go to ARTIFACTS. Any console error fails, except
// the 404 of a feature probe for a feature this server lacks (printed).
// Steps that need endpoints this server lacks are SKIPPED with the reason.
//
// usage: node dashboard_test.mjs LTNAV_BINARY ARTIFACTS_DIR

import {spawn} from 'node:child_process';
import dgram from 'node:dgram';
import fs from 'node:fs';
import os from 'node:os';
import path from 'node:path';
import {chromium} from 'playwright-core';

const [ltnav, artifacts] = process.argv.slice(2);
if (!ltnav || !artifacts) { console.error('usage: dashboard_test.mjs LTNAV ARTIFACTS'); process.exit(2); }
fs.mkdirSync(artifacts, {recursive: true});
const chromiumPath = process.env.CHROMIUM || ['/usr/bin/chromium', '/usr/bin/chromium-browser'].find((p) => fs.existsSync(p));
if (!chromiumPath) { console.log('FAIL: chromium is not installed (deploy/setup.sh installs it)'); process.exit(1); }

const PROBES = {auth: '/api/v1/auth', library: '/api/v1/workspaces', operations: '/api/v1/operations'};
let failures = 0, skips = 0;
const ok = (what) => console.log(`ok: ${what}`);
const fail = (what) => { console.log(`FAIL: ${what}`); failures += 1; };
const skip = (what, why) => { console.log(`SKIP: ${what} — ${why}`); skips += 1; };
const check = (cond, what) => (cond ? ok(what) : fail(what));

async function waitFor(fn, {timeoutMs = 10000, intervalMs = 100, what = 'condition'} = {}) {
  const end = Date.now() + timeoutMs;
  let last;
  while (Date.now() < end) {
    last = await fn();
    if (last) return last;
    await new Promise((r) => setTimeout(r, intervalMs));
  }
  throw new Error(`timed out after ${timeoutMs} ms waiting for ${what}`);
}

// ---- the server
const tmp = fs.mkdtempSync(path.join(os.tmpdir(), 'ltnav-web-'));
const servers = [];
// Through setpriv (when there) a server gets SIGKILL if this script dies
// without killing it (the wrapper's timeout, a crash).
const setpriv = ['/usr/bin/setpriv', '/bin/setpriv'].find((p) => fs.existsSync(p));
async function startServer(name, extra = []) {
  const serve = [ltnav, 'serve', '--port', '0', '--data-dir', path.join(tmp, name), ...extra];
  const server = setpriv
    ? spawn(setpriv, ['--pdeathsig', 'KILL', ...serve], {stdio: ['ignore', 'pipe', 'pipe']})
    : spawn(serve[0], serve.slice(1), {stdio: ['ignore', 'pipe', 'pipe']});
  servers.push(server);
  let serverErr = '';
  server.stderr.on('data', (d) => { serverErr += d; });
  return await new Promise((resolve, reject) => {
    let out = '';
    const timer = setTimeout(() => reject(new Error(`server did not start:\n${serverErr}`)), 15000);
    server.stdout.on('data', (d) => {
      out += d;
      const m = out.match(/^listening on (http:\/\/\S+)$/m);
      if (m) { clearTimeout(timer); resolve(m[1]); }
    });
    server.on('exit', (code) => { clearTimeout(timer); reject(new Error(`server exited ${code}:\n${serverErr}`)); });
  });
}
const base = await startServer('data');
console.log(`server ${base}, artifacts ${artifacts}`);

async function api(method, p, body) {
  const r = await fetch(base + p, {method, headers: body ? {'Content-Type': 'application/json'} : {},
                                   body: body ? JSON.stringify(body) : undefined});
  const text = await r.text();
  let json = null; try { json = JSON.parse(text); } catch { /* not json */ }
  return {status: r.status, json};
}
const status = async () => (await api('GET', '/api/v1/status')).json;
const pose = async () => {
  const s = await status();
  return s.truth || s.odometry || {x_m: 0, y_m: 0, yaw_rad: 0};
};
const dist = (a, b) => Math.hypot(a.x_m - b.x_m, a.y_m - b.y_m);

// A 474×474 catadioptric-like ring as a binary PGM: a textured bright disc
// (random grey dots), a dark centre, a dark surround (as the drivers test's
// SyntheticRing), for a replay camera.
function syntheticRingPgm(seed) {
  const n = 474, c = 237, img = new Uint8Array(n * n).fill(15);
  let x = seed >>> 0;
  const rand = () => { x = (x + 0x6D2B79F5) >>> 0; let t = Math.imul(x ^ (x >>> 15), 1 | x);
    t ^= t + Math.imul(t ^ (t >>> 7), 61 | t); return ((t ^ (t >>> 14)) >>> 0) / 4294967296; };
  const disc = (cx, cy, r, g) => {
    for (let v = Math.max(0, Math.floor(cy - r)); v <= Math.min(n - 1, Math.ceil(cy + r)); v++) {
      for (let u = Math.max(0, Math.floor(cx - r)); u <= Math.min(n - 1, Math.ceil(cx + r)); u++) {
        if ((u - cx) ** 2 + (v - cy) ** 2 <= r * r) img[v * n + u] = g;
      }
    }
  };
  disc(c, c, 220, 170);
  for (let i = 0; i < 3000; i++) {
    const r = 70 + 140 * rand(), a = 2 * Math.PI * rand();
    disc(Math.round(c + r * Math.cos(a)), Math.round(c + r * Math.sin(a)), 2 + Math.floor(3 * rand()),
         60 + Math.floor(196 * rand()));
  }
  disc(c, c, 55, 10);
  return Buffer.concat([Buffer.from(`P5\n${n} ${n}\n255\n`), Buffer.from(img)]);
}

// ---- the browser
const browser = await chromium.launch({executablePath: chromiumPath, headless: true,
  args: ['--no-sandbox', '--disable-gpu', '--disable-dev-shm-usage', '--no-first-run',
         '--disable-background-networking', '--disable-component-update', '--disable-sync']});
const context = await browser.newContext({viewport: {width: 1280, height: 800}});
const page = await context.newPage();
const consoleErrors = [];
const probe404 = [];
let expected = null;  // a status a step provokes on purpose
page.on('console', (m) => {
  if (m.type() !== 'error') return;
  if (expected && m.text().includes(`status of ${expected}`)) return;
  const url = m.location().url || '';
  const p = url.startsWith(base) ? url.slice(base.length) : url;
  if (/status of 404/.test(m.text()) && Object.values(PROBES).includes(p)) { probe404.push(p); return; }
  consoleErrors.push(`${m.text()} (${url})`);
});
page.on('pageerror', (e) => consoleErrors.push(`uncaught: ${e.message}`));
// Another page (of another server) whose console errors count too, the 404s
// of the feature probes excepted.
const watchedPage = async (name) => {
  const other = await context.newPage();
  other.on('console', (m) => {
    if (m.type() !== 'error') return;
    const url = m.location().url || '';
    if (/status of 404/.test(m.text()) && Object.values(PROBES).some((p) => url.endsWith(p))) return;
    consoleErrors.push(`${name} page: ${m.text()} (${url})`);
  });
  other.on('pageerror', (e) => consoleErrors.push(`${name} page uncaught: ${e.message}`));
  return other;
};

const shot = async (name) => {
  const file = path.join(artifacts, `${name}.png`);
  await page.screenshot({path: file, fullPage: true});
  console.log(`screenshot ${file}`);
};
const tab = async (name) => { await page.click(`#tab-${name}`); await page.waitForSelector(`#view-${name}:not([hidden])`); };
const canvasHash = (id) => page.evaluate((i) => {
  const d = document.getElementById(i).toDataURL();
  let h = 0; for (let k = 0; k < d.length; k++) h = (h * 31 + d.charCodeAt(k)) | 0;
  return h;
}, id);

let exitCode = 1;
try {
  await page.goto(`${base}/`);
  await page.waitForSelector('body[data-ready="true"]', {timeout: 10000});
  const features = (await page.getAttribute('body', 'data-features') || '').split(' ').filter(Boolean);
  const has = (f) => features.includes(f);
  console.log(`features of this server: ${features.join(', ') || 'none beyond robot control'}`);
  for (const [f, p] of Object.entries(PROBES)) {
    if (!has(f)) console.log(`note: ${p} is missing on this server; the page shows "not available on this robot"`);
  }
  await waitFor(() => page.getAttribute('#conn', 'data-state').then((s) => s === 'online'), {what: 'stream online'});
  ok('the stream connects (hello received)');
  await waitFor(() => page.textContent('#health-status').then((t) => t === 'ok'), {what: 'health ok'});
  ok('the page shows a healthy server');
  await waitFor(() => page.textContent('#live-loop').then((t) => /Hz, frame \d+/.test(t)), {what: 'telemetry'});
  ok('telemetry reaches the live view');
  if (!has('library')) {
    await tab('library');
    check(await page.isVisible('#library-unavailable'), 'the library view says "not available on this robot"');
    await tab('live');
  }
  if (!has('operations')) check(await page.isVisible('#teach-unavailable'), 'teach says "not available on this robot"');
  await shot('live-idle-1280x800');

  // Keyboard teleop: held = drive, released = stop. Always available.
  await page.focus('body');
  let p0 = await pose();
  await page.keyboard.down('ArrowUp');
  await waitFor(async () => dist(await pose(), p0) > 0.3, {what: 'the robot to move 0.3 m', timeoutMs: 8000});
  ok('holding ArrowUp drives the robot (> 0.3 m)');
  await page.keyboard.up('ArrowUp');
  await waitFor(async () => (await status()).commanded.linear_mps === 0, {what: 'zero command', timeoutMs: 1000});
  ok('releasing the key sends a zero command at once');
  // The simulated P3-DX brakes at 0.3 m/s^2: from 0.3 m/s it coasts ~0.15 m in 1 s.
  const released = await pose();
  let previous = released;
  const stopped = await waitFor(async () => {
    await new Promise((r) => setTimeout(r, 250));
    const now = await pose();
    const still = dist(now, previous) < 0.002;
    previous = now;
    return still ? now : null;
  }, {what: 'the robot to stand still', timeoutMs: 3000, intervalMs: 0});
  check(dist(stopped, released) < 0.25,
        `releasing the key stops the robot (coasted ${dist(stopped, released).toFixed(3)} m, limit 0.25 m)`);

  // Teach.
  let routeId = null;
  if (!has('operations')) {
    skip('teach a route by holding arrow keys', 'POST /api/v1/teach is not on this server (branch ops)');
  } else {
    await page.fill('#teach-name', 'browser route');
    await page.click('#teach-start');
    await waitFor(() => page.textContent('#live-mode').then((t) => t === 'teaching'), {what: 'mode teaching'});
    ok('teach starts (mode teaching)');
    await page.focus('body');
    p0 = await pose();
    await page.keyboard.down('ArrowUp');
    // Straight ahead for 2 m: ArrowUp held the whole time.
    await waitFor(async () => dist(await pose(), p0) > 2.0, {what: 'drive 2 m', timeoutMs: 20000});
    await page.keyboard.up('ArrowUp');
    ok('taught by holding the arrow keys');
    const taught = await page.textContent('#live-progress-text');
    check(/^taught \d+ viewframes?, [\d.]+ kB of map$/.test(taught) &&
          await page.evaluate(() => !document.getElementById('live-progress').hasAttribute('value')),
          `teach progress: an indeterminate bar and "${taught}"`);
    await shot('live-teaching-1280x800');
    // While teaching the Camera view shows Z∞ against the last viewframe.
    await tab('camera');
    const teachUsed = await waitFor(async () => {
      const r = Number(await page.getAttribute('#pano-overlay', 'data-rotation'));
      return r > 0 ? [r, Number(await page.getAttribute('#pano-overlay', 'data-flow'))] : null;
    }, {what: 'rotation landmarks over the panorama while teaching', timeoutMs: 10000});
    ok(`while teaching the panorama shows ${teachUsed[0]} rotation landmarks and ${teachUsed[1]} flow vectors`);
    await shot('camera-teaching-1280x800');
    await tab('live');
    await page.click('#teach-stop');
    await waitFor(() => page.textContent('#live-mode').then((t) => t !== 'teaching'), {what: 'teaching to end'});
    ok('teach stops');
  }

  // Library.
  if (!has('library')) {
    skip('see the route in the library', 'GET /api/v1/routes is not on this server (branch library)');
    if (has('operations')) {
      const value = await page.$eval('#repeat-route', (el) =>
        [...el.options].find((o) => o.textContent.startsWith('browser route'))?.value ?? '');
      if (value) routeId = Number(value);
      check(routeId !== null, `the taught route can be chosen for a repeat (id ${routeId})`);
    }
  } else if (!has('operations')) {
    skip('see the taught route in the library', 'no route was taught (no /api/v1/teach)');
    await tab('library'); await shot('library-1280x800');
  } else {
    await tab('library');
    const row = await page.waitForSelector('#routes tr[data-route-id]:has-text("browser route")', {timeout: 10000});
    routeId = Number(await row.getAttribute('data-route-id'));
    ok(`the taught route is in the library (id ${routeId})`);
    await shot('library-1280x800');
  }

  // Map and prune.
  if (routeId === null || !has('library')) {
    skip('preview and apply a prune', has('library') ? 'no route was taught' : 'no route library on this server');
    await tab('map'); await shot('map-1280x800');
  } else {
    await tab('map');
    await page.selectOption('#map-route', String(routeId));
    await waitFor(() => page.textContent('#map-note').then((t) => /viewframes, height/.test(t)), {what: 'tree'});
    ok(`the tree loads: ${await page.textContent('#map-note')}`);
    const max = Number(await page.getAttribute('#prune-slider', 'max'));
    if (max < 1) {
      skip('prune', `the taught tree has height ${max + 1}; nothing to cut`);
    } else {
      await page.$eval('#prune-slider', (el) => { el.value = '1'; el.dispatchEvent(new Event('input', {bubbles: true})); });
      await waitFor(() => page.getAttribute('#prune-preview', 'data-for')
                          .then((t) => t === JSON.stringify({levels: 1, dry_run: true})), {what: 'the preview of levels 1'});
      ok(`prune preview: memory ${await page.textContent('#prune-memory')}, merged ${await page.textContent('#prune-merged')}, ` +
         `smallest ${await page.textContent('#prune-min')}`);
      await shot('map-prune-preview-1280x800');
      const before = (await api('GET', `/api/v1/routes/${routeId}`)).json.current_version;
      await page.click('#prune-apply');
      await page.waitForSelector('#ask[open]');
      await page.click('#ask-ok');
      await waitFor(async () => (await api('GET', `/api/v1/routes/${routeId}`)).json.current_version !== before,
                    {what: 'a new version'});
      ok('prune applied: a new version');
      await waitFor(() => page.isEnabled('#prune-undo'), {what: 'undo enabled'});
      await page.click('#prune-undo');
      await waitFor(async () => (await api('GET', `/api/v1/routes/${routeId}`)).json.current_version === before,
                    {what: 'restored version'});
      ok(`undo restores version ${before}`);
      // The page says so once its map and preview show the restored version;
      // only then is its next preview the last one before the other prune.
      await waitFor(() => page.$$eval('#messages .message', (els) => els.some((e) => /restored version/.test(e.textContent))),
                    {what: 'the restore message'});

      // Two operators: the page previews version v, someone else prunes the
      // route meanwhile; the page's prune is refused (412, If-Match) with a
      // readable message and stores nothing.
      await page.$eval('#prune-slider', (el) => { el.value = '1'; el.dispatchEvent(new Event('input', {bubbles: true})); });
      await waitFor(() => page.getAttribute('#prune-preview', 'data-for')
                          .then((t) => t === JSON.stringify({levels: 1, dry_run: true})), {what: 'a second preview'});
      const other = await api('POST', `/api/v1/routes/${routeId}/prune`, {levels: 1});
      check(other.status === 201, `someone else prunes the route meanwhile (version ${other.json && other.json.version})`);
      expected = 412;
      await page.click('#prune-apply');
      await page.waitForSelector('#ask[open]');
      await page.click('#ask-ok');
      const stale = await waitFor(() => page.$$eval('#messages .message.error', (els) => els.map((e) => e.textContent))
                                      .then((t) => t.find((x) => /someone changed this route/.test(x))),
                                  {what: 'a readable message for the stale prune', timeoutMs: 5000});
      expected = null;
      ok(`a stale prune is refused: "${stale}"`);
      const now = (await api('GET', `/api/v1/routes/${routeId}`)).json.current_version;
      check(now === other.json.version, `the refused prune stored nothing (still version ${now})`);
      await shot('map-prune-refused-1280x800');
      // Back to where the rest of the test expects the route.
      check((await api('POST', `/api/v1/routes/${routeId}/versions/${before}/restore`)).status === 200,
            `restore version ${before}`);
    }
    await shot('map-1280x800');
  }

  // Repeat.
  if (routeId === null || !has('operations')) {
    skip('repeat and watch the azimuth plot and the robot marker move', 'no taught route or no /api/v1/repeat');
  } else {
    await tab('live');
    await page.selectOption('#repeat-route', String(routeId));
    await page.click('#repeat-home');
    await waitFor(() => page.textContent('#live-mode').then((t) => ['repeating', 'searching'].includes(t)),
                  {what: 'mode repeating'});
    ok('repeat (home) starts');
    const h0 = await canvasHash('azimuth');
    p0 = await pose();
    await waitFor(async () => dist(await pose(), p0) > 0.3, {what: 'the robot to move while repeating', timeoutMs: 20000});
    ok('the robot moves while repeating');
    check(await canvasHash('azimuth') !== h0, 'the azimuth plot changes');
    const samples = await waitFor(async () => {
      const n = Number(await page.getAttribute('#azimuth', 'data-samples'));
      return n >= 5 ? n : null;
    }, {what: 'azimuth samples on the plot', timeoutMs: 10000});
    ok(`the azimuth plot shows ${samples} homing directions, ${await page.getAttribute('#azimuth', 'data-switches')} switches`);
    check(/\d+ of \d+/.test(await page.textContent('#live-viewframe')), `viewframe shown: ${await page.textContent('#live-viewframe')}`);
    await shot('live-repeating-1280x800');
    await tab('map');
    // The checks from here on need a repeat in progress. The one above runs
    // on the simulator's time and these on the browser's: a loaded machine
    // takes long enough over them that it reaches home first. Then the
    // route is repeated forward from there (its operation may still be
    // writing its run log: a 409 until then).
    const moving = async () => ['repeating', 'searching'].includes((await status()).mode);
    const keepRepeating = async () => {
      if (await moving()) return;
      await waitFor(async () => (await api('POST', '/api/v1/repeat', {route_id: routeId, direction: 'forward'}))
                        .status === 202, {what: 'a forward repeat to go on with'});
      ok('the repeat home had ended: a forward repeat goes on with the checks');
      await waitFor(moving, {what: 'mode repeating'});
    };
    // The marker follows the robot's true pose: waited for while the robot
    // moves, not looked at once after a fixed second (which a loaded machine
    // spent without a redraw).
    await keepRepeating();
    const m0 = await canvasHash('topdown');
    const q0 = await pose();
    const markerMoved = await waitFor(async () => {
      await keepRepeating();
      return dist(await pose(), q0) > 0.05 && (await canvasHash('topdown')) !== m0;
    }, {what: 'the robot marker to move on the top-down plot'}).catch(() => false);
    check(markerMoved, 'the robot marker moves on the top-down plot');
    await shot('map-repeating-1280x800');
    await tab('camera');
    // The panorama of the simulated camera (GET /api/v1/camera/panorama), the
    // homing direction drawn over it.
    const panorama = await waitFor(() => page.evaluate(() => {
      const img = document.getElementById('panorama');
      return !img.hidden && img.complete && img.naturalWidth > 0 ? [img.naturalWidth, img.naturalHeight] : null;
    }), {what: 'the panorama image in the Camera view', timeoutMs: 10000});
    check(panorama[0] === 720 && panorama[1] === 172, `the Camera view shows the panorama (${panorama.join(' × ')} px)`);
    check(await page.isHidden('#pano-note'), 'no "no camera image" note on the simulator');
    // Fig. 5: the landmarks of the rotation estimate and the translational
    // flow vectors, from the repeater's matches, over the image.
    const used = await waitFor(async () => {
      await keepRepeating();
      const r = Number(await page.getAttribute('#pano-overlay', 'data-rotation'));
      const f = Number(await page.getAttribute('#pano-overlay', 'data-flow'));
      return r > 0 && f > 0 ? [r, f] : null;
    }, {what: 'rotation landmarks and flow vectors over the panorama', timeoutMs: 10000});
    ok(`the panorama shows ${used[0]} rotation landmarks and ${used[1]} flow vectors`);
    check(await page.isVisible('#pano-used-key'), 'the caption explains the rotation landmarks and the flow');
    await page.locator('#view-camera figure').first().screenshot({path: path.join(artifacts, 'camera-panorama.png')});
    console.log(`screenshot ${path.join(artifacts, 'camera-panorama.png')}`);
    await shot('camera-repeating-1280x800');
  }

  // E-stop: while driving (teleop or repeat), the robot stops.
  const repeating = ['repeating', 'searching'].includes((await status()).mode);
  if (!repeating) {
    await page.focus('body');
    await page.keyboard.down('ArrowUp');
  }
  await waitFor(async () => (await status()).commanded.linear_mps !== 0,
                {what: `driving (${repeating ? 'the repeat' : 'ArrowUp'}) before the e-stop`});
  await page.click('#estop');
  if (!repeating) await page.keyboard.up('ArrowUp');
  await waitFor(async () => (await status()).estop_latched, {what: 'e-stop latched'});
  await waitFor(() => page.textContent('#estop-state').then((t) => /LATCHED/.test(t)), {what: 'page shows latched'});
  ok(`the e-stop latches while ${repeating ? 'repeating' : 'driving by key'} and the page says so`);
  await new Promise((r) => setTimeout(r, 300));
  p0 = await pose();
  await new Promise((r) => setTimeout(r, 1000));
  const s = await status();
  check(dist(await pose(), p0) < 0.01 && s.commanded.linear_mps === 0 && s.commanded.angular_radps === 0,
        'after the e-stop the robot does not move (< 1 cm in 1 s, zero command)');
  // An API error is shown as a readable message: driving while latched is a 409.
  expected = 409;
  await page.focus('#tab-live');
  await page.keyboard.down('ArrowUp');
  const shown = await waitFor(() => page.$$eval('.message.error', (els) => els.map((e) => e.textContent).join(' | '))
                                  .then((t) => (/emergency stop is latched/.test(t) ? t : null)),
                              {what: 'a readable message for the 409', timeoutMs: 5000});
  await page.keyboard.up('ArrowUp');
  ok(`an API error reads: "${shown.replace(/Dismiss/g, '').trim()}"`);
  await tab('live');
  await shot('live-estopped-1280x800');
  expected = null;
  await page.click('#estop-release');
  await waitFor(async () => !(await status()).estop_latched, {what: 'e-stop released'});
  ok('release from the page');

  // Keyboard: the e-stop is reachable with Tab and focus is visible.
  // Start the focus order from the top of the document.
  await page.evaluate(() => { document.body.tabIndex = -1; document.body.focus(); document.body.removeAttribute('tabindex'); });
  let reached = false;
  for (let k = 0; k < 12 && !reached; k++) {
    await page.keyboard.press('Tab');
    reached = await page.evaluate(() => document.activeElement && document.activeElement.id === 'estop');
  }
  check(reached, 'the e-stop is reachable by Tab');
  const outline = await page.$eval('#estop', (el) => getComputedStyle(el).outlineStyle);
  check(outline !== 'none', `focus is visible (outline ${outline})`);

  // Library: pages. The page asks for one route per page here (the route
  // below rewrites its first request), so it must follow `next` to list both.
  if (routeId !== null && has('library')) {
    const file = await (await fetch(`${base}/api/v1/routes/${routeId}/export`)).arrayBuffer();
    const imported = await fetch(`${base}/api/v1/routes/import`, {method: 'POST', body: file,
      headers: {'Content-Type': 'application/octet-stream'}});
    check(imported.status === 201, 'a second route (an import of the first)');
    const copyId = (await imported.json()).id;
    const followed = [];
    await page.route(/\/api\/v1\/routes(\?.*)?$/, async (route) => {
      const url = new URL(route.request().url());
      if (url.searchParams.has('cursor')) followed.push(url.search);
      else url.searchParams.set('limit', '1');
      await route.continue({url: url.toString()});
    });
    await tab('live');
    await tab('library');
    await page.waitForSelector(`#routes tr[data-route-id="${copyId}"]`, {timeout: 10000});
    check(await page.isVisible(`#routes tr[data-route-id="${routeId}"]`) && followed.length >= 1,
          `the library follows the next link (pages after the first: ${followed.join(' ')})`);
    await page.unroute(/\/api\/v1\/routes(\?.*)?$/);
    await api('DELETE', `/api/v1/routes/${copyId}`);
  }

  // Library: versions (the prune and its undo made some) and rename.
  if (routeId !== null && has('library')) {
    await tab('library');
    await page.click(`#routes tr[data-route-id="${routeId}"] button:has-text("Versions")`);
    const rows = await waitFor(() => page.$$eval('#versions tbody tr', (r) => r.length).then((n) => (n >= 2 ? n : null)),
                               {what: 'versions listed'});
    ok(`the library lists ${rows} versions of the route`);
    await page.click(`#routes tr[data-route-id="${routeId}"] button:has-text("Rename")`);
    await page.waitForSelector('#ask[open]');
    await page.fill('#ask-input', 'browser route renamed');
    await page.click('#ask-ok');
    await page.waitForSelector(`#routes tr[data-route-id="${routeId}"]:has-text("browser route renamed")`, {timeout: 5000});
    ok('rename from the page');
    const href = await page.getAttribute(`#routes tr[data-route-id="${routeId}"] a:has-text("Export")`, 'href');
    const exported = await fetch(base + href);
    check(exported.ok && (await exported.arrayBuffer()).byteLength > 100, `the export link downloads the route (${href})`);
    await shot('library-versions-1280x800');
  }

  // Tablet.
  await page.setViewportSize({width: 768, height: 1024});
  for (const v of ['live', 'map', 'camera', 'library']) {
    await tab(v);
    const overflow = await page.evaluate(() => document.documentElement.scrollWidth - window.innerWidth);
    check(overflow <= 0, `${v} view fits 768 px wide (overflow ${overflow} px)`);
    await shot(`${v}-768x1024`);
  }

  // A robot that requires a token: the page asks for it, keeps it in
  // sessionStorage, sends it as Bearer and gets a ticket for the stream.
  if (!has('auth')) {
    skip('token entry', 'GET /api/v1/auth is not on this server (branch platform)');
  } else {
    const secret = 'web-test-token-0123456789abcdef0123456789';
    const authBase = await startServer('auth', ['--auth-required', 'true', '--auth-token', secret]);
    const authPage = await watchedPage('auth');
    await authPage.setViewportSize({width: 1280, height: 800});
    await authPage.goto(`${authBase}/`);
    await authPage.waitForSelector('#ask[open]', {timeout: 10000});
    ok('a robot that requires a token asks for one');
    await authPage.screenshot({path: path.join(artifacts, 'token-1280x800.png')});
    await authPage.fill('#ask-input', secret);
    await authPage.click('#ask-ok');
    await waitFor(() => authPage.getAttribute('#conn', 'data-state').then((x) => x === 'online'),
                  {what: 'the stream with a ticket'});
    ok('the stream connects with a ticket');
    check(await authPage.evaluate(() => sessionStorage.getItem('ltnav.token')) === secret, 'the token is in sessionStorage');
    const authPose = async () => (await (await fetch(`${authBase}/api/v1/status`)).json()).truth;
    const a0 = await authPose();
    await authPage.evaluate(() => { document.body.tabIndex = -1; document.body.focus(); document.body.removeAttribute('tabindex'); });
    await authPage.keyboard.down('ArrowUp');
    await waitFor(async () => dist(await authPose(), a0) > 0.2, {what: 'driving with the token', timeoutMs: 8000});
    await authPage.keyboard.up('ArrowUp');
    ok('teleop with the bearer token drives the robot');
    await authPage.close();
  }

  // A real camera (a UDP base and --camera replay:FOLDER of ring images): the
  // Camera view shows the vision pipeline's last panorama, and the page asks
  // for nothing that fails (its console errors count below).
  // The base is a robot that answers every command with its odometry (it
  // stands still), so health sees a connected base.
  const sink = dgram.createSocket('udp4');
  let odomSeq = 0;
  sink.on('message', (msg, rinfo) => {
    if (!msg.toString().startsWith('CMDVEL')) return;
    sink.send(`ODOM ${++odomSeq} 0.0 0.0 0.0 0.0 0.0\n`, rinfo.port, rinfo.address);
  });
  await new Promise((resolve) => sink.bind(0, '127.0.0.1', resolve));
  try {
    const frames = path.join(tmp, 'frames');
    fs.mkdirSync(frames);
    for (let i = 0; i < 3; i++) fs.writeFileSync(path.join(frames, `${i}.pgm`), syntheticRingPgm(i + 1));
    const udpBase = `udp:127.0.0.1:${sink.address().port}`;
    const replayBase = await startServer('replay', ['--base', udpBase, '--camera', `replay:${frames}`]);
    const replayPage = await watchedPage('replay');
    await replayPage.setViewportSize({width: 1280, height: 800});
    await replayPage.goto(`${replayBase}/`);
    await replayPage.click('#tab-camera');
    const replayed = await waitFor(() => replayPage.evaluate(() => {
      const img = document.getElementById('panorama');
      return !img.hidden && img.complete && img.naturalWidth > 0 ? [img.naturalWidth, img.naturalHeight] : null;
    }), {what: 'the replay camera\'s panorama in the Camera view', timeoutMs: 10000});
    check(replayed[0] === 720 && replayed[1] === 172,
          `a replay camera's panorama shows in the Camera view (${replayed.join(' × ')} px)`);
    check(await replayPage.isHidden('#pano-note'), 'no "no camera image" note with a replay camera');
    await replayPage.screenshot({path: path.join(artifacts, 'camera-replay-1280x800.png')});
    await replayPage.close();

    // Camera none: no robot loop, so status, operations and the other robot
    // endpoints answer 503; health says so, and the page says it once,
    // never asks them (no console error) and never asks for a panorama.
    const noneBase = await startServer('none', ['--base', udpBase, '--camera', 'none']);
    const nonePage = await watchedPage('camera-none');
    let panoramaRequests = 0;
    let robotRequests = 0;
    nonePage.on('request', (r) => {
      if (r.url().includes('/api/v1/camera/panorama')) panoramaRequests += 1;
      if (/\/api\/v1\/(status|operations)/.test(r.url())) robotRequests += 1;
    });
    await nonePage.goto(`${noneBase}/`);
    await nonePage.click('#tab-camera');
    await nonePage.waitForSelector('#pano-note:not([hidden])', {timeout: 10000});
    check(/no camera image on this robot/.test(await nonePage.textContent('#pano-note')),
          'camera none: the Camera view says there is no camera image');
    await new Promise((r) => setTimeout(r, 2000));  // a few panorama periods
    check(panoramaRequests === 0, `camera none: no panorama request (${panoramaRequests})`);
    check(await nonePage.isVisible('#robot-unavailable'), 'camera none: the page says there is no robot loop');
    check(robotRequests === 0, `camera none: no request to status or operations after start-up (${robotRequests})`);
    await nonePage.close();
  } finally {
    sink.close();
  }

  if (probe404.length) console.log(`note: feature probes answered 404 (allowed): ${[...new Set(probe404)].join(', ')}`);
  check(consoleErrors.length === 0, `no console errors${consoleErrors.length ? `: ${consoleErrors.join(' | ')}` : ''}`);
  exitCode = failures ? 1 : 0;
} catch (e) {
  console.log(`FAIL: ${e.message}`);
  try { await shot('failure'); } catch { /* closed */ }
  if (consoleErrors.length) console.log(`console errors: ${consoleErrors.join(' | ')}`);
  exitCode = 1;
} finally {
  await browser.close();
  for (const server of servers) server.kill('SIGTERM');
  fs.rmSync(tmp, {recursive: true, force: true});
}
console.log(`${failures} failed, ${skips} skipped`);
process.exit(exitCode);

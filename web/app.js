// The first page: shows the server's health answer, refreshed every 2 s.
// Speaks only the API described in proto/openapi.yaml.

const REFRESH_MS = 2000;

function formatUptime(seconds) {
  const s = Math.floor(seconds);
  const h = Math.floor(s / 3600);
  const m = Math.floor((s % 3600) / 60);
  return `${h}h ${m}m ${s % 60}s`;
}

async function refreshHealth() {
  const list = document.getElementById('health');
  const error = document.getElementById('health-error');
  try {
    const response = await fetch('/api/v1/health', {cache: 'no-store'});
    if (!response.ok) throw new Error(`HTTP ${response.status}`);
    const health = await response.json();
    document.getElementById('health-status').textContent = health.status;
    document.getElementById('health-version').textContent = health.version;
    document.getElementById('health-uptime').textContent =
        formatUptime(health.uptime_s);
    list.dataset.state = 'ok';
    error.hidden = true;
  } catch (e) {
    list.dataset.state = 'error';
    document.getElementById('health-status').textContent = 'unreachable';
    error.textContent = `Cannot reach the robot: ${e.message}`;
    error.hidden = false;
  }
}

refreshHealth();
setInterval(refreshHealth, REFRESH_MS);

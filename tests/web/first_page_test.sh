#!/usr/bin/env bash
# Browser test of the first page: the real ltnav server on a loopback port 0
# and Debian's Chromium, headless. The page must load its script, call
# GET /api/v1/health and show the answer (status ok and the version).
set -u
ltnav=$1
chromium=${CHROMIUM:-$(command -v chromium || command -v chromium-browser || true)}
if [ -z "$chromium" ]; then
  echo "FAIL: chromium is not installed (deploy/setup.sh installs it)"; exit 1
fi
tmp=$(mktemp -d); server_pid=
cleanup() { [ -n "$server_pid" ] && kill "$server_pid" 2>/dev/null; wait 2>/dev/null; rm -rf "$tmp"; }
trap cleanup EXIT

# With setpriv the server gets SIGKILL when this shell dies before its trap
# can stop it (a SIGKILL from a test runner's timeout).
die_with_parent=(); command -v setpriv >/dev/null && die_with_parent=(setpriv --pdeathsig KILL)
"${die_with_parent[@]}" "$ltnav" serve --port 0 --data "$tmp/data" > "$tmp/out" 2> "$tmp/err" &
server_pid=$!
url=
for _ in $(seq 1 200); do
  url=$(sed -n 's/^listening on \(http:\/\/.*\)$/\1/p' "$tmp/out")
  [ -n "$url" ] && break
  sleep 0.05
done
[ -n "$url" ] || { echo "FAIL: server did not start"; cat "$tmp/err"; exit 1; }
version=$("$ltnav" --version | awk '{print $2}')

dom=$(timeout 60 "$chromium" --headless --no-sandbox --disable-gpu --disable-quic \
  --no-first-run --disable-background-networking --disable-component-update \
  --disable-sync --user-data-dir="$tmp/profile" --virtual-time-budget=5000 \
  --dump-dom "$url/" 2> "$tmp/chromium.log")
status=0
check() {
  if grep -qF -- "$1" <<<"$dom"; then echo "ok: page shows $2"; else echo "FAIL: page does not show $2"; status=1; fi
}
check 'data-state="ok"' "a healthy server"
# The server's own answer: "ok", or "degraded: …" when a loaded machine
# made the loop late (the status the page shows is the server's, not ours).
if grep -qE 'id="health-status">(ok|degraded: [^<]+)<' <<<"$dom"; then
  echo "ok: page shows the health status"
else
  echo "FAIL: page does not show the health status"; status=1
fi
check "id=\"health-version\" class=\"muted\">$version<" "the version $version"
check "Landmark-Tree map" "what ltnav is"
if [ $status != 0 ]; then
  echo "--- dom"; echo "$dom" | head -60; echo "--- chromium log"; tail -20 "$tmp/chromium.log"
fi
exit $status

#!/usr/bin/env bash
# Browser test of the dashboard (tests/web/dashboard_test.mjs): the real
# ltnav server and Debian's headless chromium driven by playwright-core,
# which deploy/setup.sh installs into tests/web/node_modules.
# usage: dashboard_test.sh LTNAV_BINARY ARTIFACTS_DIR
# Exit 0: every step passed; 77 (ctest: Skipped): the steps that ran passed
# but some need endpoints this server lacks (printed as SKIP lines); else 1.
set -u
here=$(cd "$(dirname "$0")" && pwd)
command -v node >/dev/null || { echo "FAIL: node is not installed (deploy/setup.sh installs it)"; exit 1; }
if [ ! -f "$here/node_modules/playwright-core/package.json" ]; then
  echo "FAIL: playwright-core is not in $here/node_modules (run deploy/setup.sh)"; exit 1
fi
out=$(mktemp); trap 'rm -f "$out"' EXIT
timeout 280 node "$here/dashboard_test.mjs" "$1" "$2" | tee "$out"
status=${PIPESTATUS[0]}
[ "$status" = 0 ] || exit 1
if grep -q '^SKIP:' "$out"; then
  echo "SKIPPED: $(grep -c '^SKIP:' "$out") step(s) need endpoints this server does not have (see SKIP lines)"
  exit 77
fi
exit 0

#!/usr/bin/env bash
# foxglove_client_test.sh LTNAV_BINARY WORK_DIR — the Foxglove client library
# (@foxglove/ws-protocol from npm, with `ws` for Node's WebSocket; versions
# locked in package-lock.json beside this script) against the real server.
# deploy/setup.sh installs the packages into node_modules beside this script;
# without them the test fails and says so.
set -eu
binary=$1
work=$2
here=$(cd "$(dirname "$0")" && pwd)
mkdir -p "$work"
if ! command -v node >/dev/null; then
  echo "FAIL: node is needed (deploy/setup.sh installs it)"; exit 1
fi
if [ ! -f "$here/node_modules/@foxglove/ws-protocol/package.json" ] ||
   [ ! -f "$here/node_modules/ws/package.json" ]; then
  echo "FAIL: @foxglove/ws-protocol and ws are not in $here/node_modules (run deploy/setup.sh)"
  exit 1
fi
rm -rf "$work/data"
LTNAV_NODE_MODULES="$here/node_modules" exec node "$here/foxglove_client.mjs" "$binary" "$work/data"

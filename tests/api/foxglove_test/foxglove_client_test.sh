#!/usr/bin/env bash
# foxglove_client_test.sh LTNAV_BINARY WORK_DIR — the Foxglove client library
# (@foxglove/ws-protocol 0.8.0 from npm, with `ws` for Node's WebSocket)
# against the real server. The packages go into WORK_DIR/node_modules once
# (idempotent; network: the npm registry only). Exit 77 (skipped) without
# node/npm or when the registry cannot be reached.
set -eu
binary=$1
work=$2
here=$(cd "$(dirname "$0")" && pwd)
mkdir -p "$work"
if ! command -v node >/dev/null || ! command -v npm >/dev/null; then
  echo "SKIP: node and npm are needed (deploy/setup.sh installs them)"; exit 77
fi
if [ ! -f "$work/node_modules/@foxglove/ws-protocol/package.json" ] ||
   [ ! -f "$work/node_modules/ws/package.json" ]; then
  if ! npm install --prefix "$work" --no-audit --no-fund --no-save \
        @foxglove/ws-protocol@0.8.0 ws@8 >"$work/npm.log" 2>&1; then
    echo "SKIP: npm install failed (offline?):"; tail -5 "$work/npm.log"; exit 77
  fi
fi
rm -rf "$work/data"
LTNAV_NODE_MODULES="$work/node_modules" exec node "$here/foxglove_client.mjs" "$binary" "$work/data"

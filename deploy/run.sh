#!/usr/bin/env bash
# deploy/run.sh [serve flags...] — README command 1: sets up if needed, builds
# Release, and starts `ltnav serve` with the simulated robot and the SQLite
# route library in ./ltnav-data/ (override with --data DIR). The dashboard is
# at the printed URL (default http://127.0.0.1:8080). Ctrl-C stops it.
set -euo pipefail
cd "$(dirname "$0")/.."

deploy/setup.sh
cmake --preset release >/dev/null
cmake --build --preset release --target ltnav
exec build/release/ltnav serve "$@"

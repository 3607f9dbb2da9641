#!/usr/bin/env bash
# deploy/test.sh — README command 2: sets up if needed, builds with warnings as
# errors, runs every test suite through ctest (unit, api, web, lint) and then
# the unit tests again under AddressSanitizer + UndefinedBehaviorSanitizer.
# Exits non-zero on any failure. LTNAV_SKIP_SANITIZERS=1 skips the second part.
set -euo pipefail
cd "$(dirname "$0")/.."
jobs=$(nproc 2>/dev/null || echo 2)
SECONDS=0

deploy/setup.sh

echo "== build (Release, -Werror)"
cmake --preset ci -DLTNAV_PCH=ON >/dev/null
cmake --build --preset ci -j "$jobs"
echo "== test: every suite"
ctest --preset ci -j "$jobs"

if [ "${LTNAV_SKIP_SANITIZERS:-0}" != 1 ]; then
  echo "== build (ASan + UBSan, unit tests)"
  cmake --preset asan -DLTNAV_PCH=ON >/dev/null
  cmake --build --preset asan -j "$jobs" --target engine_test drivers_test db_test server_test
  echo "== test: unit tests under sanitizers"
  ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 UBSAN_OPTIONS=print_stacktrace=1 \
    ctest --preset asan -j "$jobs"
fi
echo "== all tests passed in ${SECONDS}s"

#!/usr/bin/env bash
# systemd-analyze verify on deploy/ltnav.service: every directive is one
# this machine's systemd knows, with valid syntax (a typo'd or unsupported
# key is only a warning at boot, and the service then runs without it).
# The unit's /usr/bin/ltnav is swapped for the built binary, which is not
# installed here. Exits 77 (skipped) without systemd-analyze.
#   unit_verify_test.sh UNIT LTNAV_BINARY
set -u
unit=$1 binary=$2
if ! command -v systemd-analyze >/dev/null 2>&1; then
  echo "SKIP: systemd-analyze is not installed (package systemd)"
  exit 77
fi
tmp=$(mktemp -d); trap 'rm -rf "$tmp"' EXIT
sed "s#/usr/bin/ltnav#$binary#g" "$unit" > "$tmp/ltnav.service"
systemd-analyze --version | head -n1
out=$(cd "$tmp" && systemd-analyze verify ./ltnav.service 2>&1); rc=$?
if [ $rc -ne 0 ] || [ -n "$out" ]; then
  echo "FAIL: systemd-analyze verify (exit $rc):"; echo "$out"; exit 1
fi
echo "ok: systemd-analyze verify ltnav.service: no complaint"

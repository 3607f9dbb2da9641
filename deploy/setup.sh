#!/usr/bin/env bash
# deploy/setup.sh — installs, with apt, every Debian 12 package that building,
# running and testing ltnav need. Idempotent: installs only what is missing,
# so a second run changes nothing and takes a second. Reaches no network but
# Debian's package archive (and npm's registry, for dashboard packages).
# Needs root (or sudo).
set -euo pipefail

packages=(
  # toolchain; dpkg-dev and file for the Debian package (CPack's shlibdeps)
  build-essential cmake ninja-build pkg-config git ca-certificates dpkg-dev file
  # libraries
  libeigen3-dev libopencv-dev libboost-dev libboost-system-dev
  nlohmann-json3-dev libsqlite3-dev libsqlitecpp-dev sqlite3
  libcli11-dev  # the command line's flag parser (header-only)
  # tests: GoogleTest/GoogleMock, a real browser for the dashboard tests
  libgtest-dev libgmock-dev chromium fonts-liberation curl
  python3  # the Python client (proto/python) and its tests
  groff-base  # the package test renders the man page
  clang  # lint.thread_safety checks the lock annotations (GCC still builds)
  clang-format  # lint.format: the C++ sources are clang-formatted
)
# The dashboard's test tooling runs on Node.js; keep one that is already there.
command -v node >/dev/null 2>&1 || packages+=(nodejs)
command -v npm >/dev/null 2>&1 || packages+=(npm)

missing=()
for p in "${packages[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q 'install ok installed'; then
    missing+=("$p")
  fi
done

# Test-only packages from npm, each folder with a committed lock file,
# installed into its node_modules: playwright-core for the dashboard's browser
# tests (tests/web), the Foxglove client library (tests/api/foxglove_test),
# ajv and @redocly/cli for the API contract's checks (tests/contract).
# Node trusts the system's CA store too (a network whose egress proxy has its
# own CA lists it there).
npm_folder() {
  local dir=$1 want have
  want=$(cat "$dir/package-lock.json")
  have=$(cat "$dir/node_modules/.package-lock.json" 2>/dev/null || true)
  # npm ci writes node_modules/.package-lock.json; it names the same versions
  # as the lock file when the folder is up to date.
  if [ -d "$dir/node_modules" ] && [ -n "$have" ] &&
     diff <(grep -o '"version": *"[^"]*"' <<<"$want" | sort) \
          <(grep -o '"version": *"[^"]*"' <<<"$have" | sort) >/dev/null; then
    echo "setup: npm packages of ${dir#"$root"/} present"
    return 0
  fi
  echo "setup: npm ci in ${dir#"$root"/}"
  if [ -z "${NODE_EXTRA_CA_CERTS:-}" ] && [ -f /etc/ssl/certs/ca-certificates.crt ]; then
    export NODE_EXTRA_CA_CERTS=/etc/ssl/certs/ca-certificates.crt
  fi
  (cd "$dir" && npm ci --no-audit --no-fund --loglevel=error)
}
npm_packages() {
  local root
  root="$(cd "$(dirname "$0")/.." && pwd)"
  npm_folder "$root/tests/web"
  npm_folder "$root/tests/api/foxglove_test"
  npm_folder "$root/tests/contract"
}

if [ ${#missing[@]} -eq 0 ]; then
  echo "setup: all ${#packages[@]} packages present"
  npm_packages
  exit 0
fi

sudo=
if [ "$(id -u)" != 0 ]; then
  command -v sudo >/dev/null 2>&1 || { echo "setup: run as root to install: ${missing[*]}" >&2; exit 1; }
  sudo=sudo
fi
echo "setup: installing ${missing[*]}"
export DEBIAN_FRONTEND=noninteractive
$sudo apt-get update -qq
$sudo apt-get install -y -qq --no-install-recommends "${missing[@]}"
npm_packages
echo "setup: done"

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
  # tests: GoogleTest/GoogleMock, a real browser for the dashboard tests
  libgtest-dev libgmock-dev chromium fonts-liberation curl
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

# The dashboard's browser tests drive chromium with playwright-core from npm,
# installed from the committed lock file into tests/web/node_modules.
npm_packages() {
  local dir
  dir="$(cd "$(dirname "$0")/.." && pwd)/tests/web"
  local want have
  want=$(sed -n 's/.*"playwright-core": *"\([^"]*\)".*/\1/p' "$dir/package.json" | head -1)
  have=$(sed -n 's/.*"version": *"\([^"]*\)".*/\1/p' \
         "$dir/node_modules/playwright-core/package.json" 2>/dev/null | head -1 || true)
  if [ -n "$want" ] && [ "$want" = "$have" ]; then
    echo "setup: npm playwright-core $have present"
    return 0
  fi
  echo "setup: npm ci in tests/web (playwright-core $want)"
  (cd "$dir" && npm ci --no-audit --no-fund --loglevel=error)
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

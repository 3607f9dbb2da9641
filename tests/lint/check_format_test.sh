#!/usr/bin/env bash
# The format check must pass on the tree and must fail on a misformatted file
# (so that it cannot silently pass everything).
set -u
script=$1
src=$2
"$script" "$src" || { echo "FAIL: the source tree is not clang-formatted"; exit 1; }

tmp=$(mktemp -d); trap 'rm -rf "$tmp"' EXIT
cp "$src/.clang-format" "$tmp/"
mkdir -p "$tmp/engine"
printf 'int  f( int x ){return x;}\n' > "$tmp/engine/bad.cc"
if "$script" "$tmp" >/dev/null; then
  echo "FAIL: a misformatted file was not caught"; exit 1
fi
echo "caught: engine/bad.cc"
printf 'int f(int x) { return x; }\n' > "$tmp/engine/bad.cc"
"$script" "$tmp" >/dev/null || { echo "FAIL: a formatted file was refused"; exit 1; }
echo "PASS"

#!/usr/bin/env bash
# cmake/check_format.sh SRC_DIR — fails when a C++ file of the tree differs
# from what clang-format makes of it under the root's .clang-format (Google
# style, 80 columns). Lists the files and the first differences. The files
# are the repository's own (git ls-files when SRC_DIR is a checkout, else every
# .h/.cc outside build/ and node_modules/). Fix with
#   clang-format -i FILE...    (or: git clang-format, for changed lines only)
set -euo pipefail
src=${1:?usage: check_format.sh SRC_DIR}
cd "$src"
if ! command -v clang-format >/dev/null 2>&1; then
  echo "check_format: clang-format is not installed; run deploy/setup.sh" >&2
  exit 1
fi
if git rev-parse --is-inside-work-tree >/dev/null 2>&1; then
  mapfile -t files < <(git ls-files -- '*.h' '*.cc' '*.cpp')
else
  mapfile -t files < <(find . \( -path ./build -o -name node_modules \) -prune \
    -o \( -name '*.h' -o -name '*.cc' -o -name '*.cpp' \) -print | sort)
fi
[ ${#files[@]} -gt 0 ] || { echo "check_format: no C++ files under $src" >&2; exit 1; }
if clang-format --dry-run --Werror "${files[@]}" >/dev/null 2>&1; then
  echo "check_format: ${#files[@]} files clang-formatted ($(clang-format --version | head -1))"
  exit 0
fi
bad=()
for f in "${files[@]}"; do
  [ -f "$f" ] || continue
  if ! clang-format --dry-run --Werror "$f" >/dev/null 2>&1; then bad+=("$f"); fi
done
if [ ${#bad[@]} -gt 0 ]; then
  echo "check_format: ${#bad[@]} of ${#files[@]} files are not clang-formatted:"
  for f in "${bad[@]}"; do
    echo "  $f"
    diff -u "$f" <(clang-format "$f") | sed -n '3,12p' | sed 's/^/    /'
  done
  echo "fix: clang-format -i ${bad[*]}"
  exit 1
fi
echo "check_format: clang-format failed on the file list, though each file passes alone" >&2
exit 1

#!/usr/bin/env bash
# Clang's thread-safety analysis over every translation unit that uses the
# lock annotations of engine/common/thread_annotations.h (GCC builds them and
# ignores the annotations). Each file is checked with its own include paths
# and defines from the build's compile_commands.json, with clang++
# -fsyntax-only -Wthread-safety -Werror. Then a member written without its
# lock must fail the same check, so the check cannot silently pass
# everything (e.g. if the macros expanded to nothing under clang).
# Usage: thread_safety_test.sh SOURCE_DIR BUILD_DIR
set -u
src=$1
build=$2
clangxx=$(command -v clang++ || command -v clang++-14 || true)
if [ -z "$clangxx" ]; then
  echo "FAIL: clang++ is not installed; run deploy/setup.sh (Debian package clang)"
  exit 1
fi
db="$build/compile_commands.json"
[ -f "$db" ] || { echo "FAIL: $db is missing (configure with CMAKE_EXPORT_COMPILE_COMMANDS)"; exit 1; }

# The annotated translation units: .cc files that use the annotations or
# take an annotated lock, and the .cc next to each annotated header.
files=$(cd "$src" && grep -rlE 'LTNAV_(GUARDED_BY|REQUIRES|EXCLUDES|PT_GUARDED_BY)|MutexLock' \
          --include='*.cc' --include='*.h' engine drivers db server tests \
        | grep -v 'engine/common/thread_annotations.h' \
        | sed 's/\.h$/.cc/' | sort -u)

# One file's flags: only include paths, defines and the language standard
# from its build command (not GCC's warnings, PCH or output flags).
flags_for() {
  python3 - "$db" "$1" <<'PY'
import json, shlex, sys
db, path = sys.argv[1], sys.argv[2]
for entry in json.load(open(db)):
    if entry["file"].endswith("/" + path):
        args = entry.get("arguments") or shlex.split(entry["command"])
        out, i = [], 0
        while i < len(args):
            a = args[i]
            if a in ("-I", "-isystem", "-D"):
                out += [a, args[i + 1]]; i += 2; continue
            if a.startswith(("-I", "-D", "-std=")) or a.startswith("-isystem"):
                out.append(a)
            i += 1
        print(" ".join(shlex.quote(a) for a in out))
        sys.exit(0)
sys.exit(1)
PY
}

status=0
checked=0
for f in $files; do
  [ -f "$src/$f" ] || continue  # a header-only class: checked where it is used
  if ! flags=$(flags_for "$f"); then
    echo "FAIL: $f is not in $db"; status=1; continue
  fi
  if ! eval "\"$clangxx\" -fsyntax-only -Wthread-safety -Werror $flags \"$src/$f\""; then
    echo "FAIL: $f breaks its lock annotations"; status=1
  fi
  checked=$((checked + 1))
done
[ "$checked" -gt 0 ] || { echo "FAIL: no annotated translation unit found"; exit 1; }
echo "checked $checked translation units:" $files

tmp=$(mktemp -d); trap 'rm -rf "$tmp"' EXIT
cat > "$tmp/broken.cc" <<'CC'
#include "engine/common/thread_annotations.h"
class Counter {
 public:
  void Bump() { ++count_; }  // without the lock
 private:
  ltnav::Mutex mu_;
  int count_ LTNAV_GUARDED_BY(mu_) = 0;
};
CC
if "$clangxx" -std=c++20 -fsyntax-only -Wthread-safety -Werror -I"$src" "$tmp/broken.cc" \
     >/dev/null 2>&1; then
  echo "FAIL: a guarded member written without its lock was not caught"; status=1
else
  echo "caught: a guarded member written without its lock"
fi
exit $status

#!/usr/bin/env bash
# The API contract's own checks: proto/openapi.yaml linted by @redocly/cli
# (tests/contract/redocly.yaml: the recommended-strict rules) and every
# proto/schemas/*.json compiled by ajv in strict mode (JSON Schema 2020-12).
# Both are npm packages locked in tests/contract, installed by deploy/setup.sh.
# usage: lint_test.sh SOURCE_DIR
set -u
src=${1:?usage: lint_test.sh SOURCE_DIR}
here="$src/tests/contract"
command -v node >/dev/null || { echo "FAIL: node is not installed (deploy/setup.sh installs it)"; exit 1; }
for p in @redocly/cli ajv; do
  [ -f "$here/node_modules/$p/package.json" ] ||
    { echo "FAIL: $p is not in $here/node_modules (run deploy/setup.sh)"; exit 1; }
done
status=0
# Redocly prints a banner about Node versions; the verdict is its exit status.
out=$(mktemp); trap 'rm -f "$out"' EXIT
"$here/node_modules/.bin/redocly" lint --config "$here/redocly.yaml" --format=stylish \
  "$src/proto/openapi.yaml" >"$out" 2>&1
lint=$?
grep -v '[║╔╚]' "$out" | grep -v '^ *$'
[ "$lint" = 0 ] || { echo "FAIL: proto/openapi.yaml does not pass the lint"; status=1; }
node "$here/validator.mjs" "$src/proto/schemas" --check || { echo "FAIL: a schema does not compile"; status=1; }
exit $status

#!/usr/bin/env bash
# The layering check must pass on the tree and must fail on each kind of
# forbidden include (so that it cannot silently pass everything).
set -u
script=$1
src=$2
"$script" "$src" || { echo "FAIL: the source tree breaks the layering"; exit 1; }

tmp=$(mktemp -d); trap 'rm -rf "$tmp"' EXIT
expect_fail() {
  local file=$1 line=$2
  rm -rf "$tmp"/*; mkdir -p "$tmp/$(dirname "$file")"
  printf '%s\n' "$line" > "$tmp/$file"
  if "$script" "$tmp" >/dev/null; then
    echo "FAIL: '$line' in $file was not caught"; exit 1
  fi
  echo "caught: $file: $line"
}
expect_fail engine/zinf/x.cc '#include "server/api/router.h"'
expect_fail engine/ltmap/x.h '#include <boost/asio.hpp>'
expect_fail engine/ltmap/x.cc '#include <opencv2/core.hpp>'
expect_fail drivers/sim/x.cc '#include "db/database.h"'
expect_fail drivers/sim/x.cc '#include <opencv2/core.hpp>'
expect_fail db/x.cc '  #  include "server/log.h"'
expect_fail server/api/x.cc '#include <boost/beast/http.hpp>'
expect_fail server/http/http_server.h '#include <boost/beast/core.hpp>'

rm -rf "$tmp"/*; mkdir -p "$tmp/engine/vision" "$tmp/server/http" "$tmp/drivers/render"
echo '#include <opencv2/core.hpp>' > "$tmp/engine/vision/ok.cc"
echo '#include <opencv2/imgproc.hpp>' > "$tmp/drivers/render/ok.cc"
echo '#include <boost/beast/http.hpp>' > "$tmp/server/http/ok.cc"
echo '#include <boost/beast/websocket.hpp>' > "$tmp/server/http/websocket_session.h"
"$script" "$tmp" >/dev/null || { echo "FAIL: allowed includes were refused"; exit 1; }
echo "layering check: all cases behave"

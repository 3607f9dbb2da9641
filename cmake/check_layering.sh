#!/usr/bin/env bash
# check_layering.sh [ROOT] — fails (exit 1) on an #include that breaks the
# dependency direction written in cmake/README.md, printing each offending line:
#   engine  -> std, Eigen, OpenCV (OpenCV only in engine/vision/)
#   drivers -> engine (+ Boost.Asio for serial/UDP; never db/, server/, Beast, SQLite;
#              OpenCV only in drivers/camera|render|plot|vision_tools/)
#   db      -> engine types, SQLite (never drivers/, server/, Boost)
#   server  -> everything; Boost.Beast only in server/http/ (and never in
#              server/http/http_server.h, the header the rest of server/ sees)
# The link lists in the CMakeLists.txt files enforce the same edges.
set -u
root=${1:-$(cd "$(dirname "$0")/.." && pwd)}
cd "$root" || exit 2
status=0

# forbid FOLDER REGEX WHY [EXCEPT_PATH_REGEX]
forbid() {
  local folder=$1 regex=$2 why=$3 except=${4:-}
  [ -e "$folder" ] || return 0
  while IFS= read -r hit; do
    [ -n "$hit" ] || continue
    if [ -n "$except" ] && [[ ${hit%%:*} =~ $except ]]; then continue; fi
    echo "layering: $hit   <- $why"
    status=1
  done < <(grep -rnE --include='*.h' --include='*.cc' --include='*.cpp' \
             "^[[:space:]]*#[[:space:]]*include[[:space:]]*[<\"]($regex)" "$folder" 2>/dev/null)
}

forbid engine  'drivers/|db/|server/'              'engine must not see drivers/, db/ or server/'
forbid engine  'boost/|sqlite3|SQLiteCpp/|nlohmann/' 'engine depends on std, Eigen and OpenCV only'
forbid engine  'opencv2/'                          'OpenCV only in engine/vision/' '^engine/vision/'
forbid drivers 'db/|server/'                       'drivers see the engine only'
forbid drivers 'boost/beast|sqlite3|SQLiteCpp/'    'drivers use no Beast and no SQLite'
forbid drivers 'opencv2/'                          'OpenCV only in the drivers image folders' '^drivers/(camera|render|plot|vision_tools)/'
forbid db      'drivers/|server/'                  'db sees engine types only'
forbid db      'boost/|opencv2/'                   'db uses SQLite, not Boost or OpenCV'
forbid server  'boost/beast'                       'Beast lives in server/http/ only' '^server/http/'
forbid server/http/http_server.h 'boost/'          'http_server.h is the Beast-free face of server/http'

if [ $status = 0 ]; then echo "layering: ok"; fi
exit $status

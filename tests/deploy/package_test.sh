#!/usr/bin/env bash
# Builds the Debian package with CPack, unpacks it into a scratch root
# (dpkg -x, nothing is installed on this machine) and checks its contents:
# the binary runs and finds its dashboard, the unit is hardened, the
# configuration is a conffile and parses.
set -u
build=$1
tmp=$(mktemp -d); server_pid=
cleanup() { [ -n "$server_pid" ] && kill "$server_pid" 2>/dev/null; wait 2>/dev/null; rm -rf "$tmp"; }
trap cleanup EXIT
status=0
fail() { echo "FAIL: $*"; status=1; }
ok() { echo "ok: $*"; }

cmake --build "$build" --target package > "$tmp/cpack.log" 2>&1 || { cat "$tmp/cpack.log"; echo "FAIL: cpack"; exit 1; }
deb=$(ls -t "$build"/ltnav_*.deb | head -n1)
[ -f "$deb" ] || { echo "FAIL: no .deb in $build"; exit 1; }
ok "built $(basename "$deb")"

root="$tmp/root"
dpkg -x "$deb" "$root" || { echo "FAIL: dpkg -x"; exit 1; }
for f in usr/bin/ltnav usr/share/ltnav/web/index.html usr/share/ltnav/web/app.js \
         usr/lib/systemd/system/ltnav.service etc/ltnav/ltnav.json \
         usr/share/doc/ltnav/README.md usr/share/doc/ltnav/pioneer.example.json \
         usr/share/ltnav/proto/openapi.yaml usr/share/ltnav/proto/python/ltnav_client.py \
         usr/share/ltnav/worlds/indoor-lab.json; do
  [ -e "$root/$f" ] && ok "contains /$f" || fail "missing /$f"
done
[ -x "$root/usr/bin/ltnav" ] || fail "/usr/bin/ltnav is not executable"

dpkg-deb -f "$deb" Depends | grep -q libsqlite3 && ok "depends on libsqlite3" || fail "Depends lacks libsqlite3"
dpkg-deb --ctrl-tarfile "$deb" | tar -xO ./conffiles | grep -qx /etc/ltnav/ltnav.json \
  && ok "/etc/ltnav/ltnav.json is a conffile" || fail "conffiles lacks /etc/ltnav/ltnav.json"

unit="$root/usr/lib/systemd/system/ltnav.service"
for line in 'DynamicUser=yes' 'SupplementaryGroups=dialout video' 'NoNewPrivileges=yes' \
            'ProtectSystem=strict' 'StateDirectory=ltnav' 'CapabilityBoundingSet=' \
            'ExecStart=/usr/bin/ltnav serve --config /etc/ltnav/ltnav.json --data /var/lib/ltnav'; do
  grep -qxF "$line" "$unit" && ok "unit has $line" || fail "unit lacks $line"
done

version=$("$root/usr/bin/ltnav" --version) && ok "runs: $version" || fail "ltnav --version"

# The packaged binary with the packaged configuration finds its dashboard
# beside itself (../share/ltnav/web), not in the source tree.
"$root/usr/bin/ltnav" serve --config "$root/etc/ltnav/ltnav.json" --port 0 \
  --data "$tmp/data" > "$tmp/out" 2> "$tmp/err" &
server_pid=$!
url=
for _ in $(seq 1 200); do
  url=$(sed -n 's/^listening on \(http:\/\/.*\)$/\1/p' "$tmp/out"); [ -n "$url" ] && break; sleep 0.05
done
if [ -z "$url" ]; then
  fail "packaged server did not start"; cat "$tmp/err"
else
  grep -q "simulated world $root/usr/share/ltnav/worlds/indoor-lab.json" "$tmp/err" \
    && ok "simulates the packaged world" || { fail "world not from the package"; cat "$tmp/err"; }
  grep -q "dashboard from $root/usr/share/ltnav/web" "$tmp/err" \
    && ok "serves the packaged dashboard" || { fail "dashboard not from the package"; cat "$tmp/err"; }
  curl -fsS "$url/" | grep -q 'ltnav' && ok "GET / answers" || fail "GET / failed"
  python3 "$root/usr/share/ltnav/proto/python/ltnav_client.py" --url "$url" health | grep -q '"ok"' \
    && ok "the packaged Python client answers" || fail "packaged Python client: health failed"
fi
exit $status

#!/usr/bin/env bash
# Builds the Debian package with CPack, unpacks it into a scratch root
# (dpkg -x, nothing is installed on this machine) and checks its contents:
# the binary runs and finds its dashboard, the unit is hardened and runs as
# Type=notify with its watchdog and credential, the configuration is a
# conffile and parses, the maintainer scripts do what an install and an
# upgrade need, and the Debian basics lintian would ask for are there
# (copyright, changelog, man page, ownership, a stripped binary).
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
         usr/share/ltnav/worlds/indoor-lab.json \
         usr/share/doc/ltnav/copyright usr/share/doc/ltnav/changelog.Debian.gz \
         usr/share/doc/ltnav/CHANGELOG.md usr/share/man/man1/ltnav.1.gz; do
  [ -e "$root/$f" ] && ok "contains /$f" || fail "missing /$f"
done
[ -x "$root/usr/bin/ltnav" ] || fail "/usr/bin/ltnav is not executable"

dpkg-deb -f "$deb" Depends | grep -q libsqlite3 && ok "depends on libsqlite3" || fail "Depends lacks libsqlite3"
dpkg-deb --ctrl-tarfile "$deb" | tar -xO ./conffiles | grep -qx /etc/ltnav/ltnav.json \
  && ok "/etc/ltnav/ltnav.json is a conffile" || fail "conffiles lacks /etc/ltnav/ltnav.json"

unit="$root/usr/lib/systemd/system/ltnav.service"
for line in 'DynamicUser=yes' 'SupplementaryGroups=dialout video' 'NoNewPrivileges=yes' \
            'ProtectSystem=strict' 'StateDirectory=ltnav' 'CapabilityBoundingSet=' \
            'Type=notify' 'NotifyAccess=main' 'WatchdogSec=10s' 'RestartPreventExitStatus=2' \
            'Restart=on-failure' 'LoadCredential=token:/etc/ltnav/token' 'SetCredential=token:\n' \
            'ExecStart=/usr/bin/ltnav serve --config /etc/ltnav/ltnav.json --data /var/lib/ltnav'; do
  grep -qxF "$line" "$unit" && ok "unit has $line" || fail "unit lacks $line"
done

version=$("$root/usr/bin/ltnav" --version) && ok "runs: $version" || fail "ltnav --version"
pkg_version=$(dpkg-deb -f "$deb" Version)

# --- Debian basics (what lintian checks first) --------------------------
doc="$root/usr/share/doc/ltnav"
# A gzip member made with -n has no name and a zero time stamp (bytes 4-7).
reproducible_gz() { gzip -t "$1" && [ "$(od -An -tx1 -j4 -N4 "$1" | tr -d ' ')" = 00000000 ]; }
head -n1 "$doc/copyright" | grep -qx 'Format: https://www.debian.org/doc/packaging-manuals/copyright-format/1.0/' \
  && ok "copyright is machine-readable (DEP-5)" || fail "copyright lacks the DEP-5 Format line"
grep -qx 'Files: \*' "$doc/copyright" && grep -qx 'License: Apache-2.0' "$doc/copyright" \
  && ok "copyright: Files: * under Apache-2.0" || fail "copyright lacks Files: * / License: Apache-2.0"
source_root=$(cd "$(dirname "$0")/../.." && pwd)
head -n3 "$source_root/LICENSE" | grep -q 'Version 2.0, January 2004' \
  && ok "LICENSE is the Apache License 2.0 the copyright file names" || fail "LICENSE is not Apache-2.0"
reproducible_gz "$doc/changelog.Debian.gz" && ok "changelog.Debian.gz is gzip -9n" \
  || fail "changelog.Debian.gz is not a reproducible gzip"
zcat "$doc/changelog.Debian.gz" > "$tmp/changelog"
changelog_version=$(dpkg-parsechangelog -l "$tmp/changelog" -S Version 2>&1)
[ "$changelog_version" = "$pkg_version" ] && ok "changelog.Debian.gz parses, version $pkg_version" \
  || fail "changelog.Debian.gz version '$changelog_version', package $pkg_version"
grep -q "^## $pkg_version\b" "$doc/CHANGELOG.md" && ok "CHANGELOG.md has a $pkg_version section" \
  || fail "CHANGELOG.md lacks '## $pkg_version'"
man1="$root/usr/share/man/man1/ltnav.1.gz"
reproducible_gz "$man1" && ok "ltnav.1.gz is gzip -9n" || fail "ltnav.1.gz is not a reproducible gzip"
warnings=$(zcat "$man1" | groff -man -Tutf8 -ww -z 2>&1)
[ -z "$warnings" ] && ok "ltnav.1 renders without groff warnings" || fail "groff: $warnings"
zcat "$man1" | groff -man -Tutf8 -P-cbou 2>/dev/null > "$tmp/man.txt"
# Every command of `ltnav --help`, and every serve flag, is in the page.
for c in $("$root/usr/bin/ltnav" --help | sed -n '/^commands:/,/^$/s/^  \([a-z]*\) .*/\1/p'); do
  grep -q "^   ltnav $c\$" "$tmp/man.txt" && ok "man page documents ltnav $c" || fail "man page lacks ltnav $c"
done
for flag in $("$root/usr/bin/ltnav" serve --help | grep -o '^  --[a-z-]*'); do
  grep -q -- "$flag" "$tmp/man.txt" || fail "man page lacks serve $flag"
done
grep -q 'CREDENTIALS_DIRECTORY' "$tmp/man.txt" && ok "man page names the token credential" \
  || fail "man page lacks CREDENTIALS_DIRECTORY"
others=$(dpkg-deb -c "$deb" | awk '$2 != "root/root"')
[ -z "$others" ] && ok "every file is owned by root/root" || fail "not root-owned: $others"
writable=$(dpkg-deb -c "$deb" | awk 'substr($1,9,1) == "w"')
[ -z "$writable" ] && ok "nothing is world-writable" || fail "world-writable: $writable"
file "$root/usr/bin/ltnav" | grep -q ', stripped' && ok "/usr/bin/ltnav is stripped" \
  || fail "/usr/bin/ltnav is not stripped: $(file -b "$root/usr/bin/ltnav")"
[ -n "$(dpkg-deb -f "$deb" Maintainer)" ] && [ -n "$(dpkg-deb -f "$deb" Description)" ] \
  && ok "control names a maintainer and a description" || fail "control lacks Maintainer/Description"
if command -v lintian >/dev/null 2>&1; then
  lintian --fail-on error "$deb" && ok "lintian: no errors" || fail "lintian reports errors"
else
  echo "note: lintian is not installed; only the checks above ran"
fi

# --- maintainer scripts ---------------------------------------------------
mkdir -p "$tmp/ctrl" && dpkg-deb -e "$deb" "$tmp/ctrl"
for script in postinst prerm; do
  [ -x "$tmp/ctrl/$script" ] && sh -n "$tmp/ctrl/$script" && ok "$script is an executable shell script" \
    || fail "$script is not an executable, valid shell script"
done
# postinst with a fake systemctl that records its calls, and the check for
# a running systemd pointed at a folder of ours (a copy of the script; the
# packaged one tests /run/systemd/system).
mkdir -p "$tmp/bin" "$tmp/run-systemd"
printf '#!/bin/sh\necho "$*" >> "%s"\n' "$tmp/systemctl.log" > "$tmp/bin/systemctl"
chmod +x "$tmp/bin/systemctl"
sed "s#/run/systemd/system#$tmp/run-systemd#" "$tmp/ctrl/postinst" > "$tmp/postinst"
run_postinst() { rm -f "$tmp/systemctl.log"; PATH="$tmp/bin:$PATH" sh "$tmp/postinst" "$@" && cat "$tmp/systemctl.log" 2>/dev/null | tr '\n' ';'; }
calls=$(run_postinst configure "")
[ "$calls" = "daemon-reload;" ] && ok "a first install reloads systemd and starts nothing" \
  || fail "postinst configure (install) ran: $calls"
calls=$(run_postinst configure 0.0.9)
[ "$calls" = "daemon-reload;try-restart ltnav.service;" ] \
  && ok "an upgrade reloads systemd and restarts a running ltnav (try-restart)" \
  || fail "postinst configure 0.0.9 (upgrade) ran: $calls"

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
  curl -fsS "$url/" > "$tmp/index.html" && grep -q ltnav "$tmp/index.html" && ok "GET / answers" || fail "GET / failed"
  python3 "$root/usr/share/ltnav/proto/python/ltnav_client.py" --url "$url" health | grep -q '"ok"' \
    && ok "the packaged Python client answers" || fail "packaged Python client: health failed"
fi
exit $status

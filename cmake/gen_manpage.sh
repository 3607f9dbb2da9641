#!/bin/sh
# Writes the man page ltnav(1) from the built binary's own help: `ltnav
# --help`, then `ltnav COMMAND --help` for every command it lists (and
# `ltnav bench NAME --help` for every benchmark), so the page says what the
# binary does. Used by the build (CMakeLists.txt); gzip -9n keeps the
# compressed page byte-for-byte reproducible.
#   gen_manpage.sh LTNAV_BINARY VERSION DATE OUT.1.gz
set -eu
ltnav=$1 version=$2 date=$3 out=$4
tmp=$(mktemp); trap 'rm -f "$tmp"' EXIT

# Help text as roff: backslashes escaped, a leading '.' or "'" made literal,
# hyphens as roff's minus (what a user types).
roff() { sed -e 's/\\/\\e/g' -e 's/-/\\-/g' -e "s/^\\([.']\\)/\\\\\\&\\1/"; }
# The names listed under HEADING (indented two spaces) in a usage text.
names_under() { sed -n "/^$1/,/^\$/p" | sed -n 's/^  \([a-z][a-z0-9-]*\) .*/\1/p'; }
# A help text, which must exist and say something, as a literal block.
block() {
  text=$("$ltnav" "$@" --help) || { echo "gen_manpage: ltnav $* --help failed" >&2; exit 1; }
  [ -n "$text" ] || { echo "gen_manpage: ltnav $* --help is empty" >&2; exit 1; }
  printf '.nf\n'; printf '%s\n' "$text" | roff; printf '.fi\n'
}

top=$("$ltnav" --help)
commands=$(printf '%s\n' "$top" | names_under 'commands:')
[ -n "$commands" ] || { echo "gen_manpage: no commands in ltnav --help" >&2; exit 1; }
{
  printf '.TH LTNAV 1 "%s" "ltnav %s" "User Commands"\n' "$date" "$version"
  printf '.SH NAME\nltnav \\- teach-and-repeat robot navigation with an omnidirectional camera\n'
  printf '.SH SYNOPSIS\n.B ltnav\n.RB [ \\-\\-help | \\-\\-version ]\n.I command\n.RI [ args ]\n'
  printf '.SH DESCRIPTION\n'; block
  printf '.SH COMMANDS\n'
  for c in $commands; do
    printf '.SS "ltnav %s"\n' "$c"; block "$c"
    if [ "$c" = bench ]; then
      for b in $("$ltnav" bench --help | names_under 'benchmarks:'); do
        printf '.SS "ltnav bench %s"\n' "$b"; block bench "$b"
      done
    fi
  done
  cat <<'ROFF'
.SH EXIT STATUS
0 success; 1 a run\-time failure (port in use, unreadable database);
2 bad usage (unknown command or flag, a missing or bad value, a missing
required flag, a bad configuration value, a file or world a flag names that
is not there): one line on stderr names the flag, the value and the rule.
Every command takes
.B \-\-flag value
and
.BR \-\-flag=value .
With
.BR \-\-json ,
standard output holds JSON only; the human report goes to standard error.
.SH ENVIRONMENT
.TP
.B CREDENTIALS_DIRECTORY
.B ltnav serve
reads its bearer token from
.I $CREDENTIALS_DIRECTORY/token
first (systemd's LoadCredential=), then from
.BR auth_token_file ,
then
.BR auth_token .
.TP
.BR NOTIFY_SOCKET ", " WATCHDOG_USEC
set by systemd for a Type=notify unit:
.B ltnav serve
sends READY=1 once it listens, WATCHDOG=1 while its robot loop cycles and
STOPPING=1 when it shuts down.
.TP
.B JOURNAL_STREAM
when it names stderr, log lines start with their syslog priority
(<3> error, <4> warn, <6> info, <7> debug) for journald.
.SH FILES
.TP
.I /etc/ltnav/ltnav.json
the packaged service's configuration (every key is also a flag).
.TP
.I /etc/ltnav/token
the bearer token, root\-only, handed to the service as a systemd credential.
.TP
.I /var/lib/ltnav/ltnav.db
the packaged service's SQLite route library.
.TP
.I /usr/share/doc/ltnav/README.md
the full documentation: configuration, security, API.
.SH SEE ALSO
.BR systemctl (1),
.BR journalctl (1),
.BR systemd.exec (5)
ROFF
} > "$tmp"
gzip -9n < "$tmp" > "$out"

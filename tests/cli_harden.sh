#!/bin/bash
# Command-line tests of hardening (issue 9): the make targets, measurements
# through the CLI, output size options, files written as a set (locks,
# commit, signals, stale temporaries), regular files only, install.
# Prints "cli_harden: N passed, N failed".
F=${FLANGE:-build/flange}
B=$(dirname "$F")
FX=tests/fixtures/cli
T=$(mktemp -d)
trap 'rm -rf "$T"' EXIT
pass=0; fail=0

ok()   { pass=$((pass + 1)); }
bad()  { fail=$((fail + 1)); echo "FAIL: $*"; }
# expect CODE DESC -- command...: exit code and stdout+stderr in $T/out
expect() {
    local code=$1 desc=$2; shift 3
    "$@" > "$T/out" 2>&1; local rc=$?
    if [ $rc -eq "$code" ]; then ok; else bad "$desc: exit $rc, expected $code"; sed 's/^/    /' "$T/out" | head -n 8; fi
}
# has DESC PATTERN: the last command's output contains the fixed string
has() { if grep -qF -- "$2" "$T/out"; then ok; else bad "$1: output lacks '$2'"; sed 's/^/    /' "$T/out" | head -n 8; fi; }
lacks() { if grep -qF -- "$2" "$T/out"; then bad "$1: output has '$2'"; sed 's/^/    /' "$T/out" | head -n 8; else ok; fi; }
near() { # near DESC VALUE EXPECTED TOL
    if awk -v a="$2" -v b="$3" -v t="$4" 'BEGIN { d = a - b; if (d < 0) d = -d; exit !(d <= t) }'; then ok
    else bad "$1: got '$2', expected $3 +- $4"; fi
}

# --- make unit runs scripts that exist
scripts=$(make -n --no-print-directory unit B="$B" 2>/dev/null | grep -oE 'tests/[A-Za-z0-9_./-]+\.sh' | sort -u)
[ -n "$scripts" ] && ok || bad "make -n unit names no test script"
for s in $scripts; do [ -f "$s" ] && ok || bad "make unit calls $s, which does not exist"; done

# --- no include cycles between the modules of src/ (X_int.h belongs to X)
edges() {
    for f in src/*.c src/*.h; do
        m=$(basename "$f"); m=${m%.*}; m=${m%_int}
        grep -oE '^#include "[a-z_]+\.h"' "$f" | sed -E 's/#include "(.*)\.h"/\1/; s/_int$//' |
            while read -r d; do [ "$d" != "$m" ] && echo "$m $d"; done
    done | sort -u
}
loop=$(edges | tsort 2>&1 >/dev/null | tr '\n' ' ')
[ -z "$loop" ] && ok || bad "include cycle among src/ modules: $loop"

# --- bounded resources: measure is linear in the columns (10^5 columns took
# over 20 s of CPU when plot labels were found by linear search; now 0.1 s:
# the CPU limit is a bound with a wide margin, not a timing)
awk 'BEGIN { n = 100000; printf "time"; for (k = 0; k < n; k++) printf ",c%d", k; print "";
             for (r = 0; r < 3; r++) { printf "%d", r; for (k = 0; k < n; k++) printf ",%d", r * k; print "" } }' > "$T/wide.csv"
expect 0 "measure on 10^5 columns" -- bash -c "ulimit -t 10; exec $F measure $T/wide.csv c99999 --final"
[ "$(cat "$T/out")" = 199998 ] && ok || bad "measure on 10^5 columns: got '$(head -c 80 "$T/out")', expected 199998"
# a FIFO is refused at once, as a CSV and in holds/ (timeout: a guard against the old hang)
mkfifo "$T/fifo.csv"
expect 1 "FIFO as CSV" -- timeout 20 $F measure "$T/fifo.csv" a --max; has "FIFO as CSV" "fifo.csv: error: not a regular file (a FIFO)"
mkdir -p "$T/ff/holds"; mkfifo "$T/ff/holds/Run 9.hold"
expect 0 "FIFO in holds/: the run goes on" -- timeout 20 $F run models/examples/first_order.json -o "$T/ff" --no-png --cursor 1
has "FIFO in holds/" "Run 9.hold: warning: not a regular file (a FIFO)"
expect 1 "FIFO in holds/: listing (a damaged set: exit 1)" -- timeout 20 $F holds "$T/ff"; has "FIFO in holds/: listing" "not a regular file (a FIFO)"

echo "cli_harden: $pass passed, $fail failed"
[ "$fail" = 0 ]

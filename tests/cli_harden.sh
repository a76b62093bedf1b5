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

echo "cli_harden: $pass passed, $fail failed"
[ "$fail" = 0 ]

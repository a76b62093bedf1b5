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

# --- output size: a Scope's sample_time, and --max-rows keeping extremes
SM=tests/fixtures/harden/sampled.json
expect 0 "sampled run" -- $F run $SM -o "$T/sm" --no-png
has "sampled run" "Sampled: 101 rows written of"
rows=$(($(wc -l < "$T/sm/Sampled.csv") - 1))
[ "$rows" = 101 ] && ok || bad "sample_time 0.01 over 1 s: $rows rows, expected 101"
# rows at k * 0.01 exactly; Response = 1 - exp(-(t - 0.5) / 0.1) after the step at 0.5
# and Wave = 2 sin(2 pi 37 t), to the recording's tolerance
worst=$(awk -F, 'NR > 1 { k = NR - 2; dt = $1 - k * 0.01; if (dt < 0) dt = -dt;
        r = $1 < 0.5 ? 0 : 1 - exp(-($1 - 0.5) / 0.1); er = $2 - r; if (er < 0) er = -er;
        w = 2 * sin(2 * 3.141592653589793 * 37 * $1); ew = $3 - w; if (ew < 0) ew = -ew;
        if (dt > mt) mt = dt; if (er > mr) mr = er; if (ew > mw) mw = ew }
        END { printf "%g %g %g", mt, mr, mw }' "$T/sm/Sampled.csv")
set -- $worst
near "sample times are multiples of 0.01" "$1" 0 1e-12
near "sampled Response against its closed form" "$2" 0 2e-3
near "sampled Wave against its closed form" "$3" 0 2e-3
full=$(($(wc -l < "$T/sm/Every step.csv") - 1))
expect 0 "--max-rows" -- $F run $SM -o "$T/mr" --max-rows 600 --hold "Small"
kept=$(($(wc -l < "$T/mr/Every step.csv") - 1))
[ "$full" -gt 5000 ] && [ "$kept" -le 600 ] && [ "$kept" -ge 300 ] && ok || bad "--max-rows 600: $kept rows of $full"
has "--max-rows" "Every step: $kept rows written of $full recorded (--max-rows: each time bucket's extremes kept)"
for m in --max --min --argmax --argmin --final; do
    a=$($F measure "$T/sm/Every step.csv" Wave $m); b=$($F measure "$T/mr/Every step.csv" Wave $m)
    [ "$a" = "$b" ] && ok || bad "--max-rows keeps Wave $m: $b, the whole run $a"
done
for w in "0 0.1" "0.3 0.35" "0.7 0.9"; do
    set -- $w
    a=$($F measure "$T/sm/Every step.csv" Wave --max --from $1 --to $2); b=$($F measure "$T/mr/Every step.csv" Wave --max --from $1 --to $2)
    near "--max-rows keeps the crests in [$1, $2]" "$b" "$a" 0.02
done
# the held set is what the CSV holds
expect 0 "held set of a reduced run" -- $F holds "$T/mr"; has "held set of a reduced run" "$kept samples"
expect 2 "--max-rows too small" -- $F run $SM --max-rows 3; has "--max-rows too small" "--max-rows needs a whole number of rows, 4 or more"
expect 1 "--max-rows below a scope's extremes" -- $F run $SM -o "$T/mr2" --max-rows 5
has "--max-rows below a scope's extremes" "scope 'Every step' has 2 traces; keeping the smallest and largest value of each needs at least 6 rows"
lacks "--max-rows below: refused before simulating" "simulated in"
expect 1 "negative sample_time" -- $F check $SM --set "Sampled.sample_time=-1"; has "negative sample_time" "sample_time"

# --- a run's files are a set
# the folder is locked while a run writes: a second waits
mkdir -p "$T/lk"
flock "$T/lk" sleep 2 &
sleep 0.3
expect 0 "a locked folder: the run waits" -- $F run models/examples/first_order.json -o "$T/lk"
has "a locked folder: the run waits" "locked by another run writing there; waiting for it"
wait
[ -f "$T/lk/Scope.csv" ] && [ -f "$T/lk/Scope.png" ] && ok || bad "a locked folder: the run's files after the wait"
# flange holds --drop takes the same lock
expect 0 "a held set to drop" -- $F run models/examples/first_order.json -o "$T/lk" --no-png --hold "Run 1"
flock "$T/lk" sleep 1 &
sleep 0.3
expect 0 "--drop waits for the lock" -- $F holds "$T/lk" --drop "Run 1"
has "--drop waits for the lock" "locked by another run writing there; waiting for it"
wait
# two runs into one folder at once: CSV and PNG from the same run, every time
expect 0 "run A alone" -- $F run models/examples/first_order.json -o "$T/ra" --set "Lag.den=[1 1]"
expect 0 "run B alone" -- $F run models/examples/first_order.json -o "$T/rb" --set "Lag.den=[3 1]"
mixed=0
for k in 1 2 3 4 5 6 7 8; do
    $F run models/examples/first_order.json -o "$T/rab" -q --set "Lag.den=[1 1]" & pa=$!
    $F run models/examples/first_order.json -o "$T/rab" -q --set "Lag.den=[3 1]" & pb=$!
    wait $pa $pb
    if cmp -s "$T/rab/Scope.csv" "$T/ra/Scope.csv"; then ref=ra
    elif cmp -s "$T/rab/Scope.csv" "$T/rb/Scope.csv"; then ref=rb; else ref=none; fi
    cmp -s "$T/rab/Scope.png" "$T/$ref/Scope.png" || mixed=$((mixed + 1))
done
[ $mixed = 0 ] && ok || bad "two runs into one folder: $mixed of 8 pairs left a CSV of one and a PNG of the other"
# a run that fails while writing keeps the earlier set whole and leaves nothing new
LONG=tests/fixtures/harden/long.json
expect 0 "an earlier set" -- $F run $LONG -o "$T/keep" --hold "Run 1"
cp -r "$T/keep" "$T/keep.before"
expect 1 "a picture that cannot be drawn" -- $F run $LONG -o "$T/keep" --set "Lag.den=[1 1]" --size 200x100 --hold "Run 2"
has "a picture that cannot be drawn" "too small"
has "a picture that cannot be drawn" "nothing of this run was kept"
diff -r "$T/keep" "$T/keep.before" > /dev/null && ok || bad "a failed run changed the earlier set: $(diff -rq "$T/keep" "$T/keep.before" | head -3)"
# an 80-character label whose file name is three times as long: no longer fails after writing
label=$(printf '%080d' 0 | tr 0 '*')
expect 0 "an 80-character hold label" -- $F run models/examples/first_order.json -o "$T/lab" --no-png --hold "$label"
[ -f "$T/lab/holds/$(printf '%080d' 0 | sed 's/0/%2A/g').hold" ] && ok || bad "the held file of an 80-character label"
expect 1 "an 81-character hold label, refused before simulating" -- $F run models/examples/first_order.json -o "$T/lab2" --hold "${label}x"
has "an 81-character hold label, refused before simulating" "a hold label has 1 to 80 characters, got 81"
[ ! -e "$T/lab2" ] && ok || bad "a refused run made its output folder"
# names and folders that cannot be written fail before the simulation
mkdir -p "$T/pre/Scope.csv"
expect 1 "a folder where a CSV goes" -- $F run $LONG -o "$T/pre"
has "a folder where a CSV goes" "Scope.csv: error: scope 'Scope': a folder is where this file goes; it is not replaced"
lacks "a folder where a CSV goes: before simulating" "simulated in"
touch "$T/notadir"
expect 1 "an output folder under a file" -- $F run $LONG -o "$T/notadir/out"
has "an output folder under a file" "notadir: error: not a folder, so the output folder '$T/notadir/out' cannot be made in it"
# -q: nothing but errors -- no cursor readings, no warnings, no hints
mkdir -p "$T/q/holds"; echo "label: broken" > "$T/q/holds/broken.hold"
expect 0 "-q" -- env LSAN_OPTIONS="${LSAN_OPTIONS:+$LSAN_OPTIONS:}print_suppressions=0" $F run models/examples/first_order.json -o "$T/q" -q --cursor 1
[ ! -s "$T/out" ] && ok || bad "-q printed: $(head -c 200 "$T/out")"
expect 0 "without -q" -- $F run models/examples/first_order.json -o "$T/q" --cursor 1
has "without -q: the warning" "broken.hold: warning:"
has "without -q: its hint" "hint: the set is left out"
has "without -q: the readings" "Scope: cursor at t = 1 s"
# temporaries: removed on SIGINT, SIGTERM and SIGHUP (sent while one exists:
# a large picture keeps the writing going); stale ones of dead processes swept
tmps() { find "$1" -name '.flange-*' -o -name '.*.tmp*' 2>/dev/null | wc -l; }
for sig in INT TERM HUP; do
    rm -rf "$T/sig"
    env --default-signal=INT,TERM,HUP $F run $LONG -o "$T/sig" -q --size 2000x1500 & p=$!
    seen=0
    for i in $(seq 1000); do [ "$(tmps "$T/sig")" != 0 ] && { seen=1; break; }; kill -0 $p 2>/dev/null || break; sleep 0.01; done
    kill -$sig $p 2>/dev/null; wait $p 2>/dev/null; rc=$?
    [ $seen = 1 ] && ok || bad "SIG$sig: no temporary seen while the run wrote"
    [ $rc -gt 128 ] && ok || bad "SIG$sig: the run was not ended by the signal (exit $rc)"
    [ "$(tmps "$T/sig")" = 0 ] && ok || bad "SIG$sig: temporaries left: $(ls -A "$T/sig" | tr '\n' ' ')"
    [ ! -e "$T/sig/Scope.csv" ] && [ ! -e "$T/sig/Scope.png" ] && ok || bad "SIG$sig: a run ended while writing left part of its set"
done
mkdir -p "$T/st/holds"
dead=999999999
touch "$T/st/.flange-$dead-0.tmp" "$T/st/holds/.flange-$dead-3.tmp" "$T/st/.Scope.csv.tmp$dead.123.0" "$T/st/.flange-$$-0.tmp"
expect 0 "a run sweeps stale temporaries" -- $F run models/examples/first_order.json -o "$T/st" --no-png
[ ! -e "$T/st/.flange-$dead-0.tmp" ] && [ ! -e "$T/st/holds/.flange-$dead-3.tmp" ] && [ ! -e "$T/st/.Scope.csv.tmp$dead.123.0" ] && ok || bad "stale temporaries of a dead process left: $(ls -A "$T/st" "$T/st/holds")"
[ -e "$T/st/.flange-$$-0.tmp" ] && ok || bad "a live process's temporary was removed"
rm -f "$T/st/.flange-$$-0.tmp"
# a SIGKILLed run's temporaries go with the next run
rm -rf "$T/kl"
$F run $LONG -o "$T/kl" -q --size 2000x1500 & p=$!
for i in $(seq 1000); do [ "$(tmps "$T/kl")" != 0 ] && break; kill -0 $p 2>/dev/null || break; sleep 0.01; done
kill -KILL $p 2>/dev/null; wait $p 2>/dev/null
[ "$(tmps "$T/kl")" != 0 ] && ok || bad "SIGKILL: no temporary left to sweep (the test missed the writing)"
expect 0 "the run after a SIGKILL" -- $F run models/examples/first_order.json -o "$T/kl" --no-png
[ "$(tmps "$T/kl")" = 0 ] && ok || bad "temporaries of a killed run left after the next run: $(ls -A "$T/kl" | tr '\n' ' ')"

# --- make install / uninstall into a temporary DESTDIR (of this tree's build only:
# make would rebuild a build folder of other sources)
if [ "$(cd "$B/.." 2>/dev/null && pwd)" != "$PWD" ]; then
    echo "cli_harden: $B is not this tree's build: install not tested"
else
D="$T/dest"; P=/opt/flange-test
make -s --no-print-directory install B="$B" DESTDIR="$D" PREFIX=$P > "$T/out" 2>&1 && ok || { bad "make install"; sed 's/^/    /' "$T/out" | head; }
for f in bin/flange lib/flange/libflange-render.so share/flange/DejaVuSans.ttf share/flange/DejaVuSans.copyright \
         share/man/man1/flange.1 share/bash-completion/completions/flange; do
    [ -f "$D$P/$f" ] && ok || bad "make install: $P/$f missing"
done
# the installed program finds its renderer and font relative to itself
(cd "$T" && env -u FLANGE_RENDER -u FLANGE_FONT "$D$P/bin/flange" run "$OLDPWD/models/examples/first_order.json" -o "$T/inst" -q) && ok || bad "the installed flange does not run"
sig=$(od -An -tx1 -N8 "$T/inst/Scope.png" 2>/dev/null | tr -d ' \n')
[ "$sig" = "89504e470d0a1a0a" ] && ok || bad "the installed flange drew no picture"
if command -v strace > /dev/null; then
    strace -f -e trace=openat -o "$T/strace" env -u FLANGE_RENDER -u FLANGE_FONT "$D$P/bin/flange" run models/examples/first_order.json -o "$T/inst" -q
    grep -q "$D$P/bin/../lib/flange/libflange-render.so" "$T/strace" && ok || bad "the installed flange did not load its own renderer"
    grep -q "share/flange/DejaVuSans.ttf\", O_RDONLY) = [0-9]" "$T/strace" && ok || bad "the installed renderer did not open its own font"
fi
# the man page: valid roff, and every line of every --help in it
groff -man -Tutf8 -ww "$D$P/share/man/man1/flange.1" 2> "$T/groff" > "$T/man.txt"
[ ! -s "$T/groff" ] && ok || bad "groff warns about flange.1: $(head -n 3 "$T/groff")"
missing=0
for c in "" run check set blocks measure holds; do
    $F $c --help | sed 's/[[:space:]]*$//' | grep -v '^$' | while IFS= read -r line; do
        grep -qF -- "$(printf '%s' "$line" | sed 's/^ *//')" "$T/man.txt" || echo "$c: $line"
    done
done > "$T/missing"
[ ! -s "$T/missing" ] && ok || bad "flange.1 lacks --help lines: $(head -n 3 "$T/missing")"
# bash completion: commands, options, block names
comp() { bash -c 'source "$1"; shift; COMP_WORDS=("$@"); COMP_CWORD=$((${#COMP_WORDS[@]} - 1)); _flange "$F"; printf "%s\n" "${COMPREPLY[@]}"' _ "$D$P/share/bash-completion/completions/flange" "$@"; }
export F
[ "$(comp flange "" | LC_ALL=C sort | tr '\n' ' ')" = "--help --version blocks check help holds measure run set sweep " ] && ok || bad "completion of commands: $(comp flange "" | tr '\n' ' ')"
comp flange run m.json --ma | grep -qx -- --max-rows && ok || bad "completion of run's options"
comp flange measure x.csv T --ff | grep -qx -- --fft && ok || bad "completion of measure's options"
[ "$(comp flange blocks Inert)" = Inertia ] && ok || bad "completion of block names: $(comp flange blocks Inert | tr '\n' ' ')"
[ "$(comp flange blocks "" | wc -l)" = "$($F blocks | grep -c '^  [A-Za-z]')" ] && ok || bad "completion offers other than every block"
[ "$(comp flange measure "$T/sm/Sampled.csv" W)" = Wave ] && ok || bad "completion of trace names"
make -s --no-print-directory uninstall B="$B" DESTDIR="$D" PREFIX=$P > "$T/out" 2>&1 && ok || bad "make uninstall"
left=$(find "$D" -type f | wc -l)
[ "$left" = 0 ] && ok || bad "make uninstall left $left files: $(find "$D" -type f | head -n 3)"
fi

echo "cli_harden: $pass passed, $fail failed"
[ "$fail" = 0 ]

#!/bin/bash
# Command-line tests: exit codes, messages and their positions, outputs,
# atomicity, `flange set` round trips, holds and measure.  Prints
# "cli: N passed, N failed".
F=${FLANGE:-build/flange}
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
near() { # near DESC VALUE EXPECTED TOL
    if awk -v a="$2" -v b="$3" -v t="$4" 'BEGIN { d = a - b; if (d < 0) d = -d; exit !(d <= t) }'; then ok
    else bad "$1: got '$2', expected $3 +- $4"; fi
}

# --- help, version, usage errors
expect 0 "version" -- $F --version; has "version" "flange 0."
expect 0 "help" -- $F --help; has "help" "usage: flange COMMAND"
for c in run check set blocks measure holds; do
    expect 0 "$c --help" -- $F $c --help; has "$c --help" "usage: flange $c"
done
expect 2 "no command" -- $F
expect 2 "unknown command" -- $F rnn; has "unknown command" "did you mean 'run'?"
expect 2 "run without model" -- $F run; has "run without model" "no model given"
expect 2 "unknown option" -- $F run models/examples/first_order.json --bogus; has "unknown option" "unknown option '--bogus'"
expect 2 "bad --stop" -- $F run models/examples/first_order.json --stop abc; has "bad --stop" "--stop needs a positive time"
expect 2 "--set without =" -- $F run models/examples/first_order.json --set foo; has "--set without =" "--set needs NAME=EXPR"
expect 2 "option needs a value" -- $F run models/examples/first_order.json -o; has "option needs a value" "needs a value"

# --- bad models: file:line:col, block and parameter, hints; exit 1
expect 1 "syntax error" -- $F run $FX/syntax.json --no-png -o "$T/x"; has "syntax error" "$FX/syntax.json:5:5:"
expect 1 "unknown type" -- $F check $FX/typo_type.json; has "unknown type" "$FX/typo_type.json:4:"; has "unknown type" "did you mean 'Constant'?"
expect 1 "unconnected input" -- $F check $FX/unconnected.json; has "unconnected input" "block 'G' (blocks[0]): input '1' is not connected"
expect 1 "parameter range" -- $F check $FX/bad_range.json; has "parameter range" "block 'Rotor' (blocks[2])"; has "parameter range" "parameter 'J'"
expect 1 "missing file" -- $F run "$T/nope.json"; has "missing file" "nope.json"
expect 1 "unknown --set block" -- $F check models/examples/first_order.json --set "Lgg.den=[1 2]"; has "unknown --set block" "did you mean 'Lag'?"
expect 1 "unknown --set param" -- $F check models/examples/first_order.json --set "Lag.dem=[1 2]"; has "unknown --set param" "has no parameter 'dem' (did you mean 'den'?)"
expect 1 "unknown variable" -- $F check models/examples/first_order.json --set "K=2"; has "unknown variable" "no variable 'K'"
expect 1 "signal from a block without outputs" -- $F check $FX/no_outputs.json; has "signal from a block without outputs" "$FX/no_outputs.json:2:16: error: signal from 'S': block 'S' (Scope) has no outputs"
expect 1 "subsystem file that never ends" -- timeout 60 $F check $FX/dev_zero.json; has "subsystem file that never ends" "cannot read subsystem file '/dev/zero': it is a character device, not a regular file"
expect 1 "algebraic loop" -- $F run models/examples/err_algebraic_loop.json --no-png -o "$T/x"; has "algebraic loop" "algebraic loop"
expect 1 "blocks typo" -- $F blocks Inerta; has "blocks typo" "did you mean 'Inertia'?"
expect 0 "check ok" -- $F check models/mechanical_domain_2.json; has "check ok" "ok ("

# --- a run: CSV with headings, final values, PNG of the right size
expect 0 "run first_order" -- $F run models/examples/first_order.json -o "$T/fo"
has "run prints finals" "Response"
if [ "$(head -n 1 "$T/fo/Scope.csv")" = "time,Input,Response" ]; then ok; else bad "CSV header: $(head -n 1 "$T/fo/Scope.csv")"; fi
sig=$(od -An -tx1 -N8 "$T/fo/Scope.png" | tr -d ' \n')
[ "$sig" = "89504e470d0a1a0a" ] && ok || bad "PNG signature $sig"
w=$(od -An -tu1 -j16 -N4 "$T/fo/Scope.png" | awk '{print $1*16777216+$2*65536+$3*256+$4}')
[ "$w" = 1200 ] && ok || bad "PNG width $w, expected 1200"
expect 0 "--size" -- $F run models/examples/first_order.json -o "$T/sz" --size 800x500
w=$(od -An -tu1 -j16 -N8 "$T/sz/Scope.png" | awk '{print ($1*16777216+$2*65536+$3*256+$4) "x" ($5*16777216+$6*65536+$7*256+$8)}')
[ "$w" = 800x500 ] && ok || bad "PNG size $w, expected 800x500"
# a scope inside a subsystem: '/' written as '.'; the mask value reaches it
expect 0 "subsystem scope" -- $F run $FX/sub_scope.json -o "$T/sub" --no-png
[ -f "$T/sub/Drive.Inner.csv" ] && ok || bad "subsystem scope file Drive.Inner.csv missing"
near "mask parameter k=3" "$(tail -n 1 "$T/sub/Drive.Inner.csv" | cut -d, -f2)" 3 1e-9
expect 0 "mask --set" -- $F run $FX/sub_scope.json -o "$T/sub2" --no-png --set "Drive.k=5"
near "mask --set k=5" "$(tail -n 1 "$T/sub2/Drive.Inner.csv" | cut -d, -f2)" 5 1e-9

# --- subsystems from a file and inline, with masks: the same numbers as the flat model
expect 0 "subsystem driveline" -- $F run models/examples/driveline_subsystem.json -o "$T/ds" --no-png
expect 0 "flat driveline" -- $F run models/mechanical_domain_1.json -o "$T/m1" --no-png
a=$(tail -n 1 "$T/ds/Scope.csv" | cut -d, -f2); b=$(tail -n 1 "$T/m1/Scope.csv" | cut -d, -f2)
near "subsystem = flat model" "$a" "$b" 1e-6
expect 0 "mask --set halves the torque" -- $F run models/examples/driveline_subsystem.json -o "$T/ds2" --no-png --set "Driver.demand=50"
near "half the torque, half the speed" "$(tail -n 1 "$T/ds2/Scope.csv" | cut -d, -f2)" "$(awk -v b="$b" 'BEGIN{print b/2}')" 1e-4
expect 1 "mask typo" -- $F check models/examples/driveline_subsystem.json --set "Driver.demnd=50"; has "mask typo" "did you mean 'demand'?"
expect 1 "set inside a file subsystem" -- $F set models/examples/driveline_subsystem.json "Shaft/Stiffness.c=1"; has "set inside a file subsystem" "set 'Stiffness.c' in that file"

# --- a failed run leaves earlier results as they were
cp "$T/fo/Scope.csv" "$T/before.csv"
expect 1 "failing run" -- $F run models/examples/first_order.json -o "$T/fo" --set "Lag.den=[0 0]"
cmp -s "$T/fo/Scope.csv" "$T/before.csv" && ok || bad "a failed run changed Scope.csv"
[ -z "$(ls "$T/fo" | grep -v -E '^Scope\.(csv|png)$')" ] && ok || bad "temporary files left: $(ls "$T/fo")"

# --- --stop and --set reach the run
expect 0 "--stop" -- $F run models/examples/first_order.json -o "$T/st" --no-png --stop 2
near "--stop final time" "$(tail -n 1 "$T/st/Scope.csv" | cut -d, -f1)" 2 1e-12
expect 0 "--set den" -- $F run models/examples/first_order.json -o "$T/st2" --no-png --set "Lag.den=[2 1]" --set "Step.time=0"
near "--set time constant 2" "$(tail -n 1 "$T/st2/Scope.csv" | cut -d, -f3)" "$(awk 'BEGIN{print 1-exp(-2.5)}')" 2e-3

# --- flange set: only the changed line differs; errors leave the file alone
cp models/examples/first_order.json "$T/m.json"
expect 0 "set" -- $F set "$T/m.json" Step.time=0.5
n=$(diff models/examples/first_order.json "$T/m.json" | grep -c '^[<>]')
[ "$n" = 2 ] && ok || bad "set changed $n lines (expected one line out, one in)"
diff models/examples/first_order.json "$T/m.json" | grep -q '^> .*"time": 0.5' && ok || bad "set did not write time 0.5"
cp "$T/m.json" "$T/m2.json"
expect 1 "set unknown param" -- $F set "$T/m.json" Step.tim=2; has "set unknown param" "tim"
cmp -s "$T/m.json" "$T/m2.json" && ok || bad "a failed set changed the file"
expect 0 "run after set" -- $F run "$T/m.json" -o "$T/ms" --no-png
near "set step time took effect" "$(awk -F, 'NR > 1 && $2 > 0.5 { print $1; exit }' "$T/ms/Scope.csv")" 0.5 1e-9

# --- measure and holds
expect 0 "measure final" -- $F measure "$T/fo/Scope.csv" Response --final
near "measure final" "$(cat "$T/out")" "$(awk 'BEGIN{print 1-exp(-4)}')" 1e-4
expect 2 "measure unknown trace" -- $F measure "$T/fo/Scope.csv" Respons --final; has "measure unknown trace" "Response"
expect 0 "hold Run 1" -- $F run models/examples/first_order.json -o "$T/h" --hold "Run 1"
expect 0 "hold Run 2" -- $F run models/examples/first_order.json -o "$T/h" --hold "Run 2" --set "Lag.den=[0.5 1]"
expect 0 "holds list" -- $F holds "$T/h"; has "holds list" "Run 1"; has "holds list" "Run 2"
expect 0 "holds drop" -- $F holds "$T/h" --drop "Run 1"
expect 0 "holds list 2" -- $F holds "$T/h"
grep -qF "Run 1" "$T/out" && bad "Run 1 still held after --drop" || ok
expect 0 "holds clear" -- $F holds "$T/h" --clear
expect 0 "holds empty" -- $F holds "$T/h"
grep -qF "Run 2" "$T/out" && bad "Run 2 still held after --clear" || ok

echo "cli: $pass passed, $fail failed"
[ $fail -eq 0 ]

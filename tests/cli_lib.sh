#!/bin/bash
# Command-line tests of the signal library: `flange blocks NAME` for every
# new block, the two examples of the tutorial's conclusion read back from
# their CSV files with `flange measure`, and bad input (exit codes,
# file:line:column).  Prints "cli_lib: N passed, N failed".
F=${FLANGE:-build/flange}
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
# below DESC VALUE LIMIT
below() { if awk -v a="$2" -v b="$3" 'BEGIN { exit !(a < b) }'; then ok; else bad "$1: got '$2', expected below $3"; fi; }

# --- every new block describes itself
for b in Clarke InverseClarke Park InversePark PID PI SymmetricalPWM StateSpace DiscreteStateSpace \
         DiscreteTransferFunction Derivative MinMax Fcn Lookup1D Lookup2D DeadZone Relay RateLimiter \
         LogicalOperator Goto From Selector TransportDelay Memory PulseGenerator TriangleGenerator Sawtooth \
         SignalFromFile; do
    expect 0 "blocks $b" -- $F blocks $b; has "blocks $b" "$b ("
done
expect 0 "blocks PID" -- $F blocks PID; has "blocks PID" "antiwindup"; has "blocks PID" "clamping|back-calculation|none"
expect 0 "blocks SymmetricalPWM" -- $F blocks SymmetricalPWM; has "blocks SymmetricalPWM" "Hz"
expect 0 "block list" -- $F blocks; has "block list" "control:"; has "block list" "nonlinear:"; has "block list" "routing:"
expect 1 "blocks typo" -- $F blocks SymetricalPWM; has "blocks typo" "did you mean 'SymmetricalPWM'?"

# --- the examples, read back from their CSV files
expect 0 "active_damping" -- $F run models/active_damping.json -o "$T/ad" --no-png
expect 0 "active_damping undamped" -- $F run models/active_damping.json -o "$T/ad0" --no-png --set "K_ad=0"
w=$($F measure "$T/ad/Scope.csv" "Motor speed [rad/s]" --final); w0=$($F measure "$T/ad0/Scope.csv" "Motor speed [rad/s]" --final)
near "active damping keeps the final speed (0.1 %)" "$w" "$w0" "$(awk -v a="$w0" 'BEGIN { print 1e-3 * a }')"
ptp=$($F measure "$T/ad/Damping.csv" "Shaft speed difference [rad/s]" --ptp --from 0.12 --to 1)
ptp0=$($F measure "$T/ad0/Damping.csv" "Shaft speed difference [rad/s]" --ptp --from 0.12 --to 1)
below "a period after the start the damped oscillation is gone" "$ptp" 1
below "... while without the controller it is not" 10 "$ptp0"
expect 0 "drive_cycle" -- $F run models/drive_cycle.json -o "$T/dc" --no-png
has "drive_cycle prints the distance" "Distance [mi]"
d=$($F measure "$T/dc/Scope.csv" "Distance [mi]" --final)
near "drive cycle distance: the cycle's 7.450 mi within 0.5 %" "$d" 7.450 0.0373
r=$($F measure "$T/dc/Scope.csv" "Tracking error [km/h]" --rms)
below "drive cycle rms tracking error (km/h)" "$r" 1
rm_=$($F measure "$T/dc/Scope.csv" "RMS tracking error [km/h]" --final)
near "the model's rms = measure --rms" "$rm_" "$r" 0.01
e=$($F measure "$T/dc/Scope.csv" "Wheel energy [kWh]" --final)
near "wheel energy (kWh), the kinematics' 1.184 within 2 %" "$e" 1.184 0.0237

# --- bad input: file:line:column, exit 1
mkdir -p "$T/m"
cat > "$T/m/bad_csv.json" <<'JSON'
{ "flange": 1, "name": "bad_csv",
  "blocks": [
    { "type": "SignalFromFile", "name": "Cycle",
      "file": "data.csv" },
    { "type": "Scope", "name": "S", "inputs": ["v"] } ],
  "signals": [ { "from": "Cycle", "to": "S.v" } ] }
JSON
printf 'time,v\n0,1\n1,x2\n' > "$T/m/data.csv"
expect 1 "bad CSV cell" -- $F run "$T/m/bad_csv.json" -o "$T/o" --no-png
has "bad CSV cell: the model's line" "bad_csv.json:4:15: error: block 'Cycle' (blocks[0]): parameter 'file':"
has "bad CSV cell: the file's line and column" "data.csv:3:3: 'x2' is not a finite number"
[ ! -e "$T/o/S.csv" ] && ok || bad "a failed run must not write outputs"
rm "$T/m/data.csv"
expect 1 "missing CSV" -- $F check "$T/m/bad_csv.json"; has "missing CSV" "data.csv': No such file or directory"
cat > "$T/m/bad_fcn.json" <<'JSON'
{ "flange": 1, "name": "bad_fcn",
  "blocks": [
    { "type": "Constant", "name": "C", "value": [1, 2] },
    { "type": "Fcn", "name": "F", "expr": "u(1) + Kd * u(2)" },
    { "type": "Scope", "name": "S", "inputs": ["y"] } ],
  "signals": [ { "from": "C", "to": "F" }, { "from": "F", "to": "S.y" } ] }
JSON
expect 1 "Fcn unknown name" -- $F check "$T/m/bad_fcn.json"
has "Fcn unknown name: at the character" "bad_fcn.json:4:51: error: block 'F' (blocks[1]): parameter 'expr': unknown name 'Kd'"
expect 1 "--set a bad expression" -- $F check "$T/m/bad_fcn.json" --set "F.expr=u(3)"
has "--set a bad expression" "block 'F' (blocks[1]): parameter 'expr': index 3 into 'u' is not one of 1 .. 2 (the input's width) (column 3 of \"u(3)\")"

echo "cli_lib: $pass passed, $fail failed"

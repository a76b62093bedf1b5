#!/bin/bash
# Command-line tests of the conventions (issue 9 item 3): `flange blocks NAME`
# prints a block's signs, directions and units under "conventions:", and
# the wording of the messages found on the way.  Prints
# "cli_conventions: N passed, N failed".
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
lacks() { if grep -qF -- "$2" "$T/out"; then bad "$1: output has '$2'"; else ok; fi; }

# --- the heading, then one indented line per convention, before the parameters
expect 0 "blocks CurrentSource" -- $F blocks CurrentSource
has "CurrentSource heading" "conventions:"
has "CurrentSource direction" "  a positive input i (A) enters the source at p and leaves it at n: it drives current out of n"
awk '/^conventions:/ { c = NR } /^parameters:/ { p = NR } END { exit !(c && (!p || c < p)) }' "$T/out" && ok \
    || bad "conventions not printed before the parameters"
expect 0 "blocks Gear" -- $F blocks Gear
has "Gear ratio" "  g is PLECS's ratio: flange B turns g times as fast as flange A (w_B = g w_A)"
has "Gear vs Modelica" "Modelica's IdealGear ratio is its inverse"
# three lines, each indented by two spaces, between the heading and the next blank line
n=$(awk '/^conventions:/ { on = 1; next } on && /^$/ { exit } on { if (/^  [^ ]/) n++; else bad = 1 } END { print bad ? -1 : n }' "$T/out")
[ "$n" = 3 ] && ok || bad "Gear: $n convention lines, expected 3"
expect 0 "blocks Sine" -- $F blocks Sine
has "Sine unit" "frequency is angular, in rad/s as in PLECS"
expect 0 "blocks TorqueSource" -- $F blocks TorqueSource
has "TorqueSource direction" "a positive input T (N*m) acts from A to B: it drives flange B forward and A backward"
has "TorqueSource reference" "reference (true by default) ties flange A to the reference frame: connect B only"
lacks "TorqueSource wording" "second flange"
expect 0 "blocks RotationalSpeedSensor" -- $F blocks RotationalSpeedSensor
has "sensor measures B relative to A" "speed of flange B relative to flange A"
# a block with nothing to say prints no heading
expect 0 "blocks Scope" -- $F blocks Scope
lacks "Scope has no conventions" "conventions:"

# --- wording: one block or several kept switching
expect 1 "chattering" -- $F run models/examples/err_chattering.json -o "$T/chat" --no-png
has "chattering wording" "chattering at t = 0.5 s: 'Compare' kept switching at this instant"

echo "cli_conventions: $pass passed, $fail failed"

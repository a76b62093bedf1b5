#!/bin/bash
# Hostile input at the command line (issue 9, items 7-10): files that are
# not regular files, subsystems nested too deep or growing exponentially,
# large models in any order, `flange set` checking its edit, locking the
# file, keeping its mode and owner, NaN and infinite values, names with
# control characters, unsafe model names and empty paths.
# Prints "cli_robust: N passed, N failed".
F=${FLANGE:-build/flange}
FABS=$(cd "$(dirname "$F")" && pwd)/$(basename "$F")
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
same() { if cmp -s "$2" "$3"; then ok; else bad "$1: the file changed"; fi; }

FO=models/examples/first_order.json

# --- only regular files are read (a FIFO would block for ever)
mkfifo "$T/m.fifo"
expect 1 "FIFO model" -- timeout 20 $F check "$T/m.fifo"
has "FIFO model" "$T/m.fifo: error: cannot read the diagram file: it is a FIFO (named pipe), not a regular file"
expect 1 "device model" -- $F check /dev/null
has "device model" "/dev/null: error: cannot read the diagram file: it is a character device, not a regular file"
expect 1 "directory model" -- $F check "$T"
has "directory model" "it is a directory, not a regular file"
cat > "$T/subfifo.json" <<'EOF'
{ "flange": 1,
  "blocks": [ { "type": "Subsystem", "name": "S", "file": "m.fifo" } ] }
EOF
expect 1 "FIFO subsystem file" -- timeout 20 $F check "$T/subfifo.json"
has "FIFO subsystem file" "$T/subfifo.json:2:59: error: block 'S' (blocks[0]): cannot read subsystem file '$T/m.fifo': it is a FIFO (named pipe), not a regular file"
printf '{ "flange": 1, "init": "m.fifo.m", "blocks": [] }\n' > "$T/initfifo.json"
mkfifo "$T/m.fifo.m"
expect 1 "FIFO init script" -- timeout 20 $F check "$T/initfifo.json"
has "FIFO init script" "cannot read init script '$T/m.fifo.m': it is a FIFO (named pipe), not a regular file"

# --- subsystems nested 2000 deep: an error, not a stack overflow
mkdir "$T/deep"
i=0
while [ $i -lt 2000 ]; do
    printf '{ "flange": 1, "blocks": [ { "type": "Subsystem", "name": "L", "file": "d%d.json" } ] }\n' $((i + 1)) > "$T/deep/d$i.json"
    i=$((i + 1))
done
printf '{ "flange": 1, "blocks": [ { "type": "Constant", "name": "C" } ] }\n' > "$T/deep/d2000.json"
expect 1 "2000 levels of subsystem files" -- timeout 60 $F check "$T/deep/d0.json"
has "2000 levels of subsystem files" "$T/deep/d100.json:1:28: error: block 'L' (blocks[0]): subsystems are nested more than 100 levels deep here"
expect 0 "100 levels are fine" -- $F check "$T/deep/d1900.json"

# --- files that include the level below twice: 2^24 blocks refused at once
mkdir "$T/exp"
i=0
while [ $i -lt 24 ]; do
    printf '{ "flange": 1, "blocks": [ { "type": "Subsystem", "name": "A", "file": "e%d.json" },\n  { "type": "Subsystem", "name": "B", "file": "e%d.json" } ] }\n' $((i + 1)) $((i + 1)) > "$T/exp/e$i.json"
    i=$((i + 1))
done
printf '{ "flange": 1, "blocks": [ { "type": "Constant", "name": "C" } ] }\n' > "$T/exp/e24.json"
expect 1 "exponential subsystems" -- timeout 60 $F check "$T/exp/e0.json"
has "exponential subsystems" "$T/exp/e3.json:1:26: error: these blocks expand to more than 2000000 blocks with their subsystems, more than a model may have"
has "exponential subsystems" "hint: subsystem 'A' (blocks[0]) alone expands to 1048576 blocks"

# --- a large model listed in reverse order compiles as the forward one
sh tests/gen_model.sh 3000 > "$T/big.json"
sh tests/gen_model.sh 3000 reverse > "$T/bigr.json"
expect 0 "3000 blocks" -- $F check "$T/big.json"; has "3000 blocks" "ok (3000 blocks, 900 states, 300 networks)"
expect 0 "3000 blocks, reversed" -- $F check "$T/bigr.json"; has "3000 blocks, reversed" "ok (3000 blocks, 900 states, 300 networks)"

# --- flange set refuses an edit that leaves the model with errors
cp $FO "$T/m.json"
for a in "Lag.den=[1 1|parameter 'den': expected ']' but found end of input" \
         "Step.time=1+|parameter 'time': unexpected end of input" \
         "Step.time=undefined_var|parameter 'time': unknown name 'undefined_var'" \
         "Lag.den=[0 1]|parameter 'den': the leading coefficient must be nonzero" \
         "Step.time=nan|parameter 'time': must be a finite number (got NaN)" \
         "Step.time=0/0|parameter 'time': must be a finite number (got NaN)" \
         "Step.time=1/0|parameter 'time': must be a finite number (got inf)" \
         "Step.time=1e400|parameter 'time': must be a finite number (got inf)" \
         "Step.time=10^1000|parameter 'time': must be a finite number (got inf)" \
         "Lag.num=[1 -inf]|parameter 'num': element 2 is not finite (got -inf)"; do
    as=${a%%|*}; msg=${a#*|}
    cp "$T/m.json" "$T/m0.json"
    expect 1 "set $as" -- $F set "$T/m.json" "$as"
    has "set $as" "$msg"; has "set $as" "not changed: the edit leaves the model with these errors"
    same "set $as" "$T/m.json" "$T/m0.json"
done
expect 0 "a good set" -- $F set "$T/m.json" Step.time=2
grep -q '"time": 2' "$T/m.json" && ok || bad "a good set did not write time 2"
# a library file that does not compile alone: the errors it had are not the edit's
cp models/lib/shaft.json "$T/shaft.json"
expect 0 "set in a library file" -- $F set "$T/shaft.json" Stiffness.c=10
cp "$T/shaft.json" "$T/shaft0.json"
expect 1 "a new error in a library file" -- $F set "$T/shaft.json" Damping.D=undefined
has "a new error in a library file" "parameter 'D': unknown name 'undefined'"
same "a new error in a library file" "$T/shaft.json" "$T/shaft0.json"

# --- NaN and infinity in a file: errors naming the block and parameter
cat > "$T/nan.json" <<'EOF'
{ "flange": 1,
  "blocks": [ { "type": "Constant", "name": "C", "value": "0/0" },
              { "type": "Gain", "name": "G", "K": "10^1000" },
              { "type": "Scope", "name": "S", "inputs": ["y"] } ],
  "signals": [ { "from": "C", "to": "G" }, { "from": "G", "to": "S" } ] }
EOF
expect 1 "NaN and inf in a file" -- $F check "$T/nan.json"
has "NaN and inf in a file" "$T/nan.json:2:59: error: block 'C' (blocks[0]): parameter 'value': must be a finite number (got NaN)"
has "NaN and inf in a file" "$T/nan.json:3:51: error: block 'G' (blocks[1]): parameter 'K': must be a finite number (got inf)"
# where the ParamSpec's bounds are infinite, infinity is a value
cat > "$T/inf.json" <<'EOF'
{ "flange": 1,
  "blocks": [ { "type": "Sine", "name": "U" },
              { "type": "Saturation", "name": "Sat", "upper": "inf", "lower": -1 },
              { "type": "Integrator", "name": "I", "upper": "1/0", "lower": "-inf" },
              { "type": "Scope", "name": "S", "inputs": ["y"] } ],
  "signals": [ { "from": "U", "to": "Sat" }, { "from": "Sat", "to": "I" }, { "from": "I", "to": "S" } ] }
EOF
expect 0 "infinite limits" -- $F check "$T/inf.json"
expect 1 "a NaN limit" -- $F check "$T/inf.json" --set "Sat.upper=nan"
has "a NaN limit" "block 'Sat' (blocks[1]): parameter 'upper': must be a finite number (got NaN)"
expect 2 "--stop inf" -- $F run $FO --stop inf; has "--stop inf" "--stop needs a positive time in seconds (at most 1e15), got 'inf'"
expect 2 "--stop 1e308" -- $F run $FO --stop 1e308; has "--stop 1e308" "got '1e308'"
printf '{ "flange": 1, "simulation": { "stop": 1e300 }, "blocks": [] }\n' > "$T/stop.json"
expect 1 "stop 1e300 in the file" -- $F check "$T/stop.json"
has "stop 1e300 in the file" "$T/stop.json:1:40: error: simulation: 'stop' must be a time within +-1e+15 s, got 1e+300"

# --- two flange set on one file take turns: no edit is lost
cp $FO "$T/c.json"
lost=0
for round in 1 2 3; do
    i=0
    while [ $i -lt 12 ]; do
        $F set "$T/c.json" "v${round}_$i=$i" > /dev/null 2>&1 &
        i=$((i + 1))
    done
    wait
    n=$(grep -c "\"v${round}_[0-9]*\": " "$T/c.json")
    [ "$n" = 12 ] || lost=$((lost + 12 - n))
done
[ $lost = 0 ] && ok || bad "concurrent flange set lost $lost of 36 edits"
expect 0 "the file after concurrent sets" -- $F check "$T/c.json"

# --- read-only files, mode, owner and hard links
cp $FO "$T/r.json"; chmod 444 "$T/r.json"; cp "$T/r.json" "$T/r0.json"
expect 1 "read-only file" -- $F set "$T/r.json" Step.time=3
has "read-only file" "$T/r.json: error: not changed: the file is read-only (mode 0444"
same "read-only file" "$T/r.json" "$T/r0.json"
expect 0 "read-only file, --force" -- $F set --force "$T/r.json" Step.time=3
[ "$(stat -c %a "$T/r.json")" = 444 ] && ok || bad "--force changed the mode to $(stat -c %a "$T/r.json")"
grep -q '"time": 3' "$T/r.json" && ok || bad "--force did not write"
cp $FO "$T/p.json"; chmod 640 "$T/p.json"
expect 0 "mode kept" -- $F set "$T/p.json" Step.time=3
[ "$(stat -c %a "$T/p.json")" = 640 ] && ok || bad "set changed mode 640 to $(stat -c %a "$T/p.json")"
if [ "$(id -u)" = 0 ]; then
    chown 4321:4322 "$T/p.json"
    expect 0 "owner kept" -- $F set "$T/p.json" Step.time=4
    [ "$(stat -c %u:%g "$T/p.json")" = 4321:4322 ] && ok || bad "set changed the owner to $(stat -c %u:%g "$T/p.json")"
fi
cp $FO "$T/h.json"; ln "$T/h.json" "$T/h2.json"
expect 0 "hard link" -- $F set "$T/h.json" Step.time=5
has "hard link" "warning: it has 2 hard links: the edit replaces this name's file, the other links keep the old contents"
same "the other link keeps the old contents" "$T/h2.json" $FO

# --- names: control characters refused where they are, and never printed raw
printf '{ "flange": 1,\n  "blocks": [ { "type": "Constant", "name": "a\\u001b[2Jb" } ] }\n' > "$T/esc.json"
expect 1 "ESC in a block name" -- $F check "$T/esc.json"
has "ESC in a block name" "$T/esc.json:2:47: error: blocks[0]: block name \"a\\u001B[2Jb\" contains a control character (U+001B) at character 2"
printf '{ "flange": 1, "name": "x\\ty", "blocks": [ { "type": "Scope", "name": "S", "inputs": ["ok", "b\\u0085"] } ] }\n' > "$T/esc2.json"
expect 1 "control characters in the model name and a label" -- $F check "$T/esc2.json"
has "control characters in the model name and a label" "$T/esc2.json:1:26: error: the model name \"x\\ty\" contains a control character (U+0009) at character 2"
has "control characters in the model name and a label" "$T/esc2.json:1:95: error: block 'S' (blocks[0]): parameter 'inputs': item 1 \"b\\u0085\" contains a control character (U+0085) at character 2"
printf '{ "flange": 1, "blocks": [ { "type": "Constant", "name": "C" } ],\n  "signals": [ { "from": "C", "to": "x\\u001b[2J" } ] }\n' > "$T/esc3.json"
expect 1 "ESC in a reference" -- $F check "$T/esc3.json"
has "ESC in a reference" "unknown block 'x\\x1b[2J'"
if grep -q "$(printf '\033')" "$T/out"; then bad "an ESC byte reached the terminal"; else ok; fi

# --- the default output folder is the model's name as one path component
mkdir -p "$T/w/a/b"
sed 's/"name": "first_order"/"name": "..\/..\/..\/x"/' $FO > "$T/w/a/b/m.json"
(cd "$T/w/a/b" && "$FABS" run m.json --no-png -q) > "$T/out" 2>&1 && ok || bad "run with name ../../../x: $(cat "$T/out")"
[ -f "$T/w/a/b/out/_._.._.._x/Scope.csv" ] && ok || bad "no out/_._.._.._x/Scope.csv: $(cd "$T/w" && find . -name Scope.csv)"
[ "$(cd "$T/w" && find . -name Scope.csv | wc -l)" = 1 ] && ok || bad "results outside out/: $(cd "$T/w" && find . -name Scope.csv)"

# --- scope file names too long for the file system: found by check
long=$(printf 'S%.0s' $(seq 1 230))
printf '{ "flange": 1, "blocks": [ { "type": "Scope", "name": "%s", "inputs": ["y"] }, { "type": "Constant", "name": "C" } ],\n  "signals": [ { "from": "C", "to": "%s" } ] }\n' "$long" "$long" > "$T/long.json"
expect 1 "a scope name too long for a file name" -- $F check "$T/long.json"
has "a scope name too long for a file name" "$T/long.json:1:28: error: block '$long' (blocks[0]): its files would be named"
has "a scope name too long for a file name" "(234 bytes), longer than file names may be"
sub=$(printf 'D%.0s' $(seq 1 120)); sc=$(printf 'S%.0s' $(seq 1 100))
printf '{ "flange": 1, "blocks": [ { "type": "Subsystem", "name": "%s", "blocks": [\n  { "type": "Constant", "name": "C" }, { "type": "Scope", "name": "%s", "inputs": ["y"] } ],\n  "signals": [ { "from": "C", "to": "%s" } ] } ] }\n' "$sub" "$sc" "$sc" > "$T/long2.json"
expect 1 "a scope path too long for a file name" -- $F check "$T/long2.json"
has "a scope path too long for a file name" "(225 bytes), longer than file names may be"

# --- empty paths are usage errors
expect 2 "run ''" -- $F run ""; has "run ''" "the model path is empty"
expect 2 "check ''" -- $F check ""; has "check ''" "the model path is empty"
expect 2 "set ''" -- $F set "" Step.time=1; has "set ''" "the model path is empty"
expect 2 "-o ''" -- $F run $FO -o ""; has "-o ''" "-o needs a folder, got an empty name"
expect 2 "--out ''" -- $F run $FO --out ""; has "--out ''" "--out needs a folder, got an empty name"

echo "cli_robust: $pass passed, $fail failed"
[ $fail -eq 0 ]

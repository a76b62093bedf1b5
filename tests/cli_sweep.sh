#!/bin/bash
# Command-line tests of `flange sweep`: the same table from -j 1, -j 2, two
# shards merged and mpirun -n 3 (when MPI is there); Run 2's force delay
# against the backlash checked against the free-travel closed form; failed
# cases recorded; --keep-traces against `flange run` and `flange measure`;
# --resume after a kill; random cases on any number of workers; pictures;
# every usage and model error with its message.  Prints
# "cli_sweep: N passed, N failed".
F=${FLANGE:-build/flange}
FM=${FLANGE_MPI:-build/flange-mpi}
M2=models/mechanical_domain_2.json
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
# same DESC A B: two tables equal but for the wall time (the last column)
same() {
    if cmp -s <(sed 's/,[^,]*$//' "$2") <(sed 's/,[^,]*$//' "$3"); then ok
    else bad "$1: $2 and $3 differ"; diff <(sed 's/,[^,]*$//' "$2") <(sed 's/,[^,]*$//' "$3") | head -n 6; fi
}
# png_size FILE: "W H" from the IHDR chunk
png_size() { od -An -tu1 -j16 -N8 "$1" | awk '{ print $1*16777216 + $2*65536 + $3*256 + $4, $5*16777216 + $6*65536 + $7*256 + $8 }'; }

RUN2=(--set "Torque demand.value=1" --vary "Backlash.b=0:0.001:0.012"
      --measure "Scope:Force [N]:cross 1e-6" --measure "Scope:Motor speed [rad/s]:max")

# --- help and the command list
expect 0 "sweep --help" -- $F sweep --help; has "sweep --help" "usage: flange sweep MODEL [options]"
expect 0 "help lists sweep" -- $F --help; has "help lists sweep" "sweep MODEL"
expect 2 "command typo" -- $F swep; has "command typo" "did you mean 'sweep'?"

# --- Run 2's force delay against the backlash, on one and two workers
expect 0 "sweep -j 1" -- $F sweep $M2 "${RUN2[@]}" -j 1 -o "$T/j1"
has "sweep -j 1 summary" "13 cases, 13 ok, 0 failed"
has "sweep -j 1 summary" "with 1 worker"
has "sweep -j 1 summary" "results in $T/j1/sweep.csv and sweep.png"
lacks "no progress off a terminal" $'\r'
expect 0 "sweep -j 2" -- $F sweep $M2 "${RUN2[@]}" -j 2 -o "$T/j2" --no-png; has "sweep -j 2" "with 2 workers"
same "-j 1 and -j 2 give one table" "$T/j1/sweep.csv" "$T/j2/sweep.csv"
head -n 1 "$T/j1/sweep.csv" > "$T/head"
if [ "$(cat "$T/head")" = 'case,Backlash.b,Scope:Force [N]:cross 1e-6,Scope:Motor speed [rad/s]:max,status,wall_ms' ]; then ok
else bad "table header: $(cat "$T/head")"; fi
if [ "$(tail -n +2 "$T/j1/sweep.csv" | cut -d, -f1 | tr '\n' ' ')" = "1 2 3 4 5 6 7 8 9 10 11 12 13 " ]; then ok
else bad "rows in case order: $(cut -d, -f1 "$T/j2/sweep.csv" | tr '\n' ' ')"; fi
# The motor (J = 0.014 kg m^2) starts from rest under 1 Nm.  The shaft's far
# end is massless and the vehicle side is held by its frictions, so while
# the backlash is open the spring and damper carry no torque and the motor
# turns freely, theta = T t^2 / (2 J), until it has taken up half the free
# play, b/2.  The force appears at that instant (the damper's torque jumps):
# delay = sqrt(J b / T).  With b = 0 the force starts at once (7.8e-10 s: the
# damper's rising torque reaching 1e-6 N).
awk -F, 'NR > 1 {
    b = $2; d = $3; want = sqrt(0.014 * b / 1)
    e = d - want; if (e < 0) e = -e
    if (!(e <= 1e-6 * want + 1e-8) || $5 != "ok") { printf "case %s: b = %s, delay %s, free travel %.12g\n", $1, b, d, want; bad++ }
    n++ } END { exit !(n == 13 && bad == 0) }' "$T/j1/sweep.csv" > "$T/out" && ok || { bad "delay = sqrt(J b / T)"; cat "$T/out"; }
# and its number is the one `flange run` and `flange measure` give for that case
$F run $M2 --set "Torque demand.value=1" --set "Backlash.b=0.006" -o "$T/one" --no-png -q
v=$($F measure "$T/one/Scope.csv" "Force [N]" --cross 1e-6)
row7=$(sed -n 8p "$T/j1/sweep.csv" | cut -d, -f3)
[ "$v" = "$row7" ] && ok || bad "case 7 delay '$row7', flange run + measure '$v'"
v=$($F measure "$T/one/Scope.csv" "Motor speed [rad/s]" --max)
row7=$(sed -n 8p "$T/j1/sweep.csv" | cut -d, -f4)
[ "$v" = "$row7" ] && ok || bad "case 7 max speed '$row7', flange run + measure '$v'"
# the picture: two plots of 300 px
sig=$(od -An -tx1 -N8 "$T/j1/sweep.png" | tr -d ' \n')
[ "$sig" = "89504e470d0a1a0a" ] && ok || bad "sweep.png signature $sig"
[ "$(png_size "$T/j1/sweep.png")" = "1200 640" ] && ok || bad "sweep.png size $(png_size "$T/j1/sweep.png")"
grep -q '"name": "Backlash.b"' "$T/j1/sweep.json" && grep -q '"cases": 13' "$T/j1/sweep.json" && ok \
    || bad "sweep.json: $(head -c 300 "$T/j1/sweep.json")"

# --- shards for a job array, merged
expect 0 "shard 1/2" -- $F sweep $M2 "${RUN2[@]}" --shard 1/2 -o "$T/sh"; has "shard 1/2" "results in $T/sh/sweep.1.csv"
[ "$(tail -n +2 "$T/sh/sweep.1.csv" | cut -d, -f1 | tr '\n' ' ')" = "1 3 5 7 9 11 13 " ] && ok || bad "shard 1 cases"
expect 1 "merge with a shard missing" -- $F sweep --merge "$T/sh"; has "merge with a shard missing" "shard 2 of 2 is missing (no sweep.2.json)"
expect 0 "shard 2/2" -- $F sweep $M2 "${RUN2[@]}" --shard 2/2 -o "$T/sh"
[ -e "$T/sh/sweep.png" ] && bad "a shard draws no picture" || ok
expect 0 "merge" -- $F sweep --merge "$T/sh"; has "merge" "merged 2 shards: 13 cases (13 ok, 0 failed) into $T/sh/sweep.csv and sweep.png"
same "two shards merged give the table of one run" "$T/j1/sweep.csv" "$T/sh/sweep.csv"
cmp -s "$T/j1/sweep.json" "$T/sh/sweep.json" && ok || bad "merged sweep.json differs from a local run's"
[ "$(png_size "$T/sh/sweep.png")" = "1200 640" ] && ok || bad "merged sweep.png"
expect 1 "merge nothing" -- $F sweep --merge "$T/j1"; has "merge nothing" "no shards to merge"
mkdir -p "$T/sh3" && cp "$T/sh/sweep.1.json" "$T/sh/sweep.1.csv" "$T/sh3/"
sed 's/"Torque demand.value=1"/"Torque demand.value=2"/' "$T/sh/sweep.2.json" > "$T/sh3/sweep.2.json"
cp "$T/sh/sweep.2.csv" "$T/sh3/"
expect 1 "merge different sweeps" -- $F sweep --merge "$T/sh3"; has "merge different sweeps" "define different sweeps"
head -n 4 "$T/sh/sweep.2.csv" > "$T/sh3/sweep.2.csv"; cp "$T/sh/sweep.2.json" "$T/sh3/"
expect 1 "merge an unfinished shard" -- $F sweep --merge "$T/sh3"; has "merge an unfinished shard" "3 of 13 cases have no row (the first: case 8, of shard 2/2)"
expect 2 "merge takes no model" -- $F sweep $M2 --merge "$T/sh"; has "merge takes no model" "--merge DIR takes no model"

# --- MPI: rank 0 hands out, ranks 1 and 2 run
if [ -x "$FM" ] && command -v mpirun > /dev/null; then
    [ "$(id -u)" = 0 ] && export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
    # Open MPI's own allocations outlive MPI_Finalize: not ours to report
    ASAN_OPTIONS=${ASAN_OPTIONS:+$ASAN_OPTIONS:}detect_leaks=0 \
        expect 0 "mpirun -n 3" -- timeout 120 mpirun --oversubscribe -n 3 "$FM" sweep $M2 "${RUN2[@]}" -o "$T/mpi"
    has "mpirun -n 3" "13 cases, 13 ok, 0 failed"; has "mpirun -n 3" "with 2 ranks"
    same "mpirun -n 3 gives the table of a local run" "$T/j1/sweep.csv" "$T/mpi/sweep.csv"
    cmp -s "$T/j1/sweep.png" "$T/mpi/sweep.png" && ok || bad "mpirun's sweep.png differs from a local run's"
    ASAN_OPTIONS=${ASAN_OPTIONS:+$ASAN_OPTIONS:}detect_leaks=0 \
        expect 2 "-j under mpirun" -- timeout 120 mpirun --oversubscribe -n 2 "$FM" sweep $M2 "${RUN2[@]}" -j 2 -o "$T/mpi2"
    has "-j under mpirun" "-j does not apply under mpirun"
    # flange-mpi alone is flange
    ASAN_OPTIONS=${ASAN_OPTIONS:+$ASAN_OPTIONS:}detect_leaks=0 \
        expect 0 "flange-mpi without mpirun" -- "$FM" sweep $M2 "${RUN2[@]}" -j 2 -o "$T/mpi1" --no-png
    same "flange-mpi alone" "$T/j1/sweep.csv" "$T/mpi1/sweep.csv"
else
    echo "cli_sweep: skipping the MPI tests: $( [ -x "$FM" ] || echo "no $FM (make mpi needs mpicc: apt-get install libopenmpi-dev openmpi-bin)"; command -v mpirun > /dev/null || echo "no mpirun")"
fi

# --- failed cases are recorded and do not stop the others
expect 1 "a failing case" -- $F sweep $M2 --vary "Vehicle.m=[1200 0 1500]" --measure "Scope:Force [N]:final" -o "$T/fail" --no-png
has "a failing case" "3 cases, 2 ok, 1 failed"
has "a failing case" "case 2 (Vehicle.m=0) failed: models/mechanical_domain_2.json:14:5: error: block 'Vehicle' (blocks[8]): parameter 'm'"
row=$(sed -n 3p "$T/fail/sweep.csv")
case "$row" in "2,0,,models/mechanical_domain_2.json:14:5: error: block 'Vehicle'"*) ok ;; *) bad "failed row: $row" ;; esac
[ "$(sed -n 2p "$T/fail/sweep.csv" | cut -d, -f4)" = ok ] && [ "$(sed -n 4p "$T/fail/sweep.csv" | cut -d, -f4)" = ok ] && ok || bad "the other cases ran"
expect 1 "chattering in a case" -- $F sweep models/examples/err_chattering.json --vary "Level.value=[2 0.5]" -o "$T/chat" --no-png
has "chattering in a case" "1 ok, 1 failed"
grep -q "^2,0.5,models/examples/err_chattering.json: error: chattering at t = 0.5 s: 'Compare' kept switching at this instant; hint: " "$T/chat/sweep.csv" && ok || bad "chattering row: $(sed -n 3p "$T/chat/sweep.csv")"
expect 1 "a measure without a value" -- $F sweep $M2 --vary "Backlash.b=[0 0.006]" --measure "Scope:Force [N]:cross 1e9" -o "$T/nomeas" --no-png
has "a measure without a value" "measure 'Scope:Force [N]:cross 1e9': trace 'Force [N]' does not cross that level in the window"

# --- --keep-traces: each case's scopes, as `flange run` writes them
expect 0 "keep traces" -- $F sweep $M2 "${RUN2[@]}" --keep-traces -o "$T/keep" --no-png -q
[ "$(ls "$T/keep" | grep -c '^case-')" = 13 ] && ok || bad "13 case folders: $(ls "$T/keep" | tr '\n' ' ')"
cmp -s "$T/keep/case-0007/Scope.csv" "$T/one/Scope.csv" && ok || bad "case-0007/Scope.csv differs from flange run's"
[ -e "$T/j1/case-0001" ] && bad "traces kept without --keep-traces" || ok

# --- --resume: a cut-off table is completed, the rows kept
head -n 6 "$T/j1/sweep.csv" > "$T/res.csv"; printf '6,0.005,0.0083' >> "$T/res.csv"
mkdir -p "$T/res" && cp "$T/res.csv" "$T/res/sweep.csv" && cp "$T/j1/sweep.json" "$T/res/"
expect 0 "resume" -- $F sweep $M2 "${RUN2[@]}" --resume -o "$T/res" --no-png; has "resume" "13 cases, 13 ok, 0 failed"; has "resume" "5 kept from before"
same "a resumed table is the whole table" "$T/j1/sweep.csv" "$T/res/sweep.csv"
[ "$(head -n 6 "$T/res/sweep.csv")" = "$(head -n 6 "$T/j1/sweep.csv")" ] && ok || bad "kept rows keep their wall times"
expect 0 "resume with nothing left" -- $F sweep $M2 "${RUN2[@]}" --resume -o "$T/res" --no-png; has "resume with nothing left" "13 kept from before"
expect 1 "resume another sweep" -- $F sweep $M2 --set "Torque demand.value=2" --vary "Backlash.b=0:0.001:0.012" \
    --measure "Scope:Force [N]:cross 1e-6" --measure "Scope:Motor speed [rad/s]:max" --resume -o "$T/res"
has "resume another sweep" "--resume: this file defines a different sweep"
cp "$T/j1/sweep.csv" "$T/res/sweep.csv"; sed -i 's/^4,0.003,/4,0.0031,/' "$T/res/sweep.csv"
expect 1 "resume a table of other values" -- $F sweep $M2 "${RUN2[@]}" --resume -o "$T/res"
has "resume a table of other values" "sweep.csv:5: error: case 4 has Backlash.b = 0.0031, but this sweep's case 4 has 0.003"
rm "$T/res/sweep.json"
expect 1 "resume without the definition" -- $F sweep $M2 "${RUN2[@]}" --resume -o "$T/res"
has "resume without the definition" "sweep.json: error: --resume: missing, so $T/res/sweep.csv cannot be told to be this sweep's"
expect 0 "resume with nothing there" -- $F sweep $M2 "${RUN2[@]}" --resume -o "$T/res_new" --no-png; has "resume with nothing there" "13 cases, 13 ok"
# without --resume the table is replaced
expect 0 "a new sweep replaces the table" -- $F sweep $M2 "${RUN2[@]}" -o "$T/res" --no-png; lacks "a new sweep replaces the table" "kept"

# --- killed and interrupted sweeps keep what they finished
SLOW=(--vary "Backlash.b=linspace(0,0.012,40)" --stop 200 --measure "Scope:Force [N]:final")
$F sweep $M2 "${SLOW[@]}" -j 2 -o "$T/kill" --no-png -q & pid=$!
sleep 0.3; kill -KILL $pid 2> /dev/null; wait $pid 2> /dev/null
sleep 0.1
if [ -e "$T/kill/sweep.csv" ]; then
    awk -F, 'NR > 1 && (NF != 5 || $4 != "ok") { bad = 1 } END { exit bad }' "$T/kill/sweep.csv" && ok || bad "a killed sweep's table has whole rows only"
fi
expect 0 "resume after a kill" -- $F sweep $M2 "${SLOW[@]}" -j 2 -o "$T/kill" --no-png --resume; has "resume after a kill" "40 cases, 40 ok"
$F sweep $M2 "${SLOW[@]}" -j 1 -o "$T/term" --no-png -q > "$T/out" 2>&1 & pid=$!
sleep 0.4; kill -TERM $pid 2> /dev/null; wait $pid; rc=$?
if [ $rc = 1 ]; then
    has "interrupted" "flange: interrupted:"; has "interrupted" "--resume\` runs the rest"
    n=$(($(wc -l < "$T/term/sweep.csv") - 1))
    [ $n -ge 1 ] && [ $n -lt 40 ] && ok || bad "an interrupted sweep's table has $n rows"
elif [ $rc = 0 ]; then ok; else bad "SIGTERM: exit $rc"; fi

# a worker that dies takes its case with it, and only that case
$F sweep $M2 "${SLOW[@]}" -j 2 -o "$T/crash" --no-png > "$T/out" 2>&1 & pid=$!
sleep 0.25
w=$(ps -o pid= --ppid $pid | head -n 1)
[ -n "$w" ] && kill -KILL $w
wait $pid; rc=$?
if [ -n "$w" ] && [ $rc = 1 ]; then
    has "a worker killed" "40 cases, 39 ok, 1 failed"
    has "a worker killed" "failed: the worker running this case was killed by signal 9"
    [ "$(grep -c ',ok,' "$T/crash/sweep.csv")" = 39 ] && ok || bad "the other 39 cases ran"
elif [ $rc = 0 ]; then ok; else bad "a worker killed: exit $rc"; sed 's/^/    /' "$T/out" | head -n 5; fi

# --- progress on a terminal
if command -v script > /dev/null; then
    script -qefc "$F sweep $M2 --vary 'Backlash.b=linspace(0,0.012,40)' --stop 200 -j 1 -o $T/tty --no-png" /dev/null > "$T/out" 2>&1
    has "progress on a terminal" "/40 cases, 0 failed, "; has "progress on a terminal" " left"
fi

# --- random cases: the same on any number of workers and shards
RND=(--vary "Vehicle.m=normal(1200, 50)" --vary "Road load.c_v=uniform(1800, 2200)" --samples 6 --seed 3
     --measure "Scope:Vehicle speed [mph]:final")
expect 0 "random -j 1" -- $F sweep $M2 "${RND[@]}" -j 1 -o "$T/r1"
has "random -j 1" "no picture: a picture is drawn for one varied parameter, or two on a grid"
expect 0 "random -j 2" -- $F sweep $M2 "${RND[@]}" -j 2 -o "$T/r2" --no-png
same "random cases on 1 and 2 workers" "$T/r1/sweep.csv" "$T/r2/sweep.csv"
for i in 1 2 3; do $F sweep $M2 "${RND[@]}" --shard $i/3 -o "$T/r3" -q; done
expect 0 "random shards merged" -- $F sweep --merge "$T/r3" --no-png
same "random cases in 3 shards" "$T/r1/sweep.csv" "$T/r3/sweep.csv"
$F sweep $M2 "${RND[@]/--seed/--seed}" --seed 4 -o "$T/r4" -q --no-png
[ "$(sed -n 2p "$T/r4/sweep.csv" | cut -d, -f2)" != "$(sed -n 2p "$T/r1/sweep.csv" | cut -d, -f2)" ] && ok || bad "another seed, other cases"
awk -F, 'NR > 1 { if ($3 < 1800 || $3 > 2200) bad = 1; n++ } END { exit bad || n != 6 }' "$T/r1/sweep.csv" && ok || bad "uniform(1800, 2200) values"
# a random parameter alone is drawn as points
expect 0 "random 1-D" -- $F sweep $M2 --vary "Vehicle.m=uniform(1000, 1400)" --samples 5 --measure "Scope:Vehicle speed [mph]:final" -o "$T/r5" -q
[ "$(png_size "$T/r5/sweep.png")" = "1200 340" ] && ok || bad "random 1-D picture: $(png_size "$T/r5/sweep.png")"

# --- two parameters: every combination, heat maps; --zip pairs them
expect 0 "2-D sweep" -- $F sweep $M2 --vary "Torque demand.value=[0.5 1 2]" --vary "Backlash.b=[0 0.006]" \
    --measure "Scope:Force [N]:cross 1e-6" -o "$T/h"
[ "$(tail -n +2 "$T/h/sweep.csv" | cut -d, -f2,3 | tr '\n' ' ')" = "0.5,0 0.5,0.006 1,0 1,0.006 2,0 2,0.006 " ] && ok || bad "product order: $(cut -d, -f2,3 "$T/h/sweep.csv" | tr '\n' ' ')"
awk -F, 'NR > 1 && $3 > 0 { want = sqrt(0.014 * $3 / $2); e = $4 - want; if (e < 0) e = -e; if (e > 1e-6 * want) bad = 1 } END { exit bad }' "$T/h/sweep.csv" && ok || bad "delay = sqrt(J b / T) over T and b"
[ "$(png_size "$T/h/sweep.png")" = "1000 480" ] && ok || bad "heat map size: $(png_size "$T/h/sweep.png")"
expect 0 "--zip" -- $F sweep $M2 --vary "Torque demand.value=[0.5 1 2]" --vary "Backlash.b=[0 0.003 0.006]" --zip \
    --measure "Scope:Force [N]:cross 1e-6" -o "$T/z" --no-png
[ "$(tail -n +2 "$T/z/sweep.csv" | cut -d, -f2,3 | tr '\n' ' ')" = "0.5,0 1,0.003 2,0.006 " ] && ok || bad "zip pairs: $(cut -d, -f2,3 "$T/z/sweep.csv" | tr '\n' ' ')"
expect 0 "three parameters" -- $F sweep $M2 --vary "Torque demand.value=[1 2]" --vary "Backlash.b=[0 0.006]" \
    --vary "Vehicle.m=[1000 1200]" --measure "Scope:Force [N]:final" -o "$T/p3"
has "three parameters" "no picture: a picture is drawn for one varied parameter, or two on a grid"
[ -e "$T/p3/sweep.png" ] && bad "no picture for three parameters" || ok
# a model variable and a subsystem's mask parameter are varied as --set sets them
# the shaft subsystem's mask parameter c: the motor (J = 0.014) rings on the
# shaft against the geared-down vehicle (1e4 / 10^2 kg m^2, as good as
# fixed) with the damped period 2 pi / sqrt(c/J - (D / 2J)^2), D = 0.5
expect 0 "mask parameter" -- $F sweep models/examples/driveline_subsystem.json --vary "Shaft.c=[50 100]" \
    --measure "Scope:Motor speed [rad/s]:period to 0.6" -o "$T/mask" --no-png
awk -F, 'NR > 1 { J = 0.014; w = sqrt($2 / J - (0.5 / (2 * J))^2); want = 2 * 3.141592653589793 / w
    e = $3 / want - 1; if (e < 0) e = -e; if (e > 0.005) { print "c = " $2 ": period " $3 ", damped " want; bad = 1 }; n++ }
    END { exit bad || n != 2 }' "$T/mask/sweep.csv" > "$T/out" && ok || { bad "mask parameter c: the damped period"; cat "$T/out"; }
expect 0 "VALUES over model variables" -- $F sweep models/examples/driveline_subsystem.json --vary "Motor.J=[0.9 1.1]*J_motor" \
    --measure "Scope:Motor speed [rad/s]:final" -o "$T/ws" --no-png
[ "$(tail -n +2 "$T/ws/sweep.csv" | cut -d, -f2 | tr '\n' ' ')" = "0.0126 0.015400000000000002 " ] && ok || bad "0.9 and 1.1 J_motor: $(cut -d, -f2 "$T/ws/sweep.csv" | tr '\n' ' ')"

# --- usage errors: exit 2, the message and the place
expect 2 "no model" -- $F sweep; has "no model" "no model given"
expect 2 "nothing to vary" -- $F sweep $M2; has "nothing to vary" "nothing to vary: give --vary NAME=VALUES"
expect 2 "unknown option" -- $F sweep $M2 --bogus; has "unknown option" "unknown option '--bogus'"
expect 2 "option needs a value" -- $F sweep $M2 --vary; has "option needs a value" "option '--vary' needs a value"
expect 2 "--vary without =" -- $F sweep $M2 --vary "Backlash.b"; has "--vary without =" "--vary needs NAME=VALUES"
expect 2 "bad VALUES" -- $F sweep $M2 --vary "Backlash.b=0:0.001:"; has "bad VALUES" "--vary Backlash.b=0:0.001:: column 20: "
expect 2 "unknown name in VALUES" -- $F sweep $M2 --vary "Backlash.b=[0 bmax]"; has "unknown name in VALUES" "column 15: "; has "unknown name in VALUES" "'bmax'"
expect 2 "matrix VALUES" -- $F sweep $M2 --vary "Backlash.b=[1 2; 3 4]"; has "matrix VALUES" "VALUES must be a vector, got a 2x2 matrix"
expect 2 "bad uniform" -- $F sweep $M2 --vary "Vehicle.m=uniform(2,1)" --samples 3; has "bad uniform" "uniform(a, b) needs a < b"
expect 2 "random without --samples" -- $F sweep $M2 --vary "Vehicle.m=normal(1200,50)"; has "random without --samples" "a random --vary needs --samples N"
expect 2 "--samples without random" -- $F sweep $M2 --vary "Vehicle.m=[1 2]" --samples 3; has "--samples without random" "--samples needs a random --vary"
expect 2 "--seed without --samples" -- $F sweep $M2 --vary "Vehicle.m=[1 2]" --seed 3; has "--seed without --samples" "--seed needs --samples N"
expect 2 "bad --samples" -- $F sweep $M2 --vary "Vehicle.m=normal(1,1)" --samples 0; has "bad --samples" "--samples needs a number of cases"
expect 2 "--zip of unequal vectors" -- $F sweep $M2 --vary "Vehicle.m=[1 2]" --vary "Backlash.b=[0 1 2]" --zip; has "--zip of unequal vectors" "--zip pairs vectors of one length: Vehicle.m has 2 values, Backlash.b 3"
expect 2 "--zip of one vector" -- $F sweep $M2 --vary "Vehicle.m=[1 2]" --zip; has "--zip of one vector" "--zip pairs two or more vectors"
expect 2 "varied twice" -- $F sweep $M2 --vary "Vehicle.m=[1 2]" --vary "Vehicle.m=[3 4]"; has "varied twice" "--vary Vehicle.m is given twice"
expect 2 "set and varied" -- $F sweep $M2 --vary "Vehicle.m=[1 2]" --set "Vehicle.m=3"; has "set and varied" "Vehicle.m is both set (--set) and varied (--vary)"
expect 2 "too many cases" -- $F sweep $M2 --vary "Vehicle.m=1:4000" --vary "Backlash.b=1:4000"; has "too many cases" "16000000 cases are too many (10^7 at most"
expect 2 "bad -j" -- $F sweep $M2 --vary "Vehicle.m=[1 2]" -j 0; has "bad -j" "-j needs a number of worker processes"
expect 2 "bad --shard" -- $F sweep $M2 --vary "Vehicle.m=[1 2]" --shard 3/2; has "bad --shard" "--shard needs I/N with 1 <= I <= N"
expect 2 "bad --stop" -- $F sweep $M2 --vary "Vehicle.m=[1 2]" --stop -1; has "bad --stop" "--stop needs a positive time"
expect 2 "measure spec" -- $F sweep $M2 --vary "Vehicle.m=[1 2]" --measure "Scope:Force [N]"; has "measure spec" "--measure needs SCOPE:TRACE:OPTION"
expect 2 "measure option" -- $F sweep $M2 --vary "Vehicle.m=[1 2]" --measure "Scope:Force [N]:maxx"; has "measure option" "unknown option 'maxx' (did you mean 'max'?)"
expect 2 "measure argument" -- $F sweep $M2 --vary "Vehicle.m=[1 2]" --measure "Scope:Force [N]:cross"; has "measure argument" "cross needs a number"
expect 2 "measure trace" -- $F sweep $M2 --vary "Vehicle.m=[1 2]" --measure "Scope:Forse [N]:max"
has "measure trace" "scope 'Scope' has no trace 'Forse [N]' (did you mean 'Force [N]'?)"; has "measure trace" "its traces: 'Vehicle speed [mph]'"
expect 2 "measure scope" -- $F sweep $M2 --vary "Vehicle.m=[1 2]" --measure "Scop:Force [N]:max"; has "measure scope" "the model has no scope 'Scop' (did you mean 'Scope'?)"

# --- model errors: exit 1, the compiler's words
expect 1 "unknown parameter" -- $F sweep $M2 --vary "Backlash.bb=[0 0.001]"
has "unknown parameter" "--vary Backlash.bb=[0 0.001]: the model takes none of its values"
has "unknown parameter" "block 'Backlash' (RotationalBacklash) has no parameter 'bb' (did you mean 'b'?)"
expect 1 "unknown block" -- $F sweep $M2 --vary "Backlsh.b=[0 0.001]"; has "unknown block" "no block 'Backlsh' (did you mean 'Backlash'?)"
expect 1 "unknown variable" -- $F sweep $M2 --vary "J_motr=[1 2]"; has "unknown variable" "the model has no variable 'J_motr'"
expect 1 "a model that does not compile" -- $F sweep tests/fixtures/cli/bad_range.json --vary "x=[1]"; has "a model that does not compile" "parameter 'J'"
expect 1 "missing model" -- $F sweep "$T/nope.json" --vary "x=[1]"; has "missing model" "nope.json"
expect 1 "unwritable output" -- $F sweep $M2 "${RUN2[@]}" -o /proc/flange-sweep; has "unwritable output" "/proc/flange-sweep"

echo "cli_sweep: $pass passed, $fail failed"
[ "$fail" = 0 ]

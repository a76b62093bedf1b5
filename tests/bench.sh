#!/bin/sh
# `make bench`: medians over several runs of whole `flange` processes and of
# the renderer; printed, never asserted.
F=build/flange
N=${BENCH_RUNS:-21}
mkdir -p build/bench

# median wall time in ms of N runs of a whole process (timed around
# posix_spawn, so no shell is counted)
median() { build/bench_run "$N" "$@" | awk '{ printf "%s (cpu %s)", $1, $4 }'; }

# A 100-block signal model: a sine through a chain of gains, sums and
# integrators into a scope.
gen100() {
    awk 'BEGIN {
        print "{ \"flange\": 1, \"name\": \"signal100\", \"simulation\": { \"stop\": 1 },"
        print "  \"blocks\": ["
        print "    { \"type\": \"Sine\", \"name\": \"b0\", \"amplitude\": 1, \"frequency\": 10 },"
        for (i = 1; i <= 98; i++) {
            if (i % 10 == 0) printf "    { \"type\": \"Integrator\", \"name\": \"b%d\" },\n", i
            else if (i % 10 == 5) printf "    { \"type\": \"Sum\", \"name\": \"b%d\", \"signs\": \"+-\" },\n", i
            else printf "    { \"type\": \"Gain\", \"name\": \"b%d\", \"K\": 1.001 },\n", i
        }
        print "    { \"type\": \"Scope\", \"name\": \"Scope\", \"inputs\": [\"y\"] } ],"
        print "  \"signals\": ["
        for (i = 1; i <= 98; i++) {
            if (i % 10 == 5) printf "    { \"from\": \"b%d\", \"to\": \"b%d.1\" }, { \"from\": \"b0\", \"to\": \"b%d.2\" },\n", i-1, i, i
            else printf "    { \"from\": \"b%d\", \"to\": \"b%d\" },\n", i-1, i
        }
        print "    { \"from\": \"b98\", \"to\": \"Scope.y\" } ] }"
    }' > build/bench/signal100.json
}
gen100

# A 10 kHz sampled loop through an Fcn (compiled once): 10^4 hits in 1 s;
# the same loop with a Selector in its place shows what the Fcn costs.
fcn10k() {
    cat <<JSON
{ "flange": 1, "name": "fcn10k", "simulation": { "stop": 1 },
  "variables": { "Vdc": 400, "L": 1.27e-3 },
  "blocks": [
    { "type": "Sine", "name": "s", "amplitude": [200, 150, 3], "frequency": 120 },
    { "type": "ZeroOrderHold", "name": "ZOH", "Ts": 1e-4 },
    $1,
    { "type": "UnitDelay", "name": "D", "Ts": 1e-4 },
    { "type": "Scope", "name": "S", "inputs": ["y"] } ],
  "signals": [ { "from": "s", "to": "ZOH" }, { "from": "ZOH", "to": "F" }, { "from": "F", "to": "D" },
    { "from": "D", "to": "S.y" } ] }
JSON
}
fcn10k '{ "type": "Fcn", "name": "F", "expr": "min(sqrt(u(1)^2 + u(2)^2), Vdc/sqrt(3)) * cos(u(3)) - u(3)*L*u(2) + atan2(u(2), u(1))" }' \
    > build/bench/fcn10k.json
fcn10k '{ "type": "Selector", "name": "F", "indices": 1 }' > build/bench/sel10k.json

printf '%-58s %22s %10s\n' "benchmark (median of $N runs)" "wall ms" "target"
printf '%-58s %22s %10s\n' "an empty process (/bin/true), for scale" "$(median /bin/true)" "-"
printf '%-58s %22s %10s\n' "100-block signal model, 1 s, whole process (--no-png)" \
    "$(median $F run build/bench/signal100.json -o build/bench/out100 --no-png -q)" "< 20"
printf '%-58s %22s %10s\n' "mechanical_domain_2, 5 s, whole process (--no-png)" \
    "$(median $F run models/mechanical_domain_2.json -o build/bench/m2 --no-png -q)" "<= 5"
$F run models/mechanical_domain_2.json -o build/bench/m2 --no-png | tail -n 1
printf '%-58s %22s %10s\n' "Fcn in a 10 kHz sampled loop, 1 s, whole process (--no-png)" \
    "$(median $F run build/bench/fcn10k.json -o build/bench/fcn --no-png -q)" "-"
printf '%-58s %22s %10s\n' "  the same loop with a Selector in place of the Fcn" \
    "$(median $F run build/bench/sel10k.json -o build/bench/sel --no-png -q)" "-"
printf '%-58s %22s %10s\n' "drive_cycle (1369 s of the EPA cycle), whole process" \
    "$(median $F run models/drive_cycle.json -o build/bench/dc --no-png -q)" "< 1000"
# reading and compiling large generated models (tests/gen_model.sh): one run each
big() { build/bench_run 1 $F check "$1" | awk '{ printf "%.0f (cpu %.0f, %.0f MB)", $1, $4, $5 / 1024 }'; }
sh tests/gen_model.sh 100000 > build/bench/gen1e5.json
sh tests/gen_model.sh 1000000 signal > build/bench/gen1e6s.json
sh tests/gen_model.sh 1000000 > build/bench/gen1e6.json
printf '%-58s %22s %10s\n' "flange check, 1e5 blocks (1e4 networks)" "$(big build/bench/gen1e5.json)" "< 2000"
printf '%-58s %22s %10s\n' "flange check, 1e6 blocks (signal blocks only)" "$(big build/bench/gen1e6s.json)" "< 30000"
printf '%-58s %22s %10s\n' "flange check, 1e6 blocks (1e5 networks)" "$(big build/bench/gen1e6.json)" "< 30000"
rm -f build/bench/gen1e5.json build/bench/gen1e6s.json build/bench/gen1e6.json
if [ -x build/bench_render ]; then
    build/bench_render
fi

# flange sweep: 40 cases of the vehicle model on one and two worker
# processes and on MPI ranks; the speed-up of -j 2, and what a case costs
# beyond its simulation (reading, compiling, measuring, handing out and
# filing; the process's start and end shared out): (wall - sum of the
# cases' sim_run) / 40, the sum as the sweep prints it (median of 5 runs).
sweep() { build/bench_run "$N" $F sweep models/mechanical_domain_2.json --vary "Backlash.b=linspace(0,0.012,40)" \
              --measure "Scope:Vehicle speed [mph]:final" --no-png -q -o build/bench/sweep -j "$1"; }
sim_ms() { for i in 1 2 3 4 5; do $F sweep models/mechanical_domain_2.json --vary "Backlash.b=linspace(0,0.012,40)" \
              --measure "Scope:Vehicle speed [mph]:final" --no-png -o build/bench/sweep -j 1 \
              | sed -n 's/.*(simulating \([0-9.]*\) ms).*/\1/p'; done | sort -n | sed -n 3p; }
j1=$(sweep 1); j2=$(sweep 2); s1=$(sim_ms)
# two -j 1 sweeps side by side: the parallelism the machine gives this work
# right now (2.0 on two idle cores), the yardstick for the speed-up
ONE="$F sweep models/mechanical_domain_2.json --vary 'Backlash.b=linspace(0,0.012,40)' --measure 'Scope:Vehicle speed [mph]:final' --no-png -q -j 1"
pair=$(build/bench_run "$N" /bin/sh -c "$ONE -o build/bench/sweepA & $ONE -o build/bench/sweepB; wait")
w1=${j1%% *}; w2=${j2%% *}; wp=${pair%% *}
printf '%-58s %22s %10s\n' "sweep, 40 cases of mechanical_domain_2, -j 1" "$(echo "$j1" | awk '{ printf "%s (cpu %s)", $1, $4 }')" "-"
printf '%-58s %22s %10s\n' "sweep, 40 cases of mechanical_domain_2, -j 2" "$(echo "$j2" | awk '{ printf "%s (cpu %s)", $1, $4 }')" "-"
printf '%-58s %22s %10s\n' "  speed-up of -j 2" "$(awk -v a="$w1" -v b="$w2" 'BEGIN { printf "%.2fx", a / b }')" ">= 1.8x"
printf '%-58s %22s %10s\n' "  two -j 1 sweeps side by side (2x = two free cores)" \
    "$(awk -v a="$w1" -v b="$wp" 'BEGIN { printf "%.2fx", 2 * a / b }')" "-"
printf '%-58s %22s %10s\n' "  per case beyond its simulation (-j 1; sim $s1 ms in all)" \
    "$(awk -v a="$w1" -v s="$s1" 'BEGIN { printf "%.3f", (a - s) / 40 }')" "< 1"
MPIRUN=$(command -v mpirun)
if [ -x build/flange-mpi ] && [ -n "$MPIRUN" ]; then
    [ "$(id -u)" = 0 ] && export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
    for n in 2 3; do
        r=$(build/bench_run 5 "$MPIRUN" --oversubscribe -n $n build/flange-mpi sweep models/mechanical_domain_2.json \
            --vary "Backlash.b=linspace(0,0.012,40)" --measure "Scope:Vehicle speed [mph]:final" --no-png -q -o build/bench/sweep)
        printf '%-58s %22s %10s\n' "sweep, 40 cases, mpirun -n $n ($((n - 1)) rank$([ $n -gt 2 ] && echo s) running cases)" \
            "$(echo "$r" | awk '{ printf "%s (cpu %s)", $1, $4 }')" "-"
    done
    printf '%-58s %22s %10s\n' "  (an empty mpirun -n 2, for scale)" \
        "$(build/bench_run 5 "$MPIRUN" --oversubscribe -n 2 /bin/true | awk '{ printf "%s (cpu %s)", $1, $4 }')" "-"
fi

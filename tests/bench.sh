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

printf '%-58s %22s %10s\n' "benchmark (median of $N runs)" "wall ms" "target"
printf '%-58s %22s %10s\n' "an empty process (/bin/true), for scale" "$(median /bin/true)" "-"
printf '%-58s %22s %10s\n' "100-block signal model, 1 s, whole process (--no-png)" \
    "$(median $F run build/bench/signal100.json -o build/bench/out100 --no-png -q)" "< 20"
printf '%-58s %22s %10s\n' "mechanical_domain_2, 5 s, whole process (--no-png)" \
    "$(median $F run models/mechanical_domain_2.json -o build/bench/m2 --no-png -q)" "<= 5"
$F run models/mechanical_domain_2.json -o build/bench/m2 --no-png | tail -n 1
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

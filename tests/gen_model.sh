#!/bin/sh
# Writes a diagram of about N blocks to stdout, for timing `flange check` on
# large models (tests/bench.sh).  The model is N/10 copies of a unit: a
# signal loop (Sine -> Gain -> Sum -> Integrator, fed back) driving a small
# rotational network (torque source, inertia, damper, reference, speed
# sensor), both recorded by a Scope.  Options: "reverse" lists the blocks
# last unit first and each unit's blocks in reverse order, so that nothing
# can rely on the file's order; "signal" replaces the network by five more
# signal blocks (a Gain chain), for timing without the network compiler.
#   sh tests/gen_model.sh N [reverse] [signal] > big.json
n=${1:?usage: gen_model.sh N [reverse] [signal]}
shift
rev=; sig=
for a in "$@"; do
    case $a in reverse) rev=1 ;; signal) sig=1 ;; *) echo "gen_model.sh: unknown option $a" >&2; exit 2 ;; esac
done
awk -v n="$n" -v rev="$rev" -v sig="$sig" 'BEGIN {
    u = int(n / 10); if (u < 1) u = 1
    print "{ \"flange\": 1, \"name\": \"gen" u * 10 "\", \"simulation\": { \"stop\": 1 },"
    print "  \"blocks\": ["
    for (k = 0; k < u; k++) {
        i = rev ? u - 1 - k : k
        b[0] = sprintf("{ \"type\": \"Sine\", \"name\": \"s%d\", \"amplitude\": 1, \"frequency\": %d }", i, 1 + i % 7)
        b[1] = sprintf("{ \"type\": \"Gain\", \"name\": \"g%d\", \"K\": 0.5 }", i)
        b[2] = sprintf("{ \"type\": \"Sum\", \"name\": \"e%d\", \"signs\": \"+-\" }", i)
        b[3] = sprintf("{ \"type\": \"Integrator\", \"name\": \"x%d\" }", i)
        b[4] = sprintf("{ \"type\": \"TorqueSource\", \"name\": \"T%d\", \"reference\": true }", i)
        b[5] = sprintf("{ \"type\": \"Inertia\", \"name\": \"J%d\", \"J\": 0.01 }", i)
        b[6] = sprintf("{ \"type\": \"RotationalDamper\", \"name\": \"D%d\", \"D\": 0.1 }", i)
        b[7] = sprintf("{ \"type\": \"RotationalReference\", \"name\": \"R%d\" }", i)
        b[8] = sprintf("{ \"type\": \"RotationalSpeedSensor\", \"name\": \"w%d\", \"reference\": true }", i)
        b[9] = sprintf("{ \"type\": \"Scope\", \"name\": \"S%d\", \"inputs\": [\"x\", \"w\"] }", i)
        if (sig)
            for (j = 4; j < 9; j++)
                b[j] = sprintf("{ \"type\": \"Gain\", \"name\": \"%s%d\", \"K\": 2 }", substr("TJDRw", j - 3, 1), i)
        for (j = 0; j < 10; j++)
            printf "    %s%s\n", b[rev ? 9 - j : j], k == u - 1 && j == 9 ? "" : ","
    }
    print "  ],"
    print "  \"signals\": ["
    for (k = 0; k < u; k++) {
        i = rev ? u - 1 - k : k
        printf "    { \"from\": \"s%d\", \"to\": \"g%d\" }, { \"from\": \"g%d\", \"to\": [\"e%d.1\", \"T%d%s\"] },\n", i, i, i, i, i, sig ? "" : ".T"
        if (sig)
            printf "    { \"from\": \"T%d\", \"to\": \"J%d\" }, { \"from\": \"J%d\", \"to\": \"D%d\" }, { \"from\": \"D%d\", \"to\": \"R%d\" }, { \"from\": \"R%d\", \"to\": \"w%d\" },\n", i, i, i, i, i, i, i, i
        printf "    { \"from\": \"e%d\", \"to\": \"x%d\" }, { \"from\": \"x%d\", \"to\": [\"e%d.2\", \"S%d.x\"] },\n", i, i, i, i, i
        printf "    { \"from\": \"w%d\", \"to\": \"S%d.w\" }%s\n", i, i, k == u - 1 ? "" : ","
    }
    print "  ],"
    print "  \"nodes\": ["
    for (k = 0; k < u && !sig; k++) {
        i = rev ? u - 1 - k : k
        printf "    [\"T%d.B\", \"J%d.A\", \"w%d.B\"], [\"J%d.B\", \"D%d.A\"], [\"D%d.B\", \"R%d\"]%s\n", i, i, i, i, i, i, i, k == u - 1 ? "" : ","
    }
    print "  ]"
    print "}"
}'

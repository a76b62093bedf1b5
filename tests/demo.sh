#!/bin/sh
# `make demo`: the tutorial's models, as its reader runs them, into out/.
set -e
F=build/flange
echo "== section 2: motor and drivetrain (mechanical_domain_1)"
$F run models/mechanical_domain_1.json -o out/mechanical_domain_1
echo "== section 3: the vehicle, 100 Nm (mechanical_domain_2)"
$F run models/mechanical_domain_2.json -o out/mechanical_domain_2
echo "== Run 1: 1 Nm, held as 'Run 1'"
$F run models/mechanical_domain_2.json -o out/runs --set "Torque demand.value=1" --hold "Run 1"
echo "== Run 2: 1 Nm with 0.006 rad of backlash, held as 'Run 2'"
$F run models/mechanical_domain_2.json -o out/runs --set "Torque demand.value=1" --set "Backlash.b=0.006" --hold "Run 2"
echo "== the conclusion's extensions: active damping of the start-up oscillation (active_damping)"
$F run models/active_damping.json -o out/active_damping --set "K_ad=0" --hold "K_ad = 0 (mechanical_domain_2)" -q
$F run models/active_damping.json -o out/active_damping
echo "== the conclusion's extensions: the EPA urban drive cycle (drive_cycle)"
$F run models/drive_cycle.json -o out/drive_cycle
echo "== examples"
for m in models/examples/*.json; do
    case "$(basename "$m")" in err_*) continue ;; esac
    n=$(basename "$m" .json)
    $F run "$m" -o "out/examples/$n" -q || echo "demo: $m failed" >&2
done
echo "demo: pictures and CSV files are in out/"

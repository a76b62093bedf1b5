#!/bin/sh
# Run every unit-test program given, then the command-line tests; print the
# totals as "N passed, N failed" and fail if anything failed.  With --unit
# first, only the unit-test programs (`make unit`).
unit_only=0
[ "$1" = --unit ] && { unit_only=1; shift; }
pass=0; fail=0; broken=""
for t in "$@"; do
    out=$("$t" 2>&1); rc=$?
    line=$(printf '%s\n' "$out" | grep -E '[0-9]+ passed, [0-9]+ failed' | tail -n 1)
    p=$(printf '%s' "$line" | sed -E 's/.* ([0-9]+) passed.*/\1/'); f=$(printf '%s' "$line" | sed -E 's/.* ([0-9]+) failed.*/\1/')
    [ -n "$p" ] || { p=0; f=1; }
    [ $rc -ne 0 ] && [ "$f" = 0 ] && f=1
    pass=$((pass + p)); fail=$((fail + f))
    if [ "$f" != 0 ]; then
        broken="$broken $t"
        printf '%s\n' "$out" | grep -v ' passed, ' | head -n 40
    fi
    printf '  %-40s %s\n' "$(basename "$t")" "$p passed, $f failed"
done
# command-line scripts: tests/cli.sh and tests/cli_*.sh, each ending in "NAME: N passed, N failed"
for c in tests/cli.sh tests/cli_*.sh; do
    [ -f "$c" ] && [ $unit_only = 0 ] || continue
    name=$(basename "$c" .sh)
    out=$(bash "$c" 2>&1); rc=$?
    line=$(printf '%s\n' "$out" | grep -E '^[a-z_]+: [0-9]+ passed, [0-9]+ failed' | tail -n 1)
    p=$(printf '%s' "$line" | sed -E 's/.* ([0-9]+) passed.*/\1/'); f=$(printf '%s' "$line" | sed -E 's/.* ([0-9]+) failed.*/\1/')
    [ -n "$p" ] || { p=0; f=1; }
    [ $rc -ne 0 ] && [ "$f" = 0 ] && f=1
    pass=$((pass + p)); fail=$((fail + f))
    [ "$f" != 0 ] && { broken="$broken $name"; printf '%s\n' "$out" | grep -E 'FAIL' | head -n 40; }
    printf '  %-40s %s\n' "$name.sh" "$p passed, $f failed"
done
[ -n "$broken" ] && echo "failing:$broken"
echo "$pass passed, $fail failed"
[ "$fail" = 0 ]

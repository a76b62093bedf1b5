#!/bin/sh
# The allocation sites whose failure crashes, aborts, leaks or goes unsaid,
# from a sweep of tests/unit/test_alloc_fail.c that includes a run (--sim):
# one line per phase, outcome and the three innermost frames (addr2line),
# with how many failures ended that way.  For fixing the engine, not run by
# `make test`:   make build/tests/test_alloc_fail && sh tests/alloc_fail_sites.sh
T=build/tests/test_alloc_fail
[ -x "$T" ] || { echo "alloc_fail_sites: build $T first" >&2; exit 2; }
out=$(mktemp)
trap 'rm -f "$out" "$out.a" "$out.s"' EXIT
"$T" --sim -v > "$out" 2>&1
# "failing allocation N (phase), frames: A B ..." then, when it went wrong,
# "MODEL: allocation N (phase): what"
awk '/^failing allocation/ { n = $3; f = ""; for (i = 6; i <= NF; i++) f = f " " $i; next }
     /: allocation [0-9]+ \(/ { split($0, a, ": allocation "); split(a[2], b, " ");
                                if (b[1] == n) { what = a[2]; sub(/^[0-9]+ \([a-z]+\): /, "", what);
                                                 ph = b[2]; gsub(/[():]/, "", ph); print ph "|" what "|" f } }' \
    "$out" > "$out.a"
tr ' |' '\n\n' < "$out.a" | grep '^0x' | sort -u > "$out.s"
addr2line -f -s -e "$T" $(cat "$out.s") | paste - - | paste "$out.s" - > "$out.s.sym" 2>/dev/null
awk -F'|' 'NR == FNR { split($0, s, "\t"); sym[s[1]] = s[2] "@" s[3]; next }
           { n = split($3, fr, " "); key = ""; k = 0
             for (i = 1; i <= n && k < 3; i++) {
                 f = sym[fr[i]]; if (f ~ /^(__wrap_|fail_now|in_phase|call_)/) continue
                 sub(/ .*/, "", f); key = key (k++ ? " <- " : "") f }
             count[$1 "  " $2 "  " key]++ }
           END { for (c in count) printf "%4d  %s\n", count[c], c }' "$out.s.sym" "$out.a" | sort -k2
rm -f "$out.s.sym"
grep -E '^  (read|compile|net|sim) ' "$out"

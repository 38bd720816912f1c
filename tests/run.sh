#!/bin/sh
# Runs every test program given as an argument and every tests/cli/*.sh script, then prints the
# total as "N passed, N failed". Each program/script prints its own "N passed, N failed" line.
# Exits non-zero if any test failed or any program crashed.
set -u
total_p=0; total_f=0; crashed=0
log=$(mktemp)
run_one() {
    name=$1; shift
    "$@" >"$log" 2>&1
    rc=$?
    line=$(grep -E '^[0-9]+ passed, [0-9]+ failed' "$log" | tail -n 1)
    if [ -z "$line" ]; then
        echo "CRASH $name (exit $rc, no summary line)"; tail -n 20 "$log"
        crashed=$((crashed + 1)); return
    fi
    p=${line%% passed*}; f=${line#*passed, }; f=${f%% failed*}
    total_p=$((total_p + p)); total_f=$((total_f + f))
    if [ "$rc" -ne 0 ] || [ "$f" -ne 0 ]; then
        echo "FAIL $name: $line (exit $rc)"; grep -v -E '^[0-9]+ passed' "$log" | tail -n 30
        [ "$f" -eq 0 ] && crashed=$((crashed + 1))
    else
        echo "ok   $name: $line"
    fi
}
for t in "$@"; do run_one "$(basename "$t")" "$t"; done
for s in tests/cli/*.sh; do
    [ -f "$s" ] || continue
    run_one "$(basename "$s")" sh "$s"
done
rm -f "$log"
total_f=$((total_f + crashed))
echo "$total_p passed, $total_f failed"
[ "$total_f" -eq 0 ]

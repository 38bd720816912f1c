#!/bin/sh
# `make fuzz`: runs each libFuzzer harness BUILD/fuzz_T for SECONDS over a scratch copy of its
# seed corpus (tests/fuzz/corpus/T/, read only: new inputs go to the scratch copy, which is
# deleted) plus its past crash inputs (tests/fuzz/crashes/T/), one target at a time.
# Any crash, leak, timeout or out-of-memory fails; the input is kept in BUILD/artifacts/T/
# (copy it to tests/fuzz/crashes/T/, named for what it found, with the fix: docs/fuzzing.md).
# Usage: sh tests/fuzz/run.sh BUILD SECONDS TARGET...
set -u
build=$1; secs=$2; shift 2
case $secs in
    ''|*[!0-9]*|0) echo "FUZZ_SECONDS must be a positive integer (libFuzzer reads 0 as no limit)"; exit 2 ;;
esac
failed=0
for t in "$@"; do
    bin=$build/fuzz_$t
    work=$(mktemp -d "${TMPDIR:-/tmp}/sdc-fuzz-$t.XXXXXX")
    art=$build/artifacts/$t
    log=$build/logs/$t.log
    mkdir -p "$art" "$build/logs"
    cp tests/fuzz/corpus/"$t"/* "$work"/ 2>/dev/null
    # one thread for the library's OpenMP loops: the fuzzer is single-threaded anyway
    OMP_NUM_THREADS=1 "$bin" -max_total_time="$secs" -timeout=10 -rss_limit_mb=2048 \
        -print_final_stats=1 -artifact_prefix="$art/" "$work" tests/fuzz/crashes/"$t" \
        >"$log" 2>&1
    rc=$?
    execs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log" | tail -n 1)
    corp=$(ls "$work" | wc -l)
    rm -rf "$work"
    if [ "$rc" -ne 0 ]; then
        echo "FAIL fuzz_$t (exit $rc): $(ls "$art" | tr '\n' ' ')"
        grep -E 'ERROR|SUMMARY|runtime error' "$log" | head -n 5
        echo "  log: $log"
        failed=$((failed + 1))
    else
        echo "ok   fuzz_$t: ${execs:-?} executions in ${secs} s, corpus $corp inputs"
    fi
done
[ "$failed" -eq 0 ] || { echo "$failed fuzz target(s) failed"; exit 1; }

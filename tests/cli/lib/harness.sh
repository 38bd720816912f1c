# Shared harness of the tests/cli/*.sh scripts, sourced (". tests/cli/lib/harness.sh") after
# "set -u". It lives below tests/cli/lib/ so that tests/run.sh (which runs tests/cli/*.sh) does
# not take it for a test. It sets SDC (the program under test), T (a temporary folder removed on
# exit) and the pass/fail counters; a script ends with
#   echo "$pass passed, $fail failed"; [ "$fail" -eq 0 ]
SDC=${SDC:-${SDC_BUILD:-build/release}/sdc}
T=$(mktemp -d)
trap 'rm -rf "$T"' EXIT
pass=0; fail=0
ok()  { pass=$((pass + 1)); }
bad() { fail=$((fail + 1)); echo "FAIL: $*" >&2; }
# expect CODE CMD...: runs CMD, checks the exit status, keeps stdout in $T/out, stderr in $T/err
expect() {
    code=$1; shift
    "$@" >"$T/out" 2>"$T/err"; rc=$?
    if [ "$rc" -eq "$code" ]; then ok; else bad "exit $rc (want $code): $*"; cat "$T/err" >&2; fi
}
# says WORD / prints WORD: the last expect's stderr / stdout mentions WORD
says() { if grep -q -- "$1" "$T/err"; then ok; else bad "stderr lacks '$1'"; cat "$T/err" >&2; fi; }
prints() { if grep -q -- "$1" "$T/out"; then ok; else bad "stdout lacks '$1'"; cat "$T/out" >&2; fi; }
# same A B: the two files have the same bytes
same() { if cmp -s "$1" "$2"; then ok; else bad "$1 and $2 differ"; fi; }

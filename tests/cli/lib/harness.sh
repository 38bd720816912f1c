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
# box S FILE: the box [-S, S]^3 as an OFF file of 12 outward triangles
box() {
    s=$1
    printf 'OFF\n8 12 0\n' >"$2"
    for x in -$s $s; do for y in -$s $s; do for z in -$s $s; do echo "$x $y $z" >>"$2"; done; done; done
    cat >>"$2" <<'F'
3 0 1 3
3 0 3 2
3 4 6 7
3 4 7 5
3 0 4 5
3 0 5 1
3 2 3 7
3 2 7 6
3 0 2 6
3 0 6 4
3 1 5 7
3 1 7 3
F
}

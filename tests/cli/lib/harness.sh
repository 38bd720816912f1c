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
box() { cuboid "-$1" "$1" "-$1" "$1" "-$1" "$1" "$2"; }
# cuboid X0 X1 Y0 Y1 Z0 Z1 FILE: the box [X0, X1] x [Y0, Y1] x [Z0, Z1] the same way
cuboid() {
    printf 'OFF\n8 12 0\n' >"$7"
    for x in "$1" "$2"; do for y in "$3" "$4"; do for z in "$5" "$6"; do echo "$x $y $z" >>"$7"; done; done; done
    cat >>"$7" <<'F'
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

#!/bin/sh
# Progress lines of the long single commands (issue 12): 'sdc sdf', a single 'sdc eval' and
# 'sdc field' print nothing extra on stderr when it is not a terminal (as here, and in every
# log or pipe), and, when util-linux's script(1) can give them a pseudo-terminal, one line
# redrawn with \r that ends with a newline, without changing the output's bytes; --quiet
# silences it. Prints "N passed, N failed".
set -u
. "$(dirname "$0")/lib/harness.sh"

expect 0 "$SDC" gen sphere --res 64 -o "$T/s.npy"
expect 0 "$SDC" mesh "$T/s.npy" -o "$T/s.obj" --quiet
noerr() { if [ -s "$T/err" ]; then bad "$1: stderr not empty:"; od -c "$T/err" | head -5 >&2; else ok; fi; }

# Not a terminal: stderr stays empty (nothing but warnings and errors would appear there).
expect 0 "$SDC" sdf "$T/s.obj" --res 112 --sign winding -o "$T/a.npy"
noerr "sdf"
expect 0 "$SDC" eval "$T/s.obj" "$T/s.obj" --samples 20000
noerr "eval"
expect 0 "$SDC" field "$T/s.obj" --res 16 --iters 30 -o "$T/f.npy"
noerr "field"

if command -v script >/dev/null 2>&1 && script -qec true /dev/null >/dev/null 2>&1 </dev/null; then
    # Under a pseudo-terminal (stdout and stderr both go to it; stdin from /dev/null).
    script -qec "$SDC sdf '$T/s.obj' --res 112 --sign winding -o '$T/b.npy'" /dev/null \
        </dev/null >"$T/tty" 2>&1
    if grep -q "$(printf '\r')sdf: \[" "$T/tty"; then ok; else bad "sdf: no progress line on a tty"; od -c "$T/tty" | head >&2; fi
    if tr '\r' '\n' <"$T/tty" | grep -q "100% sign"; then ok; else bad "sdf: the line does not reach 100%"; fi
    if [ "$(tail -c 1 "$T/tty" | od -An -c | tr -d ' ')" = '\n' ]; then ok; else bad "sdf: the line is not ended"; fi
    same "$T/a.npy" "$T/b.npy"
    script -qec "$SDC sdf '$T/s.obj' --res 112 --sign winding --quiet -o '$T/c.npy'" /dev/null \
        </dev/null >"$T/tty" 2>&1
    if [ -s "$T/tty" ]; then bad "sdf --quiet printed on a tty"; od -c "$T/tty" | head -5 >&2; else ok; fi
    same "$T/a.npy" "$T/c.npy"
    script -qec "$SDC eval '$T/s.obj' '$T/s.obj' --samples 200000" /dev/null </dev/null >"$T/tty" 2>&1
    if grep -q "$(printf '\r')eval: \[" "$T/tty"; then ok; else bad "eval: no progress line on a tty"; od -c "$T/tty" | head >&2; fi
    if tr '\r' '\n' <"$T/tty" | grep -q "100% done"; then ok; else bad "eval: the line does not reach 100%"; fi
else
    echo "test_progress: script(1) cannot make a pseudo-terminal here; the tty checks are skipped" >&2
fi

echo "$pass passed, $fail failed"
[ "$fail" -eq 0 ]

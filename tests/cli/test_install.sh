#!/bin/sh
# Installs into a temporary DESTDIR, then builds the README's API example against the installed
# headers and library with pkg-config (static and shared) and runs it. Prints "N passed, N failed".
set -u
B=${SDC_BUILD:-build/release}
config=${B#build/}
. "$(dirname "$0")/lib/harness.sh"
if make -s config="$config" install PREFIX=/usr DESTDIR="$T/root" >"$T/log" 2>&1; then ok; else bad "make install"; cat "$T/log" >&2; fi
for f in usr/include/sdc/sdc.h usr/lib/libsdc.a usr/lib/libsdc.so usr/lib/pkgconfig/sdc.pc usr/bin/sdc; do
    [ -e "$T/root/$f" ] && ok || bad "install lacks $f"
done
san=""
[ "$config" = sanitize ] && san="-fsanitize=address,undefined"
CFLAGS_PC="-I$T/root/usr/include"
"$B/sdc" gen sphere --res 20 -o "$T/s.npy"
if cc -std=c11 $san $CFLAGS_PC examples/api_example.c -o "$T/ex_static" "$T/root/usr/lib/libsdc.a" -fopenmp -lm >"$T/log" 2>&1; then ok; else bad "static build of the example"; cat "$T/log" >&2; fi
if "$T/ex_static" "$T/s.npy" "$T/s.obj" >"$T/out" 2>&1 && grep -q triangles "$T/out"; then ok; else bad "static example run"; cat "$T/out" >&2; fi
if cc -std=c11 $san $CFLAGS_PC examples/api_example.c -o "$T/ex_shared" -L"$T/root/usr/lib" -lsdc -fopenmp -lm >"$T/log" 2>&1; then ok; else bad "shared build of the example"; cat "$T/log" >&2; fi
if LD_LIBRARY_PATH="$T/root/usr/lib" "$T/ex_shared" "$T/s.npy" "$T/s2.obj" >"$T/out" 2>&1 && cmp -s "$T/s.obj" "$T/s2.obj"; then ok; else bad "shared example run"; cat "$T/out" >&2; fi
if command -v pkg-config >/dev/null 2>&1; then
    if PKG_CONFIG_SYSROOT_DIR="$T/root" PKG_CONFIG_LIBDIR="$T/root/usr/lib/pkgconfig" pkg-config --cflags --libs sdc | grep -q -- "-lsdc"; then ok; else bad "pkg-config"; fi
fi
echo "$pass passed, $fail failed"
[ "$fail" -eq 0 ]

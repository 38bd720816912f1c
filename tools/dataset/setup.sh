# Sourced (bash, set -euo pipefail) by tools/dataset/build and tools/dinset/build, with $out
# and $repo set: installs the Debian tools when missing, compiles the CGAL self-intersection
# checker into $out/cache/bin/selfx (and sets $selfx), builds sdc when it is missing.
ds_here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
mkdir -p "$out/cache/bin"

# 1. Debian tools (installed only when missing; waits for another apt/dpkg to finish)
need=()
for p in python3-numpy python3-scipy python3-gmsh gmsh openscad libcgal-dev libgmp-dev \
         libmpfr-dev g++ make xz-utils; do
    dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "ok installed" || need+=("$p")
done
if ((${#need[@]})); then
    echo "build: installing ${need[*]}" >&2
    export DEBIAN_FRONTEND=noninteractive
    apt_get() { apt-get -o DPkg::Lock::Timeout=600 "$@"; }
    apt_get install -y --no-install-recommends "${need[@]}" >&2 ||
        { apt_get update >&2 && apt_get install -y --no-install-recommends "${need[@]}" >&2; }
fi

# 2. the CGAL self-intersection checker (cached; rebuilt when selfx.cpp changes)
selfx="$out/cache/bin/selfx"
if [[ ! -x "$selfx" || "$ds_here/selfx.cpp" -nt "$selfx" ]]; then
    echo "build: compiling $selfx (CGAL, about 30 s)" >&2
    g++ -O2 -std=c++17 -DNDEBUG -o "$selfx.tmp.$$" "$ds_here/selfx.cpp" -lgmp -lmpfr
    mv -f "$selfx.tmp.$$" "$selfx"
fi

# 3. the sdc tool (built only when it is missing; the SDF stage needs `sdc sdf`)
if [[ ! -x "$repo/build/release/sdc" ]]; then
    echo "build: building sdc (make -j2)" >&2
    make -C "$repo" -j2 >&2 || echo "build: make failed; the SDF stage will be skipped" >&2
fi

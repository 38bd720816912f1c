"""Build of the sdc Python package: the C extension sdc._sdc over the static library libsdc.a.

The library is the repository's release build, build/release/libsdc.a (made here with
`make lib` when it is missing), or the file named by the environment variable SDC_LIB. It is
compiled with -fPIC and OpenMP, so the extension links it with -fopenmp and -lm. Intermediate
files go under the repository's build/ (gitignored), not into python/.

    /usr/bin/python3 -m pip install --no-build-isolation ./python   # install (no network)
    make python                                                       # build in place: build/release/python
"""
import os
import subprocess
import sys

import numpy
from setuptools import Extension, setup

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
INCLUDE = os.path.join(ROOT, "include")
os.chdir(HERE)  # sources and packages are named relative to python/


def static_library():
    lib = os.environ.get("SDC_LIB")
    if lib:
        if not os.path.isfile(lib):
            sys.exit("setup.py: SDC_LIB=%s: no such file" % lib)
        return lib
    lib = os.path.join(ROOT, "build", "release", "libsdc.a")
    if os.path.isfile(os.path.join(ROOT, "Makefile")):
        # A no-op when the library is up to date; builds it from a fresh clone.
        subprocess.check_call(["make", "-C", ROOT, "config=release", "lib"])
    if not os.path.isfile(lib):
        sys.exit("setup.py: %s is missing: run `make lib` in %s first" % (lib, ROOT))
    return lib


LIB = static_library()
HEADERS = sorted(os.path.join(INCLUDE, "sdc", f) for f in os.listdir(os.path.join(INCLUDE, "sdc")))
# Keep setuptools' intermediate files (build/, sdc.egg-info) out of the source tree.
SCRATCH = os.path.join(ROOT, "build", "python-setuptools")
os.makedirs(SCRATCH, exist_ok=True)

ext = Extension(
    "sdc._sdc",
    sources=["src/_sdc.c"],
    include_dirs=[INCLUDE, numpy.get_include()],
    extra_objects=[LIB],
    # Relink when the library or a header changes (build_ext compares these with the output).
    depends=[LIB] + HEADERS,
    extra_compile_args=["-std=c11", "-fopenmp", "-Wall", "-Wextra", "-Wno-unused-parameter",
                        "-Wno-missing-field-initializers"],
    # SDC_LDFLAGS: extra link flags, e.g. -fsanitize=address for a sanitize-config library.
    extra_link_args=["-fopenmp"] + os.environ.get("SDC_LDFLAGS", "").split(),
    libraries=["m"],
)

setup(
    name="sdc",
    version="0.1.0",
    description="Signed distance grids to triangle meshes (MC, DC, NDC and the learned SDC)",
    long_description="See docs/python.md in the sdc repository.",
    license="see the repository",
    python_requires=">=3.8",
    install_requires=["numpy"],
    packages=["sdc"],
    ext_modules=[ext],
    zip_safe=False,
    options={
        "build": {"build_base": os.path.join(SCRATCH, "build")},
        "egg_info": {"egg_base": SCRATCH},
    },
)

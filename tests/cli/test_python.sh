#!/bin/sh
# The Python package (python/, docs/python.md): builds the extension against this
# configuration's static library into $SDC_BUILD/python (what `make python` does) and runs its
# pytest suite (python/tests), whose central test compares sdc.mesh with `sdc mesh` byte for
# byte. Skipped with a message (0 passed, 0 failed) when /usr/bin/python3, numpy, pytest,
# setuptools or the Python headers are missing, and in the sanitize configuration: an
# ASan-linked extension loads into python only with libasan preloaded, and the package adds no
# C code of the library's own (its C layer is exercised by the release run).
set -u
PY=/usr/bin/python3
BUILD=${SDC_BUILD:-build/release}
skip() {
    echo "test_python: skipped: $*"
    echo "0 passed, 0 failed"
    exit 0
}
case "$BUILD" in
*sanitize*) skip "the sanitize build links ASan, which python cannot load without LD_PRELOAD; the package is tested in the release configuration" ;;
esac
[ -x "$PY" ] || skip "no $PY"
"$PY" -c 'import numpy' >/dev/null 2>&1 || skip "$PY has no numpy (Debian: python3-numpy; tools/setup --test-deps)"
"$PY" -c 'import pytest' >/dev/null 2>&1 || skip "$PY has no pytest (Debian: python3-pytest; tools/setup --test-deps)"
"$PY" -c 'import setuptools' >/dev/null 2>&1 || skip "$PY has no setuptools (Debian: python3-setuptools)"
inc=$("$PY" -c 'import sysconfig; print(sysconfig.get_paths()["include"])')
[ -f "$inc/Python.h" ] || skip "no $inc/Python.h (Debian: python3-dev)"
LIB=$BUILD/libsdc.a
if ! [ -f "$LIB" ]; then
    echo "test_python: $LIB not built"
    echo "0 passed, 1 failed"
    exit 1
fi
root=$(pwd)
log=$(mktemp)
trap 'rm -f "$log"' EXIT INT TERM
if ! (cd python && SDC_LIB="$root/$LIB" PYTHONDONTWRITEBYTECODE=1 "$PY" setup.py -q build \
        --build-lib "$root/$BUILD/python" --build-temp "$root/$BUILD/python-tmp") >"$log" 2>&1; then
    cat "$log"
    echo "test_python: building the extension failed"
    echo "0 passed, 1 failed"
    exit 1
fi
# pytest's own summary differs from ours: count the outcomes with a small plugin. The PyTorch
# tests (python/tests/test_torch.py) skip themselves, with the reason, where torch is missing.
SDC_CLI="$root/$BUILD/sdc" PYTHONPATH="$root/$BUILD/python" PYTHONDONTWRITEBYTECODE=1 \
    "$PY" - <<'PYEOF'
import sys
import pytest

class Count:
    passed = failed = skipped = 0

    def pytest_runtest_logreport(self, report):
        if report.when == "call" or report.outcome != "passed":
            if report.outcome == "passed":
                self.passed += 1
            elif report.outcome == "skipped":
                self.skipped += 1
            else:
                self.failed += 1

    def pytest_collectreport(self, report):
        # a whole module skipped at import (test_torch.py without torch): say why
        if report.outcome == "skipped":
            reason = report.longrepr[2] if isinstance(report.longrepr, tuple) else str(report.longrepr)
            print("test_python: skipped %s: %s" % (report.nodeid, reason.replace("Skipped: ", "")))
            self.skipped += 1

c = Count()
rc = pytest.main(["-q", "-p", "no:cacheprovider", "python/tests"], plugins=[c])
if c.skipped:
    print("test_python: %d pytest tests or modules skipped" % c.skipped)
if rc not in (0, 1) and c.failed == 0:  # usage error, collection error, internal error
    c.failed = 1
print("%d passed, %d failed" % (c.passed, c.failed))
sys.exit(1 if c.failed else 0)
PYEOF

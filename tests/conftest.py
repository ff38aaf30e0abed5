"""Shared set-up of the tests: the golden runs importable, the engine compiled once."""

import os
import sys
from pathlib import Path

import pytest

# the golden runs' definitions (tests/golden/make_golden.py) are importable by the tests
sys.path.insert(0, str(Path(__file__).resolve().parent))

# on a cold cache, the engine compiles where it is first used (a test of the first use
# itself, tests/test_startup.py, runs its commands without this): no test's Controller or
# command runs uncompiled for a while and starts a background compile
os.environ.setdefault("NTRAILER_COMPILE", "foreground")


def pytest_configure(config):
    """With ``-n N`` (pytest-xdist), compile the engine once before the workers start.

    Each worker would otherwise compile the same functions at the same time on a cold
    cache (two compiles of 15-30 s of CPU on two cores, for one cache); the workers
    then load it (``docs/performance.md``, "The test suite"). A serial run compiles
    on first use as before, and a warm cache only costs its load here.
    """
    if hasattr(config, "workerinput"):  # a worker: the controller compiled already
        return
    if not getattr(config.option, "numprocesses", None):
        return
    import subprocess

    from ntrailer._startup import FIRST_USES, compile_common

    # on a cold cache, the single run here while a child compiles the controller's step
    # and the sweep's kernel beside it (one compile on each core: about 30 s instead of
    # 55 s); then compile_common loads all three (and compiles what the child could not)
    child = subprocess.Popen(
        [sys.executable, "-c", _CHILD], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL
    )
    try:
        FIRST_USES["simulate"]()
    finally:
        child.wait()
    compile_common()


_CHILD = (
    "from ntrailer._startup import FIRST_USES\nFIRST_USES['sweep']()\nFIRST_USES['controller']()\n"
)


@pytest.fixture(scope="session")
def warm_engine():
    """The engine compiled (or loaded): a test whose stderr must hold only its own lines."""
    from ntrailer._startup import compile_common

    compile_common()

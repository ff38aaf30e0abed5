"""The command's own process: numba's BLAS probe skipped, objects frozen, same output."""

import gc
import importlib.util
import json
import os
import subprocess
import sys

import pytest

from ntrailer.cli import main

# Run the command as the console script does (main() with no argv), then report
# what the process holds.
CHILD = """
import json, sys
sys.argv = ["ntrailer", "simulate", "--duration", "0.5", "-q", "--json", sys.argv[1]]
from ntrailer.cli import main
rc = main()
report = {
    "rc": rc,
    "scipy.linalg": "scipy.linalg" in sys.modules,
    "arraymath": "numba.np.arraymath" in sys.modules,
    "probe_entry": "scipy.linalg.cython_blas" in sys.modules,
}
try:
    import scipy.linalg.cython_blas  # importable again after the probe was skipped
except ImportError as exc:
    report["scipy_import"] = str(exc)
else:
    report["scipy_import"] = "ok"
print(json.dumps(report))
"""


def _child(path, **env):
    out = subprocess.run(
        [sys.executable, "-c", CHILD, str(path)],
        env={**os.environ, **env},
        capture_output=True,
        text=True,
        timeout=300,
        check=True,
    )
    return json.loads(out.stdout.strip().splitlines()[-1])


def test_the_command_skips_numbas_blas_probe_and_writes_the_same_bytes(tmp_path, capsys):
    child = _child(tmp_path / "child.json")
    assert child["rc"] == 0
    assert child["arraymath"]  # numba's implementations were loaded (the engine ran)
    assert not child["scipy.linalg"]  # without importing scipy.linalg for its probe
    assert not child["probe_entry"]
    if importlib.util.find_spec("scipy") is not None:
        assert child["scipy_import"] == "ok"  # and scipy.linalg still imports afterwards
    # the same run in this process (main(argv): nothing skipped) writes the same file
    assert main(["simulate", "--duration", "0.5", "-q", "--json", str(tmp_path / "lib.json")]) == 0
    capsys.readouterr()
    assert (tmp_path / "child.json").read_bytes() == (tmp_path / "lib.json").read_bytes()


def test_the_command_without_the_jit_leaves_numba_alone(tmp_path):
    child = _child(tmp_path / "plain.json", NUMBA_DISABLE_JIT="1")
    assert child["rc"] == 0
    assert not child["arraymath"]  # nothing compiled to load: no registrations imported
    assert json.loads((tmp_path / "plain.json").read_text())["schema"] == "ntrailer.result/1"


@pytest.mark.skipif(importlib.util.find_spec("scipy") is None, reason="needs scipy")
def test_the_probe_is_left_alone_when_scipys_blas_is_already_imported(tmp_path):
    code = (
        "import sys, json, scipy.linalg.cython_blas\n"
        "from ntrailer._startup import skip_blas_probe\n"
        "skip_blas_probe()\n"
        "import numba.np.arraymath as a\n"
        "print(json.dumps([sys.modules['scipy.linalg.cython_blas'] is not None, a._HAVE_BLAS]))\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=300, check=True
    )
    assert json.loads(out.stdout) == [True, True]


def test_main_with_argv_changes_nothing_in_the_callers_process(capsys):
    frozen = gc.get_freeze_count()
    assert main(["presets"]) == 0
    capsys.readouterr()
    assert gc.get_freeze_count() == frozen

"""The command's own process: numba's BLAS probe skipped, objects frozen, same output."""

import gc
import importlib.util
import json
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

import ntrailer as nt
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
        env={**os.environ, "NTRAILER_COMPILE": "foreground", **env},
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


# ---- the first run: uncompiled, while a detached process fills the cache -------------

PLAIN = """
import json, sys
import numpy as np
import ntrailer as nt
from ntrailer import _jit
rebound = _jit.use_python()
from golden.make_golden import ARRAYS, CASES, thin
gold = np.load(sys.argv[1])
names = sys.argv[2].split(",") if len(sys.argv) > 2 else list(CASES)
worst = {}
for name in names:
    r = nt.simulate(**CASES[name])
    worst[name] = max(
        float(np.abs(thin(getattr(r, key)) - gold[name + "/" + key]).max()) for key in ARRAYS
    )
print(json.dumps({"rebound": rebound, "worst": worst}))
"""

TESTS = Path(__file__).resolve().parent


def _plain_golden(tmp_path, *names):
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "cache")}
    env["PYTHONPATH"] = str(TESTS) + os.pathsep + env.get("PYTHONPATH", "")
    out = subprocess.run(
        [sys.executable, "-c", PLAIN, str(TESTS / "golden" / "golden.npz")]
        + ([",".join(names)] if names else []),
        env=env,
        capture_output=True,
        text=True,
        timeout=600,
        check=True,
    )
    report = json.loads(out.stdout.strip().splitlines()[-1])
    compiled = list((tmp_path / "cache").rglob("*.nbi"))
    return report, compiled, out.stderr


def test_use_python_runs_the_golden_runs_uncompiled_to_the_bit(tmp_path):
    """After the import, as under NUMBA_DISABLE_JIT=1: the golden bits, nothing compiled.

    Three cases: the estimator, the normalized law under clipped limits (where numba's
    hypot and CPython's differ: plain Python gives the golden bits), and a jackknife.
    """
    names = ("pulse_model", "goal_normalized_clip", "stop_jackknife")
    report, compiled, err = _plain_golden(tmp_path, *names)
    assert report["rebound"] > 50  # every module's and twin's compiled names
    assert report["worst"] == dict.fromkeys(names, 0.0)
    assert compiled == []  # not one function was compiled
    assert "compiling" not in err


@pytest.mark.slow
def test_use_python_runs_every_golden_run_uncompiled_to_the_bit(tmp_path):
    report, compiled, _ = _plain_golden(tmp_path)
    from golden.make_golden import CASES

    assert set(report["worst"]) == set(CASES)
    assert max(report["worst"].values()) == 0.0, report["worst"]
    assert compiled == []


def _first_run(tmp_path, *args):
    env = {
        k: v for k, v in os.environ.items() if k not in ("NTRAILER_COMPILE", "NUMBA_DISABLE_JIT")
    }
    env["NUMBA_CACHE_DIR"] = str(tmp_path / "cache")
    return subprocess.run(
        [sys.executable, "-m", "ntrailer.cli", "simulate", *args],
        env=env,
        capture_output=True,
        text=True,
        timeout=600,
        check=True,
    )


def _pid(notice):
    match = re.search(r"pid (\d+)", notice)
    assert match, notice
    return int(match.group(1))


def _stop(pid):
    """End the background compile this test started (by its pid), if it still runs."""
    try:
        os.kill(pid, signal.SIGTERM)
    except ProcessLookupError:
        pass


def test_a_first_run_runs_uncompiled_says_so_in_one_line_and_gives_the_same_numbers(tmp_path):
    out = _first_run(tmp_path, "--duration", "2", "-q", "--json", str(tmp_path / "first.json"))
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1, out.stderr
    assert lines[0].startswith("ntrailer: first use: this run runs uncompiled")
    pid = _pid(lines[0])
    try:
        first = json.loads((tmp_path / "first.json").read_text())
        again = nt.simulate(duration=2.0)  # compiled, in this process
        np.testing.assert_allclose(first["state"], again.state, rtol=0, atol=1e-12)
        assert first["summary"]["settling_time"] == again.summary["settling_time"]
        lock = next((tmp_path / "cache").rglob("compiling.pid"), None)
        assert lock is None or int(lock.read_text()) == pid
    finally:
        _stop(pid)


def test_a_long_first_run_compiles_in_the_foreground(tmp_path):
    """600 000 unit-steps would take longer uncompiled than the compile: no notice."""
    from ntrailer._startup import PLAIN_UNIT_STEPS

    samples = PLAIN_UNIT_STEPS // 4 + 1000  # n = 3: 4 units
    out = _first_run(tmp_path, "--duration", str(samples / 1000), "-q")
    assert "runs uncompiled" not in out.stderr
    assert "compiling the engine" in out.stderr
    assert list((tmp_path / "cache").rglob("*.nbi"))


@pytest.mark.slow
def test_the_background_compile_fills_the_cache_for_the_next_run(tmp_path):
    out = _first_run(tmp_path, "--duration", "1", "-q")
    pid = _pid(out.stderr)
    try:
        deadline = time.monotonic() + 600
        while next((tmp_path / "cache").rglob("compiling.pid"), None) is not None:
            assert time.monotonic() < deadline, "the background compile took over 600 s"
            time.sleep(1)
        again = _first_run(tmp_path, "--duration", "1", "-q")
        assert again.stderr == ""  # compiled and cached: no notice, no compile
        swept = subprocess.run(
            [sys.executable, "-c", SWEEP],
            env={**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "cache")},
            capture_output=True,
            text=True,
            timeout=600,
            check=True,
        )
        assert "compiling" not in swept.stderr  # the paper's law's batch, cached too
    finally:
        _stop(pid)


SWEEP = """
import ntrailer as nt
from ntrailer.batch import simulate_batch
simulate_batch([nt.RunConfig(initial=(x, 0.5, 0, 0, 0, 0)) for x in (1.0, 2.0, 3.0)])
nt.Controller().step(0.0, [1, 0.5, 0, 0, 0, 0])
"""

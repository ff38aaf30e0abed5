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
    assert json.loads((tmp_path / "plain.json").read_text())["schema"] == "ntrailer.io.result/1"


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


def _cold_env(tmp_path):
    """A child's environment as a new user's: a fresh numba cache, the first-use paths on."""
    env = {
        k: v for k, v in os.environ.items() if k not in ("NTRAILER_COMPILE", "NUMBA_DISABLE_JIT")
    }
    env["NUMBA_CACHE_DIR"] = str(tmp_path / "cache")
    return env


def _first_run(tmp_path, *args):
    env = _cold_env(tmp_path)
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


LONG = """
import json, sys
import ntrailer as nt
from ntrailer.engine import scalar as _engine
from ntrailer._startup import PLAIN_UNIT_STEPS, first_run
samples = PLAIN_UNIT_STEPS // 4 + 1000  # n = 3: 4 units a sample
notice = first_run(nt.RunConfig(duration=samples / 1000))
print(json.dumps([notice, hasattr(_engine.run_one, "py_func")]))
"""


def test_a_long_first_run_is_left_to_compile(tmp_path):
    """Beyond PLAIN_UNIT_STEPS plain Python would be slower than the compile: no switch."""
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "cache")}
    env.pop("NTRAILER_COMPILE", None)
    out = subprocess.run(
        [sys.executable, "-c", LONG], env=env, capture_output=True, text=True, timeout=300
    )
    assert out.returncode == 0, out.stderr
    assert json.loads(out.stdout) == [None, True]  # no notice, the engine still compiled
    assert out.stderr == "" and not list((tmp_path / "cache").rglob("compiling.pid"))


@pytest.mark.slow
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
from ntrailer.engine.batch import simulate_batch
simulate_batch([nt.RunConfig(initial=(x, 0.5, 0, 0, 0, 0)) for x in (1.0, 2.0, 3.0)])
nt.Controller().step(0.0, [1, 0.5, 0, 0, 0, 0])
"""


# ---- a first Controller: its step uncompiled while the compiled one is built ----------

FIRST_CONTROLLER = """
import json, sys
import numpy as np
import ntrailer as nt
from ntrailer import _jit
states = np.load(sys.argv[1])
config = nt.RunConfig(slip="paper", estimator="model")
a, b = nt.Controller(config), nt.Controller(config)
commands = [a.step(k * 0.001, q) for k, q in enumerate(states)]
assert all(type(v) is float for c in commands for v in c)  # as the compiled step's
b.reset(states[0])
b.step(0.0, list(states[0]))
compiled = [key for key, d in _jit._DISPATCHERS.items() if d.signatures]
print(json.dumps({"commands": commands, "compiled": [a.compiled, b.compiled], "n": len(compiled)}))
"""


def test_a_first_controller_steps_uncompiled_says_so_once_and_gives_the_same_commands(tmp_path):
    """A fresh cache: both Controllers step the Python twins, nothing compiles here."""
    states = nt.simulate(duration=0.3, slip="paper", estimator="model").state
    np.save(tmp_path / "states.npy", states)
    env = _cold_env(tmp_path)
    out = subprocess.run(
        [sys.executable, "-c", FIRST_CONTROLLER, str(tmp_path / "states.npy")],
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
    )
    lines = out.stderr.strip().splitlines()
    pid = _pid(lines[0]) if lines else None
    try:
        assert out.returncode == 0, out.stderr
        assert len(lines) == 1, out.stderr  # said once, for two Controllers
        assert lines[0].startswith("ntrailer: first use: this Controller steps uncompiled")
        assert "ntrailer compile" in lines[0]
        report = json.loads(out.stdout)
        assert report["compiled"] == [False, False]
        assert report["n"] == 0  # not one function compiled in that process
        ctrl = nt.Controller(nt.RunConfig(slip="paper", estimator="model"))  # compiled here
        assert ctrl.compiled
        here = [ctrl.step(k * 0.001, q) for k, q in enumerate(states)]
        np.testing.assert_allclose(report["commands"], here, rtol=0, atol=1e-12)
    finally:
        if pid is not None:
            _stop(pid)


def test_an_uncompiled_controller_switches_to_the_compiled_step_once_it_is_loaded(monkeypatch):
    """The loader thread loads the compiled step (here: cached); the steps stay the same."""
    from ntrailer import _jit, _startup
    from ntrailer.control import controller

    monkeypatch.setattr(_startup, "POLL_SECONDS", 0.0)
    monkeypatch.setattr(
        _startup, "_SWITCH", {"notice": "", "loader": None, "ready": False, "next": 0.0}
    )
    config = nt.RunConfig(slip="paper", estimator="model")
    states = nt.simulate(config.replace(duration=2.0)).state
    first, reference = nt.Controller(config), nt.Controller(config)
    functions = (controller.init, controller._measurement, controller.step_into)
    first._init, first._measure, first._step_into = (_jit.python_twin(f) for f in functions)
    assert not first.compiled and reference.compiled
    switched = None
    for k, q in enumerate(states):
        assert first.step(k * 0.001, q) == pytest.approx(reference.step(k * 0.001, q), abs=1e-12)
        if switched is None and first.compiled:
            switched = k
    assert switched is not None, "still uncompiled after 2 000 steps"
    assert first.state == pytest.approx(reference.state, abs=1e-12)


def test_python_twins_leave_every_module_compiled():
    from ntrailer import _jit
    from ntrailer.control import controller

    twin = _jit.python_twin(controller.step_into)
    assert twin is _jit.python_twin(controller.step_into)  # made once
    assert not hasattr(twin, "py_func") and hasattr(controller.step_into, "py_func")
    assert twin.__code__ is controller.step_into.py_func.__code__
    callee = twin.__globals__["gate_into"]  # what the twin calls: a twin in turn
    assert not hasattr(callee, "py_func")
    assert callee.__code__ is controller.gate_into.py_func.__code__
    assert hasattr(vars(controller)["gate_into"], "py_func")  # the module keeps its own


@pytest.mark.slow
def test_a_first_controller_switches_by_itself_when_the_background_compile_is_done(tmp_path):
    code = (
        "import json, time, numpy as np, ntrailer as nt\n"
        "c = nt.Controller(); q = np.array(nt.default_initial(3), float); k = 0\n"
        "start = time.monotonic()\n"
        "while not c.compiled and time.monotonic() - start < 900:\n"
        "    c.step(k * 0.001, q); k += 1\n"
        "print(json.dumps([c.compiled, k]))\n"
    )
    env = _cold_env(tmp_path)
    out = subprocess.run(
        [sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=1200
    )
    pid = _pid(out.stderr)
    try:
        assert out.returncode == 0, out.stderr
        compiled, steps = json.loads(out.stdout)
        assert compiled and steps > 1
    finally:
        _stop(pid)


# ---- a first small sweep, and `ntrailer compile` ------------------------------------------


def test_a_first_small_sweep_runs_uncompiled_and_gives_the_compiled_rows(tmp_path):
    env = _cold_env(tmp_path)
    grid = "x=1:2:2,y=0.5,theta=0"
    args = ["sweep", "-q", "--grid", grid, "--duration", "2"]
    out = subprocess.run(
        [sys.executable, "-m", "ntrailer.cli", *args, "--out", str(tmp_path / "first")],
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
    )
    lines = out.stderr.strip().splitlines()
    pid = _pid(lines[0]) if lines else None
    try:
        assert out.returncode == 0, out.stderr
        assert len(lines) == 1 and "this sweep runs uncompiled" in lines[0], out.stderr
        assert main([*args, "--out", str(tmp_path / "again")]) == 0  # compiled, here
        first = np.genfromtxt(tmp_path / "first" / "runs.csv", delimiter=",", names=True)
        again = np.genfromtxt(tmp_path / "again" / "runs.csv", delimiter=",", names=True)
        assert first.dtype.names == again.dtype.names and len(first) == 2
        for name in first.dtype.names:
            np.testing.assert_allclose(first[name], again[name], rtol=0, atol=1e-12, err_msg=name)
    finally:
        if pid is not None:
            _stop(pid)


def test_a_large_or_cached_first_sweep_is_left_to_compile(monkeypatch, warm_engine):
    """Beyond PLAIN_UNIT_STEPS a sweep compiles; a cached kernel is simply loaded."""
    from ntrailer._startup import PLAIN_UNIT_STEPS, first_sweep
    from ntrailer.engine import scalar as _engine

    monkeypatch.delenv("NTRAILER_COMPILE", raising=False)
    runs = PLAIN_UNIT_STEPS // (20_000 * 4) + 1  # 20 s runs of n = 3: 80 000 unit-steps each
    assert first_sweep([nt.RunConfig()] * runs) is None
    assert first_sweep([nt.RunConfig(duration=1.0)] * 2) is None  # cached (warm_engine)
    assert hasattr(_engine.run_one, "py_func")  # nothing rebound


def test_ntrailer_compile_compiles_what_the_first_commands_need(capsys, warm_engine):
    assert main(["compile"]) == 0
    out = capsys.readouterr()
    names = [line.split()[0] for line in out.out.splitlines()]
    assert names == ["simulate", "controller", "sweep", "all"]
    assert "compiling the engine into" in out.err

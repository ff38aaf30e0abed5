"""Every golden run of the version before the controller refactor, reproduced to 1e-12.

The goldens (``tests/golden/``) were written by ``tests/golden/make_golden.py`` with
the pure-Python simulator and the old batch kernel; they cover every feature of a run.

One difference is explained, not hidden: the normalized law divides by ``√r`` with
``r = hypot(x, y)``, and numba's ``math.hypot`` differs from CPython's by one ulp in
about 0.6 % of calls. The old single-run simulator was plain Python; every path now
runs the compiled step, so the golden case with the normalized law that turns sharply
under clipped limits (``goal_normalized_clip``) follows it to 1e-12 in the state
(1e-9 in the inputs, which scale the state's ulps by the gains) for 4 s, and then
drifts (1e-9 at 4.92 s, 1e-3 at 5.64 s). With ``NUMBA_DISABLE_JIT=1`` the same source runs as plain
Python, CPython's hypot included, and reproduces every golden case exactly
(:func:`test_plain_python_reproduces_every_golden_run_exactly`).
"""

import json
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import ntrailer as nt
from golden.make_golden import ARRAYS, BATCH, CASES, STRIDE, thin  # noqa: E402
from ntrailer.engine.batch import simulate_batch

HERE = Path(__file__).resolve().parent / "golden"
GOLD = np.load(HERE / "golden.npz")
META = json.loads((HERE / "golden.json").read_text())
TOL = dict(rtol=1e-12, atol=1e-12)


def _same_summary(new: dict, old: dict) -> None:
    for key, value in old.items():
        got = new[key]
        if isinstance(value, dict):
            _same_summary(got, value)
        elif isinstance(value, list):
            np.testing.assert_allclose(got, value, **TOL, err_msg=key)
        elif isinstance(value, float) and not isinstance(value, bool):
            assert got is not None and math.isclose(got, value, rel_tol=1e-12, abs_tol=1e-12), key
        else:
            assert got == value, key


HYPOT_SENSITIVE = {"goal_normalized_clip": 4.0}  # s: reproduced to 1e-12 up to this time


@pytest.mark.parametrize("name", list(CASES))
def test_golden_run(name):
    r = nt.simulate(**CASES[name])
    if name in HYPOT_SENSITIVE:
        rows = int(HYPOT_SENSITIVE[name] / r.config["dt"]) // STRIDE
        for key in ARRAYS:
            got, want = thin(getattr(r, key))[:rows], GOLD[f"{name}/{key}"][:rows]
            # the state to 1e-12; inputs amplify its ulps by the gains (3.8e-12 at 0.85 s)
            tol = TOL if key in ("t", "state") else dict(rtol=1e-9, atol=1e-9)
            np.testing.assert_allclose(got, want, **tol, err_msg=key)
        return
    for key in ARRAYS:
        np.testing.assert_allclose(thin(getattr(r, key)), GOLD[f"{name}/{key}"], **TOL, err_msg=key)
    if f"{name}/measured_state" in GOLD:
        np.testing.assert_allclose(thin(r.measured_state), GOLD[f"{name}/measured_state"], **TOL)
    else:
        assert r.measured_state is None
    _same_summary(r.summary, META[name]["summary"])
    assert [dict(p) for p in r.phases] == META[name]["phases"]


def test_golden_batch():
    b = simulate_batch([nt.RunConfig(**c) for c in BATCH], record=True)
    np.testing.assert_allclose(b.final_state, GOLD["batch/final_state"], **TOL)
    np.testing.assert_allclose(b.max_joint_angles, GOLD["batch/max_joint_angles"], **TOL)
    np.testing.assert_allclose(b.states[:, ::STRIDE], GOLD["batch/states"], **TOL)
    np.testing.assert_allclose(b.inputs[:, ::STRIDE], GOLD["batch/inputs"], **TOL)
    for i, old in enumerate(META["batch"]["summaries"]):
        _same_summary(b.summary(i), old)


PLAIN = """
import json, sys
import numpy as np
import ntrailer as nt
from golden.make_golden import ARRAYS, CASES, thin
gold = np.load(sys.argv[1])
worst = {}
for name in sys.argv[2].split(","):
    r = nt.simulate(**CASES[name])
    worst[name] = max(
        float(np.abs(thin(getattr(r, key)) - gold[name + "/" + key]).max()) for key in ARRAYS
    )
print(json.dumps(worst))
"""


SOME = ("pulse_model", "goal_normalized_clip", "stop_jackknife", "drive")
"""The small version's cases: the estimator, CPython's hypot, a jackknife, drive outputs."""


@pytest.mark.parametrize(
    "names", [pytest.param(tuple(CASES), marks=pytest.mark.slow, id="all"), SOME]
)
def test_plain_python_reproduces_every_golden_run_exactly(names):
    """``NUMBA_DISABLE_JIT=1`` runs the same source as plain Python: the old bits, all cases."""
    env = {**os.environ, "NUMBA_DISABLE_JIT": "1"}
    tests = str(Path(__file__).resolve().parent)
    env["PYTHONPATH"] = tests + os.pathsep + env.get("PYTHONPATH", "")
    out = subprocess.run(
        [sys.executable, "-c", PLAIN, str(HERE / "golden.npz"), ",".join(names)],
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
        check=True,
    )
    worst = json.loads(out.stdout)
    assert set(worst) == set(names)
    assert max(worst.values()) <= 1e-12, worst

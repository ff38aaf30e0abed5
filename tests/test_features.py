"""The feature goldens (``tests/golden/features.*``), reproduced bit for bit.

They were written by ``tests/golden/make_features.py`` on the main of before the
redesign (issue 21; the planned truck again after the stage-wise OCP of issue 22, whose
optimum moved the run by 2e-11 m): the dock in its variants, the follower, the presets, the planned
dock, the physics plant, the lane engine's strategies beside the scalar engine, the
Gym env's expert and the Controller in a user's loop. A refactor must give the same
bits; a change of behaviour must regenerate them on purpose and say why.
"""

import json
import math
from pathlib import Path

import numpy as np
import pytest

from golden import make_features as mf

HERE = Path(__file__).resolve().parent / "golden"
GOLD = np.load(HERE / "features.npz")
META = json.loads((HERE / "features.json").read_text())
NEEDS = {"truck_ocp": "casadi", "mujoco": "mujoco"}
# The planned dock's plan is a numerical optimum: CasADi evaluates its NLP either by C
# code it compiled on first use (cached) or by its SX virtual machine until then, and
# the two round differently in the last bits (the plan's states moved by 2e-11 m). The
# run that tracks it is held to 1e-8 instead of bit for bit.
PLANNED = "truck_ocp"


def _equal_summary(new, old, where=""):
    for key, value in old.items():
        got = new[key]
        if isinstance(value, dict):
            _equal_summary(got, value, f"{where}{key}.")
        elif isinstance(value, float) and math.isnan(value):
            assert isinstance(got, float) and math.isnan(got), where + key
        else:
            assert got == value, where + key


@pytest.fixture(scope="module")
def runs():
    for module in NEEDS.values():
        pytest.importorskip(module)
    pytest.importorskip("gymnasium")
    arrays, meta = mf.run_cases()
    return arrays, json.loads(json.dumps(meta, default=str))


def test_the_same_arrays_bit_for_bit(runs):
    arrays, _ = runs
    assert sorted(arrays) == sorted(GOLD.files)
    for key in GOLD.files:
        if key.startswith(PLANNED + "/"):
            np.testing.assert_allclose(arrays[key], GOLD[key], rtol=1e-8, atol=1e-9, err_msg=key)
        else:
            np.testing.assert_array_equal(arrays[key], GOLD[key], err_msg=key)


def test_the_same_summaries_and_phases(runs):
    _, meta = runs
    assert sorted(meta) == sorted(META)
    for name, old in META.items():
        assert meta[name]["phases"] == old["phases"], name
        if name == PLANNED:
            new = meta[name]["summary"]
            assert new["dock_time"] == old["summary"]["dock_time"], name
            assert new["docked"] == old["summary"]["docked"], name
            assert math.isclose(
                new["final_position_error"], old["summary"]["final_position_error"], rel_tol=1e-6
            ), name
            continue
        _equal_summary(meta[name]["summary"], old["summary"], f"{name}: ")

"""The packed vectors' declarations (control.layout): offsets, views, docs, no stray index."""

import re
from pathlib import Path

import numpy as np
import pytest

import ntrailer as nt
from ntrailer.control import layout
from ntrailer.control.controller import init, params

ROOT = Path(__file__).resolve().parent.parent
SRC = ROOT / "src" / "ntrailer"


def test_the_generated_offsets_are_current():
    current = (SRC / "control/_offsets.py").read_text()
    assert current == layout.generate(), "python -m ntrailer.control.layout"


def test_offsets_follow_the_declared_sizes():
    from ntrailer.control import _offsets as o

    for lay in layout.layouts():
        at = 0
        for f in lay.fields:
            assert getattr(o, lay.prefix + f.name.upper()) == at, (lay.name, f.name)
            at += f.length()
        assert getattr(o, lay.prefix + "SIZE") == at


@pytest.mark.parametrize("n, delay", [(0, 0), (1, 2), (3, 0), (5, 4)])
def test_the_vectors_have_the_declared_sizes(n, delay):
    config = nt.RunConfig(
        vehicle=nt.Vehicle.uniform(n, 0.4, 0.2), initial=(0.5,) * (n + 3), delay=delay
    )
    p = params(config)
    assert p.P.shape == (layout.parameters().size(n=n),)
    S = init(p, p.q0)
    assert S.shape == (layout.STATE.size(n=n, delay=delay),)
    view = layout.STATE.view(S, n=n, delay=delay)
    np.testing.assert_array_equal(view.qprev, p.q0)  # init keeps the start as q(k-1)
    assert view.segment == S[-1]
    assert view.ring.shape == (4 * (delay + 1),)


def test_a_view_reads_and_writes_the_same_memory():
    S = np.zeros(layout.STATE.size(n=2, delay=1))
    view = layout.STATE.view(S, n=2, delay=1)
    view.phase = 3.0
    view.joint_offsets = [1.0, 2.0]
    assert S[layout.STATE.offset("phase")] == 3.0
    at = layout.STATE.offset("joint_offsets", n=2, delay=1)
    assert S[at : at + 2].tolist() == [1.0, 2.0]
    with pytest.raises(AttributeError, match="no field 'bogus'"):
        view.bogus  # noqa: B018
    with pytest.raises(ValueError, match="slots"):
        layout.STATE.view(np.zeros(3), n=2, delay=1)


def test_params_read_by_name():
    p = params(nt.RunConfig(u_max=0.7, goal=(1.0, 2.0, 0.5), strategy="dock"))
    v = p.view
    assert (v.umax, v.xd, v.yd, v.thd) == (0.7, 1.0, 2.0, 0.5)
    assert v.strat == layout.CODES["STRATEGY_"]["dock"]
    dock = layout.DOCK.view(v.dock)
    assert dock.speed > 0.0 and dock.x_stage > 0.0


def test_the_docs_tables_are_generated():
    text = (ROOT / "docs" / "controller.md").read_text()
    assert layout.parameters().markdown() in text
    for name in ("STATE", "SAFE", "DOCK"):
        assert getattr(layout, name).markdown() in text, name


KERNELS = (
    "control/controller.py",
    "control/strategy.py",
    "engine/lanes.py",
    "engine/scalar.py",
    "engine/metrics.py",
    "envs/_gym.py",
    "engine/simulate.py",
    "engine/batch.py",
)
PACKED = r"\b(P|S|acc|row|rec|LIM|PL|GL|SD|sp|dp|E)\["


@pytest.mark.parametrize("module", KERNELS)
def test_no_packed_vector_is_indexed_by_a_bare_number(module):
    """Every slot of a packed vector is read by its generated name, not by a number."""
    bad = []
    lines = (SRC / module).read_text().splitlines()
    for i, line in enumerate(lines, 1):
        code = line.split("#")[0]
        if module == "engine/batch.py" and re.fullmatch(r"\s*(P|rec)\[0\],", code):
            continue  # the single run's row of the batch's arrays (axis 0: the vehicles)
        numbered = re.search(PACKED + r"\s*(-?\d+)\s*[\],]", code)
        offset = re.search(r"\b(P_[A-Z]+|so|do)\s*\+\s*\d+\s*\]", code)
        if numbered or offset:
            bad.append(f"{module}:{i}: {line.strip()}")
    assert not bad, "\n".join(bad)


def test_the_codes_are_the_user_facing_names():
    from ntrailer.control.strategy import PHASES, STRATEGIES
    from ntrailer.engine.metrics import STATUS

    assert PHASES == ("approach", "park", "reverse", "stop", "forward", "plan")
    assert STRATEGIES == ("paper", "safe", "dock", "follow")
    assert STATUS == ("ok", "stopped_on_jackknife", "non_finite", "diverged", "unstable", "no_plan")


def test_a_controller_key_gets_its_slot_and_its_value(monkeypatch):
    """A key marked ``controller`` is packed into P by name, with no other declaration."""
    import dataclasses

    from ntrailer.config import run as config

    key = dataclasses.replace(config.KEY["u_max"], name="probe_limit", controller=True)
    monkeypatch.setattr(config, "CONTROLLER_KEYS", (key,))
    layout.parameters.cache_clear()
    try:
        full = layout.parameters()
        assert full.offset("probe_limit") == layout.PARAMETERS_FIXED.fixed_size
        assert key.packed(None) == np.inf and key.packed(0.25) == 0.25
        switch = config.KEY["stop_on_jackknife"]
        assert dataclasses.replace(switch, controller=True).packed(True) == 1.0
        choice = dataclasses.replace(config.KEY["law"], controller=True)
        assert choice.packed("normalized") == 1.0
    finally:
        layout.parameters.cache_clear()
    with pytest.raises(TypeError, match="packs"):
        dataclasses.replace(config.KEY["L"], controller=True)


def test_every_generated_text_is_current_and_found():
    from ntrailer.control import _generated

    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    assert _generated.README_TABLE.search(readme), "README.md lost its flag table's markers"
    doc = (ROOT / "docs" / "controller.md").read_text(encoding="utf-8")
    assert len(_generated.LAYOUT_TABLE.findall(doc)) == 4
    # a stale table is found and rewritten
    assert _generated._readme(readme.replace("| `--trailers N` |", "| `--trailerz N` |")) == readme
    assert _generated.main(["--check"]) == 0, "python -m ntrailer.control._generated"

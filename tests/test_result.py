"""ntrailer.result: the immutable Result, and its phases."""

import copy
import json
import pickle

import numpy as np
import pytest

import ntrailer as nt
from ntrailer.result import Result


def _bare(**kw):
    """A Result of two samples built by hand (no simulation)."""
    r = nt.simulate(duration=0.002)
    fields = dict(
        config=r.config,
        t=r.t,
        state=r.state,
        tractor_input=r.tractor_input,
        trailer_command=r.trailer_command,
        slip=r.slip,
        slip_estimate=r.slip_estimate,
        summary=r.summary,
    )
    return Result(**{**fields, **kw})


def test_default_phases_are_not_shared_between_results():
    a, b = _bare(), _bare()
    assert a.phases == b.phases == ({"t": 0.0, "name": "park"},)
    try:
        a.phases[0]["name"] = "approach"
    except TypeError:
        pass
    assert b.phases[0]["name"] == "park"  # one result's phase cannot change another's
    assert a.phases[0]["name"] == "park"  # nor its own
    with pytest.raises(TypeError):
        a.phases[0]["name"] = "approach"
    with pytest.raises(TypeError):
        a.phases[0].update(t=1.0)
    assert b.phases[0] == {"t": 0.0, "name": "park"}
    assert _bare().phases[0] == {"t": 0.0, "name": "park"}


def test_given_phases_are_copied_and_read_only():
    given = [{"t": 0.0, "name": "approach"}, {"t": 1.5, "name": "park"}]
    r = _bare(phases=given)
    given[1]["t"] = 99.0
    given.append({"t": 3.0, "name": "approach"})
    assert isinstance(r.phases, tuple) and len(r.phases) == 2
    assert r.phases[1] == {"t": 1.5, "name": "park"}
    for mutate in (
        lambda p: p.__setitem__("t", 2.0),
        lambda p: p.__delitem__("t"),
        lambda p: p.pop("t"),
        lambda p: p.popitem(),
        lambda p: p.clear(),
        lambda p: p.setdefault("x", 1),
        lambda p: p.__ior__({"t": 2.0}),
    ):
        with pytest.raises(TypeError, match="read-only"):
            mutate(r.phases[1])
    assert r.phases[1] == {"t": 1.5, "name": "park"}


def test_phases_survive_json_pickle_copy_and_replace(tmp_path):
    from dataclasses import replace

    r = nt.simulate(initial=(-1, 1, 0, 0, 0, 0), strategy="safe", duration=4.0)
    assert [p["name"] for p in r.phases] == ["approach", "park"]
    path = tmp_path / "r.json"
    r.to_json(path)
    assert json.loads(path.read_text())["phases"] == [dict(p) for p in r.phases]
    for again in (
        Result.from_json(path),
        pickle.loads(pickle.dumps(r)),
        copy.deepcopy(r),
        replace(r),
    ):
        assert again.phases == r.phases
        assert again.phases[0] is not r.phases[0]
        with pytest.raises(TypeError):
            again.phases[0]["t"] = 5.0
    # the phase records are plain mappings to readers: a copy is an ordinary dict
    p = dict(r.phases[1])
    p["t"] = 0.0
    assert r.phases[1]["t"] > 0.0 and not np.isnan(r.phases[1]["t"])

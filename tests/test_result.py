"""ntrailer.io.result: the immutable Result, and its phases."""

import copy
import json
import pickle

import numpy as np
import pytest

import ntrailer as nt
from ntrailer.io.result import Result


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


# --- a strided result (simulate(record_stride=K)) --------------------------------------------


@pytest.fixture(scope="module")
def strided():
    return nt.simulate(duration=1.0, record_stride=70, noise=(0.01, 0.01))


def _same(a, b):
    assert a.record_stride == b.record_stride and a.summary == b.summary
    for name in ("t", "state", "tractor_input", "slip", "slip_estimate", "measured_state"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name))


def test_a_strided_result_round_trips_through_json_and_npz(strided, tmp_path):
    from ntrailer.io.npz import read_npz, write_npz

    assert len(strided.t) == 16 and strided.t[-1] == pytest.approx(1.0)
    assert np.diff(strided.t)[-1] == pytest.approx(0.02)  # the last step is shorter
    strided.to_json(tmp_path / "r.json")
    data = json.loads((tmp_path / "r.json").read_text())
    assert data["record_stride"] == 70
    _same(Result.from_json(tmp_path / "r.json"), strided)
    write_npz(strided, tmp_path / "r.npz")
    _same(read_npz(tmp_path / "r.npz"), strided)


def test_an_old_result_without_record_stride_reads_as_stride_1():
    data = nt.simulate(duration=0.1).to_dict()
    del data["record_stride"]
    assert Result.from_dict(data).record_stride == 1


@pytest.mark.parametrize(
    "change, match",
    [
        ({"record_stride": 0}, "record_stride = 0 must be"),
        ({"record_stride": "70"}, "record_stride = '70' must be"),
        ({"record_stride": 1}, "t does not step by config.dt"),
        ({"record_stride": 60}, "t does not step by record_stride x config.dt = 60 x"),
        ({"record_stride": 71}, "t does not step by record_stride x"),
    ],
)
def test_a_strided_t_is_checked_against_its_stride(strided, change, match):
    data = {**strided.to_dict(), **change}
    with pytest.raises(nt.InputError, match=match):
        Result.from_dict(data)


def test_a_strided_t_with_a_last_step_too_long_or_off_the_samples_is_refused(strided):
    for last in (1.0 + 0.07, 0.98 + 0.0005):
        data = strided.to_dict()
        data["t"] = [*data["t"][:-1], last]
        with pytest.raises(nt.InputError, match="t does not step"):
            Result.from_dict(data)


def test_animate_from_a_strided_json(strided, tmp_path):
    from ntrailer.cli import main
    from ntrailer.viz.animate import frame_indices

    js, gif = tmp_path / "r.json", tmp_path / "r.gif"
    strided.to_json(js)
    assert main(["animate", "--from", str(js), "--out", str(gif), "-q"]) == 0
    assert gif.stat().st_size > 0
    # real time: a row is 70 ms, so every row at 25 fps; the last always drawn
    assert frame_indices(strided, fps=25) == list(range(16))
    assert frame_indices(strided, fps=1) == [0, 14, 15]


@pytest.mark.parametrize(
    "changes",
    [
        {},
        {"noise": (0.01, 0.02), "seed": 3, "delay": 2},  # measured_state
        {"track": 0.5, "wheel_radius": 0.1, "wheelbase": 0.3, "steer_max": 0.5},  # drive
        {"strategy": "safe", "slip": "paper", "estimator": "model", "u_max": 1.0},
    ],
)
def test_to_json_writes_the_bytes_of_json_dump_of_to_dict(tmp_path, changes):
    # the writer encodes entry by entry; the file must be what json.dump would write
    import gc

    r = nt.simulate(duration=0.3, **changes)
    path = tmp_path / "r.json"
    was_enabled = gc.isenabled()
    r.to_json(path)
    assert gc.isenabled() == was_enabled  # the collector is only paused
    expected = json.dumps(r.to_dict(), allow_nan=False)
    assert path.read_text(encoding="utf-8") == expected
    back = Result.from_json(path)
    assert np.array_equal(back.state, r.state)
    assert gc.isenabled() == was_enabled


@pytest.mark.parametrize(
    "changes",
    [
        dict(duration=3.0),
        dict(strategy="safe", initial=(-1.0, 1.0, 0.0, 0.0, 0.0, 0.0), duration=12.0),
        dict(noise=(0.001, 0.01), slip="paper", estimator="model", duration=1.0),
        dict(wheelbase=0.5, steer_max=1.0, duration=1.0005),
    ],
)
@pytest.mark.parametrize("stride", [3, 10, 5000])
def test_a_thinned_result_is_the_strided_run_bit_for_bit(changes, stride):
    """What ``simulate --json`` writes by default: the rows record_stride records."""
    thinned = nt.simulate(**changes).thinned(stride)
    strided = nt.simulate(record_stride=stride, **changes)
    assert json.dumps(thinned.to_dict()) == json.dumps(strided.to_dict())


def test_thinning_needs_every_sample_and_a_stride():
    r = nt.simulate(duration=0.1, record_stride=2)
    with pytest.raises(nt.InputError, match="cannot be thinned again"):
        r.thinned(3)
    with pytest.raises(nt.InputError, match="stride = 0"):
        r.thinned(0)
    assert r.thinned(1) is r

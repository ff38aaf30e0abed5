"""The lane engine (ntrailer.engine.lanes) against the scalar engine: the same rows, bit for bit."""

import math
from pathlib import Path

import numpy as np
import pytest

import ntrailer as nt
from ntrailer.control.controller import params as controller_params
from ntrailer.engine import lanes as _lanes
from ntrailer.engine.batch import lanes_support, simulate_batch
from ntrailer.errors import InputError

PATHS = Path(__file__).resolve().parents[1] / "examples" / "paths"
OTHER = nt.Vehicle.uniform(3, L=[0.3, 0.25, 0.35], Lh=[0.1, 0.05, 0.2])
ZERO = (0.0,) * 6
CAR = dict(wheelbase=0.4, steer_max=math.pi / 6, steer_rate_max=math.pi / 10, du_max=1.0)

# every supported option (each entry is one run of the batch), n = 3
EVERY_OPTION = [
    dict(),
    dict(law="normalized", goal=(0.5, -0.3, 0.4), vehicle=OTHER),
    dict(estimator="paper", slip="paper"),
    dict(estimator="model", slip="paper", kz=30.0),
    dict(estimator="model", slip="sine:0.5,0.2,1"),
    dict(estimator="paper", slip="constant:0.1,0.05"),
    dict(slip="step:0.2,0.3,0.0", estimator="none"),
    dict(slip="pulse:0.2,0.6,0.5,0.2", estimator="model"),
    dict(u_max=0.5, w_max=2.0, saturation="clip", vehicle=OTHER),
    dict(u_max=0.5, w_max=2.0, dw_max=5.0, du_max=2.0),
    dict(strategy="safe", initial=(-1.0, 1.0, 0.0, 0.0, 0.0, 0.0)),
    dict(strategy="dock", initial=(1.5, 0.5, 0.0, 0.0, 0.0, 0.0)),
    dict(strategy="dock", initial=(1.5, 0.5, 0.0, 0.0, 0.0, 0.0), **CAR),
    dict(strategy="follow", path=str(PATHS / "arc.csv"), initial=ZERO, u_max=0.5, w_max=4.0),
    dict(open_loop=(0.2, 0.5)),
    dict(initial=(0.5, 1.0, 0.0, 1.4, -1.4, 0.0), stop_on_jackknife=True, beta_max=0.5),
    dict(initial=(-1.0, 1e-3, 3.0, 3.0, -3.2, 3.1), vehicle=OTHER),
]


def _same(a, b):
    same_nan = np.isnan(a) & np.isnan(b)
    return bool(((a == b) | same_nan).all())


@pytest.mark.parametrize(("substeps", "threads"), [(1, 2), (3, 1)])
def test_lanes_give_the_scalar_rows_bit_for_bit(substeps, threads, monkeypatch):
    """Every option, a partial block (5 lanes of 8 in the last), one or two threads."""
    monkeypatch.setattr(_lanes, "LANES", 8)
    configs = []
    for i, kw in enumerate(EVERY_OPTION * 2):
        kw = dict(kw)
        kw.setdefault("substeps", substeps)
        kw.setdefault("initial", (1.0 - 0.1 * i, 0.5 + 0.05 * i, 0.1, 0.0, -0.1, 0.05))
        configs.append(nt.RunConfig(duration=3.0, **kw))
    configs = configs[:37]
    assert all(lanes_support(c) is None for c in configs)
    a = simulate_batch(configs, threads=threads, engine="scalar")
    b = simulate_batch(configs, threads=threads, engine="lanes")
    for i in range(len(configs)):
        assert _same(a.metrics[i], b.metrics[i]), (i, a.metrics[i], b.metrics[i])
    assert _same(a.max_joint_angles, b.max_joint_angles)
    assert np.array_equal(a.final_state, b.final_state)
    statuses = set(a.metrics[:, nt.engine.batch.METRICS.index("status")])
    assert {0.0, 1.0} <= statuses  # finished, stopped on a jackknife


# the paper's law alone (the lanes' own loop, _lanes.run_law_block), n = 3
LAW_ALONE = [
    dict(),
    dict(law="normalized", goal=(0.5, -0.3, 0.4), vehicle=OTHER),
    dict(slip="paper"),
    dict(slip="step:0.2,0.3,0.0"),
    dict(slip="sine:0.5,0.2,1", substeps=3),
    dict(u_max=0.5, w_max=2.0, saturation="clip", vehicle=OTHER),
    dict(u_max=0.5, w_max=2.0, dw_max=5.0, du_max=2.0),
    dict(law="normalized", u_max=0.4, gains=(20.0, 5.0)),
    dict(initial=(0.5, 1.0, 0.0, 1.4, -1.4, 0.0), stop_on_jackknife=True, beta_max=0.5),
    dict(initial=(-1.0, 1e-3, 3.0, 3.0, -3.2, 3.1), vehicle=OTHER),
    dict(initial=(0.0, 0.0, 0.0, 0.0, 0.0, 0.0)),  # at the goal: r = 0, settled, docked
    dict(initial=(0.004, 0.0, 0.0, 0.0, 0.0, 0.0), goal=(0.0, 0.0, 0.0)),
    dict(initial=(1.0, -1.0, 7.0, 7.0, 7.0, 7.0)),  # joint offsets of 2 pi
]


@pytest.mark.parametrize("threads", [1, 2])
def test_blocks_of_the_paper_law_give_the_scalar_rows_bit_for_bit(threads, monkeypatch):
    """Only the paper's law: every block runs the lanes' own loop (partial blocks too)."""
    monkeypatch.setattr(_lanes, "LANES", 8)
    configs = []
    for i, kw in enumerate(LAW_ALONE * 2):
        kw = dict(kw)
        kw.setdefault("initial", (1.0 - 0.1 * i, 0.5 + 0.05 * i, 0.1, 0.0, -0.1, 0.05))
        kw.setdefault("substeps", 1 + i % 2)
        configs.append(nt.RunConfig(duration=4.0, **kw))
    # substeps, like dt and the duration, are one per batch: two batches
    for sub in (1, 3):
        cs = [c.replace(substeps=sub) for c in configs[:21]]
        assert all(_lanes.law_alone(controller_params(c).P) for c in cs)
        a = simulate_batch(cs, threads=threads, engine="scalar")
        b = simulate_batch(cs, threads=threads, engine="lanes")
        for i in range(len(cs)):
            assert _same(a.metrics[i], b.metrics[i]), (i, a.metrics[i], b.metrics[i])
        assert _same(a.max_joint_angles, b.max_joint_angles)
        assert np.array_equal(a.final_state, b.final_state)
        col = {k: a.metrics[:, nt.engine.batch.METRICS.index(k)] for k in ("status", "docked")}
        assert {0.0, 1.0} <= set(col["status"]) and 1.0 in col["docked"]


def test_paper_law_lanes_that_diverge_end_as_in_the_scalar_engine(monkeypatch):
    """dt = 0.5 s: RK4 with the paper's gains diverges from some starts, not from others."""
    monkeypatch.setattr(_lanes, "LANES", 4)
    base = nt.RunConfig(vehicle=nt.Vehicle.uniform(1), dt=0.5, duration=40.0)
    starts = [(3.0, 2.0), (0.01, 0.0), (-2.0, 1.0), (0.0, 0.0), (0.02, 0.01), (5.0, -4.0)]
    configs = [base.replace(initial=(x, y, 0.0, 0.0)) for x, y in starts]
    a = simulate_batch(configs, engine="scalar", threads=1)
    b = simulate_batch(configs, engine="lanes", threads=1)
    statuses = {a.summary(i)["status"] for i in range(len(configs))}
    assert "ok" in statuses and statuses & {"diverged", "non_finite"}
    assert all(_same(a.metrics[i], b.metrics[i]) for i in range(len(configs)))
    assert np.array_equal(a.final_state, b.final_state)


def test_a_diverged_lane_ends_as_in_the_scalar_engine():
    """The largest input the config allows passes |q_i| = 1e9 m after 1000 s (test_batch)."""
    base = nt.RunConfig(vehicle=nt.Vehicle.uniform(1), initial=(0.0,) * 4, dt=1.0, duration=1500.0)
    configs = [base.replace(open_loop=(0.0, 1e6)), base.replace(open_loop=(0.01, 0.5)), base]
    a = simulate_batch(configs, engine="scalar", threads=1)
    b = simulate_batch(configs, engine="lanes", threads=1)
    assert a.summary(0)["status"] == "diverged" and a.summary(1)["status"] == "ok"
    assert all(_same(a.metrics[i], b.metrics[i]) for i in range(3))
    assert np.array_equal(a.final_state, b.final_state)


@pytest.mark.parametrize(
    "kw",
    [
        dict(estimator="model", slip="paper"),
        dict(law="normalized", u_max=0.5, w_max=2.0, dw_max=5.0, goal=(0.3, -0.2, 0.5)),
    ],
)
def test_a_single_run_equals_its_lane(kw):
    """simulate (scalar, recorded) and a batch on the lanes agree bit for bit."""
    cfg = nt.RunConfig(duration=5.0, **kw)
    r = nt.simulate(cfg)
    b = simulate_batch([cfg, cfg.replace(initial=(1.0, 1.0, 0.0, 0.0, 0.0, 0.0))], engine="lanes")
    assert np.array_equal(b.final_state[0], r.state[-1])
    assert b.summary(0) == r.summary


def test_auto_picks_the_engine_and_lanes_refuses_what_it_cannot_run():
    cfgs = [nt.RunConfig(duration=0.05), nt.RunConfig(duration=0.05, delay=1)]
    assert lanes_support(cfgs[1]) == "a measurement delay"
    assert lanes_support(nt.RunConfig(noise=(0.001, 0.01))) == "noise"
    for record in (False, True):  # the scalar engine, no error
        out = simulate_batch(cfgs, record=record)
        assert out.metrics.shape[0] == 2
    with pytest.raises(InputError, match=r"does not support a measurement delay \(run 1\)"):
        simulate_batch(cfgs, engine="lanes")
    with pytest.raises(InputError, match="a record"):
        simulate_batch(cfgs[:1], record=True, engine="lanes")
    with pytest.raises(InputError, match="engine = 'simd' must be one of auto, lanes, scalar"):
        simulate_batch(cfgs, engine="simd")


def test_sweep_engines_write_the_same_runs(tmp_path, capsys):
    """`ntrailer sweep --engine lanes|scalar`: the same runs.csv; a bad name is exit 2."""
    from ntrailer.cli import main

    grid = ["--grid", "x=-1.5:1.5:5,y=-1:1:3,theta=0|1", "--duration", "4", "-q"]
    tables = {}
    for engine in ("lanes", "scalar"):
        out = tmp_path / engine
        assert main(["sweep", "--out", str(out), "--engine", engine, *grid]) == 0
        tables[engine] = (out / "runs.csv").read_text()
    assert tables["lanes"] == tables["scalar"] and tables["lanes"].count("\n") == 31
    assert main(["sweep", "--out", str(tmp_path / "bad"), "--engine", "gpu", *grid]) == 2
    err = capsys.readouterr().err
    assert "engine = 'gpu' must be one of auto, lanes, scalar" in err and len(err.splitlines()) == 1
    assert not (tmp_path / "bad").exists()
    flags = ["--delay", "1", "--engine", "lanes", *grid]
    assert main(["sweep", "--out", str(tmp_path / "delay"), *flags]) == 2
    assert "does not support a measurement delay (run 0)" in capsys.readouterr().err


@pytest.mark.parametrize("vehicles", [1, 7, 64, 65, 400, 10_201])
@pytest.mark.parametrize("threads", [1, 2, 3])
def test_blocks_are_at_most_lanes_wide_and_shared_evenly(vehicles, threads):
    width = _lanes.lane_width(vehicles, threads)
    blocks = -(-vehicles // width)
    assert 1 <= width <= _lanes.LANES
    assert (blocks - 1) * width < vehicles <= blocks * width
    if vehicles >= threads * _lanes.LANES:  # every thread gets as many blocks
        assert blocks % threads == 0
    if vehicles >= threads:  # and none is left idle
        assert blocks >= threads


def _strategy_grid():
    """Starts of safe and dock that reach every phase, and their limits and stops."""
    starts = [
        (x, y, th, th, th, th)
        for x in (-1.5, 0.0, 1.5)
        for y in (-1.0, 0.3, 1.2)
        for th in (0.0, 2.5)
    ]
    starts += [(1.5, 0.01, 0.0, 0.0, 0.0, 0.0), (1.2, 0.3, 0.1, 0.1, 0.1, 0.1)]
    configs = []
    for strategy in ("safe", "dock"):
        for i, q in enumerate(starts):
            kw = dict(strategy=strategy, initial=q, duration=12.0)
            if i % 5 == 1:  # the limits (safe and dock fit their speeds within them)
                kw.update(u_max=0.5, w_max=2.0, du_max=1.0, dw_max=4.0)
            if i % 7 == 3:  # a jackknife in the approach ends the run
                kw.update(stop_on_jackknife=True, beta_max=0.35)
            if i % 6 == 5:  # slip (estimator none), the normalized law, another goal
                kw.update(slip="sine:0.5,0.2,1", law="normalized", goal=(0.2, -0.1, 0.3))
            configs.append(nt.RunConfig(**kw))
    # lanes that step_into runs every sample, in the same blocks
    configs.insert(5, nt.RunConfig(strategy="safe", estimator="paper", slip="paper", duration=12.0))
    configs.insert(17, nt.RunConfig(strategy="dock", initial=(1.5, 0.5, 0.0, 0.0, 0.0, 0.0), **CAR))
    return [c.replace(duration=12.0) for c in configs]


@pytest.mark.parametrize("threads", [1, 2])
def test_safe_and_dock_lanes_give_the_scalar_rows_bit_for_bit(threads, monkeypatch):
    """Every phase of both strategies in the lanes' own step (_lanes.lane_modes), mixed blocks.

    Direct parks and reverses, approaches that stage (the dock brakes, reverses and
    stops), the park's speed bounds, rate limits, jackknife stops; an estimator and a
    car-like tractor in the same blocks run step_into, each lane switching between the
    two at any sample.
    """
    monkeypatch.setattr(_lanes, "LANES", 8)
    configs = _strategy_grid()
    a = simulate_batch(configs, threads=threads, engine="scalar")
    b = simulate_batch(configs, threads=threads, engine="lanes")
    for i in range(len(configs)):
        assert _same(a.metrics[i], b.metrics[i]), (i, a.metrics[i], b.metrics[i])
    assert _same(a.max_joint_angles, b.max_joint_angles)
    assert np.array_equal(a.final_state, b.final_state)
    col = {k: a.metrics[:, nt.engine.batch.METRICS.index(k)] for k in nt.engine.batch.METRICS}
    safe = np.array([c.strategy == "safe" for c in configs])
    for strategy in (safe, ~safe):  # parked (reversed) directly, and after an approach
        assert (col["park_time"][strategy] == 0.0).any() and (
            col["park_time"][strategy] > 1.0
        ).any()
    assert {0.0, 1.0} <= set(col["docked"][~safe])  # stopped at the goal, and still reversing
    assert {0.0, 1.0} <= set(col["stopped_on_jackknife"])


LANES_PLAIN = """
import json, sys
import ntrailer as nt
from ntrailer.engine.batch import simulate_batch
cs = [nt.RunConfig(duration=0.2, initial=(1.0, 0.5, 0.1, 0.0, -0.1, 0.05)),
      nt.RunConfig(duration=0.2, initial=(-1.0, 1.0, 0.0, 0.0, 0.0, 0.0), strategy="safe")]
b = simulate_batch(cs, engine="lanes", threads=2)
print(json.dumps(b.metrics.tolist()))
"""


def test_the_lanes_run_as_plain_python_with_the_jit_disabled():
    """``NUMBA_DISABLE_JIT=1``: the lanes' twins are the plain functions; the same rows."""
    import json
    import os
    import subprocess
    import sys

    env = {**os.environ, "NUMBA_DISABLE_JIT": "1"}
    out = subprocess.run(
        [sys.executable, "-c", LANES_PLAIN],
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
        check=True,
    )
    plain = np.array(json.loads(out.stdout), dtype=float)
    cs = [
        nt.RunConfig(duration=0.2, initial=(1.0, 0.5, 0.1, 0.0, -0.1, 0.05)),
        nt.RunConfig(duration=0.2, initial=(-1.0, 1.0, 0.0, 0.0, 0.0, 0.0), strategy="safe"),
    ]
    compiled = simulate_batch(cs, engine="lanes", threads=2).metrics
    both = np.isnan(plain) & np.isnan(compiled)
    assert np.allclose(np.where(both, 0, plain), np.where(both, 0, compiled), rtol=0, atol=1e-12)


def test_each_block_gets_the_kernel_that_compiles_only_what_it_needs():
    """Paper's law alone: the plain block; safe and dock: the lanes' own step, without
    ``step_into`` (so a first sweep of them does not compile it); else the generic block."""
    from ntrailer.engine.batch import block_kernels

    kinds = [
        dict(),
        dict(strategy="safe"),
        dict(strategy="dock"),
        dict(estimator="paper", slip="paper"),
        dict(strategy="dock", **CAR),
    ]
    P = np.stack([controller_params(nt.RunConfig(**kw)).P for kw in kinds])
    spans = [(0, 1), (1, 2), (2, 3), (3, 4), (4, 5), (0, 3), (1, 4)]
    got = block_kernels(P, spans)
    want = [_lanes.run_law_block] + [_lanes.run_lane_stepped_block] * 2 + [_lanes.run_block] * 2
    assert got == want + [_lanes.run_lane_stepped_block, _lanes.run_block]
    own = _lanes.run_lane_stepped_block.py_func
    assert own.__globals__["FALLBACK"] is False and _lanes.FALLBACK is True
    assert own.__code__ is _lanes.run_block.py_func.__code__  # the same source, compiled apart

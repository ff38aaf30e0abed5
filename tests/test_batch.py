"""Issue 5: the batch engine equals single runs; `ntrailer sweep`, locally and on Dask."""

import csv
import json
import math
from functools import partial

import numpy as np
import pytest

import ntrailer as nt
from ntrailer.cli import main
from ntrailer.engine.batch import simulate_batch
from ntrailer.study.sweep import parse_box, parse_grid, parse_params, plan_sweep, run_sweep

MIXED = [
    dict(initial=(1.0, 0.5, 0, 0, 0, 0)),
    dict(initial=(-1.0, 1.0, 0, 0, 0, 0), slip="paper", estimator="model"),
    dict(initial=(0.7, -0.8, 0.3, 0.2, 0.1, 0.0), slip="paper", estimator="paper"),
    dict(slip="sine:0.5,0.2,2,0.3", estimator="model", kz=30.0, law="normalized"),
    dict(u_max=0.5, w_max=1.0, du_max=2.0, dw_max=4.0, saturation="clip"),
    dict(initial=(-1.2, 0.4, 3.0, 3.0, 3.0, 3.0), u_max=0.6, w_max=2.0, substeps=1),
    dict(goal=(0.5, -0.3, 1.0), slip="step:0.3,0.2,0.1", estimator="model"),
    dict(open_loop=(0.3, -0.4), vehicle=nt.Vehicle.uniform(3, [0.2, 0.3, 0.4], [0.0, 0.1, -0.2])),
    dict(
        vehicle=nt.Vehicle.uniform(3, [0.3, 0.2, 0.5], [0.2, -0.15, 0.3]),
        initial=(1.5, 1.0, 0, 0, 0, 0),
        slip="pulse:0.5,0.9,0.3,-0.2",
        estimator="paper",
    ),
    dict(initial=(-1, 1, 0, 0, 0, 0), beta_max=[2.0, 1.0, 2.5], stop_on_jackknife=True),
]


def test_batch_equals_single_runs():
    configs = [nt.RunConfig(duration=3.0, **kw) for kw in MIXED]
    batch = simulate_batch(configs, record=True, threads=2)
    for i, cfg in enumerate(configs):
        r = nt.simulate(cfg)
        k = len(r.t)
        np.testing.assert_allclose(batch.states[i, :k], r.state, rtol=0, atol=1e-9, err_msg=str(i))
        np.testing.assert_allclose(batch.inputs[i, : k - 1], r.tractor_input, rtol=0, atol=1e-9)
        s, b = r.summary, batch.summary(i)
        for key in (
            "final_position_error",
            "final_heading_error",
            "max_joint_angle",
            "max_abs_u0",
            "max_abs_w0",
        ):
            assert b[key] == pytest.approx(s[key], abs=1e-9), (i, key)
        assert b["settling_time"] == s["settling_time"], i
        assert (b["jackknife"] is None) == (s["jackknife"] is None), i
        if s["jackknife"]:
            assert b["jackknife"]["time"] == pytest.approx(s["jackknife"]["time"])
            assert b["jackknife"]["joint"] == s["jackknife"]["joint"]
        assert b["stopped_on_jackknife"] == s["stopped_on_jackknife"]


@pytest.mark.parametrize("n", [0, 1, 5])
def test_batch_other_trailer_counts(n):
    veh = nt.Vehicle.uniform(n, 0.3, 0.2)
    configs = [
        nt.RunConfig(
            vehicle=veh,
            initial=(1.0, y, *(0.0,) * (n + 1)),
            duration=2.0,
            slip="paper",
            estimator="model",
        )
        for y in (-0.5, 0.5)
    ]
    if n == 0:
        configs = [c.replace(open_loop=(0.4, 0.6)) for c in configs]
    batch = simulate_batch(configs, record=True)
    for i, cfg in enumerate(configs):
        np.testing.assert_allclose(batch.states[i], nt.simulate(cfg).state, atol=1e-9)


def _ramp(t):
    return 0.0, 0.05 * t


def _steps(t):
    return (0.2, 0.1) if 0.4 <= t < 0.9 else (0.0, 0.0)


_steps.piecewise_constant = True

EVERY_FEATURE = [
    dict(slip="paper", estimator="model"),
    dict(slip="sine:0.5,0.2,1", estimator="paper"),
    dict(noise=(0.0005, 0.005), seed=3, estimator="model", slip="paper", kz=30.0),
    dict(noise=(0.001, 0.01), seed=4, estimator="paper"),
    dict(delay=3, estimator="model", slip="paper"),
    dict(delay=2, noise=(0.0005, 0.005), seed=5, estimator="model"),
    dict(slip=_ramp, estimator="model"),
    dict(slip=_steps, estimator="paper"),
    dict(estimator="none", slip="step:0.2,0.3,0.0"),
    dict(initial=(-1.0, 1.0, 0, 0, 0, 0), strategy="safe"),
    dict(initial=(-1.0, 1.0, 0, 0, 0, 0), strategy="safe", noise=(0.0005, 0.005), seed=6),
    dict(initial=(0.5, 1.5, 0, 0, 0, 0), strategy="safe", u_max=0.5, w_max=2.0, delay=1),
    dict(open_loop=lambda t: (0.3 * np.sin(t), 0.2)),
]


@pytest.mark.parametrize("substeps", [1, 3])
def test_batch_equals_single_runs_for_every_feature(substeps):
    """Noise (seeded), delay, sub-steps, callables, every estimator, both strategies."""
    configs = [nt.RunConfig(duration=3.0, substeps=substeps, **kw) for kw in EVERY_FEATURE]
    batch = simulate_batch(configs, record=True, threads=2)
    for i, cfg in enumerate(configs):
        r = nt.simulate(cfg)
        k = len(r.t)
        # the same compiled step on a thread of the pool and on the caller's: the same bits
        np.testing.assert_array_equal(batch.states[i, :k], r.state, err_msg=str(i))
        np.testing.assert_array_equal(batch.inputs[i, : k - 1], r.tractor_input)
        np.testing.assert_allclose(batch.states[i, :k], r.state, rtol=0, atol=1e-9)
        assert batch.summary(i) == r.summary
        if cfg.noisy:
            np.testing.assert_array_equal(batch.measured[i, : k - 1], r.measured_state)


def test_batch_refuses_mixed_shapes():
    with pytest.raises(ValueError, match="same trailers, dt, duration, substeps and record_stride"):
        simulate_batch([nt.RunConfig(), nt.RunConfig(dt=0.002)])
    with pytest.raises(ValueError, match="record_stride = 4; the first has .* record_stride = 1"):
        simulate_batch([nt.RunConfig(), nt.RunConfig(record_stride=4)], record=True)
    with pytest.raises(ValueError, match="at least one run"):
        simulate_batch([])


def test_a_run_that_stops_being_finite_is_a_failed_status_not_nan():
    def bad(t):
        return (math.nan, 1.0) if t > 0.1 else (0.0, 1.0)

    ok = nt.RunConfig(duration=0.5)
    b = simulate_batch([ok, ok.replace(open_loop=bad)])
    good, failed = b.summary(0), b.summary(1)
    assert good["status"] == "ok" and good["failure_time"] is None
    assert failed["status"] == "non_finite"
    assert failed["failure_time"] == pytest.approx(0.102)  # the first sample after t > 0.1
    assert failed["settling_time"] is None
    assert b.failed.tolist() == [False, True]
    # the largest input the config allows (1e6 m/s) passes |q_i| = 1e9 m after 1000 s
    huge = nt.RunConfig(
        vehicle=nt.Vehicle.uniform(0),
        initial=(0, 0, 0),
        open_loop=(0.0, 1e6),
        dt=1.0,
        duration=2000.0,
    )
    s = simulate_batch([huge]).summary(0)
    assert s["status"] == "diverged" and s["failure_time"] == pytest.approx(1001.0)
    with pytest.raises(nt.SimulationError, match="diverged at t = 1001 s"):
        nt.simulate(huge)


def test_threads_do_not_change_results():
    configs = [
        nt.RunConfig(initial=(x, 0.7, 0, 0, 0, 0), duration=1.0) for x in np.linspace(-1, 1, 9)
    ]
    a = simulate_batch(configs, threads=1)
    b = simulate_batch(configs, threads=2)
    np.testing.assert_array_equal(a.metrics, b.metrics)
    np.testing.assert_array_equal(a.final_state, b.final_state)


def test_grid_and_sample_parsing():
    g = parse_grid("x=-2:2:5,y=1|2,theta=0.5", 3)
    assert g == {"x": [-2.0, -1.0, 0.0, 1.0, 2.0], "y": [1.0, 2.0], "theta": [0.5]}
    assert parse_box("x=-2:2,beta_2=-0.5:0.5", 3) == {"x": (-2.0, 2.0), "beta_2": (-0.5, 0.5)}
    assert parse_params(["alpha_u=5|10", "slip_scale=0:1:3"]) == {
        "alpha_u": [5.0, 10.0],
        "slip_scale": [0.0, 0.5, 1.0],
    }


@pytest.mark.parametrize(
    "call, message",
    [
        (lambda: parse_grid("z=1:2:3", 3), "unknown start variable 'z'"),
        (lambda: parse_grid("x=1:2", 3), "give A:B:N"),
        (lambda: parse_grid("x=1:2:0", 3), "give A:B:N"),
        (lambda: parse_grid("x=1:2:3,x=0", 3), "x is given twice"),
        (lambda: parse_grid("x", 3), "'x' is not NAME=VALUES"),
        (lambda: parse_grid("beta_4=0", 3), "unknown start variable 'beta_4'"),
        (lambda: parse_grid("x=a|b", 3), "give A:B:N"),
        (lambda: parse_box("x=2:1", 3), "give LO:HI with LO <= HI"),
        (lambda: parse_box("x=1", 3), "give LO:HI"),
        (lambda: parse_params(["gain=1"]), "unknown parameter 'gain'"),
    ],
)
def test_bad_specs(call, message):
    with pytest.raises(ValueError, match=message):
        call()


def test_plan_rules():
    base = nt.RunConfig(duration=0.5)
    with pytest.raises(ValueError, match="not both"):
        plan_sweep(base, grid={"x": [1.0]}, samples=3, box={"x": (0, 1)})
    with pytest.raises(ValueError, match="needs --box"):
        plan_sweep(base, samples=3)
    with pytest.raises(ValueError, match="slip_scale needs a slip profile other than none"):
        plan_sweep(base, params={"slip_scale": [1.0]})
    with pytest.raises(ValueError, match=r"run 1 \(L = 0\): L_1 = 0 m must be > 0"):
        plan_sweep(base, params={"L": [0.1, 0.0]})
    s = plan_sweep(base, samples=50, box={"x": (-1, 1), "theta": (0, 1)}, seed=3)
    assert s.rows.shape == (50, 2) and s.rows[:, 0].min() >= -1 and s.rows[:, 1].max() <= 1
    again = plan_sweep(base, samples=50, box={"x": (-1, 1), "theta": (0, 1)}, seed=3)
    np.testing.assert_array_equal(s.rows, again.rows)
    grid = plan_sweep(base, grid={"x": [1.0, 2.0], "beta_1": [0.5]}, params={"alpha_u": [5, 10]})
    assert grid.rows.shape == (4, 3)
    cfg = grid.config(3)
    assert cfg.initial[:2] == (2.0, 0.5) and cfg.gains.alpha_u == 10.0
    assert cfg.initial[2] - cfg.initial[3] == pytest.approx(0.5)


def _read(folder):
    with open(folder / "runs.csv") as f:
        rows = list(csv.DictReader(f))
    return rows, json.loads((folder / "summary.json").read_text())


def test_sweep_outputs_agree(tmp_path, capsys):
    out = tmp_path / "sw"
    code = main(
        [
            "sweep",
            "--out",
            str(out),
            "--grid",
            "x=-1.5:1.5:5,y=-1:1:3,theta=0|1.5708",
            "--duration",
            "4",
            "--chunk",
            "7",
            "-q",
        ]
    )
    assert code == 0, capsys.readouterr().err
    rows, summary = _read(out)
    assert len(rows) == 5 * 3 * 2 == summary["runs"]
    conv = sum(r["converged"] == "true" for r in rows)
    clean = sum(r["clean"] == "true" for r in rows)
    jack = sum(r["jackknife"] == "true" for r in rows)
    assert summary["counts"]["converged"] == conv
    assert summary["counts"]["clean"] == clean
    assert summary["counts"]["jackknifed"] == jack
    assert summary["converged_share"] == pytest.approx(conv / len(rows))
    assert summary["clean_share"] == pytest.approx(clean / len(rows))
    # a row equals the single run of the same start
    r = rows[7]
    single = nt.simulate(
        initial=(float(r["x"]), float(r["y"]), *(float(r["theta"]),) * 4), duration=4.0
    )
    assert float(r["final_position_error"]) == pytest.approx(
        single.summary["final_position_error"], abs=1e-12
    )
    from PIL import Image

    with Image.open(out / "roa.png") as im:
        assert im.size[0] > 800


def test_workers_one_and_two_identical(tmp_path):
    base = nt.RunConfig(duration=2.0)
    sweep = plan_sweep(
        base, grid={"x": [-1.0, 0.5, 1.0], "y": [-0.5, 0.5]}, params={"alpha_u": [5.0, 10.0]}
    )
    a = run_sweep(sweep, tmp_path / "a", workers=1, chunk=5, progress=False)
    b = run_sweep(sweep, tmp_path / "b", workers=2, chunk=3, progress=False)
    assert (tmp_path / "a" / "runs.csv").read_text() == (tmp_path / "b" / "runs.csv").read_text()
    assert a["counts"] == b["counts"]


def test_dask_local_cluster_gives_identical_results(tmp_path):
    distributed = pytest.importorskip("distributed")
    base = nt.RunConfig(duration=1.0, slip="paper", estimator="model")
    sweep = plan_sweep(base, grid={"x": [-1.0, 1.0], "y": [-0.5, 0.0, 0.5]})
    run_sweep(sweep, tmp_path / "local", chunk=2, progress=False)
    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
    ) as cluster:
        run_sweep(
            sweep, tmp_path / "dask", chunk=2, scheduler=cluster.scheduler_address, progress=False
        )
    assert (tmp_path / "local" / "runs.csv").read_text() == (
        tmp_path / "dask" / "runs.csv"
    ).read_text()


def test_bad_sweep_cli(tmp_path, capsys):
    cases = [
        (["--grid", "q=1"], "unknown start variable 'q'"),
        (["--samples", "5"], "--samples needs --box"),
        (["--samples", "0", "--box", "x=0:1"], "--samples '0' must be >= 1"),
        (["--grid", "x=0", "--param", "alpha_u=-1"], "alpha_u = -1.0 must be a finite number > 0"),
        (["--grid", "x=0", "--scheduler", "tcp://127.0.0.1:1"], "cannot connect"),
    ]
    for flags, message in cases:
        out = tmp_path / "o"
        code = main(["sweep", "--out", str(out), "--duration", "0.1", *flags, "-q"])
        err = capsys.readouterr().err
        assert code == 2, flags
        assert message in err and err.count("\n") == 1, (flags, err)
        assert not out.exists()


def test_calls_are_spread_over_at_most_the_threads_asked_for():
    """``_spread``: every call runs once; one thread is the caller's; an error is raised."""
    import threading
    import time

    from ntrailer.engine.batch import _spread

    for threads in (1, 2, 3):
        seen: list[tuple[int, int]] = []

        def call(i: int, seen: list[tuple[int, int]] = seen) -> None:
            time.sleep(0.002)
            seen.append((i, threading.get_ident()))

        _spread([partial(call, i) for i in range(12)], threads)
        assert sorted(i for i, _ in seen) == list(range(12))
        idents = {t for _, t in seen}
        assert len(idents) <= threads
        assert (idents == {threading.get_ident()}) == (threads == 1)

    ran: list[int] = []

    def fails() -> None:
        raise ValueError("lane 7")

    with pytest.raises(ValueError, match="lane 7"):
        _spread([fails] + [partial(ran.append, i) for i in range(50)], 2)


@pytest.mark.parametrize("threads", [0, -2, 1.5, True, "2", float("nan")])
def test_a_bad_thread_count_is_refused_by_name(threads):
    with pytest.raises(nt.InputError, match=r"^threads = .* must be an integer >= 1"):
        simulate_batch([nt.RunConfig(duration=0.01)], threads=threads)


def test_more_threads_than_numba_allows_are_accepted_and_give_the_same_rows():
    import numba

    c = nt.RunConfig(duration=0.2)
    most = numba.config.NUMBA_NUM_THREADS
    a = simulate_batch([c] * 3, threads=most + 5)
    b = simulate_batch([c] * 3, threads=None)
    np.testing.assert_array_equal(a.metrics, b.metrics)


def test_a_batch_runs_physics_and_planning_runs_in_their_plants_loops_as_simulate_does():
    """simulate_batch gave a MuJoCo run or a dock that plans as it goes to the kinematic
    engine, silently: each now runs as simulate runs it (the others on the engine)."""
    pytest.importorskip("mujoco")
    base = dict(duration=1.0, record_stride=50)
    physics = nt.RunConfig(plant="mujoco", **base)
    kinematic = nt.RunConfig(initial=(1.5, 0.5, 0.0, 0.0, 0.0, 0.0), **base)
    b = simulate_batch([physics, kinematic], record=True)
    for i, c in enumerate((physics, kinematic)):
        alone = nt.simulate(c)
        assert np.array_equal(b.states[i, : len(alone.state)], alone.state), i
        assert np.array_equal(b.inputs[i, : len(alone.tractor_input)], alone.tractor_input), i
        assert np.array_equal(b.final_state[i], alone.state[-1])
        for key in ("status", "settling_time", "max_joint_angle", "final_position_error"):
            assert b.summary(i)[key] == alone.summary[key], (i, key)
    # the MuJoCo run is not the kinematic one (which it was: the engine's)
    engine = simulate_batch([physics.replace(plant="kinematic")], record=True)
    assert not np.array_equal(engine.states[0], b.states[0])


def test_a_batch_of_a_searched_dock_with_no_plan_fails_that_run_as_a_sweep_does():
    pytest.importorskip("casadi")
    pytest.importorskip("shapely")
    from ntrailer.config.run import RunConfig
    from test_search import _boxed

    boxed = RunConfig.from_mapping({**_boxed(), "planner": "search", "duration": 5.0})
    b = simulate_batch([boxed])
    assert b.summary(0)["status"] == "no_plan" and bool(b.failed[0])

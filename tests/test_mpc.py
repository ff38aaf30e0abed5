"""The stage-wise transcription (fatrop against IPOPT) and the receding-horizon dock."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ntrailer.config.run import RunConfig, load_preset

pytest.importorskip("casadi")

from ntrailer.engine.simulate import plant_loop  # noqa: E402
from ntrailer.planning import (
    ocp,  # noqa: E402
    planner,  # noqa: E402
)
from ntrailer.plants.kinematic import KinematicPlant  # noqa: E402

TRUCK = RunConfig.from_mapping(load_preset("truck"))
T_STAR = 27.8  # s: fatrop's time-optimal solution of its truck-trailer task


def _solve(name, config, intervals=20):
    b = planner.plan_bounds(config, 0.9)
    tr = ocp.Transcription(config.vehicle.L, config.vehicle.Lh, b, intervals, 1, name)
    q0 = np.asarray(config.initial, dtype=float)
    T0, z = planner.initial_guesses(config, q0, b.u_max, intervals, b.wheelbase, b.phi_max)[0]
    guess = tr.pack(T0, z, np.zeros((intervals, 2)))
    return tr, tr.solve(np.r_[q0, 0.0, 0.0], tuple(config.goal), guess)


def test_fatrop_finds_ipopts_optimum_on_a_small_task():
    """The same stage-wise NLP: both converge, to minimum times within 0.5 %."""
    task = TRUCK.replace(goal=(-3.0, 0.5, 0.0), duration=40.0)
    _, fat = _solve("fatrop", task)
    tr, ipo = _solve("ipopt", task)
    assert fat.success and ipo.success, (fat.status, ipo.status)
    assert abs(fat.duration - ipo.duration) <= 0.005 * ipo.duration
    # the solution obeys its bounds and ends at the goal, checked from its nodes
    for sol in (fat, ipo):
        z = sol.states
        assert np.abs(z[:, 5]).max() <= 0.9 * 0.2 + 1e-6  # |u_0| within 90 % of u_max
        assert np.abs(sol.inputs[:, 1]).max() <= 0.9 * math.pi / 10 + 1e-6  # dφ/dt
        np.testing.assert_allclose(z[-1, :2], [-3.0, 0.5], atol=1e-6)
        np.testing.assert_allclose(z[-1, 2:5], 0.0, atol=1e-6)


def _docked(run, config):
    """Docked from the recorded states: 1 cm, 1°, every joint within 1°, stopped."""
    q = run["states"][-1]
    xg, yg, thg = config.goal
    beta = np.diff(q[2:])
    u = run["record"][-1, 1]
    return (
        math.hypot(q[0] - xg, q[1] - yg) <= 0.01
        and abs(q[4] - thg) <= math.radians(1.0)
        and np.abs(beta).max() <= math.radians(1.0)
        and u == 0.0
    )


@pytest.fixture
def unhurried(monkeypatch):
    """Solves are never late: the replanning itself, whatever this machine's load (the
    solves' wall times are the benchmark's, bench/bench_planner.py)."""
    from ntrailer.planning import mpc

    monkeypatch.setattr(mpc.RecedingHorizon, "budget_factor", math.inf)


def test_the_mpc_docks_the_truck_through_a_slip_pulse(unhurried):
    """A short task with a pulse of (0.1 rad/s, 0.05 m/s) for 1 s: replanned, docked."""
    cfg = TRUCK.replace(
        planner="mpc",
        goal=(-3.0, 0.5, 0.0),
        duration=35.0,
        slip="pulse:3,4,0.1,0.05",
        estimator="model",
        replan_every=0.5,
    )
    run = plant_loop(cfg, KinematicPlant(cfg.vehicle, cfg.substeps))
    s = run["summary"]
    assert _docked(run, cfg), run["states"][-1]
    assert s["replans"] >= 40 and s["replan_failures"] <= 5
    assert s["solve_time"]["median"] > 0.0


def _missed(reason):
    return [pytest.mark.xfail(reason=reason, strict=True), pytest.mark.study]


# the time-optimal replan from the state just after the pulse (90 % of the limits) already
# arrives later than 1.2 T*: 36.98 s for the pulse at 15 s, 42.07 s at 25 s (docs/dock.md)
LATE_PULSE = _missed("the optimum from the disturbed state arrives after 1.2 T* (docs/dock.md)")
# a slip that acts on a standing train moves it out of the dock's 1 cm, 1 deg within 1 s
# (test_a_constant_slip_moves_a_standing_train_out_of_the_dock): docked cannot hold
CONSTANT = _missed("a constant slip moves the standing train: docked cannot hold to the end")


@pytest.mark.slow
@pytest.mark.parametrize(
    "slip",
    [
        "pulse:5,6,0.1,0.05",
        pytest.param("pulse:15,16,0.1,0.05", marks=LATE_PULSE),
        pytest.param("pulse:25,26,0.1,0.05", marks=LATE_PULSE),
        pytest.param("constant:0.02,0.01", marks=CONSTANT),
        "pulse:0.05,0.2,0.2,0.2",  # eq. 26 scaled to the truck's speed
    ],
)
def test_the_mpc_docks_fatrops_task_under_slip_within_1_2_t_star(slip, unhurried):
    """The issue's slip study at the default period, solves never late (see docs/dock.md)."""
    cfg = TRUCK.replace(planner="mpc", slip=slip, estimator="model")
    run = plant_loop(cfg, KinematicPlant(cfg.vehicle, cfg.substeps))
    assert _docked(run, cfg)
    assert run["summary"]["dock_time"] <= 1.2 * T_STAR


NOISE = (0.0005, 0.005)  # m, rad: the measurement noise
# seed 2 ends its last plan 2 cm short with a joint at 1.5 deg, and stages (docs/dock.md)
END_SHORT = _missed("noise seed 2: the last plan ends 2 cm short, a joint at 1.5 deg")


@pytest.mark.slow
def test_the_mpc_docks_a_short_task_under_noise(unhurried):
    """CI's version of the noise study: goal (-3, 0.5, 0), replanned every 0.5 s."""
    cfg = TRUCK.replace(
        planner="mpc",
        goal=(-3.0, 0.5, 0.0),
        duration=35.0,
        noise=NOISE,
        seed=0,
        replan_every=0.5,
    )
    run = plant_loop(cfg, KinematicPlant(cfg.vehicle, cfg.substeps))
    assert _docked(run, cfg), run["states"][-1]


@pytest.mark.slow
@pytest.mark.study  # about a minute each: run with -m study
@pytest.mark.parametrize("seed", [0, 1, pytest.param(2, marks=END_SHORT)])
def test_the_mpc_docks_fatrops_task_under_noise_within_1_2_t_star(seed, unhurried):
    """0.5 mm and 5 mrad of noise: the replans start from the filtered deviation."""
    cfg = TRUCK.replace(planner="mpc", noise=NOISE, seed=seed)
    run = plant_loop(cfg, KinematicPlant(cfg.vehicle, cfg.substeps))
    assert _docked(run, cfg)
    assert run["summary"]["dock_time"] <= 1.2 * T_STAR


def test_a_constant_slip_moves_a_standing_train_out_of_the_dock():
    """Under eq. (3)'s slip (0.02 rad/s, 0.01 m/s) a train at the goal, straight, with the
    input held at (0, 0), leaves 1 cm and 1 deg within 1 s: no run can end docked."""
    cfg = TRUCK.replace(slip="constant:0.02,0.01")
    plant = KinematicPlant(cfg.vehicle, cfg.substeps)
    xg, yg, thg = cfg.goal
    plant.reset((xg, yg, thg, thg, thg))
    for k in range(int(round(1.0 / cfg.dt))):
        q = np.asarray(plant.advance(k * cfg.dt, (0.0, 0.0), cfg.dt, cfg.slip), dtype=float)
    moved = math.hypot(q[0] - xg, q[1] - yg)
    turned = abs(q[4] - thg)
    assert moved >= 0.0099 and turned >= math.radians(1.1), (moved, turned)


def test_the_controller_replans_in_its_step(unhurried):
    """``Controller(planner="mpc")``: its ``step`` triggers the solves; it drives the plan."""
    import ntrailer as nt

    cfg = TRUCK.replace(planner="mpc", goal=(-3.0, 0.5, 0.0), duration=35.0, replan_every=0.5)
    ctrl = nt.Controller(cfg)
    plant = KinematicPlant(cfg.vehicle, cfg.substeps)
    plant.reset(cfg.initial)
    for k in range(int(3.0 / cfg.dt)):
        w0, u0 = ctrl.step(k * cfg.dt, plant.state())
        plant.advance(k * cfg.dt, (w0, u0), cfg.dt, None)
    assert ctrl.phase == "plan" and ctrl.horizon.replans >= 5
    assert u0 < 0.0  # reversing towards the goal behind it, as the plan says


@pytest.mark.slow
@pytest.mark.study  # 1-2.5 min: a study, run with -m study
def test_the_mpc_docks_fatrops_task_on_the_physics_plant(unhurried):
    """MuJoCo's rigid bodies, wheels with friction 0.2: a plant the plan was not made on."""
    pytest.importorskip("mujoco")
    import ntrailer as nt

    cfg = TRUCK.replace(planner="mpc", plant="mujoco", friction=0.2)
    r = nt.simulate(cfg)
    s = r.summary
    q = np.asarray(r.state)[-1]
    xg, yg, thg = cfg.goal
    assert s["docked"] and s["dock_time"] <= 1.2 * T_STAR
    assert math.hypot(q[0] - xg, q[1] - yg) <= 0.01
    assert s["replans"] >= 100


@pytest.mark.parametrize("trailers", [2, 3])
@pytest.mark.parametrize("to_end", [False, True])
def test_the_compiled_tracking_table_is_casadis_to_round_off(trailers, to_end):
    """mpc.window_table's compiled kernels (ntrailer.planning.tracker) against CasADi's
    step and the numpy recursion: the same reference, gains within 1e-11 of their scale."""
    from ntrailer.planning.mpc import window_table

    base = load_preset("truck")
    if trailers == 3:
        base = {**base, "trailers": 3, "L": [1.1, 0.8, 0.6], "Lh": [0.1, 0.2, 0.15]}
        base["initial"] = [0.0] * 6
    cfg = RunConfig.from_mapping({**base, "planner": "mpc"})
    m = trailers + 3
    rng = np.random.default_rng(trailers)
    T, N = 30.0, 50
    t = np.linspace(0.0, 1.0, N + 1)[:, None]
    q = 0.5 * np.sin(3.0 * t + rng.normal(size=(1, m)))  # smooth nodes, any plan's shape
    z = np.column_stack([q, 0.15 * np.cos(2.0 * t), 0.3 * t])  # u_0, phi
    v = 0.2 * rng.normal(size=(N, 2))
    slip = (0.03, -0.02)
    window = T if to_end else 1.5
    fast, h = window_table(cfg, 0.4, T, z, v, slip, window=window, compiled=True)
    slow, h2 = window_table(cfg, 0.4, T, z, v, slip, window=window, compiled=False)
    assert h == h2 and fast.shape == slow.shape
    assert fast.shape[0] == (N * math.ceil(T / N / 0.01 - 1e-9) + 1 if to_end else 151)
    np.testing.assert_allclose(fast[:, : m + 4], slow[:, : m + 4], rtol=0.0, atol=1e-12)
    gains = slow[:, m + 4 :]
    np.testing.assert_allclose(fast[:, m + 4 :], gains, rtol=0.0, atol=1e-11 * np.abs(gains).max())


def test_the_replans_start_from_a_filtered_deviation():
    """The filter follows an offset (exp(-1 s / 0.3 s) left after 1 s) and averages noise
    (about sqrt(dt / 2 tau) of it, here 0.041) at 1 kHz."""
    from ntrailer.planning.mpc import DEVIATION_FILTER, filter_deviation

    dt, sigma, offset = 0.001, 0.005, 0.02
    rng = np.random.default_rng(3)
    dev = None
    out = []
    for _ in range(2000):
        dev = filter_deviation(dev, offset + sigma * rng.standard_normal(5), dt)
        out.append(dev.copy())
    late = np.array(out[1000:])
    follow = math.exp(-1.0 / DEVIATION_FILTER)  # of the first sample's error, at most
    assert np.abs(late.mean(axis=0) - offset).max() <= follow * 4 * sigma + 0.2 * sigma
    assert late.std(axis=0).max() <= 0.1 * sigma

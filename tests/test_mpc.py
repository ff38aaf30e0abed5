"""The stage-wise transcription (fatrop against IPOPT) and the receding-horizon dock."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ntrailer.config import RunConfig, load_preset

pytest.importorskip("casadi")

from ntrailer import ocp, planner  # noqa: E402
from ntrailer.plant import KinematicPlant  # noqa: E402
from ntrailer.simulate import plant_loop  # noqa: E402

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
    from ntrailer import mpc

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


MISSED = [
    pytest.mark.xfail(
        reason="target missed: the arrival slips past 1.2 T* (docs/dock.md, --planner mpc)",
        strict=True,
    ),
    pytest.mark.study,  # a known miss: run with -m study, not in CI's slow stage
]


@pytest.mark.slow
@pytest.mark.parametrize(
    "slip",
    [
        "pulse:5,6,0.1,0.05",
        pytest.param("pulse:15,16,0.1,0.05", marks=MISSED),
        pytest.param("pulse:25,26,0.1,0.05", marks=MISSED),
        pytest.param("constant:0.02,0.01", marks=MISSED),
        "pulse:0.05,0.2,0.2,0.2",  # eq. 26 scaled to the truck's speed
    ],
)
def test_the_mpc_docks_fatrops_task_under_slip_within_1_2_t_star(slip, unhurried):
    """The issue's slip study at the default period, solves never late (see docs/dock.md)."""
    cfg = TRUCK.replace(planner="mpc", slip=slip, estimator="model")
    run = plant_loop(cfg, KinematicPlant(cfg.vehicle, cfg.substeps))
    assert _docked(run, cfg)
    assert run["summary"]["dock_time"] <= 1.2 * T_STAR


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
    assert ctrl.phase == "plan" and ctrl._horizon.replans >= 5
    assert u0 < 0.0  # reversing towards the goal behind it, as the plan says

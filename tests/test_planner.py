"""The planned dock (``--planner ocp``): the plan, its reference, its tracker, its errors."""

from __future__ import annotations

import math

import numpy as np
import pytest

import ntrailer as nt
from ntrailer.cli import main
from ntrailer.config.run import RunConfig, load_preset

pytest.importorskip("casadi")

from ntrailer.planning import planner  # noqa: E402

T_STAR = 27.8  # s: fatrop's time-optimal solution of its truck-trailer task
TRUCK = RunConfig.from_mapping(load_preset("truck"))


def _dense_inputs(table, m):
    """The reference's tractor input ``(ω_0, u_0)`` per row, from its speed and steering."""
    u, phi = table[:, m], table[:, m + 1]
    return u * np.tan(phi) / 0.4, u


def test_the_planners_model_is_eqs_1_to_4():
    """CasADi's symbolic model against ntrailer's numpy one, at random states."""
    ca = pytest.importorskip("casadi")
    from ntrailer.model.vehicle import state_derivative

    veh = nt.Vehicle((1.1, 0.8, 0.5), (0.1, -0.2, 0.3))
    f = planner._model(ca, veh.L, veh.Lh, 0.4)
    rng = np.random.default_rng(5)
    for _ in range(20):
        q = rng.uniform(-2.0, 2.0, veh.n + 3)
        u, phi, a, dphi = rng.uniform(-1.0, 1.0, 4)
        z = np.r_[q, u, phi]
        got = np.asarray(f(z, [a, dphi])).ravel()
        want = state_derivative(q, (u * math.tan(phi) / 0.4, u), veh)
        np.testing.assert_allclose(got[: veh.n + 3], want, rtol=1e-12, atol=1e-12)
        assert got[-2:] == pytest.approx([a, dphi], abs=0.0)


@pytest.fixture(scope="module")
def fatrop():
    """fatrop's task planned within 90 % of the limits (the preset), with its reference."""
    found = planner.plan(TRUCK)
    table, h = planner.reference_table(found, TRUCK)
    return found, table, h


def test_fatrops_task_planned_at_the_limits_takes_fatrops_time():
    """At 100 % of the limits our transcription finds T* within 3 % of fatrop's 27.8 s."""
    found = planner.plan(TRUCK, margin=1.0)
    assert found.duration == pytest.approx(T_STAR, rel=0.03)
    assert found.cusps == 1  # forward, a cusp, reverse


def test_the_plan_keeps_its_bounds_and_ends_at_the_goal(fatrop):
    found, table, h = fatrop
    m = 5
    assert found.states[0] == pytest.approx(TRUCK.initial, abs=1e-9)
    assert found.states[-1] == pytest.approx([0.0, -2.0] + [math.pi / 2] * 3, abs=1e-7)
    assert abs(found.speed[0]) < 1e-12 and abs(found.speed[-1]) < 1e-9
    tol = 1e-7  # IPOPT's constraint tolerance
    assert np.abs(found.speed).max() <= 0.9 * 0.2 + tol
    assert np.abs(found.steering).max() <= 0.9 * math.pi / 6 + tol
    assert np.abs(found.accel).max() <= 0.9 * 1.0 + tol
    assert np.abs(found.steering_rate).max() <= 0.9 * math.pi / 10 + tol
    # the dense reference obeys the joint bound between the nodes too, and ends docked
    beta = table[:, 2 : m - 1] - table[:, 3:m]
    assert np.abs(beta).max() <= 0.9 * math.pi / 2 + 0.01
    end = table[-1, :m] - np.array([0.0, -2.0] + [math.pi / 2] * 3)
    assert np.abs(end).max() < 1e-3
    assert h <= 0.01 and (table.shape[0] - 1) * h == pytest.approx(found.duration, rel=1e-12)


def test_fatrops_truck_docks_within_one_and_a_half_t_star_within_its_constraints():
    r = nt.simulate(TRUCK)
    s = r.summary
    assert s["docked"] and s["dock_time"] <= 1.5 * T_STAR and s["jackknife"] is None
    assert s["final_position_error"] <= 1e-3 and max(map(abs, s["final_joint_angles"])) < 1e-3
    assert [p["name"] for p in r.phases] == ["plan", "stop"]
    w, u = r.tractor_input.T
    assert np.abs(u).max() <= 0.2 + 1e-12
    assert np.abs(np.diff(u)).max() / TRUCK.dt <= 1.0 + 1e-9
    assert np.abs(w).max() <= np.abs(u).max() * math.tan(math.pi / 6) / 0.4 + 1e-12
    car = r.drive["car_like"]
    assert car["max_abs_steering_angle"] <= math.pi / 6 + 1e-12
    assert car["max_abs_steering_rate"] <= math.pi / 10 * (1 + 1e-9)
    assert np.abs(r.joint_angles).max() < math.pi / 2


def test_the_feedback_holds_the_train_on_a_plan_that_open_loop_loses(fatrop):
    """A start 3 cm and 1° off the plan's: the open-loop input ends far off (computed
    here by numpy), the tracked dock within the docking tolerances."""
    from ntrailer.model.vehicle import state_derivative
    from ntrailer.plants.kinematic import KinematicPlant

    found, table, h = fatrop
    m = 5
    off = np.array([0.0, 0.03, math.radians(1.0), 0.0, 0.0])
    # open loop, by RK4 in numpy with the reference's input held over each pair of rows
    w, u = _dense_inputs(table, m)
    q = np.array(TRUCK.initial) + off
    veh = TRUCK.vehicle
    h = 2 * h
    for k in range(0, table.shape[0] - 1, 2):
        v = (w[k], u[k])
        k1 = state_derivative(q, v, veh)
        k2 = state_derivative(q + h / 2 * k1, v, veh)
        k3 = state_derivative(q + h / 2 * k2, v, veh)
        k4 = state_derivative(q + h * k3, v, veh)
        q = q + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    open_loop_error = math.hypot(q[0], q[1] + 2.0)
    print(f"open loop ends {open_loop_error:.3f} m off")
    assert open_loop_error > 0.05

    class Offset(KinematicPlant):
        def reset(self, q0):
            super().reset(np.asarray(q0) + off)

    cfg = TRUCK.replace(duration=40.0)
    r = nt.simulate(cfg, plant=Offset(cfg.vehicle))
    assert r.summary["final_position_error"] < 0.01 < open_loop_error
    assert r.summary["docked"]


def test_noise_on_the_measurement_is_tolerated():
    r = nt.simulate(TRUCK.replace(noise=(0.0005, 0.005), seed=1))
    assert r.summary["docked"] and r.summary["dock_time"] <= 1.5 * T_STAR


def test_off_the_plan_the_dock_stages_instead():
    """A start 30 cm off the plan's: the dock leaves the plan and stages (still docks)."""
    from ntrailer.plants.kinematic import KinematicPlant

    cfg = TRUCK.replace(goal=(-8.0, 0.0, 0.0), duration=260.0)

    class Offset(KinematicPlant):
        def reset(self, q0):
            super().reset(np.asarray(q0) + np.array([0.0, 0.3, 0.0, 0.0, 0.0]))

    r = nt.simulate(cfg, plant=Offset(cfg.vehicle))
    names = [p["name"] for p in r.phases]
    assert names[0] == "plan" and "reverse" in names and names[-1] == "stop"
    assert r.phases[1]["t"] < 10.0  # left the plan early, not at its end
    assert r.summary["docked"] and np.abs(r.joint_angles).max() < math.pi / 2


def test_the_controller_replans_from_where_it_is_reset():
    ctrl = nt.Controller(TRUCK.replace(goal=(-8.0, 0.0, 0.0), duration=50.0))
    first = ctrl.config.dock_plan[0]
    assert first.states[0] == pytest.approx(TRUCK.initial)
    ctrl.reset([0.5, 0.2, 0.1, 0.1, 0.1])
    again = ctrl.config.dock_plan[0]
    assert again.states[0] == pytest.approx([0.5, 0.2, 0.1, 0.1, 0.1], abs=1e-9)
    assert again.duration != first.duration
    ctrl.step(0.0, [0.5, 0.2, 0.1, 0.1, 0.1])
    assert ctrl.phase == "plan"


def test_a_batch_of_planned_docks_equals_its_single_runs():
    """Plans of different lengths share one padded table in a batch."""
    from ntrailer.engine.batch import simulate_batch

    cfgs = [TRUCK.replace(goal=g, duration=50.0) for g in [(-8.0, 0.0, 0.0), (-8.0, 0.5, 0.0)]]
    batch = simulate_batch(cfgs, threads=1)
    for i, c in enumerate(cfgs):
        s = nt.simulate(c).summary
        assert batch.summary(i)["docked"] == s["docked"] is True
        assert batch.summary(i)["dock_time"] == s["dock_time"]


@pytest.mark.parametrize(
    ("changes", "message"),
    [
        ({"u_max": None}, "planner 'ocp' needs finite u_max and du_max (here inf m/s"),
        ({"planner": "mpc", "u_max": None}, "planner 'mpc' needs finite u_max and du_max"),
        (
            {"planner": "mpc", "wheelbase": None, "steer_max": None, "steer_rate_max": None},
            "planner 'mpc' plans for a car-like tractor",
        ),
        ({"wheelbase": None, "steer_max": None, "steer_rate_max": None}, "car-like tractor"),
        ({"strategy": "safe"}, "it needs strategy 'dock', not 'safe'"),
    ],
)
def test_bad_planner_settings_are_refused_in_one_line(changes, message):
    with pytest.raises(nt.InputError, match=message.replace("(", r"\(")):
        TRUCK.replace(**changes)


def test_without_casadi_the_cli_says_what_to_install(monkeypatch, capsys):
    import importlib.util

    real = importlib.util.find_spec
    monkeypatch.setattr(
        importlib.util, "find_spec", lambda name, *a: None if name == "casadi" else real(name, *a)
    )
    assert main(["simulate", "--preset", "truck"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "pip install 'ntrailer[planner]'" in err


def test_when_no_manoeuvre_is_found_the_dock_stages_and_says_so(monkeypatch, capsys):
    """IPOPT's failure (forced here) is no error: the run stages, the summary says why."""

    def fail(config, *a, **k):
        raise planner.PlanError("no manoeuvre found (forced by the test)")

    monkeypatch.setattr(planner, "plan", fail)
    cfg = TRUCK.replace(goal=(-8.0, 0.0, 0.0), duration=45.0)
    assert cfg.dock_plan is None and "forced by the test" in cfg.plan_failure
    r = nt.simulate(cfg)
    assert [p["name"] for p in r.phases] == ["reverse", "stop"] and r.summary["docked"]
    args = ["simulate", "--preset", "truck", "--goal=-8,0,0", "--duration", "45"]
    assert main(args) == 0
    out = capsys.readouterr().out
    assert "  plan                  none: no manoeuvre found (forced by the test); the dock " in out


def test_the_cli_says_it_plans_and_prints_the_plan(capsys):
    args = ["simulate", "--preset", "truck", "--goal=-8,0,0", "--duration", "50"]
    assert main(args) == 0
    captured = capsys.readouterr()
    assert captured.err == ""  # stderr is no terminal here: planning says nothing
    plan = planner.plan(TRUCK.replace(goal=(-8.0, 0.0, 0.0), duration=50.0))
    line = next(x for x in captured.out.splitlines() if x.startswith("  plan "))
    assert line.startswith(f"  plan                  {plan.duration:.3f} s, 0 cusps, tractor 8")
    docked = next(x for x in captured.out.splitlines() if x.startswith("  docked "))
    assert float(docked.split()[1]) == pytest.approx(plan.duration, abs=0.01)
    assert main([*args, "-q"]) == 0
    assert "planning" not in capsys.readouterr().err


def test_the_plan_docks_the_truck_on_the_physics_plant():
    """A plant it was not designed on: MuJoCo's rigid bodies, wheels with friction 0.2."""
    pytest.importorskip("mujoco")
    r = nt.simulate(TRUCK.replace(plant="mujoco", friction=0.2))
    s = r.summary
    assert s["docked"] and s["dock_time"] <= 1.5 * T_STAR
    assert s["final_position_error"] < 0.005
    assert [p["name"] for p in r.phases] == ["plan", "stop"]

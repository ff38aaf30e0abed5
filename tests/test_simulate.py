"""The sampled-data loop: constraints, integrator order, convergence, V, slip and estimators."""

import math

import numpy as np
import pytest

import ntrailer as nt
from ntrailer.engine.simulate import rk4_step
from ntrailer.model.vehicle import Vehicle, forward_chain

GEOMETRIES = {
    "paper": Vehicle.uniform(3, 0.05, 0.17),
    "mixed": Vehicle.uniform(3, [0.4, 0.25, 0.6], [0.3, -0.2, 0.15]),
    "on-axle": Vehicle.uniform(3, [0.5, 0.3, 0.7], [0.0, 0.0, 0.0]),
}


def _lateral_speeds(result):
    """Lateral velocity of every axle, by central differences of ``axles``."""
    axles, t = result.axles, result.t
    vel = (axles[2:] - axles[:-2]) / (t[2:] - t[:-2])[:, None, None]
    th = result.state[1:-1, 2:]
    normal = np.stack([-np.sin(th), np.cos(th)], axis=-1)
    speed = np.linalg.norm(vel, axis=-1)
    return np.abs(np.sum(vel * normal, axis=-1)), speed


@pytest.mark.parametrize("name", list(GEOMETRIES))
def test_open_loop_axles_move_along_their_headings(name):
    veh = GEOMETRIES[name]

    def steer(t):
        return 0.8 * math.sin(1.3 * t), 0.6 + 0.2 * math.cos(0.7 * t)

    r = nt.simulate(
        vehicle=veh, initial=(0, 0, 0.3, 0.1, -0.2, 0.2), open_loop=steer, duration=3.0, dt=0.0005
    )
    lateral, speed = _lateral_speeds(r)
    assert speed.max() > 0.3  # the vehicle really moves
    # central differences are O(dt^2) accurate: a lateral speed of ~1e-6 m/s is noise
    assert lateral.max() < 1e-4 * max(1.0, speed.max())
    axles, hitches = r.axles, r.hitches
    for i in range(veh.n):
        np.testing.assert_allclose(
            np.linalg.norm(axles[:, i] - hitches[:, i], axis=-1), abs(veh.Lh[i]), atol=1e-12
        )
        np.testing.assert_allclose(
            np.linalg.norm(hitches[:, i] - axles[:, i + 1], axis=-1), veh.L[i], atol=1e-12
        )


def test_open_loop_constant_input_lone_tractor_is_a_circle():
    r = nt.simulate(
        vehicle=Vehicle.uniform(0), initial=(0, 0, 0), open_loop=(0.5, 1.0), duration=2.0, dt=0.01
    )
    t = r.t
    # unicycle from the origin heading 0 with w = 0.5, u = 1: circle of radius 2
    np.testing.assert_allclose(r.state[:, 0], 2.0 * np.sin(0.5 * t), atol=1e-9)
    np.testing.assert_allclose(r.state[:, 1], 2.0 * (1 - np.cos(0.5 * t)), atol=1e-9)
    np.testing.assert_allclose(r.state[:, 2], 0.5 * t, atol=1e-12)


def test_rk4_is_fourth_order():
    veh = GEOMETRIES["mixed"]
    q0 = [0.0, 0.0, 0.3, 0.1, -0.2, 0.4]

    def f(t, q):
        return nt.state_derivative(q, [0.8 * math.cos(t), 0.5], veh).tolist()

    def solve(steps):
        q, h = q0, 2.0 / steps
        for k in range(steps):
            q = rk4_step(f, k * h, q, h)
        return np.array(q)

    ref = solve(2048)
    errors = [np.abs(solve(s) - ref).max() for s in (8, 16, 32, 64)]
    slopes = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    print("RK4 error ratios by step halving:", [round(float(2**s), 2) for s in slopes])
    assert np.all(slopes > 3.7) and np.all(slopes < 4.4)


@pytest.mark.parametrize(
    "kwargs",
    [
        {},
        {"initial": (-1, 1, 0, 0, 0, 0)},
        {"slip": "paper", "estimator": "model"},
        {"slip": "sine:0.5,0.3,2", "estimator": "paper"},
    ],
)
def test_default_substeps_are_converged(kwargs):
    one = nt.simulate(duration=5.0, **kwargs)
    eight = nt.simulate(duration=5.0, substeps=8, **kwargs)
    # one RK4 step per 1 ms sample agrees with eight to a few micrometres
    assert np.abs(one.axles - eight.axles).max() < 1e-5
    assert np.abs(one.state - eight.state).max() < 5e-5


def test_closed_loop_trailer_velocity_equals_command_at_each_sample():
    r = nt.simulate(initial=(-0.8, 0.6, 0.5, 0.4, 0.2, 0.1), duration=3.0)
    veh = r.vehicle
    vn = forward_chain(r.state[:-1], r.tractor_input, veh)[:, -1]
    np.testing.assert_allclose(vn, r.trailer_command, rtol=1e-9, atol=1e-9)
    # and the command is the law of eq. (16) at that sample (no estimator)
    for k in (0, 100, 2500):
        x, y, th = nt.goal_frame(*r.state[k, :2], r.state[k, -1], r.goal)
        assert r.trailer_command[k] == pytest.approx(nt.paper_law(x, y, th), rel=1e-12)


RING = [
    (1.2 * math.cos(a), 1.2 * math.sin(a))
    for a in np.linspace(0, 2 * math.pi, 8, endpoint=False) + 0.3
]


@pytest.mark.parametrize("start", RING)
def test_closed_loop_converges_from_a_ring_of_starts(start):
    th = math.atan2(start[1], start[0]) / 2
    r = nt.simulate(initial=(*start, th, th, th, th), duration=20.0)
    V = r.lyapunov
    # V never increases (sampling lets it creep by at most ~1e-8 relative)
    assert np.all(np.diff(V) <= 1e-6 * V[:-1] + 1e-12)
    assert V[-1] < 1e-50
    s = r.summary
    assert s["final_position_error"] < 0.01
    assert abs(s["final_heading_error"]) < math.radians(3)


def test_any_goal_pose_is_the_origin_problem_moved():
    goal = (2.0, -1.0, math.pi / 3)
    c, s = math.cos(goal[2]), math.sin(goal[2])
    start_local = (-0.7, 0.9, 0.4, 0.3, 0.2, 0.1)
    x, y = start_local[:2]
    start_world = (
        goal[0] + c * x - s * y,
        goal[1] + s * x + c * y,
        *(a + goal[2] for a in start_local[2:]),
    )
    local = nt.simulate(initial=start_local, duration=8.0)
    world = nt.simulate(initial=start_world, goal=goal, duration=8.0)
    np.testing.assert_allclose(world.errors, local.errors, atol=1e-8)
    np.testing.assert_allclose(world.tractor_input, local.tractor_input, rtol=1e-7, atol=1e-7)
    assert world.summary["final_position_error"] < 0.02


def test_mirror_symmetry():
    a = nt.simulate(initial=(0.8, 0.5, 0.3, 0.2, 0.1, 0.0), duration=4.0)
    b = nt.simulate(initial=(0.8, -0.5, -0.3, -0.2, -0.1, -0.0), duration=4.0)
    np.testing.assert_allclose(b.state[:, 0], a.state[:, 0], atol=1e-9)
    np.testing.assert_allclose(b.state[:, 1:], -a.state[:, 1:], atol=1e-9)


def _pulse_runs(estimator):
    base = nt.simulate(duration=3.0)
    run = nt.simulate(duration=3.0, slip="paper", estimator=estimator)
    dev = np.linalg.norm(run.axles[:, -1] - base.axles[:, -1], axis=-1).max()
    return run, dev


def test_model_estimator_matches_the_true_slip_during_the_pulse():
    run, dev = _pulse_runs("model")
    # the estimate at sample k is the slip over sample k-1
    err = np.abs(run.slip_estimate[1:] - run.slip[:-1])
    assert err.max() < 1e-4
    inside = (run.t[:-1] > 0.0505) & (run.t[:-1] < 0.2)
    np.testing.assert_allclose(run.slip_estimate[inside], 1.0, atol=1e-4)
    # no slip: the model estimator sees none
    clean = nt.simulate(duration=1.0, estimator="model")
    assert np.abs(clean.slip_estimate).max() < 1e-9


def test_compensation_shrinks_the_deviation_and_paper_estimator_is_reported():
    _, dev_none = _pulse_runs("none")
    run_model, dev_model = _pulse_runs("model")
    run_paper, dev_paper = _pulse_runs("paper")
    inside = (run_paper.t[:-1] > 0.0505) & (run_paper.t[:-1] < 0.2)
    paper_err = np.abs(run_paper.slip_estimate[inside] - 1.0).max(axis=0)
    paper_idle = np.abs(run_paper.slip_estimate[run_paper.t[:-1] > 0.3]).max(axis=0)
    print(
        f"\nmax deviation of the last trailer from the slip-free path (paper pulse, 3 s):"
        f"\n  no estimator    {dev_none * 1000:.2f} mm"
        f"\n  model estimator {dev_model * 1000:.2f} mm"
        f"\n  paper estimator {dev_paper * 1000:.2f} mm"
        f"\n  paper estimator error during the pulse (w, u): {paper_err[0]:.3f} rad/s, "
        f"{paper_err[1]:.4f} m/s; reads {paper_idle[0]:.4f} rad/s, {paper_idle[1]:.5f} m/s "
        f"of 'slip' after it from the within-sample drift"
    )
    assert dev_model < 0.2 * dev_none
    assert dev_paper < 0.2 * dev_none
    # the paper's estimator mistakes the drift within a sample for slip; the model's does not
    assert paper_idle[0] > 1e-3
    assert np.abs(run_model.slip_estimate[run_model.t[:-1] > 0.3]).max() < 1e-9


def test_open_loop_on_axle_works_but_closed_loop_is_refused():
    veh = GEOMETRIES["on-axle"]
    r = nt.simulate(vehicle=veh, open_loop=(0.2, 0.5), duration=1.0)
    assert np.isfinite(r.state).all()
    with pytest.raises(ValueError, match=r"Lh_1 = 0 \(on-axle hitch\)"):
        nt.simulate(vehicle=veh, duration=1.0)


def test_jackknife_is_flagged_for_a_folding_start():
    r = nt.simulate(initial=(-1, 1, 0, 0, 0, 0), duration=2.0)
    jk = r.summary["jackknife"]
    beta = np.abs(r.joint_angles)
    k = int(np.flatnonzero((beta > math.pi / 2).any(axis=1))[0])
    assert jk["time"] == pytest.approx(r.t[k])
    assert abs(jk["angle"]) > math.pi / 2
    assert r.summary["max_joint_angle"] > 3.0
    assert nt.simulate(duration=2.0).summary["jackknife"] is None


def test_settling_time_definition():
    r = nt.simulate(duration=20.0)
    ts = r.summary["settling_time"]
    e = r.errors
    ok = (np.hypot(e[:, 0], e[:, 1]) <= 0.01) & (np.abs(e[:, 2]) <= math.radians(1))
    k = int(round(ts / 1e-3))
    assert ok[k:].all() and not ok[k - 1]
    assert nt.simulate(duration=2.0).summary["settling_time"] is None


def test_result_is_immutable_and_round_trips(tmp_path):
    r = nt.simulate(duration=0.5, slip="paper", estimator="paper")
    with pytest.raises(ValueError):
        r.state[0, 0] = 1.0
    path = tmp_path / "r.json"
    r.to_json(path)
    back = nt.Result.from_json(path)
    np.testing.assert_array_equal(back.state, r.state)
    np.testing.assert_array_equal(back.slip_estimate, r.slip_estimate)
    assert back.summary == r.summary
    rerun = nt.simulate(nt.RunConfig.from_mapping(back.config))
    np.testing.assert_array_equal(rerun.state, r.state)


class _InfinitePlant:
    """A plant whose state holds +inf and -inf at once after its first sample."""

    def reset(self, q0):
        self.q = np.array(q0, dtype=float)

    def state(self):
        return self.q.copy()

    def advance(self, t, v0, dt, slip):
        self.q = np.array([math.inf, -math.inf, 1e300, -1e300, 0.0, 0.0])
        return self.q.copy()


def test_the_finiteness_check_cannot_crash_on_plus_and_minus_inf():
    """math.fsum raised on +inf with -inf and on huge values; the check now cannot."""
    with pytest.raises(nt.SimulationError, match="stopped being finite at t = 0.001 s"):
        nt.simulate(plant=_InfinitePlant(), duration=0.01)


# --- record_stride: every K-th sample recorded, the summary from every sample ---------------


@pytest.mark.parametrize(
    "changes",
    [
        {"duration": 2.0},
        {"duration": 2.0, "noise": (0.01, 0.01), "delay": 3, "estimator": "model"},
        {"duration": 3.0, "strategy": "safe", "initial": (0.5, 1.0, 0.3, 0.3, 0.3, 0.3)},
    ],
    ids=["default", "noisy", "phases"],
)
@pytest.mark.parametrize("stride", [1, 7, 100, 5000])
def test_a_strided_run_records_the_rows_of_the_full_run(changes, stride):
    full = nt.simulate(**changes)
    r = nt.simulate(record_stride=stride, **changes)
    steps = len(full.t) - 1
    ks = np.r_[np.arange(0, steps, stride), steps]
    assert r.record_stride == stride
    np.testing.assert_array_equal(r.state, full.state[ks])
    np.testing.assert_array_equal(r.state[-1], full.state[-1])
    np.testing.assert_allclose(r.t, full.t[ks], rtol=0, atol=1e-12)
    for name in ("tractor_input", "tractor_command", "trailer_command", "slip"):
        np.testing.assert_array_equal(getattr(r, name), getattr(full, name)[ks[:-1]])
    np.testing.assert_array_equal(r.slip_estimate, full.slip_estimate[ks[:-1]])
    if full.measured_state is not None:
        np.testing.assert_array_equal(r.measured_state, full.measured_state[ks[:-1]])
    assert r.summary == full.summary
    assert len(r.state) == len(r.tractor_input) + 1
    assert [p["name"] for p in r.phases] == [p["name"] for p in full.phases]


def test_a_strided_run_stopped_on_a_jackknife_ends_on_its_stop():
    kw = {"duration": 5.0, "initial": (-1, 1, 0, 0, 0, 0), "stop_on_jackknife": True}
    full = nt.simulate(**kw)
    r = nt.simulate(record_stride=300, **kw)
    assert full.summary["stopped_on_jackknife"] and r.summary == full.summary
    np.testing.assert_array_equal(r.state[-1], full.state[-1])
    assert r.t[-1] == pytest.approx(full.t[-1])


def test_a_python_plant_honours_the_record_stride():
    from ntrailer.plants.kinematic import KinematicPlant

    config = nt.RunConfig(duration=1.0)
    full = nt.simulate(config, plant=KinematicPlant(config.vehicle))
    r = nt.simulate(config, plant=KinematicPlant(config.vehicle), record_stride=30)
    ks = np.r_[np.arange(0, 1000, 30), 1000]
    np.testing.assert_array_equal(r.state, full.state[ks])
    np.testing.assert_array_equal(r.tractor_input, full.tractor_input[ks[:-1]])
    assert r.summary == full.summary and r.record_stride == 30


@pytest.mark.parametrize("bad", [0, -1, 1.5, True, "2"])
def test_a_bad_record_stride_is_refused(bad):
    with pytest.raises(nt.InputError, match="record_stride"):
        nt.simulate(duration=0.1, record_stride=bad)


def test_a_strided_follow_run_keeps_the_tracking_errors_of_every_sample():
    """The engine accounts for the tracking errors at every sample, whatever the stride."""
    from pathlib import Path

    from ntrailer.model.path import load_path, tracking_metrics
    from ntrailer.plants.kinematic import KinematicPlant

    path = Path(__file__).resolve().parents[1] / "examples" / "paths" / "arc.csv"
    config = nt.RunConfig(
        strategy="follow", path=str(path), duration=6.0, u_max=0.5, w_max=4.0, initial=(0.0,) * 6
    )
    full = nt.simulate(config)
    strided = nt.simulate(config, record_stride=250)
    assert strided.summary == full.summary
    # the errors of the full run's states, computed here the vectorised way (path.py)
    expected = tracking_metrics(load_path(path), full.state)
    for key, value in expected.items():
        assert full.summary[key] == pytest.approx(value, rel=1e-9, abs=1e-15)
    assert 1e-5 < full.summary["tracking_error_max"] < 0.02
    # a strided run's own states would give other errors: the summary is not theirs
    assert tracking_metrics(load_path(path), strided.state) != expected
    # a plant driven from Python accounts for them the same way
    python = nt.simulate(config, plant=KinematicPlant(config.vehicle), record_stride=250)
    for key in expected:
        assert python.summary[key] == pytest.approx(full.summary[key], rel=1e-12)
    # other strategies carry no tracking errors
    assert "tracking_error_rms" not in nt.simulate(duration=0.1).summary

"""The Gym env's expert with the receding-horizon dock (``planner="mpc"``) on the truck task.

Every check is computed from the env's own states: the true state at the episode's end
against the goal, within the env's success tolerances (1 cm, 1 degree; with
``success="docked"`` every joint within 1 degree too).
"""

import math

import numpy as np
import pytest

gym = pytest.importorskip("gymnasium", reason="the gym extra (pip install 'ntrailer[gym]')")
pytest.importorskip("casadi", reason="the planner extra (pip install 'ntrailer[planner]')")

import ntrailer as nt  # noqa: E402
from ntrailer.config.run import load_preset  # noqa: E402
from ntrailer.envs import ExpertPolicy, ParkingEnv, ParkingVectorEnv  # noqa: E402

DRIVE = ("wheelbase", "steer_max", "steer_rate_max")
POSITION_TOL = 0.01  # m: the env's success tolerance on the last trailer (docs/gym.md)
ANGLE_TOL = math.radians(1.0)  # rad: on its heading and, with success="docked", every joint
T_STAR = 27.8  # s: fatrop's time-optimal solution of the truck task (tests/test_mpc.py)
SECOND_START = (0.5, 0.5, 0.0, 0.0, 0.0)  # the truck's mpc docks from here in simulate too
EVERY = 0.5  # s: replan_every of the short tests (the CLI's `--replan-every 0.5`)


def truck(**options):
    """The truck preset's keys for the env, and its steering for the expert."""
    keys = load_preset("truck")
    drive = {k: keys.pop(k) for k in DRIVE}
    keys.pop("planner")  # the expert's (the env refuses a planner: it needs the steering)
    return {**keys, **options}, drive


@pytest.fixture
def unhurried(monkeypatch):
    """Solves are never late: the replanning itself, whatever this machine's load (as in
    tests/test_mpc.py; the solves' wall times are the benchmark's)."""
    from ntrailer.planning import mpc

    monkeypatch.setattr(mpc.RecedingHorizon, "budget_factor", math.inf)


def errors(q, goal):
    """From a true state: the last trailer's distance (m) and heading error (rad) to the
    goal, and the largest |β_i| (rad)."""
    xg, yg, thg = goal
    heading = (q[-1] - thg + math.pi) % (2.0 * math.pi) - math.pi
    return math.hypot(q[0] - xg, q[1] - yg), abs(heading), float(np.abs(np.diff(q[2:])).max())


def assert_docked(info, q, goal, docked=True):
    """Ended in success, and the state says so within the tolerances."""
    assert info["is_success"] and not info["jackknife"], info
    pos, head, beta = errors(q, goal)
    assert pos <= POSITION_TOL and head <= ANGLE_TOL, (pos, head)
    if docked:
        assert beta <= ANGLE_TOL, beta


def episode(env, expert, **reset):
    """One episode to its end: (info, true state at the end, terminated)."""
    obs, info = env.reset(**reset)
    while True:
        obs, _, terminated, truncated, info = env.step(expert(obs))
        if terminated or truncated:
            return info, env.unwrapped.true_state, terminated


def replan_times(horizon):
    """The times (s) of the plans taken: the first from the start, then the replans."""
    return np.array([t for t, _ in horizon.history])


def test_the_mpc_expert_docks_the_truck_and_plans_again_after_a_reset(unhurried):
    """Two episodes from two starts: each docks, each on a plan made from its own start."""
    keys, drive = truck(start="initial", success="docked")
    env = ParkingEnv(**keys)
    expert = ExpertPolicy(env, planner="mpc", replan_every=EVERY, **drive)
    ctrl = expert.controllers[0]
    step = env.options.control_period * env.config.dt
    assert ctrl.config.dt == step == 0.01  # the controller's period is the env's step
    goal = env.config.goal
    horizons = []
    for start, reset in (
        (keys["initial"], {}),
        (SECOND_START, {"options": {"initial": SECOND_START}}),
    ):
        info, q, terminated = episode(env, expert, **reset)
        assert terminated
        assert_docked(info, q, goal)
        assert info["time"] <= 1.2 * T_STAR  # the target, as simulate's
        h = ctrl.horizon
        # the first plan is the one made from this episode's start, at its time 0
        t0, nodes = h.history[0]
        assert t0 == 0.0
        np.testing.assert_allclose(nodes[0], start, atol=1e-9)
        # then it replanned every replan_every s, on the env's steps, to the last 5 s
        t = replan_times(h)
        assert h.replans >= 40 and h.failures <= 5 and not h.staged, h.summary()
        gaps = np.diff(t) / EVERY
        np.testing.assert_allclose(gaps, np.round(gaps), atol=1e-9)
        np.testing.assert_allclose(t / step, np.round(t / step), atol=1e-6)
        assert t[-1] >= info["time"] - 5.0 - 2 * EVERY
        horizons.append(h)
    assert horizons[0] is not horizons[1]  # the reset planned again, in a new horizon


def test_the_vector_envs_expert_runs_one_receding_horizon_per_env(unhurried):
    """Env 1 restarts 0.5 s after env 0: its controller plans on its own clock, and both
    episodes, from the same start, are the same and dock."""
    keys, drive = truck(start="initial", success="docked")
    venv = ParkingVectorEnv(num_envs=2, threads=1, **keys)
    expert = ExpertPolicy(venv, planner="mpc", replan_every=EVERY, **drive)
    a, b = expert.controllers
    assert a is not b
    obs, _ = venv.reset(seed=0)
    for _ in range(50):
        obs, *_ = venv.step(expert(obs))
    obs, _ = venv.reset(options={"reset_mask": np.array([False, True])})
    ended = {}
    while len(ended) < 2:
        obs, _, terminated, truncated, info = venv.step(expert(obs))
        for i in np.flatnonzero(terminated | truncated):
            if int(i) not in ended:
                ctrl = expert.controllers[i]
                ended[int(i)] = (
                    bool(terminated[i]),
                    {k: info[k][i] for k in ("is_success", "jackknife", "time")},
                    venv.true_state[i],
                    ctrl.horizon,
                )
    goal = venv.config.goal
    for i in (0, 1):
        term, info, q, h = ended[i]
        assert term
        assert_docked(info, q, goal)
        assert h.history[0][0] == 0.0 and h.replans >= 40 and not h.staged
    assert ended[0][3] is not ended[1][3]  # each env its own horizon
    # the same episode on each env's own clock: the same plans, the same end
    assert ended[0][1]["time"] == ended[1][1]["time"]
    np.testing.assert_allclose(ended[0][2], ended[1][2], atol=1e-9)
    np.testing.assert_allclose(replan_times(ended[0][3]), replan_times(ended[1][3]), atol=1e-9)


@pytest.mark.slow
def test_the_mpc_expert_docks_the_truck_as_simulate_does(unhurried):
    """The default period (a replan every 0.1 s): the env's episode ends in success within
    0.1 s of the time `ntrailer simulate --preset truck --planner mpc` settles (1 cm, 1 deg)."""
    keys, drive = truck(start="initial")
    env = ParkingEnv(**keys)
    expert = ExpertPolicy(env, planner="mpc", **drive)
    info, q, terminated = episode(env, expert)
    assert terminated
    assert_docked(info, q, env.config.goal, docked=False)
    assert expert.controllers[0].horizon.replans >= 200
    run = nt.simulate(nt.RunConfig.from_mapping({**load_preset("truck"), "planner": "mpc"}))
    s = run.summary
    assert s["docked"] and s["replans"] >= 200
    assert abs(info["time"] - s["settling_time"]) <= 0.1, (info["time"], s["settling_time"])


def one_line(call, match):
    with pytest.raises(nt.InputError, match=match) as err:
        call()
    assert "\n" not in str(err.value)
    return str(err.value)


def test_what_the_mpc_expert_cannot_do_is_said_in_one_line():
    keys, drive = truck(start="initial")
    env = ParkingEnv(**keys)
    # the env refuses the truck preset's steering and planner, and says where they go
    message = one_line(
        lambda: ParkingEnv(**load_preset("truck")), "steer_max, steer_rate_max, planner = 'ocp'"
    )
    assert "ExpertPolicy(env, planner='ocp'" in message
    one_line(lambda: ParkingEnv(planner="mpc", **keys), "planner = 'mpc' is set")
    # the expert without its steering
    one_line(
        lambda: ExpertPolicy(env, planner="mpc"),
        "ExpertPolicy: planner 'mpc' plans for a car-like tractor",
    )
    # vehicles and limits the planned dock refuses
    bent = ParkingEnv(**{**keys, "Lh": [0.1, -0.2], "strategy": "paper"})  # the paper's law
    one_line(
        lambda: ExpertPolicy(bent, strategy="dock", planner="mpc", **drive),
        "strategy 'dock' needs every Lh_i > 0, but Lh_2 = -0.2",
    )
    free = ParkingEnv(**{**keys, "du_max": None})
    one_line(
        lambda: ExpertPolicy(free, planner="mpc", **drive),
        "planner 'mpc' needs finite u_max and du_max",
    )
    one_line(
        lambda: ExpertPolicy(env, planner="mpc", strategy="safe", **drive),
        "needs strategy 'dock'",
    )
    # a start the plan takes longer from than the episode lasts: at the expert's making
    # (it plans from the configured initial), and at an episode's start, naming it
    short = ParkingEnv(**{**keys, "duration": 30.0})
    one_line(
        lambda: ExpertPolicy(short, planner="mpc", **drive),
        r"ExpertPolicy: start \(0, 0, 0, 0, 0\): no plan within the run: the manoeuvre found "
        r"takes 31\.\d+ s, longer than duration = 30 s",
    )
    expert = ExpertPolicy(env, planner="mpc", **drive)
    for start, message in (
        ([30.0, 0.0, 0.0, 0.0, 0.0], r"planner 'mpc': the goal .* is 1\d\d s away at least"),
        ([-1.23, -0.78, 1.67, 1.67, 1.67], r"no plan within the run: the manoeuvre found takes"),
    ):
        obs, _ = env.reset(options={"initial": start})
        shown = ", ".join(f"{v:.4g}" for v in start)
        one_line(lambda o=obs: expert(o), rf"ExpertPolicy: env 0's start \({shown}\): {message}")


def test_the_gym_pages_mpc_example_prints_what_it_says(unhurried, capsys):
    """docs/gym.md's receding-horizon example runs and prints its comment's lines."""
    import re
    from pathlib import Path

    text = (Path(__file__).resolve().parents[1] / "docs" / "gym.md").read_text(encoding="utf-8")
    (block,) = [b for b in re.findall(r"```python\n(.*?)```", text, re.S) if "mpc" in b]
    exec(compile(block, "docs/gym.md", "exec"), {})
    printed = capsys.readouterr().out.splitlines()
    assert printed == re.findall(r"^# (True .*)$", block, re.M)
    assert len(printed) == 2 and all(line.startswith("True ") for line in printed)

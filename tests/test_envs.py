"""The Gymnasium environments: API, seeding, reward, vector env, expert, bad options."""

import importlib.util
import math
import subprocess
import sys
import time
import warnings
from pathlib import Path

import numpy as np
import pytest

gym = pytest.importorskip("gymnasium", reason="the gym extra (pip install 'ntrailer[gym]')")

import ntrailer as nt  # noqa: E402
from ntrailer.envs import (  # noqa: E402
    ENV_ID,
    ExpertPolicy,
    ParkingEnv,
    ParkingVectorEnv,
    compute_reward,
)
from ntrailer.plants.kinematic import KinematicPlant  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
ONE = {"trailers": 1, "L": 0.3, "Lh": 0.2}
GEOMETRY = {0: {"trailers": 0}, 1: ONE, 3: {"trailers": 3}}


@pytest.mark.parametrize("n", [0, 1, 3])
def test_check_env_passes(n):
    from gymnasium.utils.env_checker import check_env

    env = gym.make(ENV_ID, render_mode="rgb_array", **GEOMETRY[n]).unwrapped
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # any warning of the checker fails the test
        check_env(env, skip_render_check=False)
    obs, _ = env.reset(seed=0)
    assert obs["observation"].shape == (6 + 2 * n,)
    assert env.observation_space.contains(obs)


def _rollout(env, seed, steps, action_seed=7):
    rng = np.random.default_rng(action_seed)
    obs, info = env.reset(seed=seed)
    out = [obs["observation"]]
    for _ in range(steps):
        obs, r, term, trunc, info = env.step(rng.uniform(-1, 1, 2))
        out.append(np.r_[obs["observation"], r, term, trunc])
        if term or trunc:
            obs, info = env.reset()
            out.append(obs["observation"])
    return np.concatenate(out)


def test_seeding_makes_resets_and_episodes_reproducible():
    opts = dict(noise=(0.001, 0.01), slip="paper", duration=0.3, **ONE)
    a = _rollout(ParkingEnv(**opts), 11, 80)
    b = _rollout(ParkingEnv(**opts), 11, 80)
    assert np.array_equal(a, b)  # bit for bit, noise and autoreset starts included
    c = _rollout(ParkingEnv(**opts), 12, 80)
    assert a.shape != c.shape or not np.array_equal(a, c)
    # a random start covers the square and any heading; the train starts straight
    env = ParkingEnv(trailers=3)
    starts = np.array([env.reset(seed=s)[0]["observation"] for s in range(300)])
    assert np.abs(starts[:, :2]).max() <= 2.0 and np.abs(starts[:, :2]).max() > 1.9
    heading = np.arctan2(starts[:, 3], starts[:, 2])
    assert heading.min() < -3.0 and heading.max() > 3.0
    assert np.array_equal(starts[:, 4:10:2], np.ones((300, 3)))  # cos beta_i = 1


def test_compute_reward_is_vectorized_and_matches_the_step_reward():
    env = ParkingEnv(**ONE)
    obs, info = env.reset(seed=0)
    obs, r, term, trunc, info = env.step(np.array([0.3, 0.5], dtype=np.float32))
    assert not info["jackknife"]
    assert r == env.compute_reward(obs["achieved_goal"], obs["desired_goal"], info)
    a = np.random.default_rng(0).normal(size=(7, 4))
    d = np.random.default_rng(1).normal(size=(7, 4))
    batch = env.compute_reward(a, d, [info] * 7)
    assert batch.shape == (7,)
    single = [env.compute_reward(a[i], d[i], info) for i in range(7)]
    assert np.allclose(batch, single, rtol=0, atol=0)
    # the weighted p-norm form: -(sum w |a - d|)^p, zero at the goal
    w = np.array(env.options.reward_weights)
    assert np.allclose(batch, -np.sqrt(np.abs(a - d) @ w), rtol=1e-15)
    assert compute_reward(a, a).tolist() == [0.0] * 7
    assert compute_reward(a.reshape(7, 1, 4), d.reshape(7, 1, 4)).shape == (7, 1)


def test_the_step_is_the_compiled_plant_under_the_scaled_action():
    env = ParkingEnv(slip="constant:0.1,0.2", control_period=10, substeps=2, **ONE)
    env.reset(seed=4)
    q0 = env.true_state
    obs, r, term, trunc, info = env.step([0.5, -0.25])
    w0, u0 = 0.5 * 4.0, -0.25 * 1.0  # the env's default limits
    assert env.applied == (w0, u0)
    plant = KinematicPlant(env.config.vehicle, substeps=2)
    plant.reset(q0)
    for k in range(10):
        q = plant.advance(k * 1e-3, (w0, u0), 1e-3, env.config.slip)
    assert np.array_equal(env.true_state, q)
    assert info["slip"].tolist() == pytest.approx([0.1, 0.2], rel=1e-12)
    assert obs["observation"][-2:].tolist() == [0.5, -0.25]
    assert info["time"] == pytest.approx(0.01)
    # actions beyond the box are clipped; rate limits act over the env step (10 ms)
    env = ParkingEnv(du_max=2.0, **ONE)
    env.reset(seed=0)
    env.step([3.0, 1.0])  # scale (the default saturation): one factor, 0.02 / 1
    assert env.applied == pytest.approx((0.08, 0.02), rel=1e-12)
    env = ParkingEnv(du_max=2.0, saturation="clip", **ONE)
    env.reset(seed=0)
    env.step([3.0, 1.0])
    assert env.applied == pytest.approx((4.0, 0.02), rel=1e-12)


def test_success_and_jackknife_end_the_episode():
    env = ParkingEnv(**ONE)
    env.reset(options={"initial": [0.004, 0.0, 0.0, 0.0]})
    obs, r, term, trunc, info = env.step([0.0, 0.0])
    assert term and not trunc and info["is_success"] and not info["jackknife"]
    docked = ParkingEnv(success="docked", **ONE)
    docked.reset(options={"initial": [0.004, 0.0, 0.1, 0.0]})  # at the goal, bent 0.1 rad
    assert not docked.step([0.0, 0.0])[4]["is_success"]
    # reversing while turning folds the lone trailer: a jackknife, with its penalty
    env.reset(seed=1)
    for _ in range(2000):
        obs, r, term, trunc, info = env.step([1.0, -1.0])
        if term:
            break
    assert term and info["jackknife"] and not info["is_success"]
    assert abs(info["beta"][0]) > math.pi / 2
    goal_reward = env.compute_reward(obs["achieved_goal"], obs["desired_goal"], info)
    left = env.max_episode_steps - env.elapsed_steps + 1
    assert r == goal_reward * left  # as if it stood there, folded, to the time limit
    fixed = ParkingEnv(jackknife_reward=-5.0, **ONE)
    fixed.reset(seed=1)
    for _ in range(2000):
        obs, r, term, trunc, info = fixed.step([1.0, -1.0])
        if term:
            break
    assert r == fixed.compute_reward(obs["achieved_goal"], obs["desired_goal"], info) - 5.0
    # truncation at the time limit
    env = ParkingEnv(duration=0.05, **ONE)
    env.reset(seed=0)
    flags = [env.step([0.0, 0.0])[2:4] for _ in range(5)]
    assert flags == [(False, False)] * 4 + [(False, True)]
    assert env.max_episode_steps == 5


def test_the_vector_env_equals_single_envs_stepped_alike():
    opts = dict(noise=(0.001, 0.01), slip="pulse:0.02,0.2,0.5,0.3", duration=0.4, **ONE)
    N = 5
    vec = ParkingVectorEnv(num_envs=N, **opts)
    singles = [ParkingEnv(**opts) for _ in range(N)]
    obs, info = vec.reset(seed=21)
    for i, env in enumerate(singles):
        o, inf = env.reset(seed=21 + i)
        assert np.array_equal(obs["observation"][i], o["observation"])
    rng = np.random.default_rng(3)
    ended = np.zeros(N, dtype=bool)
    resets = 0
    for _ in range(150):
        actions = rng.uniform(-1, 1, (N, 2)).astype(np.float32)
        obs, rew, term, trunc, info = vec.step(actions)
        for i, env in enumerate(singles):
            if ended[i]:  # NEXT_STEP: this step resets the env, its action ignored
                o, inf = env.reset()
                r, te, tr = 0.0, False, False
                resets += 1
            else:
                o, r, te, tr, inf = env.step(actions[i])
            for key in o:
                assert np.array_equal(obs[key][i], o[key])
            assert (rew[i], term[i], trunc[i]) == (r, te, tr)
            for key in ("is_success", "jackknife", "beta", "slip", "time"):
                assert np.array_equal(info[key][i], inf[key]), key
        ended = term | trunc
    assert resets >= N  # every env went through autoreset at least once
    assert vec.metadata["autoreset_mode"] == gym.vector.AutoresetMode.NEXT_STEP


def test_the_vector_env_gives_the_same_bits_on_any_number_of_threads():
    runs = []
    for threads in (None, 1, 2):
        vec = ParkingVectorEnv(num_envs=64, threads=threads, duration=0.1, **ONE)
        vec.reset(seed=5)
        rng = np.random.default_rng(0)
        for _ in range(15):
            obs, rew, *_ = vec.step(rng.uniform(-1, 1, (64, 2)))
        runs.append(np.c_[obs["observation"], rew])
    assert np.array_equal(runs[0], runs[1]) and np.array_equal(runs[0], runs[2])


def test_the_vector_env_without_autoreset_and_its_spaces():
    vec = ParkingVectorEnv(num_envs=3, autoreset_mode="disabled", duration=0.02, **ONE)
    obs, _ = vec.reset(seed=0)
    assert vec.observation_space.contains(obs)
    assert vec.action_space.shape == (3, 2)
    vec.step(np.zeros((3, 2)))
    *_, trunc, _ = vec.step(np.zeros((3, 2)))
    assert trunc.all()
    with pytest.raises(nt.InputError, match="has ended; reset it first"):
        vec.step(np.zeros((3, 2)))
    mask = np.array([True, False, True])
    vec.reset(options={"reset_mask": mask})
    with pytest.raises(nt.InputError, match="env 1 has ended"):
        vec.step(np.zeros((3, 2)))


def test_registered_ids_make_the_envs():
    env = gym.make(ENV_ID, trailers=1, L=0.3, Lh=0.2)
    assert isinstance(env.unwrapped, ParkingEnv) and env.unwrapped.config.vehicle.n == 1
    vec = gym.make_vec(ENV_ID, num_envs=4, vectorization_mode="vector_entry_point", trailers=2)
    assert isinstance(vec.unwrapped, ParkingVectorEnv) and vec.num_envs == 4
    # without importing ntrailer.envs first: the module:id form imports it
    code = (
        "import gymnasium as gym; e = gym.make('ntrailer.envs:ntrailer/Parking-v0'); "
        "print(type(e.unwrapped).__name__, e.reset(seed=0)[0]['observation'].shape)"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert done.stdout.split() == ["ParkingEnv", "(12,)"]


def test_without_gymnasium_the_import_says_what_to_install():
    code = (
        "import sys; sys.modules['gymnasium'] = None\n"
        "import ntrailer\n"
        "try:\n    import ntrailer.envs\nexcept ImportError as e:\n    print(e)\n"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert done.stdout == "ntrailer.envs needs gymnasium: pip install 'ntrailer[gym]'\n"
    code = "import sys, ntrailer, ntrailer.cli; print('gymnasium' in sys.modules)"
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert done.stdout == "False\n"  # the package imports gymnasium only when asked


def test_render_draws_the_train():
    env = ParkingEnv(render_mode="rgb_array", **ONE)
    env.reset(seed=0)
    first = env.render()
    assert first.shape == (480, 480, 3) and first.dtype == np.uint8
    assert len(np.unique(first.reshape(-1, 3), axis=0)) > 10  # more than a blank canvas
    for _ in range(100):
        env.step([0.0, 1.0])
    assert not np.array_equal(env.render(), first)  # the train moved
    assert ParkingEnv(**ONE).render() is None


def _study():
    spec = importlib.util.spec_from_file_location("gym_study", ROOT / "examples" / "gym_study.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.mark.parametrize("resets", [pytest.param(24, marks=pytest.mark.slow), 6])
@pytest.mark.parametrize("strategy", ["dock", "safe"])
def test_the_expert_parks_where_random_actions_fold_the_train(strategy, resets):
    study = _study()
    expert = study.study("expert", resets, seed=100, strategy=strategy, trailers=3)
    assert expert["success_rate"] == 1.0 and expert["jackknife_rate"] == 0.0
    assert 3.0 < expert["time_to_success_median"] < 30.0
    rand = study.study("random", resets, seed=100, trailers=3)
    assert rand["success_rate"] < 0.1


def test_the_expert_on_a_single_env_with_slip_noise_and_the_estimator():
    env = ParkingEnv(slip="paper", estimator="model", noise=(0.0005, 0.005), **ONE)
    expert = ExpertPolicy(env)
    assert expert.config.dt == pytest.approx(0.01) and expert.config.substeps == 10
    for seed in range(3):
        obs, info = env.reset(seed=seed)
        done = False
        while not done:
            action = expert(obs)
            assert action.shape == (2,) and env.action_space.contains(action)
            obs, r, term, trunc, info = env.step(action)
            done = term or trunc
        assert info["is_success"] and not info["jackknife"]
    assert expert.controllers[0].slip_estimate != (0.0, 0.0)  # the estimator ran


BAD = [
    ({"control_period": 0}, "control_period = 0 must be in"),
    ({"control_period": 2.5}, "control_period = 2.5 must be an integer"),
    ({"control_period": True}, "control_period = True must be an integer"),
    ({"start": "anywhere"}, "start = 'anywhere' must be one of random, initial"),
    ({"start_half_width": -1.0}, "start_half_width = -1.0 must be > 0"),
    ({"start_half_width": math.inf}, "start_half_width = inf must be finite"),
    ({"start_beta": 2.0}, r"start_beta = 2.0 rad must be in \[0, pi/2\)"),
    ({"start_beta": 0.5, "beta_max": 0.4}, "start_beta = 0.5 rad must be below beta_max"),
    ({"success": "close"}, "success = 'close' must be one of pose, docked"),
    ({"position_scale": 0}, "position_scale = 0 must be > 0"),
    ({"reward_weights": (1.0, 1.0)}, "reward_weights = .* must be 4 numbers"),
    ({"reward_weights": (1, 1, -1, 0)}, "must be 4 numbers >= 0"),
    ({"reward_weights": "abcd"}, r"reward_weights\[0\] = 'a' must be a number"),
    ({"reward_p": 0.0}, "reward_p = 0.0 must be > 0"),
    ({"jackknife_reward": 5.0}, "jackknife_reward = 5.0 must be <= 0"),
    ({"jackknife_reward": "never"}, "jackknife_reward = 'never' must be 'remaining' or a number"),
    ({"colour": "red"}, "unknown option 'colour'; env options: start, control_period"),
    ({"open_loop": (0.0, 1.0)}, "strategy .dock. needs closed loop"),
    ({"open_loop": (0.0, 1.0), "strategy": "paper"}, "open_loop is set"),
    ({"delay": 2}, "delay = 2: the env has no measurement delay"),
    ({"strategy": "follow", "path": "examples/paths/s_curve.csv"}, "strategy 'follow'"),
    ({"wheelbase": 0.4, "steer_max": 0.5}, "steer_max is set"),
    ({"planner": "mpc"}, r"planner = 'mpc' is set: .*; give it to the expert"),
    (
        {"planner": "ocp", "wheelbase": 0.4, "steer_max": 0.5, "u_max": 0.2, "du_max": 1.0},
        r"steer_max, planner = 'ocp' are set: .* ExpertPolicy\(env, planner='ocp', wheelbase",
    ),
    ({"dt": 0.01, "duration": 0.05}, "control_period x dt = 0.1 s is longer than duration"),
    ({"trailers": -1}, "trailers"),
    ({"u_max": -1.0}, "u_max"),
    ({"render_mode": "human"}, "render_mode = 'human' must be None or 'rgb_array'"),
    ({"plant": "mujoco"}, "plant = 'mujoco': the env steps the kinematic plant only"),
    ({"friction": 0.5}, "friction = 0.5 is read by the physics plant only"),
    ({"patch": [[0, 1, -1, 1, 0.1]]}, "patch = .* is read by the physics plant only"),
    ({"max_episode_steps": 6001}, r"max_episode_steps = 6001 must be in \[1, 6000\]"),
    ({"max_episode_steps": 2.5}, "max_episode_steps = 2.5 must be an integer"),
]


@pytest.mark.parametrize("options, message", BAD)
def test_bad_options_are_refused_in_one_line(options, message):
    for make in (ParkingEnv, lambda **o: ParkingVectorEnv(num_envs=2, **o)):
        with pytest.raises(nt.InputError, match=message) as err:
            make(**options)
        assert "\n" not in str(err.value)


def test_bad_calls_are_refused():
    with pytest.raises(nt.InputError, match="u_max is unset"):
        ParkingEnv(nt.RunConfig())
    assert ParkingEnv(nt.RunConfig(u_max=0.5, w_max=1.0)).config.u_max == 0.5
    env = ParkingEnv(**ONE)
    env.reset(seed=0)
    with pytest.raises(nt.InputError, match="the action must be finite"):
        env.step([math.nan, 0.0])
    with pytest.raises(nt.InputError, match=r"the action must have shape \(2,\), got \(3,\)"):
        env.step([0.0, 0.0, 0.0])
    with pytest.raises(nt.InputError, match="options\\['initial'\\] must be 4 finite numbers"):
        env.reset(options={"initial": [0.0, 0.0]})
    with pytest.raises(nt.InputError, match="reset option 'goal' is unknown"):
        env.reset(options={"goal": [0.0, 0.0, 0.0]})
    for bad in (0, 2.5, True):
        with pytest.raises(nt.InputError, match="num_envs"):
            ParkingVectorEnv(num_envs=bad)
    for bad in (0, 1.5, 10_000):
        with pytest.raises(nt.InputError, match="threads"):
            ParkingVectorEnv(num_envs=2, threads=bad)
    with pytest.raises(nt.InputError, match="same_step is not supported"):
        ParkingVectorEnv(num_envs=2, autoreset_mode="same_step")
    vec = ParkingVectorEnv(num_envs=2)
    with pytest.raises(nt.InputError, match="call reset"):
        vec.step(np.zeros((2, 2)))
    with pytest.raises(nt.InputError, match="seed has 3 entries"):
        vec.reset(seed=[1, 2, 3])
    with pytest.raises(nt.InputError, match="ExpertPolicy needs a ParkingEnv"):
        ExpertPolicy(object())


def test_the_gym_page_runs_and_prints_what_it_says(capsys):
    import re

    text = (ROOT / "docs" / "gym.md").read_text(encoding="utf-8")
    block = re.findall(r"```python\n(.*?)```", text, re.S)[0]
    exec(compile(block, "docs/gym.md", "exec"), {})
    printed = capsys.readouterr().out.strip()
    assert f'print(info["is_success"], info["time"])  # {printed}' in block


# --- issue 27: the env's keys, calls and shapes -----------------------------------------


def test_max_episode_steps_is_honoured_or_refused_by_name():
    for n, env in (
        (5, gym.make(ENV_ID, max_episode_steps=5, **ONE)),  # gymnasium's TimeLimit
        (7, ParkingEnv(max_episode_steps=7, **ONE)),  # the env's own
    ):
        env.reset(seed=0)
        flags = [env.step([0.0, 0.0])[2:4] for _ in range(n)]
        assert flags[-1] == (False, True) and all(f == (False, False) for f in flags[:-1])
    vec = ParkingVectorEnv(num_envs=2, max_episode_steps=3, **ONE)
    vec.reset(seed=0)
    truncated = [vec.step(np.zeros((2, 2)))[3].tolist() for _ in range(3)]
    assert truncated == [[False, False], [False, False], [True, True]]
    # past the env's own 6000 steps (60 s of 10 ms): refused by name, not cut short
    env = gym.make(ENV_ID, max_episode_steps=20000, **ONE)
    with pytest.raises(nt.InputError, match="max_episode_steps = 20000 must be in .1, 6000.") as e:
        env.reset(seed=0)
    assert "give duration = 200 (s)" in str(e.value)
    assert gym.make(ENV_ID, max_episode_steps=20000, duration=200.0, **ONE).reset(seed=0)
    with pytest.raises(nt.InputError, match="max_episode_steps = 20000"):
        gym.make_vec(ENV_ID, num_envs=2, vectorization_mode="vector_entry_point",
                     max_episode_steps=20000)  # fmt: skip


def test_step_before_reset_and_bad_actions_and_goals_are_clear_errors():
    from ntrailer.envs.parking import ResetNeeded

    env = ParkingEnv(**ONE)
    with pytest.raises(ResetNeeded, match=r"call reset\(\) before step\(\)"):
        env.step([0.0, 0.0])
    assert issubclass(ResetNeeded, gym.error.ResetNeeded)
    env.reset(seed=0)
    for bad, message in (
        ([0.0, 0.0, 0.0], r"shape \(2,\), got \(3,\)"),
        ([[0.0, 0.0, 0.0]], r"shape \(2,\), got \(1, 3\)"),
        ([1 + 2j, 0.0], "must be real numbers"),
        (np.array([0.5j, 0.0]), "must be real numbers"),
        ([True, 0.0], "must be real numbers"),
        (["1", "0"], "must be real numbers"),
        ([None, 0.0], "must be real numbers"),
    ):
        with warnings.catch_warnings():
            warnings.simplefilter("error")  # no NumPy ComplexWarning on the way
            with pytest.raises(nt.InputError, match=message):
                env.step(bad)
    assert env.elapsed_steps == 0  # nothing was stepped
    assert env.step(np.array([[0.2, 0.1]]))[0]["observation"].shape == (8,)  # (1, 2) is fine
    vec = ParkingVectorEnv(num_envs=3, **ONE)
    vec.reset(seed=0)
    with pytest.raises(nt.InputError, match=r"shape \(3, 2\), got \(2, 2\)"):
        vec.step(np.zeros((2, 2)))
    with pytest.raises(nt.InputError, match="must be real numbers"):
        vec.step(np.zeros((3, 2), dtype=complex))
    g = np.zeros(4)
    for a, d, message in (
        (np.zeros(3), g, r"achieved_goal has shape \(3,\); a goal is 4 numbers"),
        (g, np.zeros((5, 3)), r"desired_goal has shape \(5, 3\)"),
        (np.zeros((2, 4)), np.zeros((3, 4)), "do not broadcast"),
        (np.float64(1.0), g, r"achieved_goal has shape \(\)"),
        (["a", "b", "c", "d"], g, "must be real numbers"),
    ):
        with pytest.raises(nt.InputError, match=message):
            env.compute_reward(a, d, None)
    # a batch against one goal broadcasts, as HER relabelling uses it
    r = env.compute_reward(np.zeros((5, 4)), g, None)
    assert r.shape == (5,) and np.all(r == 0.0)


def test_a_vector_env_past_the_memory_budget_is_refused(monkeypatch):
    from ntrailer.envs.vector import ENV_BYTES, ENV_UNIT_BYTES
    from ntrailer.study.budget import BudgetError

    monkeypatch.setenv("NTRAILER_MEMORY", "8G")
    t0 = time.monotonic()
    with pytest.raises(BudgetError, match=r"ParkingVectorEnv\(10000000\) needs about") as e:
        ParkingVectorEnv(num_envs=10**7)
    assert time.monotonic() - t0 < 2.0 and "use fewer num_envs" in str(e.value)
    want = 10**7 * (ENV_BYTES + ENV_UNIT_BYTES * 4)  # n = 3
    assert f"{want / 1e9:.3g} GB" in str(e.value)
    assert ParkingVectorEnv(num_envs=1000).num_envs == 1000


def test_the_estimate_bounds_what_a_vector_env_uses():
    import tracemalloc

    from ntrailer.envs.vector import ENV_BYTES, ENV_UNIT_BYTES

    for n, N in ((0, 5000), (3, 5000)):
        warm = ParkingVectorEnv(num_envs=2, trailers=n, threads=1)
        warm.reset(seed=0)
        warm.step(np.zeros((2, 2)))  # every function traced below compiled or loaded first
        del warm
        tracemalloc.start()
        env = ParkingVectorEnv(num_envs=N, trailers=n, threads=1)
        env.reset(seed=0)
        out = env.step(np.zeros((N, 2)))
        peak = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
        del env, out
        assert peak < N * (ENV_BYTES + ENV_UNIT_BYTES * (n + 1)), (n, peak / N)


def test_expert_keys_are_checked_by_name():
    env = ParkingEnv(**ONE)
    with pytest.raises(nt.InputError, match="ExpertPolicy: unknown key 'bogus'"):
        ExpertPolicy(env, bogus=1)
    with pytest.raises(nt.InputError, match="unknown key 'stratgy'; did you mean 'strategy'"):
        ExpertPolicy(env, stratgy="safe")
    with pytest.raises(nt.InputError, match="trailers is the env's"):
        ExpertPolicy(env, trailers=2)
    assert ExpertPolicy(env, strategy="safe").config.strategy == "safe"


# --- injected sensor faults (issue 24) ------------------------------------------------------

FAULTY = dict(start="initial", initial=[3.0, 1.0, 0.0, 0.0], **ONE)
SPECS = ["dropout:2,2.5", "outlier:4,0,1.0", "outlier:5,3,0.8"]


def _episode(faults):
    env = ParkingEnv(**FAULTY, faults=faults)
    expert = ExpertPolicy(env)
    obs, info = env.reset(seed=0)
    steps, done = [], False
    while not done:
        obs, _, terminated, truncated, info = env.step(expert(obs))
        steps.append((obs["observation"].copy(), info, env.true_state, env.measured_state))
        done = terminated or truncated
    return env, expert, steps


def test_injected_faults_reach_the_measurement_and_the_expert_docks_through_them():
    env, expert, steps = _episode(SPECS)
    dt = env.unwrapped._core.step_time  # 0.01 s
    n = 1
    seen = {"missing": 0, "outliers": 0}
    last_measured = None
    for k, (obs, info, true, measured) in enumerate(steps):
        t = (k + 1) * dt  # the time of the measurement after step k
        assert info["time"] == pytest.approx(t)
        if 2.0 - 1e-9 <= t <= 2.5 + 1e-9:  # the dropout: nothing measured
            assert info["measurement"] == "missing" and np.isnan(measured).all()
            # the observation holds the last measured one, with the action applied since
            assert np.array_equal(obs[: 4 + 2 * n], last_measured[: 4 + 2 * n])
            assert info["measurement_age"] == pytest.approx(t - (2.0 - dt), abs=1e-9)
            seen["missing"] += 1
            continue
        assert info["measurement"] == "measured" and info["measurement_age"] == 0.0
        delta = measured - true
        if abs(t - 4.0) < dt / 2:  # 1 m on x_n: the observation is the corrupted fix
            assert delta[0] == pytest.approx(1.0, abs=1e-12)
            assert np.abs(delta[1:]).max() == 0.0
            assert obs[0] == pytest.approx(measured[0], abs=1e-12)  # goal at the origin, s = 1
            seen["outliers"] += 1
        elif abs(t - 5.0) < dt / 2:  # 0.8 rad on θ_1: β_1 = θ_0 - θ_1 seen 0.8 rad less
            assert delta[3] == pytest.approx(0.8, abs=1e-12)
            b = measured[2] - measured[3]
            assert obs[4] == pytest.approx(math.cos(b), abs=1e-12)
            assert obs[5] == pytest.approx(math.sin(b), abs=1e-12)
            seen["outliers"] += 1
        else:
            assert np.array_equal(measured, true)  # no noise: the measurement is the truth
        last_measured = obs
    assert seen == {"missing": 51, "outliers": 2}
    info = steps[-1][1]
    assert info["is_success"] and not info["jackknife"]
    # the expert's controller predicted through the dropout, stopped, and rejected both
    counts = expert.controllers[0].faults
    assert counts["rejected_samples"] == 2 and counts["controlled_stops"] == 1, counts


def test_a_vector_env_injects_the_same_faults_as_its_single_envs():
    opts = dict(FAULTY, faults=SPECS, duration=6.0)
    vec = ParkingVectorEnv(num_envs=2, **opts)
    singles = [ParkingEnv(**opts) for _ in range(2)]
    obs, _ = vec.reset(seed=5)
    for i, env in enumerate(singles):
        env.reset(seed=5 + i)
    rng = np.random.default_rng(7)
    for _ in range(599):  # the episodes' 600th step truncates them
        actions = rng.uniform(-0.3, 0.3, (2, 2)).astype(np.float32)
        obs, _, term, trunc, info = vec.step(actions)
        for i, env in enumerate(singles):
            o, _, _, _, inf = env.step(actions[i])
            assert np.array_equal(obs["observation"][i], o["observation"])
            assert np.array_equal(vec.measured_state[i], env.measured_state, equal_nan=True)
            assert info["measurement"][i] == inf["measurement"]
            assert info["measurement_age"][i] == inf["measurement_age"]
        assert not (term | trunc).any()


@pytest.mark.parametrize(
    "faults, message",
    [
        (["jitter:0.0001"], "jitter is a fault of a controller's clock"),
        (["late:0.1,0.01"], "late is a fault of a controller's clock"),
        (["dropout:0,1"], "an episode begins from the measurement at its reset"),
        (["outlier:0,2,0.5"], "an episode begins from the measurement at its reset"),
        (["outlier:1,9,0.5"], "INDEX = 9 must be an integer 0"),
    ],
)
def test_faults_the_env_cannot_inject_are_refused_in_one_line(faults, message):
    with pytest.raises(nt.InputError, match=message) as info:
        ParkingEnv(**ONE, faults=faults)
    assert "\n" not in str(info.value)

"""The parking env's speed: the vector env against a plain Python loop over single envs.

Run: python bench/bench_gym.py [--envs 1024] [--steps 200] [--repeats 5]

Env-step: one env advanced by one action, ``control_period`` (10) engine samples of
1 ms of the n = 3 paper train, with random actions, the observations, rewards, flags
and infos built, and NEXT_STEP autoreset. Figures (docs/performance.md) are the best
of ``--repeats``; the machine is shared, so the effective cores are printed.
"""

import argparse
import json
import time

import numpy as np

from _common import effective_cores, machine
from ntrailer.envs import ExpertPolicy, ParkingEnv, ParkingVectorEnv


def vector_rate(num_envs, steps, repeats, threads=None, amplitude=1.0, **options):
    env = ParkingVectorEnv(num_envs=num_envs, trailers=3, threads=threads, **options)
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    actions = rng.uniform(-amplitude, amplitude, (steps, num_envs, 2))
    env.step(actions[0])  # compiled and warm
    best, best_kernel = np.inf, np.inf
    ends = 0
    for _ in range(repeats):
        env.reset(seed=0)
        ends = 0
        t0 = time.perf_counter()
        for a in actions:
            _, _, term, trunc, _ = env.step(a)
            ends += int((term | trunc).sum())
        best = min(best, time.perf_counter() - t0)
        active = np.ones(num_envs, dtype=bool)
        env.reset(seed=0)
        t0 = time.perf_counter()
        for a in actions:
            env._run(a, active)
        best_kernel = min(best_kernel, time.perf_counter() - t0)
    return num_envs * steps / best, num_envs * steps / best_kernel, ends / steps


def single_loop_rate(num_envs, steps, repeats, amplitude=1.0):
    envs = [ParkingEnv(trailers=3) for _ in range(num_envs)]
    for i, e in enumerate(envs):
        e.reset(seed=i)
    rng = np.random.default_rng(0)
    actions = rng.uniform(-amplitude, amplitude, (steps, num_envs, 2))
    best = np.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        for a in actions:
            for i, e in enumerate(envs):
                _, _, term, trunc, _ = e.step(a[i])
                if term or trunc:
                    e.reset()
        best = min(best, time.perf_counter() - t0)
    return num_envs * steps / best


def expert_rate(steps, repeats):
    env = ParkingEnv(trailers=3)
    expert = ExpertPolicy(env)
    best = np.inf
    for _ in range(repeats):
        obs, _ = env.reset(seed=0)
        t0 = time.perf_counter()
        for _ in range(steps):
            obs, *_ = env.step(expert(obs))
        best = min(best, time.perf_counter() - t0)
    return steps / best


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--envs", type=int, default=1024)
    ap.add_argument("--steps", type=int, default=200)
    ap.add_argument("--repeats", type=int, default=5)
    args = ap.parse_args()
    print(machine())
    print(f"effective cores: {effective_cores():.2f}")
    rows = {}
    cases = [
        ("random actions in the box", 1.0, {}),
        ("actions in [-0.2, 0.2]", 0.2, {}),
        ("random actions, noise 0.5 mm / 5 mrad", 1.0, {"noise": (0.0005, 0.005)}),
    ]
    for name, amplitude, options in cases:
        for threads in (1, 2):
            rate, kernel, ends = vector_rate(
                args.envs, args.steps, args.repeats, threads, amplitude, **options
            )
            key = f"{name}, {threads} thread(s)"
            rows[key] = {"env_steps_per_s": rate, "compiled_call": kernel, "resets": ends}
            print(
                f"ParkingVectorEnv({args.envs}), {key}: {rate:,.0f} env-steps/s "
                f"(the compiled step alone: {kernel:,.0f}; {ends:.1f} autoresets a step)",
                flush=True,
            )
    loop_steps = max(5, args.steps // 10)
    for name, amplitude in (("random actions in the box", 1.0), ("actions in [-0.2, 0.2]", 0.2)):
        rate = single_loop_rate(args.envs, loop_steps, max(1, args.repeats // 2), amplitude)
        rows[f"Python loop, {name}"] = rate
        print(f"Python loop over {args.envs} ParkingEnv, {name}: {rate:,.0f} env-steps/s")
    rows["expert_single"] = expert_rate(2000, max(1, args.repeats // 2))
    print(f"ParkingEnv stepped by ExpertPolicy: {rows['expert_single']:,.0f} env-steps/s")
    print(json.dumps(rows))


if __name__ == "__main__":
    main()

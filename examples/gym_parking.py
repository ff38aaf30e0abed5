"""One episode of ``ntrailer/Parking-v0`` driven by the expert, then one by random actions.

    python examples/gym_parking.py                  # n = 3, seed 0
    python examples/gym_parking.py --seed 4 --png last.png --strategy safe

Prints each episode's end (success, jackknife or time limit), its time and return;
``--png`` writes the expert's last frame (``render_mode="rgb_array"``).
"""

from __future__ import annotations

import argparse
import sys

import gymnasium as gym
import numpy as np

import ntrailer.envs  # noqa: F401  (registers ntrailer/Parking-v0)
from ntrailer.envs import ExpertPolicy


def episode(env, policy, seed):
    obs, info = env.reset(seed=seed)
    total, done = 0.0, False
    while not done:
        obs, reward, terminated, truncated, info = env.step(policy(obs))
        total += reward
        done = terminated or truncated
    end = "success" if info["is_success"] else "jackknife" if info["jackknife"] else "time limit"
    return end, info["time"], total


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--trailers", type=int, default=3)
    ap.add_argument("--strategy", default="dock", choices=("paper", "safe", "dock"))
    ap.add_argument("--png", help="write the expert's last frame here")
    args = ap.parse_args(argv)
    env = gym.make(
        "ntrailer/Parking-v0",
        render_mode="rgb_array",
        trailers=args.trailers,
        strategy=args.strategy,
    )
    expert = ExpertPolicy(env)
    end, t, total = episode(env, expert, args.seed)
    print(f"expert: {end} at t = {t:.2f} s, return {total:.1f}")
    if args.png:
        from matplotlib.image import imsave

        imsave(args.png, env.render())
    rng = np.random.default_rng(args.seed)
    end, t, total = episode(env, lambda obs: rng.uniform(-1, 1, 2).astype(np.float32), args.seed)
    print(f"random: {end} at t = {t:.2f} s, return {total:.1f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

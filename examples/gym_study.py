"""The expert against a random policy in ``ntrailer/Parking-v0``, over seeded resets.

Episode ``i`` is the single env's ``reset(seed=SEED + i)``; the episodes run side by
side in a :class:`~ntrailer.envs.ParkingVectorEnv` (which draws them bit for bit as
single envs would). Each is counted once, at its first end: success, jackknife, or
truncation at the time limit. ``docs/gym.md`` has the results.

    python examples/gym_study.py                       # n = 3 and n = 1, 1000 resets each
    python examples/gym_study.py --trailers 3 --resets 100 --strategy safe
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time

import numpy as np

from ntrailer.envs import ExpertPolicy, ParkingVectorEnv

CASES = {  # the paper's geometry for n = 3; docs/strategy.md's for n = 1
    3: {"trailers": 3, "L": 0.05, "Lh": 0.17},
    1: {"trailers": 1, "L": 0.3, "Lh": 0.2},
}


def study(policy: str, resets: int, seed: int = 0, strategy: str = "dock", **options) -> dict:
    """Success rate and time to success of ``policy`` ("expert" or "random") over ``resets``."""
    env = ParkingVectorEnv(num_envs=resets, strategy=strategy, **options)
    obs, info = env.reset(seed=seed)
    expert = ExpertPolicy(env) if policy == "expert" else None
    rng = np.random.default_rng(seed)
    outcome = np.zeros(resets, dtype=np.int8)  # 0 running, 1 success, 2 jackknife, 3 truncated
    t_end = np.full(resets, np.nan)
    start = time.perf_counter()
    while (outcome == 0).any():
        if expert is not None:
            action = expert(obs)
        else:
            action = rng.uniform(-1.0, 1.0, (resets, 2)).astype(np.float32)
        obs, reward, terminated, truncated, info = env.step(action)
        new = (outcome == 0) & (terminated | truncated)
        code = np.where(info["is_success"], 1, np.where(info["jackknife"], 2, 3))
        outcome[new] = code[new]
        t_end[new] = info["time"][new]
    wall = time.perf_counter() - start
    ok = outcome == 1
    t_ok = t_end[ok]
    return {
        "policy": policy,
        "strategy": strategy if policy == "expert" else None,
        "resets": resets,
        "seed": seed,
        "options": options,
        "success_rate": float(ok.mean()),
        "jackknife_rate": float((outcome == 2).mean()),
        "truncated_rate": float((outcome == 3).mean()),
        "time_to_success_median": float(np.median(t_ok)) if ok.any() else math.nan,
        "time_to_success_p95": float(np.percentile(t_ok, 95)) if ok.any() else math.nan,
        "time_to_success_max": float(t_ok.max()) if ok.any() else math.nan,
        "wall_s": wall,
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--trailers", type=int, choices=sorted(CASES), action="append")
    ap.add_argument("--resets", type=int, default=1000)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--strategy", default="dock", choices=("paper", "safe", "dock"))
    ap.add_argument("--success", default="pose", choices=("pose", "docked"))
    ap.add_argument("--slip", default="none", help="the true slip, e.g. paper")
    ap.add_argument("--estimator", default="none", choices=("none", "paper", "model"))
    ap.add_argument("--noise", default="0,0", help="SIGMA_POS,SIGMA_ANG (m, rad)")
    ap.add_argument("--json", help="write the rows to this JSON file")
    args = ap.parse_args(argv)
    extra = {}
    if args.slip != "none":
        extra["slip"] = args.slip
    if args.estimator != "none":
        extra["estimator"] = args.estimator
    noise = tuple(float(v) for v in args.noise.split(","))
    if noise != (0.0, 0.0):
        extra["noise"] = noise
    rows = []
    for n in args.trailers or [3, 1]:
        for policy in ("expert", "random"):
            row = study(
                policy,
                args.resets,
                args.seed,
                args.strategy,
                success=args.success,
                **CASES[n],
                **extra,
            )
            rows.append(row)
            print(
                f"n = {n}  {policy:6s}  success {row['success_rate']:.4f}  "
                f"jackknife {row['jackknife_rate']:.4f}  truncated {row['truncated_rate']:.4f}  "
                f"time to success median {row['time_to_success_median']:.2f} s "
                f"(p95 {row['time_to_success_p95']:.2f} s, max {row['time_to_success_max']:.2f} s)"
                f"  [{row['wall_s']:.1f} s]",
                flush=True,
            )
    if args.json:
        with open(args.json, "w", encoding="utf-8") as f:
            json.dump(rows, f, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())

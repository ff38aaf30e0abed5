"""Benchmarks of the batch engine and of one controller step (figures for docs/performance.md).

Run: python bench/bench_batch.py [--quick]

Vehicle-step: one sample of one vehicle (the paper's law, estimator none, RK4 with one
sub-step, the on-the-fly summary). Each figure is the best of several repeats, since
these machines are shared and noisy; ratios are taken within one run.
"""

import argparse
import os
import platform
import time
import timeit

import numpy as np

import ntrailer as nt
from ntrailer.batch import simulate_batch
from ntrailer.control import controller_step


def configs(n, batch, steps, seed=0):
    rng = np.random.default_rng(seed)
    veh = nt.Vehicle.uniform(n, 0.05, 0.17)
    return [
        nt.RunConfig(
            vehicle=veh,
            initial=(*rng.uniform(0.5, 2.0, 2), *(0.0,) * (n + 1)),
            duration=steps * 1e-3,
        )
        for _ in range(batch)
    ]


def best_rate(cfgs, threads, repeats):
    steps = len(cfgs) * cfgs[0].samples
    best = np.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        simulate_batch(cfgs, threads=threads)
        best = min(best, time.perf_counter() - t0)
    return steps / best


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true", help="fewer steps and repeats")
    args = ap.parse_args()
    repeats = 2 if args.quick else 3
    work = 2e6 if args.quick else 6e6  # vehicle-steps per measurement at n = 3
    simulate_batch(configs(3, 2, 10), threads=1)  # compile (or load the cache)
    print(
        f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
        f"Python {platform.python_version()}, numpy {np.__version__}, "
        f"numba {__import__('numba').__version__}"
    )
    print(
        "\n| n | batch | M vehicle-steps/s, 1 thread | M vehicle-steps/s, 2 threads | "
        "ns per vehicle-step (1 thread) |"
    )
    print("|---|---|---|---|---|")
    per_step = {}
    for n in (1, 3, 10, 30):
        for batch in (1, 100, 10_000):
            steps = int(max(200, min(20_000, work * 3 / max(n, 1) / batch)))
            cfgs = configs(n, batch, steps)
            r1 = best_rate(cfgs, 1, repeats)
            r2 = best_rate(cfgs, 2, repeats)
            per_step[(n, batch)] = 1e9 / r1
            print(f"| {n} | {batch} | {r1 / 1e6:.2f} | {r2 / 1e6:.2f} | {1e9 / r1:.0f} |")
    ns = np.array([1, 3, 10, 30])
    cost = np.array([per_step[(n, 10_000)] for n in ns])
    slope, icpt = np.polyfit(ns, cost, 1)
    resid = np.abs(cost - (slope * ns + icpt)) / cost
    print(
        f"\ncost per vehicle-step, batch 10 000, 1 thread: {icpt:.0f} ns + {slope:.0f} ns per "
        f"trailer (linear fit; largest relative residual {resid.max():.1%})"
    )
    # one controller step from Python: state in, tractor command out
    veh = nt.Vehicle()
    q = [1.0, 0.5, 0.1, 0.05, 0.0, -0.05]
    qa = np.array(q)
    number = 20_000
    t_list = min(timeit.repeat(lambda: controller_step(q, veh), number=number, repeat=5)) / number
    t_arr = (
        min(timeit.repeat(lambda: controller_step(qa.tolist(), veh), number=number, repeat=5))
        / number
    )
    print(
        f"\none controller step from Python (n = 3): {t_list * 1e6:.2f} us with a list, "
        f"{t_arr * 1e6:.2f} us from a numpy array (tolist included)"
    )
    for n in (10, 30):
        v = nt.Vehicle.uniform(n)
        qn = [1.0, 0.5] + [0.0] * (n + 1)
        t = min(timeit.repeat(lambda qn=qn, v=v: controller_step(qn, v), number=number, repeat=3))
        t /= number
        print(f"  n = {n}: {t * 1e6:.2f} us")
    t0 = time.perf_counter()
    nt.simulate()
    print(
        f"\nsingle-run simulator, paper defaults (20 000 samples): {time.perf_counter() - t0:.2f} s"
    )


if __name__ == "__main__":
    main()

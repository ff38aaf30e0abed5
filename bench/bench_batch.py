"""Benchmarks of the batch engine and of one controller step (figures for docs/performance.md).

Run: python bench/bench_batch.py [--quick] [--old SRC]

Vehicle-step: one sample of one vehicle (the controller step of ntrailer.control.controller
with the paper's law and estimator none, one RK4 step of the plant, the on-the-fly
summary). Each figure is the best of several repeats, since these machines are shared
and noisy; ratios are taken within one run. With ``--old SRC`` (or
``$NTRAILER_OLD_SRC``), the previous release's engine is measured too, alternately
with this one, in child processes.
"""

import argparse
import statistics
import time
import timeit

import numpy as np

import ntrailer as nt
from _common import SRC, add_old_argument, effective_cores, machine, old_src, run_child
from ntrailer.engine.batch import simulate_batch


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


# a child process's measurement: the engine's rate on B vehicles of n = 3 (both trees
# have simulate_batch(configs, threads=...) and RunConfig(vehicle=..., initial=...))
ENGINE_RATE = """
import json, time
import numpy as np
import ntrailer as nt
from ntrailer.engine.batch import simulate_batch
n, batch, steps, threads, repeats = {n}, {batch}, {steps}, {threads}, {repeats}
rng = np.random.default_rng(0)
veh = nt.Vehicle.uniform(n, 0.05, 0.17)
cfgs = [nt.RunConfig(vehicle=veh, initial=(*rng.uniform(0.5, 2.0, 2), *(0.0,) * (n + 1)),
        duration=steps * 1e-3) for _ in range(batch)]
simulate_batch(cfgs[:2], threads=threads)
best = np.inf
for _ in range(repeats):
    t0 = time.perf_counter()
    simulate_batch(cfgs, threads=threads)
    best = min(best, time.perf_counter() - t0)
print(json.dumps(batch * cfgs[0].samples / best))
"""


def compare_old(old, rounds, quick):
    """The engine's rate, this tree against the previous release, alternately."""
    print("\n## Against the previous release's engine (child processes, alternately)\n")
    print(
        "| n | batch | threads | M vehicle-steps/s, previous | M vehicle-steps/s, this tree "
        "| this / previous |"
    )
    print("|---|---|---|---|---|---|")
    for n, batch, threads in ((3, 1, 1), (3, 10_000, 1), (3, 10_000, 2), (30, 10_000, 2)):
        steps = int(max(200, min(20_000, (2e6 if quick else 6e6) * 3 / n / batch)))
        code = ENGINE_RATE.format(n=n, batch=batch, steps=steps, threads=threads, repeats=2)
        new, prev = [], []
        for _ in range(rounds):
            prev.append(run_child(code, old))
            new.append(run_child(code, SRC))
        b_new, b_old = max(new), max(prev)
        print(
            f"| {n} | {batch} | {threads} | {b_old / 1e6:.2f} | {b_new / 1e6:.2f} | "
            f"{b_new / b_old:.2f} (rounds: {statistics.median(new) / statistics.median(prev):.2f}"
            " median) |"
        )


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true", help="fewer steps and repeats")
    add_old_argument(ap)
    args = ap.parse_args()
    old = old_src(args.old)
    repeats = 2 if args.quick else 3
    work = 2e6 if args.quick else 6e6  # vehicle-steps per measurement at n = 3
    simulate_batch(configs(3, 2, 10), threads=1)  # compile (or load the cache)
    simulate_batch(configs(3, 2, 10), threads=2)
    print(machine())
    print(
        f"best of {repeats} repeats per figure; effective cores now {effective_cores():.2f} "
        "(2.0: both cores free)"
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
    # estimators (n = 3, batch 100, both cores, the paper's slip pulse)
    veh = nt.Vehicle()
    steps = int(work / 100)
    est = {}
    for estimator in ("none", "paper", "model"):
        cfgs = [c.replace(slip="paper", estimator=estimator) for c in configs(3, 100, steps)]
        est[estimator] = best_rate(cfgs, 2, repeats)
    print(
        "\nestimators (n = 3, batch 100, 2 threads, the paper's slip pulse), M vehicle-steps/s: "
        + ", ".join(f"{k} {v / 1e6:.2f}" for k, v in est.items())
    )
    # one controller step from Python: state in, tractor command out (ntrailer.Controller)
    q = [1.0, 0.5, 0.1, 0.05, 0.0, -0.05]
    qa = np.array(q)
    number = 20_000
    ctrl = nt.Controller(vehicle=veh, initial=tuple(q))
    ctrl.reset()
    t_list = min(timeit.repeat(lambda: ctrl.step(0.0, q), number=number, repeat=5)) / number
    t_arr = min(timeit.repeat(lambda: ctrl.step(0.0, qa), number=number, repeat=5)) / number
    print(
        f"\none Controller.step from Python (n = 3, estimator none, law paper): "
        f"{t_list * 1e6:.2f} us with a list, {t_arr * 1e6:.2f} us with a numpy array"
    )
    for n in (10, 30):
        v = nt.Vehicle.uniform(n)
        qn = [1.0, 0.5] + [0.0] * (n + 1)
        c = nt.Controller(vehicle=v, initial=tuple(qn))
        c.reset()
        t = min(timeit.repeat(lambda qn=qn, c=c: c.step(0.0, qn), number=number, repeat=3))
        t /= number
        print(f"  n = {n}: {t * 1e6:.2f} us")
    print("  (estimators and both laws: python bench/bench_controller.py)")
    t_sim = min(timeit.repeat(nt.simulate, number=1, repeat=repeats))
    print(f"\nsingle run on the engine, paper defaults (20 000 samples, recorded): {t_sim:.3f} s")
    if old is not None:
        compare_old(old, 2 if args.quick else 3, args.quick)


if __name__ == "__main__":
    main()

"""Where one vehicle-step of the engine goes: its parts timed alone in compiled loops.

Run: python bench/bench_engine_parts.py [--repeats N]

n = 3, the paper's law, estimator none, no slip, 20 000 samples of the run from
(1, 1). Each part runs alone over the recorded states of that run, in a loop
compiled here (numba, not cached: about 5 s to compile): the controller step
(``controller.step_into``), the plant's RK4 step (``plant.advance``, with and
without the trig reused from the inverse chain), the summary's accounting per
sample (``metrics.sample``, ``applied``, ``check_state``). The engine itself runs
the same run on one thread through ``batch.run_engine``. Internal functions are
called with their current signatures; this script follows them when they change.
Best of N; a shared machine's figures are best cases.
"""

from __future__ import annotations

import argparse
import time

import numba
import numpy as np

import ntrailer as nt
from _common import machine, table
from ntrailer.control import controller as ctl
from ntrailer.engine import metrics as mt
from ntrailer.engine.batch import run_engine
from ntrailer.plants.kinematic import advance

K = 20_000
DT = 1e-3


@numba.njit
def steps(P, G, Q, V, S, W, T):
    s = 0.0
    aw, au = 0.0, 0.0  # the input applied over the previous sample (the gate predicts with it)
    qm = np.empty(Q.shape[1])  # the step writes a missing or rejected entry into its measurement
    for k in range(Q.shape[0]):
        for i in range(qm.shape[0]):
            qm[i] = Q[k, i]
        w0, u0, known = ctl.step_into(P, G, S, W, k * DT, qm, aw, au, 0.0, 0.0, T)
        aw, au = V[k, 0], V[k, 1]
        s += w0
    return s


@numba.njit
def plants(G, Q, V, W, out, known):
    p = np.zeros(4)
    table = np.zeros((1, 3, 2))
    to = ctl.trig_offset(Q.shape[1])
    for k in range(Q.shape[0]):
        advance(
            Q[k], 0, k * DT, V[k, 0], V[k, 1], G, 0, p, 0, table, 0, 1, DT, W, out, 0, known, W, to
        )
    return out[0]


@numba.njit
def summaries(Q, acc, max_beta, offsets, goal, beta_max):
    j = 0
    for k in range(Q.shape[0]):
        j += mt.sample(acc, max_beta, offsets, Q[k], k, k * DT, goal, beta_max)
        mt.applied(acc, 0.1, 0.2)
        mt.check_state(acc, Q[k], k * DT)
    return j


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeats", type=int, default=15)
    args = ap.parse_args()
    cfg = nt.RunConfig(initial=(1.0, 1.0, 0.0, 0.0, 0.0, 0.0), duration=K * DT)
    r = nt.simulate(cfg)
    Q = np.ascontiguousarray(r.state[:K])
    V = np.ascontiguousarray(r.tractor_input)
    p = ctl.params(cfg)
    W = np.zeros(ctl.work_size(3))
    out = np.zeros(6)
    acc = np.empty(mt.ACCUMULATOR)
    max_beta, offsets = np.zeros(3), np.zeros(3)
    mt.start(acc, max_beta, offsets, Q[0])
    goal = np.array([0.0, 0.0, 0.0, 1.0, 0.0])
    beta_max = np.full(3, np.pi / 2)
    parts = {
        "controller step (step_into)": lambda: steps(p.P, p.G, Q, V, ctl.init(p), W, p.T),
        "plant RK4 step (advance)": lambda: plants(p.G, Q, V, W, out, False),
        "plant RK4 step, trig reused": lambda: plants(p.G, Q, V, W, out, True),
        "summary per sample (sample, applied, check_state)": lambda: summaries(
            Q, acc, max_beta, offsets, goal, beta_max
        ),
        "the engine, one thread, nothing recorded": lambda: run_engine([cfg], False, 1),
        "the engine, one thread, everything recorded": lambda: run_engine([cfg], True, 1),
    }
    t0 = time.perf_counter()
    for f in parts.values():
        f()
    compile_s = time.perf_counter() - t0
    best = dict.fromkeys(parts, float("inf"))
    for _ in range(args.repeats):  # in turn
        for name, f in parts.items():
            t0 = time.perf_counter()
            f()
            best[name] = min(best[name], time.perf_counter() - t0)
    ns = {name: t / K * 1e9 for name, t in best.items()}
    print(machine())
    print(f"best of {args.repeats}, in turn; the loops here compiled in {compile_s:.1f} s\n")
    print(table(["part (n = 3)", "ns a sample"], [[k, f"{v:.0f}"] for k, v in ns.items()]))
    alone = (
        ns["controller step (step_into)"]
        + ns["plant RK4 step, trig reused"]
        + ns["summary per sample (sample, applied, check_state)"]
    )
    engine = ns["the engine, one thread, nothing recorded"]
    print(
        f"\nthe three parts alone: {alone:.0f} ns; the engine: {engine:.0f} ns; the loop's own "
        f"work (measurement copy, ring, state copy, checks, call boundaries): "
        f"{engine - alone:.0f} ns ({(engine - alone) / engine:.0%})"
    )


if __name__ == "__main__":
    main()

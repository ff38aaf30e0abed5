"""The cost of the exact clearance: one compiled call per state, per shipped yard.

Prints, for each yard of ``ntrailer yards``, the time of ``train_clearance`` (the exact
least distance, every unit against every obstacle and the wall) and of ``train_free``
(the planner's check, stopping at the first distance below ``clearance``), called
from a compiled loop over random states of the yard's train anywhere in its bounds,
and the run's overhead: the same run of 20 s with and without its yard (scalar engine).

    python bench/bench_clearance.py [--states N] [--repeats R]
"""

from __future__ import annotations

import argparse
from functools import partial

import numpy as np

import ntrailer as nt
from _common import best_of, machine
from ntrailer._jit import jit
from ntrailer.config.yards import list_yards, load_yard
from ntrailer.model import geometry as g


@jit
def _loop_clearance(Q, L, Lh, w, f, r, yard):
    s = 0.0
    for k in range(Q.shape[0]):
        d, _, _ = g.train_clearance(Q[k], L, Lh, w, f, r, yard)
        s += d
    return s


@jit
def _loop_free(Q, L, Lh, w, f, r, yard, c):
    s = 0
    for k in range(Q.shape[0]):
        s += g.train_free(Q[k], L, Lh, w, f, r, yard, c)
    return s


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--states", type=int, default=20000)
    ap.add_argument("--repeats", type=int, default=5)
    a = ap.parse_args()
    print(machine())
    print(f"{'yard':16s} {'n':>2s} {'obst':>4s} {'clearance us':>12s} {'free us':>8s} "
          f"{'run ms':>7s} {'+yard ms':>8s}")  # fmt: skip
    rng = np.random.default_rng(0)
    for name in list_yards():
        c = load_yard(name)
        n = c.vehicle.n
        L, Lh = np.array(c.vehicle.L), np.array(c.vehicle.Lh)
        w, f, r = c.footprint.arrays()
        packed = c.yard.pack()
        q0 = np.asarray(c.initial, dtype=float)
        Q = np.repeat(q0[None], a.states, axis=0)
        x0, x1, y0, y1 = c.yard.bounds
        Q[:, 0] = rng.uniform(x0, x1, a.states)
        Q[:, 1] = rng.uniform(y0, y1, a.states)
        Q[:, 2:] = rng.uniform(-np.pi, np.pi, (a.states, 1)) + rng.uniform(
            -0.5, 0.5, (a.states, n + 1)
        )
        args = (L, Lh, w, f, r, packed)
        _loop_clearance(Q[:2], *args)
        _loop_free(Q[:2], *args, c.yard.clearance)
        keep = c.yard.clearance
        tc = best_of(partial(_loop_clearance, Q, *args), a.repeats) / a.states
        tf = best_of(partial(_loop_free, Q, *args, keep), a.repeats) / a.states
        short = c.replace(duration=20.0)
        bare = short.replace(obstacles=(), bounds=None, footprint_width=None,
                             footprint_front=None, footprint_rear=None)  # fmt: skip
        nt.simulate(short)
        nt.simulate(bare)
        t_yard = best_of(partial(nt.simulate, short), 3)
        t_bare = best_of(partial(nt.simulate, bare), 3)
        k = len(packed.starts) - 1 + len(packed.circles)
        print(f"{name:16s} {n:2d} {k:4d} {tc * 1e6:12.2f} {tf * 1e6:8.2f} "
              f"{t_bare * 1e3:7.1f} {t_yard * 1e3:8.1f}")  # fmt: skip


if __name__ == "__main__":
    main()

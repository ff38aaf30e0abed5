"""The planned dock's solves: fatrop against IPOPT, interpreted against compiled, cold and warm.

Run: python bench/bench_planner.py [--repeats R] [--skip-paper] [--skip-warm] [--skip-ipopt]

Side by side in one run, on this machine (its load is printed: the figures of a shared
machine are upper bounds):

- **cold**: fatrop's truck task (``--preset truck``, 50 stages, one RK4 step each, the
  receding horizon's transcription) from straight at the origin, by each solver, with
  the NLP's functions interpreted (SX) and compiled (``codegen``, cached); the best of R;
  the minimum times, which must agree within 0.5 %;
- **warm**: the re-solves of a receding-horizon run of that task (``--planner mpc``,
  every 0.1 s, no slip), each solve's wall time: median, 99th percentile, max;
- **paper**: the paper's train behind a car-like tractor (ℓ = 0.4 m, φ ≤ 0.5 rad,
  0.6 rad/s, |u_0| ≤ 1 m/s, |du_0/dt| ≤ 1 m/s²) from (−1, 1) heading 0: cold.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from _common import machine
from ntrailer.config.run import RunConfig, load_preset
from ntrailer.planning import ocp, planner

TRUCK = RunConfig.from_mapping(load_preset("truck"))
PAPER = RunConfig(
    initial=(-1.0, 1.0, 0.0, 0.0, 0.0, 0.0),
    strategy="dock",
    planner="ocp",
    u_max=1.0,
    du_max=1.0,
    w_max=4.0,
    wheelbase=0.4,
    steer_max=0.5,
    steer_rate_max=0.6,
    duration=30.0,
)


def cold(
    config: RunConfig, solver: str, codegen: bool, repeats: int
) -> tuple[float, float, int, float]:
    """Best wall time (s) of the cold solve, its ``T`` (s), iterations and the set-up (s).

    The set-up is building the transcription and its solver (with ``codegen``, loading
    the cached compiled functions, or generating and compiling them at first use).
    """
    b = planner.plan_bounds(config, 0.9)
    veh = config.vehicle
    t0 = time.perf_counter()
    tr = ocp.transcription(veh.L, veh.Lh, b, 50, 1, solver, codegen)
    tr._solver(3000, float("inf"), False, None)
    setup = time.perf_counter() - t0
    q0 = np.asarray(config.initial, dtype=float)
    xg, yg, thg = config.goal
    best, sol = np.inf, None
    for T0, z in planner.initial_guesses(config, q0, b.u_max, 50, b.wheelbase, b.phi_max):
        guess = tr.pack(T0, z, np.zeros((50, 2)))
        tr.solve(np.r_[q0, 0.0, 0.0], (xg, yg, thg), guess, max_iter=3000)  # the setup
        for _ in range(repeats):
            t0 = time.perf_counter()
            s = tr.solve(np.r_[q0, 0.0, 0.0], (xg, yg, thg), guess, max_iter=3000)
            best = min(best, time.perf_counter() - t0)
        if s.success:
            sol = s
            break
        best = np.inf
    assert sol is not None, "no guess converged"
    return best, sol.duration, sol.iterations, setup


def warm(solver: str) -> dict[str, float]:
    """The receding horizon's re-solves on the truck task (s)."""
    from ntrailer.engine.simulate import plant_loop
    from ntrailer.plants.kinematic import KinematicPlant

    cfg = TRUCK.replace(planner="mpc", solver=solver, duration=35.0)
    run = plant_loop(cfg, KinematicPlant(cfg.vehicle, cfg.substeps))
    h = run["horizon"]
    t = np.asarray(h.solve_times)
    return {
        "median": float(np.median(t)),
        "p95": float(np.percentile(t, 95)),
        "p99": float(np.percentile(t, 99)),
        "max": float(t.max()),
        "iterations": float(np.median(h.iterations)),
        "max_iterations": float(np.max(h.iterations)),
        "failures": h.failures,
        "replans": h.replans,
        "docked": run["summary"]["docked"],
        "dock_time": run["summary"]["dock_time"],
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--skip-paper", action="store_true")
    ap.add_argument("--skip-warm", action="store_true")
    ap.add_argument("--skip-ipopt", action="store_true")
    args = ap.parse_args()
    print(machine())
    print("\n| task | solver | NLP functions | set-up (s) | cold (s) | T (s) | iterations |")
    print("|---|---|---|---|---|---|---|")
    optimum = {}
    solvers = ocp.SOLVERS[:1] if args.skip_ipopt else ocp.SOLVERS
    tasks = [("truck", TRUCK)] + ([] if args.skip_paper else [("paper, car-like", PAPER)])
    for name, cfg in tasks:
        for solver in solvers:
            for codegen in (False, True):
                wall, T, it, setup = cold(cfg, solver, codegen, args.repeats)
                optimum[(name, solver)] = T
                kind = "compiled" if codegen else "interpreted (SX)"
                print(f"| {name} | {solver} | {kind} | {setup:.2f} | {wall:.3f} | {T:.3f} | {it} |")
    for name, _ in tasks:
        if args.skip_ipopt:
            break
        f, i = optimum[(name, "fatrop")], optimum[(name, "ipopt")]
        print(f"\n{name}: fatrop's T against IPOPT's: {100 * (f - i) / i:+.3f} %")
    if args.skip_warm:
        return
    head = (
        "| solver | warm median (ms) | p95 (ms) | p99 (ms) | max (ms) | iterations median / max "
        "| late or failed | run |"
    )
    print("\n" + head)
    print("|---|---|---|---|---|---|---|---|")
    for solver in solvers:
        w = warm(solver)
        print(
            f"| {solver} | {1e3 * w['median']:.1f} | {1e3 * w['p95']:.1f} | {1e3 * w['p99']:.1f} | "
            f"{1e3 * w['max']:.1f} | {w['iterations']:.0f} / {w['max_iterations']:.0f} | "
            f"{w['failures']} of "
            f"{w['replans']} | docked {w['docked']} at {w['dock_time']} s |"
        )


if __name__ == "__main__":
    main()

"""The receding horizon's cost: a 9 × 9 sweep of the truck task, ``--planner ocp`` against ``mpc``.

Run: python bench/bench_mpc_cost.py [--quick] [--workers W] [--duration T] [--out DIR]
[--old SRC]

Issue 22's cost target for ``--planner mpc``: "a sweep of the truck task over a 9 × 9
grid of goals finishes in less time than today's ``--planner ocp`` sweep of the same
grid". ``ntrailer sweep`` grids the start, not the goal (its ``--grid`` names are start
variables), so the grid is one of starts with the truck preset's goal fixed, which is
the same question: the model is invariant under translation, so a start at ``(x, y)``,
heading 0, to the goal ``(0, -2, π/2)`` is the preset's start ``(0, 0)`` to the goal
``(-x, -2 - y, π/2)``. The grid ``x=-1:1:9,y=-1:1:9,theta=0`` (starts 0.25 m apart
within a metre of the preset's, the train straight) is thus the goals
``x_g ∈ [-1, 1]``, ``y_g ∈ [-3, -1]`` at heading π/2 from the preset's start: every
one of them has a plan (26.9-44.3 s at 90 % of the limits), within ``--duration``
(default 50 s: the preset's 40 s is shorter than some of them, and a run whose plan
does not fit fails its sweep).

The two sweeps run in turn in this one run, each as the whole command (``ntrailer
sweep --preset truck --planner P --grid ... --duration T --workers W -q``, a child
process), with the same grid, duration and workers (default 1: one core for each
sweep, so the two compare the same work; the receding horizon's solves must also
fit their period, which a second worker on a shared core makes harder), after a
one-run sweep of each planner that is not timed (whatever they compile is compiled
first; the sweeps run with ``NTRAILER_COMPILE=foreground``, never uncompiled). Printed:
the wall time of each command and of its runs alone (``elapsed_s`` of its
``summary.json``: without the start, the imports and ``roa.png``), its CPU time (user +
system, the workers included), the ratios mpc / ocp, and each sweep's docked share
and dock times (median, p10-p90) from its ``summary.json``.

With ``--old SRC`` (or ``$NTRAILER_OLD_SRC``: the ``src`` folder of another checkout),
the same two sweeps then run on that tree too, and its ratio is printed beside this
one's.

``--quick``: a 3 × 3 grid (``x=-1:1:3,y=-1:1:3``), a couple of minutes. The full grid
takes several minutes (mostly the receding horizon's 81 runs: its solves every 0.1 s
and its plant loop in Python). The machine is shared: read the load printed with the
figures.
"""

from __future__ import annotations

import argparse
import json
import os
import tempfile
from pathlib import Path
from typing import Any

from _common import SRC, add_old_argument, machine, ntrailer_command, old_src, table, wall_and_cpu

GRID = "x=-1:1:9,y=-1:1:9,theta=0"
QUICK_GRID = "x=-1:1:3,y=-1:1:3,theta=0"
WARM_GRID = "x=0,y=0,theta=0"
PLANNERS = ("ocp", "mpc")


def sweep(
    src: Path, planner: str, grid: str, duration: float, workers: int, out: Path
) -> dict[str, Any]:
    """One ``ntrailer sweep`` of the truck task on ``src``: wall and CPU time (s), summary."""
    argv = ntrailer_command(
        "sweep",
        "--preset",
        "truck",
        "--planner",
        planner,
        "--grid",
        grid,
        "--duration",
        f"{duration:g}",
        "--workers",
        str(workers),
        "--out",
        str(out),
        "-q",
    )
    load = os.getloadavg()[0]
    elapsed, cpu = wall_and_cpu(argv, src, NTRAILER_COMPILE="foreground")
    summary = json.loads((out / "summary.json").read_text())
    return {"wall": elapsed, "cpu": cpu, "summary": summary, "load": load}


def warm_up(src: Path, root: Path, duration: float) -> None:
    """A one-run sweep of each planner: whatever the sweeps compile, compiled before timing.

    ``NTRAILER_COMPILE=foreground`` (here and in the timed sweeps): a sweep on a cold
    numba cache would otherwise run uncompiled while a background process compiles.
    """
    for planner in PLANNERS:
        sweep(src, planner, WARM_GRID, duration, 1, root / f"warm-{planner}")


def _dock(summary: dict[str, Any]) -> str:
    d = summary.get("dock_time")
    if not isinstance(d, dict):
        return "-"
    return f"{d['median']:.2f} ({d['p10']:.2f}-{d['p90']:.2f})"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help=f"a 3 x 3 grid ({QUICK_GRID})")
    ap.add_argument("--workers", type=int, default=1)
    ap.add_argument("--duration", type=float, default=50.0)
    ap.add_argument("--out", help="keep the sweeps' outputs in DIR/TREE-PLANNER")
    add_old_argument(ap)
    args = ap.parse_args()
    grid = QUICK_GRID if args.quick else GRID
    old = old_src(args.old)
    trees = [("this tree", SRC)] + ([("old", old)] if old is not None else [])
    print(machine())
    print(
        f"\nntrailer sweep --preset truck --grid {grid} --duration {args.duration:g} "
        f"--workers {args.workers}, --planner ocp then mpc"
        + (", this tree then the old one" if old is not None else "")
        + "\n"
    )
    results: dict[tuple[str, str], dict[str, Any]] = {}
    with tempfile.TemporaryDirectory(prefix="ntrailer-mpc-cost-") as tmp:
        root = Path(args.out) if args.out else Path(tmp)
        for name, src in trees:
            tag = name.replace(" ", "-")
            warm_up(src, root / tag, args.duration)
            for planner in PLANNERS:
                out = root / f"{tag}-{planner}"
                r = sweep(src, planner, grid, args.duration, args.workers, out)
                results[(name, planner)] = r
                s = r["summary"]
                print(
                    f"{name}, {planner}: {r['wall']:.1f} s wall ({s['elapsed_s']:.1f} s running "
                    f"the runs), {r['cpu']:.1f} s CPU, docked {s['docked_share']:.3f} of "
                    f"{s['runs']} (load {r['load']:.2f})",
                    flush=True,
                )
    rows = []
    for (name, planner), r in results.items():
        s = r["summary"]
        rows.append(
            [
                name,
                planner,
                f"{r['wall']:.1f}",
                f"{s['elapsed_s']:.1f}",
                f"{r['cpu']:.1f}",
                f"{r['cpu'] / s['runs']:.2f}",
                f"{s['docked_share']:.3f} ({s['counts']['docked']} of {s['runs']})",
                _dock(s),
                f"{r['load']:.2f}",
            ]
        )
    header = [
        "tree",
        "planner",
        "wall (s)",
        "of it the runs (s)",
        "CPU (s)",
        "CPU a run (s)",
        "docked share",
        "dock time median (p10-p90), s",
        "load at start",
    ]
    print()
    print(table(header, rows))
    print()
    for name, _ in trees:
        ocp, mpc = results[(name, "ocp")], results[(name, "mpc")]
        runs = mpc["summary"]["elapsed_s"] / ocp["summary"]["elapsed_s"]
        print(
            f"{name}: mpc / ocp: wall {mpc['wall'] / ocp['wall']:.2f}, the runs {runs:.2f}, "
            f"CPU {mpc['cpu'] / ocp['cpu']:.2f} (the target: under 1)"
        )
    print(machine())


if __name__ == "__main__":
    main()

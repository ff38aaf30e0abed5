"""The receding horizon's cost: a 9 × 9 sweep of the truck task, ``--planner ocp`` against ``mpc``.

Run: python bench/bench_mpc_cost.py [--quick] [--workers W] [--duration T] [--out DIR]
[--timeout S] [--old SRC] [--per-run [--run-timeout S]] [--one [--rounds R]]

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

A sweep is stopped after ``--timeout`` s (default 3600) and reported with the runs it
finished: a fatrop solve can loop for ever inside one iteration (its inertia
correction has no bound; docs/performance.md, "The receding horizon's cost"), and
then so does its sweep. ``--per-run`` runs every run of both sweeps on its own
instead, by the sweep's own per-run code in one worker process that is replaced when
a run takes longer than ``--run-timeout`` s (default 120): which runs hang, and the
CPU, docked share and dock times of the others (not whole commands: no start-up,
no ``roa.png``).

``--one`` is the run behind the target instead: one ``--planner mpc`` run of the
truck task (``plant_loop``, as ``simulate``; its solves never late, so the same run
whatever the load), ``--rounds`` times, the trees in turn: its CPU, the part of it in
the tracking tables (``mpc.window_table``) and in the solves, its replans and dock
time.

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
import resource
import signal
import statistics
import subprocess
import tempfile
import time
from pathlib import Path
from typing import Any

from _common import (
    SRC,
    add_old_argument,
    child_env,
    machine,
    ntrailer_command,
    old_src,
    run_child,
    table,
)

GRID = "x=-1:1:9,y=-1:1:9,theta=0"
QUICK_GRID = "x=-1:1:3,y=-1:1:3,theta=0"
WARM_GRID = "x=0,y=0,theta=0"
PLANNERS = ("ocp", "mpc")


def sweep(
    src: Path,
    planner: str,
    grid: str,
    duration: float,
    workers: int,
    out: Path,
    timeout: float | None = None,
) -> dict[str, Any]:
    """One ``ntrailer sweep`` of the truck task on ``src``: wall and CPU time (s), summary.

    Past ``timeout`` s the sweep's process group is killed (a fatrop solve can loop for
    ever: docs/performance.md, "The receding horizon's cost"); the result then has no
    summary but the runs it finished (its checkpoints in ``out/.chunks``).
    """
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
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    child = subprocess.Popen(
        argv,
        env=child_env(src, NTRAILER_COMPILE="foreground"),
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        start_new_session=True,  # its own process group: the workers too, on a timeout
    )
    try:
        _, err = child.communicate(timeout=timeout)
        timed_out = False
    except subprocess.TimeoutExpired:
        os.killpg(child.pid, signal.SIGKILL)
        _, err = child.communicate()
        timed_out = True
    elapsed = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = after.ru_utime - before.ru_utime + after.ru_stime - before.ru_stime
    result: dict[str, Any] = {"wall": elapsed, "cpu": cpu, "load": load, "summary": None}
    if timed_out:
        plan = json.loads((out / ".chunks" / "plan.json").read_text())
        result["finished"] = len(list((out / ".chunks").glob("chunk-*.npz")))
        result["runs"] = int(plan["runs"])
        return result
    if child.returncode != 0:
        raise RuntimeError(f"{' '.join(argv)} failed:\n{err.decode()[-2000:]}")
    result["summary"] = json.loads((out / "summary.json").read_text())
    return result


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


def _outcome(r: dict[str, Any]) -> str:
    s = r["summary"]
    if s is None:
        return (
            f"stopped after {r['wall']:.1f} s wall, {r['cpu']:.1f} s CPU: {r['finished']} of "
            f"{r['runs']} runs finished (load {r['load']:.2f})"
        )
    return (
        f"{r['wall']:.1f} s wall ({s['elapsed_s']:.1f} s running the runs), {r['cpu']:.1f} s "
        f"CPU, docked {s['docked_share']:.3f} of {s['runs']} (load {r['load']:.2f})"
    )


def _row(r: dict[str, Any]) -> list[str]:
    s = r["summary"]
    if s is None:
        return [
            f"> {r['wall']:.1f} (stopped)",
            "-",
            f"> {r['cpu']:.1f}",
            "-",
            f"{r['finished']} of {r['runs']} runs finished",
            "-",
            f"{r['load']:.2f}",
        ]
    return [
        f"{r['wall']:.1f}",
        f"{s['elapsed_s']:.1f}",
        f"{r['cpu']:.1f}",
        f"{r['cpu'] / s['runs']:.2f}",
        f"{s['docked_share']:.3f} ({s['counts']['docked']} of {s['runs']})",
        _dock(s),
        f"{r['load']:.2f}",
    ]


def _worker(conn: Any, src: str) -> None:
    """A process that runs sweep runs one at a time, as the sweep runs them (``--per-run``).

    Each task is ``(planner, duration, grid, i)``: run ``i`` of that sweep, by the
    sweep's own per-run code (``ntrailer.study.sweep._per_run_chunk``); the answer is
    its CPU and wall time (s), docked and dock time. ``("rows", ...)`` answers the
    grid's starts.
    """
    import sys

    os.environ["NTRAILER_COMPILE"] = "foreground"
    sys.path.insert(0, src)
    import numpy as np

    from ntrailer.config.run import RunConfig, load_preset
    from ntrailer.study import sweep as sw

    while True:
        task = conn.recv()
        if task is None:
            return
        kind, planner, duration, grid, i = task
        base = RunConfig.from_mapping(load_preset("truck")).replace(
            planner=planner, duration=duration
        )
        plan = sw.plan_sweep(base, grid=sw.parse_grid(grid, base.vehicle.n))
        if kind == "rows":
            conn.send(plan.rows.tolist())
            continue
        row = plan.rows[i].tolist()
        c0, w0 = time.process_time(), time.perf_counter()
        part = sw._per_run_chunk(base.to_dict(), plan.columns, [row])
        cpu, wall = time.process_time() - c0, time.perf_counter() - w0
        one = sw.Sweep(plan.base, plan.columns, np.array([row], dtype=float))
        t = sw._table(one, *part)
        conn.send((cpu, wall, bool(t["docked"][0]), float(t["dock_time"][0])))


class _Runner:
    """One worker process at a time (spawned), killed and replaced when a run hangs."""

    def __init__(self, src: Path, planner: str, duration: float) -> None:
        self.src, self.planner, self.duration = str(src), planner, duration
        self.proc: Any = None
        self._start()

    def _start(self) -> None:
        import multiprocessing

        ctx = multiprocessing.get_context("spawn")
        self.conn, child = ctx.Pipe()
        self.proc = ctx.Process(target=_worker, args=(child, self.src), daemon=True)
        self.proc.start()
        self.ask("run", WARM_GRID, 0, None)  # loaded and compiled: not timed

    def ask(self, kind: str, grid: str, i: int, timeout: float | None) -> Any:
        self.conn.send((kind, self.planner, self.duration, grid, i))
        if not self.conn.poll(timeout):
            self.proc.kill()  # hung (a fatrop solve that never returns): a new worker
            self.proc.join()
            self._start()
            return None
        return self.conn.recv()

    def close(self) -> None:
        self.conn.send(None)
        self.proc.join(10)


def per_run(src: Path, planner: str, grid: str, duration: float, timeout: float) -> dict[str, Any]:
    """Every run of the sweep on its own, each at most ``timeout`` s (``--per-run``)."""
    runner = _Runner(src, planner, duration)
    rows = runner.ask("rows", grid, 0, None)
    done: list[tuple[float, float, bool, float]] = []
    hung: list[list[float]] = []
    for i, row in enumerate(rows):
        answer = runner.ask("run", grid, i, timeout)
        if answer is None:
            hung.append(row)
            print(f"  {planner}: run {i} from {row[:2]} hung, stopped after {timeout:g} s")
        else:
            done.append(answer)
    runner.close()
    cpu = [d[0] for d in done]
    docks = [d[3] for d in done if d[2]]
    return {
        "runs": len(rows),
        "done": len(done),
        "hung": hung,
        "cpu": sum(cpu),
        "wall": sum(d[1] for d in done),
        "cpu_median": statistics.median(cpu) if cpu else float("nan"),
        "docked": len(docks),
        "dock_median": statistics.median(docks) if docks else float("nan"),
    }


def main_per_run(grid: str, duration: float, timeout: float, trees: list[tuple[str, Path]]) -> None:
    """``--per-run``: each run of both sweeps in a worker process, a timeout on each."""
    print(
        f"each run of ntrailer sweep --preset truck --grid {grid} --duration {duration:g} on "
        f"its own (the sweep's per-run code, one worker process), stopped after {timeout:g} s\n"
    )
    header = [
        "tree",
        "planner",
        "runs done / hung",
        "CPU of the runs done (s)",
        "CPU a run, mean / median (s)",
        "docked",
        "dock time median (s)",
    ]
    rows = []
    out = {}
    for name, src in trees:
        for planner in PLANNERS:
            out[(name, planner)] = r = per_run(src, planner, grid, duration, timeout)
            mean = r["cpu"] / r["done"] if r["done"] else float("nan")
            rows.append(
                [
                    name,
                    planner,
                    f"{r['done']} / {len(r['hung'])}",
                    f"{r['cpu']:.1f}",
                    f"{mean:.2f} / {r['cpu_median']:.2f}",
                    f"{r['docked']} of {r['runs']}",
                    f"{r['dock_median']:.2f}",
                ]
            )
            print(f"{name}, {planner}: {rows[-1][2:]}", flush=True)
    print()
    print(table(header, rows))
    for name, _ in trees:
        o, m = out[(name, "ocp")], out[(name, "mpc")]
        if o["done"] and m["done"]:
            ratio = (m["cpu"] / m["done"]) / (o["cpu"] / o["done"])
            print(f"{name}: mpc / ocp, CPU a run done: {ratio:.2f}")
    print(machine())


ONE_RUN = """
import json, math, time
import numpy as np
from ntrailer.config.run import RunConfig, load_preset
from ntrailer.engine.simulate import plant_loop
from ntrailer.plants.kinematic import KinematicPlant
from ntrailer.planning import mpc

mpc.RecedingHorizon.budget_factor = math.inf  # solves never late: the same run whatever the load
spent = [0.0]
table = mpc.window_table


def timed(*a, **k):
    c = time.process_time()
    out = table(*a, **k)
    spent[0] += time.process_time() - c
    return out


mpc.window_table = timed
cfg = RunConfig.from_mapping(load_preset("truck")).replace(planner="mpc")
table(cfg, 0.4, 30.0, np.zeros((51, 7)), np.zeros((50, 2)), (0.0, 0.0))  # loaded, compiled
spent[0] = 0.0
c0 = time.process_time()
run = plant_loop(cfg, KinematicPlant(cfg.vehicle, cfg.substeps))
h = run["horizon"]
print(json.dumps({"cpu": time.process_time() - c0, "tables": spent[0],
                  "solves": float(sum(h.solve_times)), "replans": h.replans,
                  "failures": h.failures, "dock_time": run["summary"]["dock_time"],
                  "final": np.asarray(run["states"][-1]).tolist()}))
"""
"""One run of the truck task (``--one``): its CPU, the tracking tables' and the solves'."""


def main_one(trees: list[tuple[str, Path]], rounds: int) -> None:
    """``--one``: one ``--planner mpc`` run of the truck task per tree, ``rounds`` in turn."""
    print(
        "\nntrailer simulate --preset truck --planner mpc (plant_loop, solves never late), "
        f"{rounds} rounds, the trees in turn; CPU (s) of the run\n"
    )
    rows = []
    for k in range(rounds):
        for name, src in trees:
            r = run_child(ONE_RUN, src)
            rows.append(
                [
                    name,
                    k + 1,
                    f"{r['cpu']:.2f}",
                    f"{r['tables']:.2f} ({100 * r['tables'] / r['cpu']:.0f} %)",
                    f"{r['solves']:.2f}",
                    f"{r['replans']} / {r['failures']}",
                    f"{r['dock_time']:.3f}",
                    f"{os.getloadavg()[0]:.2f}",
                ]
            )
            print(f"{name}, round {k + 1}: {rows[-1][2:]}", flush=True)
    header = [
        "tree",
        "round",
        "CPU (s)",
        "tracking tables (s)",
        "solves (s)",
        "replans / failed",
        "docked at (s)",
        "load after",
    ]
    print()
    print(table(header, rows))
    print(machine())


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help=f"a 3 x 3 grid ({QUICK_GRID})")
    ap.add_argument("--workers", type=int, default=1)
    ap.add_argument("--duration", type=float, default=50.0)
    ap.add_argument("--out", help="keep the sweeps' outputs in DIR/TREE-PLANNER")
    ap.add_argument(
        "--timeout",
        type=float,
        default=3600.0,
        help="stop a sweep after this many seconds (default 3600) and report the runs it did",
    )
    ap.add_argument(
        "--per-run",
        action="store_true",
        help="run each start on its own in a worker process, each stopped after --run-timeout",
    )
    ap.add_argument("--run-timeout", type=float, default=120.0)
    ap.add_argument(
        "--one", action="store_true", help="one mpc run of the truck task: where its CPU goes"
    )
    ap.add_argument("--rounds", type=int, default=2, help="--one: rounds, the trees in turn")
    add_old_argument(ap)
    args = ap.parse_args()
    grid = QUICK_GRID if args.quick else GRID
    old = old_src(args.old)
    trees = [("this tree", SRC)] + ([("old", old)] if old is not None else [])
    print(machine())
    if args.one:
        main_one(trees, args.rounds)
        return
    if args.per_run:
        main_per_run(grid, args.duration, args.run_timeout, trees)
        return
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
                r = sweep(src, planner, grid, args.duration, args.workers, out, args.timeout)
                results[(name, planner)] = r
                print(f"{name}, {planner}: {_outcome(r)}", flush=True)
    rows = [[name, planner, *_row(r)] for (name, planner), r in results.items()]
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
        if ocp["summary"] is None or mpc["summary"] is None:  # a stopped sweep: a bound
            if ocp["summary"] is None and mpc["summary"] is None:
                print(f"{name}: both sweeps were stopped: no ratio")
                continue
            bound = "at least" if mpc["summary"] is None else "at most"
            print(
                f"{name}: mpc / ocp: wall {bound} {mpc['wall'] / ocp['wall']:.2f}, CPU {bound} "
                f"{mpc['cpu'] / ocp['cpu']:.2f} (a sweep was stopped; the target: under 1)"
            )
            continue
        runs = mpc["summary"]["elapsed_s"] / ocp["summary"]["elapsed_s"]
        print(
            f"{name}: mpc / ocp: wall {mpc['wall'] / ocp['wall']:.2f}, the runs {runs:.2f}, "
            f"CPU {mpc['cpu'] / ocp['cpu']:.2f} (the target: under 1)"
        )
    print(machine())


if __name__ == "__main__":
    main()

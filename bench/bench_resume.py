"""What checkpointing costs a sweep, and what a killed Dask worker costs (issue 15).

Run: python bench/bench_resume.py [--only overhead,parts,dask] [--grid SPEC]

- ``overhead``: the 10 201-run sweep ``--grid "x=-2:2:101,y=-2:2:101,theta=0"`` (20 s
  at 1 kHz, 204 million vehicle-steps; about 1-2 min on this machine), once, with its
  checkpoint work timed inside (``summary.json``'s ``checkpoint_s``: the plan's hash, the
  chunks read back, every chunk written and flushed to disk) and the removal of
  ``.chunks`` at the end, against the whole sweep's wall time.
- ``parts``: the same pieces alone, best of several repeats: the plan of 10 201 runs,
  writing one chunk of 256 runs (flushed), reading it back.
- ``dask``: a LocalCluster of two one-thread worker processes runs a sweep of 8
  chunks, without a fault and with the worker that has just computed chunk 3 killed
  (``NTRAILER_SWEEP_FAULT=exit:3:MARKER``): the extra wall time against one chunk's,
  and the two ``runs.csv`` compared byte for byte.
"""

from __future__ import annotations

import argparse
import os
import shutil
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np

import ntrailer as nt
from _common import effective_cores, machine
from ntrailer.study.checkpoint import Checkpoints, sweep_plan
from ntrailer.study.sweep import FAULT_ENV, _run_chunk, _spans, parse_grid, plan_sweep, run_sweep

GRID = "x=-2:2:101,y=-2:2:101,theta=0"


def overhead(grid: str) -> None:
    print(f'\n## Checkpoint overhead: `ntrailer sweep --grid "{grid}"` (one run)\n')
    base = nt.RunConfig()
    sweep = plan_sweep(base, grid=parse_grid(grid, base.vehicle.n))
    with tempfile.TemporaryDirectory(prefix="ntrailer-resume-") as tmp:
        out = Path(tmp) / "s"
        real_remove = Checkpoints.remove
        removal = [0.0]

        def timed_remove(self: Checkpoints) -> None:
            t = time.perf_counter()
            real_remove(self)
            removal[0] = time.perf_counter() - t

        Checkpoints.remove = timed_remove  # type: ignore[method-assign]
        t0 = time.perf_counter()
        summary = run_sweep(sweep, out, progress=False)
        wall = time.perf_counter() - t0
        Checkpoints.remove = real_remove  # type: ignore[method-assign]
    cost = summary["checkpoint_s"] + removal[0]
    print(f"runs {summary['runs']}, chunks {summary['chunks']} of {summary['chunk']}")
    print("| | s |\n|---|---|")
    row("the whole `run_sweep` (compile check, chunks, assembly, roa.png)", f"{wall:.2f}")
    row("of which the sessions' time (`elapsed_s`)", f"{summary['elapsed_s']:.2f}")
    cs = summary["checkpoint_s"]
    row("checkpoints: plan, read back, chunks written and flushed (`checkpoint_s`)", f"{cs:.3f}")
    row("checkpoints: `.chunks` removed at the end", f"{removal[0]:.4f}")
    row("**checkpoint overhead / whole sweep**", f"**{cost / wall:.2%}**")


def row(*cells: str) -> None:
    """One row of a markdown table."""
    print("| " + " | ".join(cells) + " |")


def parts(repeats: int = 7) -> None:
    print("\n## The pieces alone (best of 7)\n")
    base = nt.RunConfig()
    sweep = plan_sweep(base, grid=parse_grid(GRID, base.vehicle.n))
    b = base.to_dict()
    t_plan = []
    for _ in range(repeats):
        t = time.perf_counter()
        plan = sweep_plan(b, sweep.columns, sweep.rows, 256)
        t_plan.append(time.perf_counter() - t)
    rows = sweep.rows[:256].tolist()
    part = _run_chunk(b, sweep.columns, rows, None, 0)
    t_write, t_read = [], []
    with tempfile.TemporaryDirectory(prefix="ntrailer-resume-") as tmp:
        store = Checkpoints(Path(tmp) / "s", plan)
        store.start()
        span = _spans(len(sweep.rows), 256)[0]
        for _ in range(repeats):
            t = time.perf_counter()
            store.write(0, span, part, 0.0)
            t_write.append(time.perf_counter() - t)
            t = time.perf_counter()
            assert store.read(0, span) is not None
            t_read.append(time.perf_counter() - t)
        size = (store.path / "chunk-000000.npz").stat().st_size
    chunks = len(_spans(len(sweep.rows), 256))
    print("| piece | ms | per sweep of 10 201 runs (40 chunks), ms |\n|---|---|---|")
    w, r, p = min(t_write) * 1e3, min(t_read) * 1e3, min(t_plan) * 1e3
    row("the plan and its hash (10 201 runs)", f"{p:.2f}", f"{p:.1f}")
    median = statistics.median(t_write) * 1e3
    kib = size / 1024
    row(
        f"write a chunk of 256 runs, flushed ({kib:.0f} KiB)",
        f"{w:.2f} ({median:.2f})",
        f"{w * chunks:.1f}",
    )
    row("read it back and check it", f"{r:.2f}", f"{r * chunks:.1f}")


def dask(chunk: int = 128, duration: float = 10.0) -> None:
    import distributed

    print("\n## A killed Dask worker (LocalCluster, 2 worker processes x 1 thread)\n")
    base = nt.RunConfig(duration=duration)
    grid = {"x": np.linspace(-2, 2, 128).tolist(), "y": np.linspace(-2, 2, 8).tolist()}
    sweep = plan_sweep(base, grid=grid)  # 1024 runs
    chunks = len(_spans(len(sweep.rows), chunk))
    with tempfile.TemporaryDirectory(prefix="ntrailer-resume-") as tmp:
        with (
            distributed.LocalCluster(
                n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
            ) as cluster,
            distributed.Client(cluster) as client,
        ):
            addr = cluster.scheduler_address
            run_sweep(sweep, Path(tmp) / "warm", chunk=chunk, scheduler=addr, progress=False)
            times = {}
            for name in ("no fault", "killed", "no fault again", "killed again"):
                marker = Path(tmp) / f"marker-{name}"
                client.wait_for_workers(2, timeout=60)
                spec = f"exit:3:{marker}" if "killed" in name else None
                client.run(_setenv, spec)
                out = Path(tmp) / name.replace(" ", "-")
                t = time.perf_counter()
                run_sweep(sweep, out, chunk=chunk, scheduler=addr, progress=False)
                times[name] = time.perf_counter() - t
                client.run(_setenv, None)
                if "killed" in name:
                    assert marker.exists(), "the worker was not killed"
            same = all(
                (Path(tmp) / n / "runs.csv").read_bytes()
                == (Path(tmp) / "no-fault" / "runs.csv").read_bytes()
                for n in ("killed", "no-fault-again", "killed-again")
            )
        shutil.rmtree(tmp, ignore_errors=True)
    one_chunk = min(times["no fault"], times["no fault again"]) / chunks * 2  # 2 workers
    print(f"{len(sweep.rows)} runs of {duration:g} s in {chunks} chunks of {chunk}")
    print("| sweep | wall s |\n|---|---|")
    for name, t in times.items():
        print(f"| {name} | {t:.2f} |")
    extra = [times["killed"] - times["no fault"], times["killed again"] - times["no fault again"]]
    print(
        f"\none chunk's time on one worker: {one_chunk:.2f} s; a killed worker's extra wall "
        f"time: {extra[0]:.2f} s, {extra[1]:.2f} s; runs.csv byte-identical: {same}"
    )


def _setenv(value: str | None) -> None:
    if value is None:
        os.environ.pop(FAULT_ENV, None)
    else:
        os.environ[FAULT_ENV] = value


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--only", default="overhead,parts,dask")
    ap.add_argument("--grid", default=GRID)
    args = ap.parse_args()
    only = set(args.only.split(","))
    print(machine())
    if "parts" in only:
        parts()
    if "dask" in only:
        dask()
    if "overhead" in only:
        overhead(args.grid)
    print(f"\neffective cores at the end: {effective_cores():.2f} (2.0: both cores free)")


if __name__ == "__main__":
    main()

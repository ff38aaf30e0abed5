"""Whole commands and what they cost: ``simulate --json``/``--npz``, file formats, compile, sweep.

Run: python bench/bench_cli.py [--only simulate,formats,compile,sweep] [--repeats N]
[--sweep-rounds N] [--old SRC]

- ``simulate``: the wall time of ``ntrailer simulate --json out.json`` (and ``--npz``,
  and no output) as child processes, best of N, the variants taken in turn; with
  scipy importable (as in the dev extra, which python-control brings it into) and
  hidden (as in an install of ntrailer's own dependencies); and without each step of
  the command's quick start and end (:mod:`ntrailer._startup`: numba's BLAS probe
  skipped, ``gc.freeze()``), and without ntrailer's bytecode. Then where the time goes
  (interpreter start, imports, loading the engine from numba's cache, the run, the
  JSON write, the interpreter's exit), from time stamps inside the command's child.
  ntrailer's bytecode is compiled first, as an install does.
- ``formats``: size, write and read time of the JSON and NPZ forms for the default
  run (20 s) and a 200 s run, in this process; and the JSON writer's options.
- ``compile``: the engine's first compile with an empty numba cache
  (``NUMBA_CACHE_DIR`` a fresh temporary folder): a first ``simulate()`` (the loop of
  one run), then a first batch of the paper's law (the lanes' own loop, as a first
  sweep compiles it), then one of strategy ``safe`` (the lanes that step any
  controller); and the batch of the paper's law alone in a fresh cache; then the
  load from the cache.
- ``sweep``: ``ntrailer sweep --grid "x=-2:2:101,y=-2:2:101,theta=0"`` as a whole
  command (10 201 runs of 20 s at 1 kHz).

With ``--old SRC`` (or ``$NTRAILER_OLD_SRC``), the previous release runs the same
commands, alternately with this tree. The machine is shared and noisy: compare the
ratios, and read each figure as a best case.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from _common import (
    SRC,
    add_old_argument,
    best_of,
    child_env,
    compile_bytecode,
    drop_bytecode,
    effective_cores,
    machine,
    ntrailer_command,
    old_src,
    table,
    wall,
    wall_and_cpu,
)

BREAKDOWN = """
import sys, time
stamps = [("start", time.time())]
if {no_scipy}:
    sys.modules["scipy"] = None
import ntrailer.cli as cli
stamps.append(("imports", time.time()))
import ntrailer.io.result as result
engine = sys.modules["ntrailer.simulate"]
run = cli.simulate
def timed_run(*args, **kwargs):
    stamps.append(("argparse, checks", time.time()))
    engine.simulate(duration=0.001)  # numba loads the engine from its cache
    stamps.append(("load", time.time()))
    r = run(*args, **kwargs)
    stamps.append(("run", time.time()))
    return r
cli.simulate = timed_run
write = result.Result.to_json
def timed_write(self, path):
    write(self, path)
    stamps.append(("json", time.time()))
result.Result.to_json = timed_write
sys.argv = ["ntrailer", "simulate", "--json", {json_path!r}]
rc = cli.main()
stamps.append(("summary", time.time()))
import atexit, json
atexit.register(lambda: sys.stderr.write(json.dumps(stamps) + chr(10)))  # as late as can be
sys.exit(rc)
"""
"""``ntrailer simulate --json`` as the console script runs it, with time stamps
between its parts (wall clock, shared with the parent: the interpreter's start is
from the parent's launch to the first stamp, its exit from the last stamp to the
parent seeing the child end)."""

PARTS = ("start", "imports", "argparse, checks", "load", "run", "json", "summary", "exit")


def _run_breakdown(src: Path, tmp: Path, no_scipy: bool) -> dict[str, float]:
    code = BREAKDOWN.format(no_scipy=no_scipy, json_path=str(tmp / "b.json"))
    t0 = time.time()
    out = subprocess.run(
        [sys.executable, "-c", code], env=child_env(src), capture_output=True, text=True
    )
    t1 = time.time()
    if out.returncode != 0:
        raise RuntimeError(out.stderr[-2000:])
    stamps = json.loads(out.stderr.strip().splitlines()[-1])
    parts, before = {}, t0
    for name, t in stamps:
        parts[name] = t - before
        before = t
    parts["exit"] = t1 - before
    parts["whole"] = t1 - t0
    return parts


def bench_simulate(repeats: int, old: Path | None) -> None:
    print("\n## `ntrailer simulate` as a whole command (child processes)\n")
    tmp = Path(tempfile.mkdtemp(prefix="ntrailer-bench-"))
    trees = [("this tree", SRC)] + ([("previous", old)] if old is not None else [])
    for _, src in trees:
        compile_bytecode(src)
    print(
        "ntrailer's bytecode compiled first (as an install does; "
        f"PYTHONDONTWRITEBYTECODE={os.environ.get('PYTHONDONTWRITEBYTECODE', '')!r} here)\n"
    )
    try:
        json_out, npz_out = str(tmp / "out.json"), str(tmp / "out.npz")
        js, nz = ("--json", json_out), ("--npz", npz_out)
        # (tree, command, scipy importable) -> (src, args, no_scipy, without, bytecode)
        variants: dict[tuple[str, str, str], tuple[Path, tuple[str, ...], bool, tuple, bool]]
        variants = {
            ("this tree", "--json out.json", "yes"): (SRC, js, False, (), True),
            ("this tree", "--json out.json", "no"): (SRC, js, True, (), True),
            ("this tree", "--json out.json, BLAS probe made", "yes"): (
                SRC,
                js,
                False,
                ("probe",),
                True,
            ),
            ("this tree", "--json out.json, no gc.freeze()", "yes"): (
                SRC,
                js,
                False,
                ("freeze",),
                True,
            ),
            ("this tree", "--json out.json, neither", "yes"): (
                SRC,
                js,
                False,
                ("probe", "freeze"),
                True,
            ),
            ("this tree", "--json out.json, no bytecode", "yes"): (SRC, js, False, (), False),
            ("this tree", "--npz out.npz", "yes"): (SRC, nz, False, (), True),
            ("this tree", "--npz out.npz", "no"): (SRC, nz, True, (), True),
            ("this tree", "(no output)", "yes"): (SRC, (), False, (), True),
            ("this tree", "(no output)", "no"): (SRC, (), True, (), True),
        }
        if old is not None:
            for command, args in (("--json out.json", js), ("(no output)", ())):
                for hide in (False, True):
                    key = ("previous", command, "no" if hide else "yes")
                    variants[key] = (old, args, hide, (), True)

        def timed(src, args, hide, without, bytecode):
            for p in (json_out, npz_out):
                if os.path.exists(p):
                    os.remove(p)
            if bytecode:
                compile_bytecode(src)
                extra = {}
            else:
                drop_bytecode(src)
                extra = {"PYTHONDONTWRITEBYTECODE": "1"}
            argv = ntrailer_command("simulate", *args, no_scipy=hide, without=without)
            try:
                return wall_and_cpu(argv, src, **extra)
            finally:
                compile_bytecode(src)

        for v in variants.values():  # warm: the cache, the file system
            timed(*v)
        walls: dict[tuple[str, str, str], list[float]] = {key: [] for key in variants}
        cpus: dict[tuple[str, str, str], list[float]] = {key: [] for key in variants}
        for _ in range(repeats):
            for key, v in variants.items():
                w, c = timed(*v)
                walls[key].append(w)
                cpus[key].append(c)
        best = {key: min(v) for key, v in walls.items()}
        python = best_of(lambda: subprocess.run([sys.executable, "-c", "pass"]), repeats)
        rows = [
            [
                *key,
                f"{best[key]:.2f}",
                f"{sorted(walls[key])[len(walls[key]) // 2]:.2f}",
                f"{min(cpus[key]):.2f}",
            ]
            for key in variants
        ]
        print(f"best of {repeats}, the variants in turn; `python -c pass`: {python:.3f} s\n")
        print(
            table(
                ["tree", "ntrailer simulate ...", "scipy importable", "s", "median s", "CPU s"],
                rows,
            )
        )
        if old is not None:
            for hide in ("yes", "no"):
                a = best[("previous", "--json out.json", hide)]
                b = best[("this tree", "--json out.json", hide)]
                print(f"\n--json, scipy importable: {hide}: this tree / previous = {b / a:.2f}")

        print("\n### Where the time goes (the command in child processes, best of each part)\n")
        parts: dict[tuple[str, bool], dict[str, float]] = {}
        for _ in range(repeats):
            for name, src in trees:
                for hide in (False, True):
                    got = _run_breakdown(src, tmp, hide)
                    have = parts.setdefault((name, hide), {})
                    for k, v in got.items():
                        have[k] = min(have.get(k, float("inf")), v)
        rows = []
        for (name, hide), p in parts.items():
            known = sum(p.get(k, 0.0) for k in PARTS)
            rows.append(
                [name, "no" if hide else "yes"]
                + [f"{p.get(k, 0.0):.3f}" for k in PARTS]
                + [f"{known:.3f}", f"{p['whole']:.3f}"]
            )
        print(
            table(
                [
                    "tree",
                    "scipy",
                    "interpreter start",
                    "import ntrailer.cli",
                    "argparse, checks (and the BLAS probe skipped)",
                    "engine load (numba's cache)",
                    "the run",
                    "JSON write",
                    "summary line",
                    "interpreter exit",
                    "sum of the bests",
                    "best whole",
                ],
                rows,
            )
        )
        print(
            "\n(the previous release's simulate is pure Python: its 'engine load' is only "
            "a first tiny run, and its run is the Python loop)"
        )
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def bench_formats(repeats: int) -> None:
    import ntrailer as nt
    from ntrailer.io.files import atomic_write
    from ntrailer.io.npz import read_npz, write_npz
    from ntrailer.io.result import _collector_paused, _plain

    print("\n## What each format costs (this process)\n")
    tmp = Path(tempfile.mkdtemp(prefix="ntrailer-bench-"))
    rows, options = [], []
    try:
        for duration in (20.0, 200.0):
            r = nt.simulate(duration=duration)
            reps = repeats if duration <= 20 else max(2, repeats // 2)
            pj, pn = tmp / "r.json", tmp / "r.npz"
            t_wj = best_of(lambda r=r, pj=pj: r.to_json(pj), reps)
            t_rj = best_of(lambda pj=pj: nt.Result.from_json(pj), reps)
            t_wn = best_of(lambda r=r, pn=pn: write_npz(r, pn), reps)
            t_rn = best_of(lambda pn=pn: read_npz(pn), reps)
            for name, size, w, rd in (
                ("JSON", pj.stat().st_size, t_wj, t_rj),
                ("NPZ", pn.stat().st_size, t_wn, t_rn),
            ):
                rows.append([f"{duration:g} s", name, f"{size / 1e6:.1f}", f"{w:.3f}", f"{rd:.3f}"])
            # the JSON writer's options
            ref = tmp / "ref.json"

            def before(r=r, ref=ref):  # to_dict with the collector on, then json.dump
                data = {k: _plain(k, v) for k, v in r._entries()}
                atomic_write(ref, lambda f: json.dump(data, f, allow_nan=False))

            t_dump = best_of(before, reps)
            same = ref.read_bytes() == pj.read_bytes()
            options.append(
                [
                    f"{duration:g} s",
                    "json.dump(to_dict()) (the writer before)",
                    f"{ref.stat().st_size / 1e6:.1f}",
                    f"{t_dump:.3f}",
                    "same bytes" if same else "DIFFERENT",
                ]
            )
            options.append(
                [
                    f"{duration:g} s",
                    "to_json now: json.dumps per entry, collector paused",
                    f"{pj.stat().st_size / 1e6:.1f}",
                    f"{t_wj:.3f}",
                    "reference",
                ]
            )
            p2 = tmp / "slim.json"

            def slim(r=r, p2=p2):  # to_json's way, without the two derived entries
                with open(p2, "w", encoding="utf-8") as f:
                    sep = "{"
                    for key, value in r._entries():
                        if key in ("axles", "lyapunov"):
                            continue
                        with _collector_paused():
                            text = json.dumps(_plain(key, value), allow_nan=False)
                        f.write(f"{sep}{json.dumps(key)}: {text}")
                        sep = ", "
                    f.write("}")

            t_slim = best_of(slim, reps)
            options.append(
                [
                    f"{duration:g} s",
                    "without the derived axles and lyapunov (a schema change)",
                    f"{p2.stat().st_size / 1e6:.1f}",
                    f"{t_slim:.3f}",
                    "not the schema",
                ]
            )
            try:
                import orjson
            except ImportError:
                pass
            else:
                import numpy as np

                p3 = tmp / "or.json"

                def contiguous(v):
                    if isinstance(v, np.ndarray):
                        return np.ascontiguousarray(v)
                    if isinstance(v, dict):
                        return {k: contiguous(x) for k, x in v.items()}
                    return v

                def orj(r=r, p3=p3):
                    data = {k: contiguous(v) for k, v in r._entries()}
                    p3.write_bytes(orjson.dumps(data, option=orjson.OPT_SERIALIZE_NUMPY))

                t_or = best_of(orj, reps)
                back = json.loads(p3.read_bytes())
                equal = back == json.loads(pj.read_bytes())
                options.append(
                    [
                        f"{duration:g} s",
                        f"orjson {orjson.__version__} on the arrays (not a dependency)",
                        f"{p3.stat().st_size / 1e6:.1f}",
                        f"{t_or:.3f}",
                        "same values" if equal else "DIFFERENT values",
                    ]
                )
        print(f"best of {repeats} (of {max(2, repeats // 2)} for 200 s)\n")
        print(table(["run", "format", "MB", "write, s", "read (checked), s"], rows))
        print("\nthe JSON writer's options:\n")
        print(table(["run", "writer", "MB", "write, s", "output"], options))
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


COMPILE = """
import json, time
t0 = time.perf_counter()
import ntrailer as nt
from ntrailer.engine.batch import simulate_batch
t1 = time.perf_counter()
out = {"imports": t1 - t0}
if {serial}:
    nt.simulate(duration=0.01)
    out["serial"] = time.perf_counter() - t1
t2 = time.perf_counter()
c = nt.RunConfig(duration=0.01)
simulate_batch([c, c])
out["parallel"] = time.perf_counter() - t2
t3 = time.perf_counter()
simulate_batch([c.replace(strategy="safe")] * 2)
out["strategy"] = time.perf_counter() - t3
print(json.dumps(out))
"""


def _compile_child(src: Path, cache: str, serial: bool) -> tuple[dict[str, float], bool]:
    out = subprocess.run(
        [sys.executable, "-c", COMPILE.replace("{serial}", str(serial))],
        env=child_env(src, NUMBA_CACHE_DIR=cache),
        capture_output=True,
        text=True,
    )
    if out.returncode != 0:
        raise RuntimeError(out.stderr[-2000:])
    return json.loads(out.stdout.strip().splitlines()[-1]), "compiling" in out.stderr


def bench_compile(rounds: int, old: Path | None) -> None:
    print("\n## The engine's first compile, and its load from the cache\n")
    trees = [("this tree", SRC)] + ([("previous", old)] if old is not None else [])
    rows = []
    results: dict[str, list] = {}
    for _ in range(rounds):
        for name, src in trees:
            with tempfile.TemporaryDirectory(prefix="numba-cache-") as cache:
                first, said = _compile_child(src, cache, serial=True)
                cached, _ = _compile_child(src, cache, serial=True)
            with tempfile.TemporaryDirectory(prefix="numba-cache-") as cache:
                alone, _ = _compile_child(src, cache, serial=False)
            results.setdefault(name, []).append((first, cached, alone, said))
    for name, runs in results.items():

        def low(i: int, key: str, runs=runs) -> float:
            return min(r[i].get(key, float("nan")) for r in runs)

        rows.append(
            [
                name,
                f"{low(0, 'serial'):.1f}",
                f"{low(0, 'parallel'):.1f}",
                f"{low(0, 'serial') + low(0, 'parallel'):.1f}",
                f"{low(2, 'parallel'):.1f}",
                f"{low(0, 'strategy'):.1f}",
                f"{low(1, 'serial'):.2f}",
                f"{low(1, 'parallel'):.2f}",
                "yes" if all(r[3] for r in runs) else "no",
            ]
        )
    print(f"best of {rounds} rounds, each in a fresh NUMBA_CACHE_DIR\n")
    print(
        table(
            [
                "tree",
                "simulate(): the single-run loop, s",
                "then simulate_batch: the paper law's lanes, s",
                "both, s",
                "the lanes alone (a first sweep), s",
                "then a batch of strategy safe: the other lanes, s",
                "cached: simulate(), s",
                "cached: simulate_batch, s",
                "message on stderr",
            ],
            rows,
        )
    )
    print(
        "\n(the previous release's simulate() was pure Python: its 'serial kernel' figure "
        "is a first short run; its batch kernel is the only compile)"
    )


def bench_sweep(rounds: int, old: Path | None) -> None:
    print('\n## `ntrailer sweep --grid "x=-2:2:101,y=-2:2:101,theta=0"` (whole command)\n')
    trees = [("this tree", SRC)] + ([("previous", old)] if old is not None else [])
    best = {name: float("inf") for name, _ in trees}
    for _ in range(rounds):
        for name, src in trees:
            with tempfile.TemporaryDirectory(prefix="ntrailer-sweep-") as tmp:
                argv = ntrailer_command(
                    "sweep", "--grid", "x=-2:2:101,y=-2:2:101,theta=0", "--out", tmp + "/s", "-q"
                )
                best[name] = min(best[name], wall(argv, src))
    steps = 10_201 * 20_000
    print(f"effective cores after the sweeps: {effective_cores():.2f} (2.0: both cores free)\n")
    rows = [[name, f"{t:.1f}", f"{steps / t / 1e6:.2f}"] for name, t in best.items()]
    print(f"best of {rounds} rounds, the trees in turn; 10 201 runs x 20 000 samples\n")
    print(table(["tree", "s", "M vehicle-steps/s over the whole command"], rows))
    if old is not None:
        print(f"\nthis tree / previous = {best['this tree'] / best['previous']:.2f} (time)")


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--only", default="simulate,formats,compile,sweep")
    ap.add_argument("--repeats", type=int, default=5, help="best of N (commands, writes)")
    ap.add_argument("--compile-rounds", type=int, default=2)
    ap.add_argument("--sweep-rounds", type=int, default=2)
    add_old_argument(ap)
    args = ap.parse_args()
    old = old_src(args.old)
    only = set(args.only.split(","))
    print(machine())
    t0 = time.perf_counter()
    if "simulate" in only:
        bench_simulate(args.repeats, old)
    if "formats" in only:
        bench_formats(args.repeats)
    if "compile" in only:
        bench_compile(args.compile_rounds, old)
    if "sweep" in only:
        bench_sweep(args.sweep_rounds, old)
    print(f"\n(bench_cli took {time.perf_counter() - t0:.0f} s)")


if __name__ == "__main__":
    main()

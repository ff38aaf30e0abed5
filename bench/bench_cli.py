"""Whole commands and what they cost: ``simulate --json``/``--npz``, file formats, compile, sweep.

Run: python bench/bench_cli.py [--only simulate,formats,compile,sweep] [--repeats N]
[--sweep-rounds N] [--old SRC]

- ``simulate``: the wall time of ``ntrailer simulate --json out.json`` (and ``--npz``,
  and no output) as child processes, best of N, the variants taken in turn; then where
  the time goes (interpreter, imports, loading the engine from numba's cache, the
  run, the writes), measured inside children. Each with scipy importable (as in the
  dev extra, which python-control brings it into) and hidden (as in an install of
  ntrailer's own dependencies).
- ``formats``: size, write and read time of the JSON and NPZ forms for the default
  run (20 s) and a 200 s run, in this process; and the JSON writer's options.
- ``compile``: the engine's first compile with an empty numba cache
  (``NUMBA_CACHE_DIR`` a fresh temporary folder), then its load from that cache.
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
    effective_cores,
    machine,
    ntrailer_command,
    old_src,
    table,
    wall,
)

BREAKDOWN = """
import json, sys, time
if {no_scipy}:
    sys.modules["scipy"] = None
t0 = time.perf_counter()
import ntrailer.cli
t1 = time.perf_counter()
from ntrailer import simulate
simulate(duration=0.001)
t2 = time.perf_counter()
r = simulate()
t3 = time.perf_counter()
r.to_json({json_path!r})
t4 = time.perf_counter()
out = dict(imports=t1 - t0, load=t2 - t1, run=t3 - t2, json=t4 - t3)
try:
    from ntrailer.npz import write_npz
except ImportError:
    pass
else:
    write_npz(r, {npz_path!r})
    out["npz"] = time.perf_counter() - t4
print(json.dumps(out))
"""


def _run_breakdown(src: Path, tmp: Path, no_scipy: bool) -> dict[str, float]:
    code = BREAKDOWN.format(
        no_scipy=no_scipy, json_path=str(tmp / "b.json"), npz_path=str(tmp / "b.npz")
    )
    out = subprocess.run(
        [sys.executable, "-c", code], env=child_env(src), capture_output=True, text=True
    )
    if out.returncode != 0:
        raise RuntimeError(out.stderr[-2000:])
    return json.loads(out.stdout.strip().splitlines()[-1])


def bench_simulate(repeats: int, old: Path | None) -> None:
    print("\n## `ntrailer simulate` as a whole command (child processes)\n")
    tmp = Path(tempfile.mkdtemp(prefix="ntrailer-bench-"))
    try:
        json_out, npz_out = str(tmp / "out.json"), str(tmp / "out.npz")
        variants = {
            ("this tree", "--json out.json", "yes"): (SRC, ("--json", json_out), False),
            ("this tree", "--json out.json", "no"): (SRC, ("--json", json_out), True),
            ("this tree", "--json out.json, gc.freeze() at exit", "no"): (
                SRC,
                ("--json", json_out),
                "freeze",
            ),
            ("this tree", "--npz out.npz", "yes"): (SRC, ("--npz", npz_out), False),
            ("this tree", "--npz out.npz", "no"): (SRC, ("--npz", npz_out), True),
            ("this tree", "(no output)", "yes"): (SRC, (), False),
            ("this tree", "(no output)", "no"): (SRC, (), True),
        }
        if old is not None:
            variants[("previous", "--json out.json", "yes")] = (old, ("--json", json_out), False)
            variants[("previous", "--json out.json", "no")] = (old, ("--json", json_out), True)
            variants[("previous", "(no output)", "yes")] = (old, (), False)
            variants[("previous", "(no output)", "no")] = (old, (), True)

        def command(args, hide):
            return ntrailer_command("simulate", *args, no_scipy=bool(hide), freeze=hide == "freeze")

        for src, args, hide in variants.values():  # warm: the cache, the file system
            wall(command(args, hide), src)
        best = dict.fromkeys(variants, float("inf"))
        for _ in range(repeats):
            for key, (src, args, hide) in variants.items():
                for p in (json_out, npz_out):
                    if os.path.exists(p):
                        os.remove(p)
                t = wall(command(args, hide), src)
                best[key] = min(best[key], t)
        python = best_of(lambda: subprocess.run([sys.executable, "-c", "pass"]), repeats)
        rows = [[*key, f"{t:.2f}"] for key, t in best.items()]
        print(f"best of {repeats}, the variants in turn; `python -c pass`: {python:.3f} s\n")
        print(table(["tree", "ntrailer simulate ...", "scipy importable", "s"], rows))
        if old is not None:
            for hide in ("yes", "no"):
                a = best[("previous", "--json out.json", hide)]
                b = best[("this tree", "--json out.json", hide)]
                print(f"\n--json, scipy importable: {hide}: this tree / previous = {b / a:.2f}")

        print("\n### Where the time goes (inside child processes, best of each part)\n")
        trees = [("this tree", SRC)] + ([("previous", old)] if old is not None else [])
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
            whole = best[(name, "--json out.json", "no" if hide else "yes")]
            known = python + sum(p[k] for k in ("imports", "load", "run", "json"))
            rows.append(
                [
                    name,
                    "no" if hide else "yes",
                    f"{python:.3f}",
                    f"{p['imports']:.3f}",
                    f"{p['load']:.3f}",
                    f"{p['run']:.3f}",
                    f"{p['json']:.3f}",
                    f"{p['npz']:.3f}" if "npz" in p else "-",
                    f"{whole - known:.3f}",
                    f"{whole:.2f}",
                ]
            )
        print(
            table(
                [
                    "tree",
                    "scipy",
                    "interpreter",
                    "import ntrailer.cli",
                    "engine load (1st call)",
                    "the run",
                    "JSON write",
                    "(NPZ write)",
                    "rest: argparse, checks, summary, interpreter exit",
                    "whole --json",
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
    from ntrailer.files import atomic_write
    from ntrailer.npz import read_npz, write_npz
    from ntrailer.result import _collector_paused, _plain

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
from ntrailer.batch import simulate_batch
t1 = time.perf_counter()
out = {"imports": t1 - t0}
if {serial}:
    nt.simulate(duration=0.01)
    out["serial"] = time.perf_counter() - t1
t2 = time.perf_counter()
c = nt.RunConfig(duration=0.01)
simulate_batch([c, c])
out["parallel"] = time.perf_counter() - t2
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
                "simulate(): serial kernel, s",
                "then simulate_batch: parallel kernel, s",
                "both, s",
                "parallel kernel alone, s",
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

"""This tree against another checkout, in turn: the figures a refactor must keep (issue 21).

Run: python bench/bench_against.py OLD_SRC [--rounds 3] [--quick]

OLD_SRC is another checkout's ``src`` folder (e.g. a ``git worktree`` of the previous
main). Each case runs in a child process with ``PYTHONPATH`` set to one tree, the two
trees alternately, ``--rounds`` times; each figure is the best over the rounds, so a
busy spell on the machine hits both alike. The cases:

- ``simulate``: one ``ntrailer.simulate(duration=20)`` (20 000 samples, n = 3), warm;
- ``controller``: ``Controller.step`` per call, the paper's defaults, warm;
- ``lanes``: strategies paper, safe and dock on the lanes, 400 starts of 20 s each
  (x, y in [-2, 2], 2 threads), vehicle-steps per second;
- ``compile``: the first ``simulate(duration=1)`` in a fresh numba cache (s).

Prints each figure for both trees and the ratio new / old.
"""

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parent.parent / "src"

CASES = {
    "simulate": """
import time, ntrailer as nt
nt.simulate(duration=0.5)
best = float("inf")
for _ in range(REPEATS):
    t0 = time.perf_counter()
    nt.simulate(duration=20.0)
    best = min(best, time.perf_counter() - t0)
print(best)
""",
    "controller": """
import time, numpy as np, ntrailer as nt
ctrl = nt.Controller(nt.RunConfig())
q = np.array(ctrl.params.q0)
ctrl.step(0.0, q)
best = float("inf")
for r in range(REPEATS):
    ctrl = nt.Controller(nt.RunConfig())
    t0 = time.perf_counter()
    for k in range(20000):
        ctrl.step(k * 1e-3, q)
    best = min(best, (time.perf_counter() - t0) / 20000)
print(best)
""",
    "lanes": """
import time, numpy as np, ntrailer as nt
from ntrailer.engine.batch import simulate_batch
xs = np.linspace(-2, 2, 20)
cfgs = [nt.RunConfig(strategy=s, initial=(x, y, 0, 0, 0, 0), u_max=1.0, w_max=4.0)
        for s in ("paper", "safe", "dock") for x in xs for y in xs if abs(x) + abs(y) > 0.3]
simulate_batch(cfgs[:8], threads=2)
best = float("inf")
for _ in range(REPEATS):
    t0 = time.perf_counter()
    simulate_batch(cfgs, threads=2)
    best = min(best, time.perf_counter() - t0)
print(sum(c.samples for c in cfgs) / best)
""",
    "compile": """
import time
t0 = time.perf_counter()
import ntrailer as nt
nt.simulate(duration=1.0)
print(time.perf_counter() - t0)
""",
}
UNITS = {"simulate": "s", "controller": "s/call", "lanes": "steps/s", "compile": "s"}


def run(src: Path, case: str, repeats: int) -> float:
    env = dict(os.environ, PYTHONPATH=str(src))
    with tempfile.TemporaryDirectory() as cache:
        if case == "compile":
            env["NUMBA_CACHE_DIR"] = cache
        code = CASES[case].replace("REPEATS", str(repeats))
        out = subprocess.run(
            [sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True
        )
    return float(out.stdout.strip().splitlines()[-1])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("old_src", help="the other checkout's src folder")
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--quick", action="store_true", help="fewer repeats in each child")
    ap.add_argument("--cases", default=",".join(CASES), help="comma-separated cases")
    args = ap.parse_args()
    old = Path(args.old_src).resolve()
    repeats = 2 if args.quick else 5
    results = {}
    for case in args.cases.split(","):
        figures = {"new": [], "old": []}
        for _ in range(args.rounds):
            for name, src in (("new", HERE), ("old", old)):
                figures[name].append(run(src, case, 1 if case == "compile" else repeats))
        higher_is_better = case == "lanes"
        pick = max if higher_is_better else min
        new, old_v = pick(figures["new"]), pick(figures["old"])
        results[case] = {"new": new, "old": old_v, "ratio": new / old_v, "unit": UNITS[case]}
        print(
            f"{case:10s} new {new:.4g} {UNITS[case]}  old {old_v:.4g}  new/old {new / old_v:.3f}",
            flush=True,
        )
    print(json.dumps(results))


if __name__ == "__main__":
    main()

"""The fault-injection sweep of issue 24 (docs/faults.md): the dock under sensor faults.

Two cases, each on a grid of straight starts (x, y over a box, the last trailer's
heading 0 or π/2), with random faults drawn per run from the run's own seed:

* n = 3, the paper's geometry, |u_0| <= 1 m/s, |ω_0| <= 4 rad/s, |du_0/dt| <= 2 m/s²,
  |dω_0/dt| <= 20 rad/s², 1 kHz, starts over [-2, 2]², 60 s;
* the ``agv`` preset (0.8 m/s, 1.2 rad/s, no rate limits, 100 Hz), starts over
  [-4, 4]², 90 s;

faults per run: 0-3 dropouts of 0.05-0.25 s and 0-5 outliers (up to 1 m on a position,
1 rad on a heading, on any entry) at uniform times in the first ``ACTIVE`` seconds, a
clock jitter of σ = 0.1 dt, 1 % of the samples late by up to 2 dt (one lateness per run,
uniform in (0, 2 dt]). Each case is run twice on the same starts: without faults (the
lane engine, today's rows) and with them (the scalar engine).

    python examples/fault_study.py            # 11 x 11 x 2 starts per case (minutes)
    python examples/fault_study.py --grid 41  # the issue's 41 x 41 x 2 (about an hour)
    python examples/fault_study.py --case "paper n = 3, noise, slip"  # a case beyond it

It prints the table of docs/faults.md and writes it, with every number, to
``--json`` if given.
"""

from __future__ import annotations

import argparse
import json
import math
import time
from typing import Any

import numpy as np

import ntrailer as nt
from ntrailer.config.run import load_preset
from ntrailer.control import faults as fl
from ntrailer.engine.batch import run_engine
from ntrailer.engine.metrics import METRICS

CASES = {
    "paper n = 3": {
        "base": dict(strategy="dock", u_max=1.0, w_max=4.0, du_max=2.0, dw_max=20.0, duration=60.0),
        "box": 2.0,
        "active": 20.0,  # s: faults fall in the first 20 s (the dock takes 13 s median)
    },
    "agv": {"base": "agv", "box": 4.0, "active": 50.0},
    # beyond the issue: a prediction that is not exact (noise, the slip pulse, the estimator)
    "paper n = 3, noise, slip": {
        "base": dict(
            strategy="dock",
            u_max=1.0,
            w_max=4.0,
            du_max=2.0,
            dw_max=20.0,
            duration=60.0,
            noise=(0.0005, 0.005),
            slip="paper",
            estimator="model",
        ),
        "box": 2.0,
        "active": 20.0,
    },
}
CASES["agv, noise, slip"] = {"base": "agv-noisy", "box": 4.0, "active": 50.0}
ISSUE_CASES = ("paper n = 3", "agv")  # the issue's sweep (the default)
MAX_DROPOUTS, DROP_LEN = 3, (0.05, 0.25)  # count, length (s)
MAX_OUTLIERS, OUT_POS, OUT_ANG = 5, 1.0, 1.0  # count, largest |dq| (m, rad)
JITTER, LATE_SHARE, LATE_MAX = 0.1, 0.01, 2.0  # σ (dt), share, lateness (dt)


def base_config(case: str) -> nt.RunConfig:
    """The case's configuration, before the start and the faults."""
    base = CASES[case]["base"]
    if base in ("agv", "agv-noisy"):
        m = load_preset("agv")
        m.update(strategy="dock", duration=90.0)
        if base == "agv-noisy":  # the noise and slip of the noisy paper case
            m.update(noise=[0.0005, 0.005], slip="paper", estimator="model")
        return nt.RunConfig.from_mapping(m)
    return nt.RunConfig(**base)


def starts(case: str, grid: int) -> list[tuple[float, ...]]:
    """Straight starts: ``grid`` x ``grid`` over the box, headings 0 and π/2."""
    c = base_config(case)
    n, box = c.vehicle.n, CASES[case]["box"]
    out = []
    for x in np.linspace(-box, box, grid):
        for y in np.linspace(-box, box, grid):
            for th in (0.0, math.pi / 2):
                out.append((float(x), float(y)) + (th,) * (n + 1))
    return out


def random_faults(rng: np.random.Generator, config: nt.RunConfig, active: float) -> list[str]:
    """One run's fault specs, drawn as the issue says."""
    dt, m = config.dt, config.vehicle.n + 3
    specs = [f"jitter:{JITTER * dt!r}", f"late:{LATE_SHARE!r},{rng.uniform(0, LATE_MAX) * dt!r}"]
    for _ in range(rng.integers(0, MAX_DROPOUTS + 1)):
        t0 = rng.uniform(0.0, active)
        specs.append(f"dropout:{t0!r},{t0 + rng.uniform(*DROP_LEN)!r}")
    for _ in range(rng.integers(0, MAX_OUTLIERS + 1)):
        i = int(rng.integers(0, m))
        big = OUT_POS if i < 2 else OUT_ANG
        specs.append(f"outlier:{rng.uniform(0.0, active)!r},{i},{rng.uniform(-big, big)!r}")
    return specs


def _rows(out: dict[str, Any]) -> dict[str, np.ndarray]:
    return {name: out["rows"][:, j] for j, name in enumerate(METRICS)}


def run_case(case: str, grid: int, threads: int | None = None) -> dict[str, Any]:
    """The case on its grid, without and with faults: the study's numbers."""
    base = base_config(case)
    qs = starts(case, grid)
    clean = [base.replace(initial=q) for q in qs]
    faulted = [
        c.replace(faults=random_faults(np.random.default_rng([i, 24]), c, CASES[case]["active"]))
        for i, c in enumerate(clean)
    ]
    t0 = time.perf_counter()
    a = run_engine(clean, record=False, threads=threads)
    t1 = time.perf_counter()
    b = run_engine(faulted, record=False, threads=threads)
    t2 = time.perf_counter()
    ra, rb = _rows(a), _rows(b)
    fouts = np.array([f["fout"] for f in b["faults"]])
    lim = base.limits
    long_drops = stopped = docked_after = stood_docked = 0
    distances = []
    for i, f in enumerate(b["faults"]):
        intervals = sorted(f["schedule"]["dropouts"])
        # the dropouts as the controller sees them: overlapping ones merge
        merged: list[list[float]] = []
        for s, e in intervals:
            if merged and s <= merged[-1][1]:
                merged[-1][1] = max(merged[-1][1], e)
            else:
                merged.append([s, e])
        if any(e - s > base.dropout_max for s, e in merged):
            long_drops += 1
        n_st = int(min(f["fout"][fl.F_NSTOPS], fl.MAX_STOPS))
        if n_st:
            stopped += 1
            distances += [float(x) for x in f["stops"][:n_st, 3]]
            resumed = f["stops"][:n_st, 2]
            # docked after the measurements returned: every sample from dock_time to the
            # end is docked, so a run docked at its end whose every stop resumed is (a
            # stop that began after dock_time stood docked through the dropout)
            if rb["docked"][i] == 1.0 and np.isfinite(resumed).all():
                docked_after += 1
                if f["stops"][0, 0] >= rb["dock_time"][i]:
                    stood_docked += 1
    outside = (
        (fouts[:, fl.F_OUTSIDE] > 0)
        | (rb["max_abs_u0"] > lim.u_max * (1 + 1e-12))
        | (rb["max_abs_w0"] > lim.w_max * (1 + 1e-12))
    )
    med_a = float(np.nanmedian(ra["dock_time"]))
    med_b = float(np.nanmedian(rb["dock_time"]))
    return {
        "case": case,
        "runs": len(qs),
        "elapsed_s": {"clean": t1 - t0, "faults": t2 - t1},
        "clean": {
            "jackknifes": int(np.isfinite(ra["jackknife_time"]).sum()),
            "docked_share": float(ra["docked"].mean()),
            "dock_time_median": med_a,
        },
        "faults": {
            "jackknifes": int(np.isfinite(rb["jackknife_time"]).sum()),
            "runs_with_commands_outside_limits": int(outside.sum()),
            "worst_rate_ratio": float(fouts[:, fl.F_RATIO].max()),
            "docked_share": float(rb["docked"].mean()),
            "dock_time_median": med_b,
            "dock_time_change": med_b / med_a - 1.0,
            "dropouts": int(fouts[:, fl.F_NDROP].sum()),
            "rejected_samples": int(fouts[:, fl.F_NREJ].sum()),
            "refused_samples": int(fouts[:, fl.F_REFUSED].sum()),
            "predicted_time": float(fouts[:, fl.F_TPRED].sum()),
            "runs_with_a_dropout_past_dropout_max": long_drops,
            "runs_with_a_controlled_stop": stopped,
            "of_which_docked_after": docked_after,
            "of_which_stood_docked": stood_docked,
            "stop_distance_max": max(distances) if distances else None,
        },
    }


def table(results: list[dict[str, Any]]) -> str:
    """The Markdown table of docs/faults.md."""
    lines = [
        "| case | runs | jackknifes | runs with commands outside the limits | docked_share "
        "| dock time median (s) | vs fault-free | rejected / refused samples | controlled stops "
        "(docked after) |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for r in results:
        c, f = r["clean"], r["faults"]
        lines.append(
            f"| {r['case']}, fault-free | {r['runs']} | {c['jackknifes']} | – | "
            f"{c['docked_share']:.4f} | {c['dock_time_median']:.2f} | – | – | – |"
        )
        lines.append(
            f"| {r['case']}, faults | {r['runs']} | {f['jackknifes']} | "
            f"{f['runs_with_commands_outside_limits']} | {f['docked_share']:.4f} | "
            f"{f['dock_time_median']:.2f} | {f['dock_time_change']:+.2%} | "
            f"{f['rejected_samples']} / {f['refused_samples']} | "
            f"{f['runs_with_a_controlled_stop']} ({f['of_which_docked_after']}) |"
        )
    return "\n".join(lines)


def main() -> None:
    """Run the study and print its table."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--grid", type=int, default=11, help="starts per axis (41: the issue's)")
    ap.add_argument("--threads", type=int, default=None)
    ap.add_argument("--case", choices=list(CASES), action="append")
    ap.add_argument("--json", help="write every number here")
    args = ap.parse_args()
    results = [run_case(c, args.grid, args.threads) for c in (args.case or ISSUE_CASES)]
    print(table(results))
    if args.json:
        with open(args.json, "w", encoding="utf-8") as f:
            json.dump(results, f, indent=1)


if __name__ == "__main__":
    main()

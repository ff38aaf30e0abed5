"""Every shipped yard: how often ``--planner search`` plans, how fast, and whether it docks.

For each yard (``src/ntrailer/data/yards/*.toml``), ``--starts`` seeded starts near
the yard's own (the last trailer moved by up to ``--spread`` m in x and y, its heading
turned by up to 0.3 rad, the train straight); a start whose footprint breaks the
clearance is drawn again (only feasible starts count). Per yard: the share planned
within ``plan_time_max``, the planning wall times (median, 95th percentile, max; after a
first plan that compiles), the manoeuvre time, path length and cusps; with
``--execute K``, the first K plans are also simulated on the kinematic plant (docked,
collisions, least clearance).

``--peer K`` runs OMPL's control-based KPIECE1 with the model as its propagator on the
first K starts, in the same process (``bench/_ompl_peer.py``; ``pip install ompl``).

``--variants`` runs the loading dock with n = 1, 2, 3 trailers and the warehouse aisle
with n = 1, 2, 3 and 5 carts instead (:data:`VARIANTS`: the lengths of each).

    PYTHONPATH=src python bench/bench_yards.py --starts 20 --execute 3
    PYTHONPATH=src python bench/bench_yards.py --starts 200 --json yards.json   # the study
    PYTHONPATH=src python bench/bench_yards.py --variants --starts 20
"""

from __future__ import annotations

import argparse
import glob
import json
import math
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "src"))

from ntrailer.config.run import RunConfig, load_toml  # noqa: E402
from ntrailer.model.geometry import train_clearance  # noqa: E402
from ntrailer.planning.searchplan import NoPlan, plan_for  # noqa: E402

YARDS = Path(__file__).resolve().parents[1] / "src" / "ntrailer" / "data" / "yards"


def _dock(n: int) -> dict[str, object]:
    """The loading dock's truck with ``n`` trailers of 8 m (n = 1), 5 m (2) or 4 m (3)
    drawbar each (hitch 0.5 m behind each axle; a trailer reaches ``L - 0.5`` m ahead of
    its axle and 1.5, 1.0 or 1.0 m behind; the truck as shipped)."""
    length = {1: 8.0, 2: 5.0, 3: 4.0}[n]
    rear = 1.5 if n == 1 else 1.0
    return {
        "trailers": n,
        "L": [length] * n,
        "Lh": [0.5] * n,
        "footprint_front": [5.0] + [length - 0.5] * n,
        "footprint_rear": [1.0] + [rear] * n,
        "initial": [-18.0, 6.0] + [0.0] * (n + 1),
    }


def _aisle(n: int) -> dict[str, object]:
    """The aisle's tug with ``n`` carts as shipped (1.2 m drawbars, hitches 0.3 m)."""
    return {
        "trailers": n,
        "L": [1.2] * n,
        "Lh": [0.3] * n,
        "footprint_front": [0.8] + [0.9] * n,
        "footprint_rear": [0.4] + [0.5] * n,
        "initial": [-15.0, 0.0] + [0.0] * (n + 1),
    }


VARIANTS = [("loading_dock", n, _dock(n)) for n in (1, 2, 3)] + [
    ("warehouse_aisle", n, _aisle(n)) for n in (1, 2, 3, 5)
]
"""``(yard, n, changes)``: the train variants of issue 23's targets."""


def starts(config: RunConfig, count: int, spread: float, seed: int) -> list[tuple[float, ...]]:
    """``count`` seeded feasible starts around the yard's own (module docstring)."""
    rng = np.random.default_rng(seed)
    veh = config.vehicle
    L, Lh = np.array(veh.L), np.array(veh.Lh)
    w, f, r = config.footprint.arrays()
    packed = config.yard.pack()
    base = np.array(config.initial, dtype=float)
    out: list[tuple[float, ...]] = []
    tries = 0
    while len(out) < count and tries < 100 * count:
        tries += 1
        q = base.copy()
        q[:2] += rng.uniform(-spread, spread, 2)
        q[2:] = base[-1] + rng.uniform(-0.3, 0.3)
        d, _, _ = train_clearance(q, L, Lh, w, f, r, packed)
        if d >= max(config.yard.clearance, 1e-9):
            out.append(tuple(float(v) for v in q))
    return out


def run_yard(
    path: Path, args: argparse.Namespace, changes: dict[str, object] | None = None
) -> dict[str, object]:
    data = load_toml(path)
    data.update(changes or {})
    data.update(planner="search", strategy="dock", plan_time_max=args.plan_time_max)
    config = RunConfig.from_mapping(data)
    t0 = time.perf_counter()
    try:  # the first plan compiles the search and builds the goal's exits: not counted
        plan_for(config)
    except NoPlan:
        pass
    first = time.perf_counter() - t0
    times, durations, lengths, cusps, failures = [], [], [], [], []
    plans = []
    for q0 in starts(config, args.starts, args.spread, args.seed):
        t0 = time.perf_counter()
        try:
            sp = plan_for(config, q0)
        except NoPlan as e:
            failures.append(str(e))
            times.append(time.perf_counter() - t0)
            continue
        times.append(sp.planning_time)
        durations.append(sp.plan.duration)
        lengths.append(sp.length)
        cusps.append(sp.cusps)
        plans.append(q0)
    row: dict[str, object] = {
        "yard": path.stem,
        "n": config.vehicle.n,
        "starts": len(times),
        "planned": len(durations) / max(1, len(times)),
        "planning_median": float(np.median(times)) if times else math.nan,
        "planning_p95": float(np.percentile(times, 95)) if times else math.nan,
        "planning_max": float(np.max(times)) if times else math.nan,
        "first_plan": first,
        "cusps_max": float(np.max(cusps)) if cusps else math.nan,
        "manoeuvre_median": float(np.median(durations)) if durations else math.nan,
        "length_median": float(np.median(lengths)) if lengths else math.nan,
        "cusps_median": float(np.median(cusps)) if cusps else math.nan,
        "failures": sorted(set(f.split(":")[0] for f in failures)),
    }
    if args.peer:
        sys.path.insert(0, str(Path(__file__).resolve().parent))
        from _ompl_peer import peer_plan

        peers = [
            peer_plan(config, q0, args.plan_time_max)
            for q0 in starts(config, args.peer, args.spread, args.seed)
        ]
        row["peer_starts"] = len(peers)
        row["peer_solved"] = sum(p["solved"] for p in peers) / max(1, len(peers))
        row["peer_time_median"] = float(np.median([p["time"] for p in peers]))
    if args.execute:
        from ntrailer.engine.simulate import SimulationError, simulate

        docked = collisions = 0
        least = math.inf
        for q0 in plans[: args.execute]:
            run = config.replace(initial=q0)
            plan = run.dock_plan
            if plan is None:
                continue
            run = run.replace(duration=plan[0].duration + 5.0)
            try:  # the run plans again (the same search): under load it may run out of time
                s = simulate(run).summary
            except SimulationError:
                continue
            docked += bool(s.get("docked"))
            collisions += bool(s.get("collision"))
            least = min(least, float(s.get("min_clearance", math.inf)))
        row.update(executed=min(args.execute, len(plans)), docked=docked, collisions=collisions)
        row["least_clearance"] = least
    return row


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--starts", type=int, default=20)
    p.add_argument("--spread", type=float, default=2.0, help="m, the starts' offsets")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--plan-time-max", type=float, default=10.0)
    p.add_argument("--execute", type=int, default=0, help="simulate the first K plans")
    p.add_argument("--yards", default="*", help="glob of yard names (default: all)")
    p.add_argument("--peer", type=int, default=0, help="OMPL KPIECE1 on the first K starts")
    p.add_argument("--json", help="write the rows as JSON")
    p.add_argument("--variants", action="store_true", help="the n variants (VARIANTS)")
    args = p.parse_args()
    rows = []
    if args.variants:
        todo = [(YARDS / f"{y}.toml", ch) for y, _, ch in VARIANTS]
    else:
        todo = [(Path(f), None) for f in sorted(glob.glob(str(YARDS / f"{args.yards}.toml")))]
    for f, ch in todo:
        row = run_yard(f, args, ch)
        rows.append(row)
        print(
            f"{row['yard']:16s} n={row['n']} planned {row['planned']:.2f} of {row['starts']}, "
            f"planning median {row['planning_median']:.3f} s, p95 {row['planning_p95']:.3f} s, "
            f"max {row['planning_max']:.3f} s; manoeuvre {row['manoeuvre_median']:.1f} s, "
            f"{row['length_median']:.1f} m, {row['cusps_median']:.0f} cusps "
            f"(max {row['cusps_max']:.0f}); first plan {row['first_plan']:.2f} s"
            + (
                f"; executed {row['executed']}: docked {row['docked']}, "
                f"collisions {row['collisions']}, least clearance {row['least_clearance']:.3f} m"
                if args.execute
                else ""
            )
            + (f"; no plan: {', '.join(row['failures'])}" if row["failures"] else "")  # type: ignore[arg-type]
            + (
                f"; OMPL KPIECE1 solved {row['peer_solved']:.2f} of {row['peer_starts']} "
                f"(median {row['peer_time_median']:.1f} s)"
                if args.peer
                else ""
            ),
            flush=True,
        )
    if args.json:
        Path(args.json).write_text(json.dumps(rows, indent=1) + "\n", encoding="utf-8")
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""Executed searched docks in the shipped yards: docked, collisions, clearance, replans.

For each yard (``src/ntrailer/data/yards/*.toml``, each with its own vehicle), the
seeded feasible starts of ``bench/bench_yards.py`` (the last trailer moved by up to
``--spread`` m, its heading by up to 0.3 rad, the train straight, every footprint
clear). Each start is planned once (``--planner search``); a start with a plan is run
(``ntrailer.engine.simulate.plant_loop``, replanning by ``ntrailer.planning.replan``) under each of:

* ``kinematic``: the kinematic plant, no slip;
* ``slip``: the slip pulse of eq. 26 scaled to the vehicle's speed, ``δ = (u_max, u_max)``
  (rad/s, m/s; the paper's ``(1, 1)`` at 1 m/s) for ``0.05 <= t <= 0.2`` s, and again
  at ``--late`` s into the run, with the ``model`` estimator;
* ``mujoco``: the MuJoCo plant (``--mujoco`` names the yards, default the loading dock).

Every result is measured here from the recorded states, not read back from the run's
summary: docked (the last trailer within 1 cm and 1 degree of the goal, every joint
within 1 degree of straight, the last command ``(0, 0)``), and the least clearance of
every footprint to every obstacle and the wall at every sample by the yard's exact
checker (``ntrailer.model.geometry.states_clearance``, held to shapely to 1e-9 m in
``tests/test_geometry.py``); a collision is a clearance of 0.

    PYTHONPATH=src python bench/bench_yard_runs.py --starts 20 --json runs.json
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "src"))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from bench_yards import YARDS, starts  # noqa: E402
from ntrailer.config.run import RunConfig, load_toml  # noqa: E402
from ntrailer.engine.simulate import plant_loop  # noqa: E402
from ntrailer.model.geometry import states_clearance  # noqa: E402
from ntrailer.plants.kinematic import KinematicPlant  # noqa: E402


def docked(run: dict, config: RunConfig) -> bool:
    """The dock's test on the run's last state and command (1 cm, 1 degree, stopped)."""
    q = run["states"][-1]
    xg, yg, thg = config.goal
    m = q.shape[0]
    wrap = lambda a: (a + math.pi) % (2 * math.pi) - math.pi  # noqa: E731
    joints = [abs(wrap(q[i] - q[i + 1])) for i in range(2, m - 1)]
    last = run["record"][run["steps"] - 1, :2] if run["steps"] else np.zeros(2)
    return (
        math.hypot(q[0] - xg, q[1] - yg) <= 0.01
        and abs(wrap(q[m - 1] - thg)) <= math.radians(1.0)
        and max(joints, default=0.0) <= math.radians(1.0)
        and bool(np.all(last == 0.0))
    )


def least_clearance(states: np.ndarray, config: RunConfig) -> float:
    veh = config.vehicle
    w, f, r = (np.ascontiguousarray(a, dtype=float) for a in config.footprint.arrays())
    d = states_clearance(
        np.ascontiguousarray(states, dtype=float),
        np.array(veh.L, dtype=float),
        np.array(veh.Lh, dtype=float),
        w,
        f,
        r,
        config.yard.pack(),
    )
    return float(np.min(d[:, 0]))


def condition(config: RunConfig, name: str, late: float) -> RunConfig:
    if name == "slip":
        u = config.limits.u_max
        slip = f"pulse:0.05,0.2,{u:g},{u:g}" if late <= 0 else None
        if slip is None:  # two pulses: eq. 26's at the start and one late in the run
            from ntrailer.model.slip import SlipProfile  # noqa: F401

            def two(t: float, u: float = u) -> tuple[float, float]:
                on = 0.05 <= t <= 0.2 or late <= t <= late + 0.15
                return (u, u) if on else (0.0, 0.0)

            return config.replace(slip=two, estimator="model")
        return config.replace(slip=slip, estimator="model")
    if name == "mujoco":
        return config.replace(plant="mujoco")
    return config


def run_one(config: RunConfig, name: str) -> dict:
    if name == "mujoco":
        from ntrailer.plants.mujoco import MujocoPlant

        plant = MujocoPlant.from_config(config)
    else:
        plant = KinematicPlant(config.vehicle, config.substeps)
    t0 = time.perf_counter()
    run = plant_loop(config, plant)
    wall = time.perf_counter() - t0
    s = run["summary"]
    least = least_clearance(run["states"], config) if run["steps"] else math.nan
    return {
        "docked": docked(run, config) and s["status"] == "ok",
        "status": s["status"],
        "least_clearance": least,
        "collision": bool(least <= 0.0),
        "engine_min_clearance": s.get("min_clearance"),
        "replans": s.get("replans"),
        "replan_reasons": s.get("replan_reasons"),
        "no_plan": s.get("no_plan"),
        "final_position_error": s.get("final_position_error"),
        "dock_time": s.get("dock_time"),
        "wall_s": wall,
    }


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--starts", type=int, default=10)
    p.add_argument("--spread", type=float, default=2.0)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--yards", default="loading_dock,parking_lot,open_lot,warehouse_aisle")
    p.add_argument("--conditions", default="kinematic,slip,mujoco")
    p.add_argument("--mujoco", default="loading_dock", help="yards run on the MuJoCo plant")
    p.add_argument("--late", type=float, default=0.0, help="a second pulse at this time (s)")
    p.add_argument("--json", help="write every run here")
    args = p.parse_args()
    out: dict[str, dict] = {}
    for name in args.yards.split(","):
        base = RunConfig.from_mapping({**load_toml(YARDS / f"{name}.toml"), "planner": "search"})
        rows = []
        for i, q0 in enumerate(starts(base, args.starts, args.spread, args.seed)):
            cfg = base.replace(initial=q0)
            t0 = time.perf_counter()
            plan = cfg.dock_plan
            spent = time.perf_counter() - t0
            row: dict = {"start": q0, "planned": plan is not None, "plan_s": spent}
            if plan is None:
                row["why"] = cfg.plan_failure
            else:
                for cond in args.conditions.split(","):
                    if cond == "mujoco" and name not in args.mujoco.split(","):
                        continue
                    c = condition(cfg, cond, args.late)
                    object.__setattr__(c, "_dock_plan", vars(cfg)["_dock_plan"])  # the same plan
                    row[cond] = run_one(c, cond)
            rows.append(row)
            print(name, i, json.dumps({k: v for k, v in row.items() if k != "start"}, default=str))
            sys.stdout.flush()
        out[name] = {"clearance": base.yard.clearance, "runs": rows}
        report(name, out[name])
    if args.json:
        Path(args.json).write_text(json.dumps(out, indent=1, default=str))
    return 0


def report(name: str, data: dict) -> None:
    rows, c = data["runs"], data["clearance"]
    planned = [r for r in rows if r["planned"]]
    print(f"== {name}: planned {len(planned)} of {len(rows)}")
    for cond in ("kinematic", "slip", "mujoco"):
        runs = [r[cond] for r in planned if cond in r]
        if not runs:
            continue
        dock = sum(r["docked"] for r in runs)
        coll = sum(r["collision"] for r in runs)
        least = min(r["least_clearance"] for r in runs)
        rep = [r["replans"] or 0 for r in runs]
        print(
            f"   {cond}: docked {dock}/{len(runs)} = {dock / len(runs):.3f}, collisions {coll}, "
            f"least clearance {least:.3f} m ({least / c:.2f} x clearance {c:g}), "
            f"replans median {np.median(rep):g} max {max(rep)}"
        )


if __name__ == "__main__":
    raise SystemExit(main())

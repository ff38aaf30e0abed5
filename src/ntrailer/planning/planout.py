"""What ``ntrailer plan`` prints, writes (``plan.json``) and draws (``plan.png``).

The plan's clearance is measured, not taken from the search: the yard's exact checker
(:func:`ntrailer.model.geometry.train_clearance`) at every state of the fine path and of
the uniform time grid. The JSON layout is documented in ``docs/plan-schema.md``.

Units: SI, angles in radians.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ..model.geometry import Footprint, Yard, describe_obstacle, train_clearance, unit_corners
from .searchplan import SearchPlan

__all__ = ["least_clearance", "plan_dict", "plan_figure", "plan_text"]

SCHEMA = "ntrailer.plan/1"
"""The ``schema`` field of ``plan.json``."""


def least_clearance(
    states: np.ndarray, config: Any, yard: Yard | None, footprint: Footprint
) -> tuple[float, int, int, int]:
    """The exact least clearance over ``states``: ``(distance, unit, obstacle, index)``.

    ``inf`` (and unit -1) with no yard and a train that never folds onto itself.
    """
    yard = yard if yard is not None else Yard()
    L = np.array(config.vehicle.L, dtype=float)
    Lh = np.array(config.vehicle.Lh, dtype=float)
    w, f, r = footprint.arrays()
    packed = yard.pack()
    best = (math.inf, -1, -1, -1)
    for k, q in enumerate(np.asarray(states, dtype=float)):
        d, u, o = train_clearance(np.ascontiguousarray(q), L, Lh, w, f, r, packed)
        if d < best[0]:
            best = (float(d), int(u), int(o), k)
    return best


def plan_dict(searched: SearchPlan, config: Any) -> dict[str, Any]:
    """``plan.json``: the plan's figures and its reference on a uniform time grid."""
    plan = searched.plan
    fine = least_clearance(searched.path, config, config.yard, config.footprint)
    grid = least_clearance(plan.states, config, config.yard, config.footprint)
    least = min(fine, grid, key=lambda c: c[0])
    h = float(plan.times[1] - plan.times[0]) if len(plan.times) > 1 else 0.0
    omega = plan.speed * np.tan(plan.steering) / plan.wheelbase
    finite = math.isfinite(least[0])
    return {
        "schema": SCHEMA,
        "planner": "search",
        "planning_time": searched.planning_time,
        "manoeuvre_time": plan.duration,
        "cusps": plan.cusps,
        "length": searched.length,
        "tractor_travel": plan.tractor_travel,
        "min_clearance": least[0] if finite else None,
        "min_clearance_unit": least[1] if finite else None,
        "min_clearance_obstacle": describe_obstacle(least[2]) if finite else None,
        "clearance": config.yard.clearance if config.yard is not None else 0.0,
        "expansions": searched.expansions,
        "goal": list(config.goal),
        "wheelbase": plan.wheelbase,
        "dt": h,
        "t": plan.times.tolist(),
        "states": plan.states.tolist(),
        "inputs": np.column_stack([omega, plan.speed]).tolist(),
        "steering": plan.steering.tolist(),
        "accel": plan.accel.tolist(),
        "steering_rate": plan.steering_rate.tolist(),
    }


def plan_text(data: dict[str, Any]) -> str:
    """The summary ``ntrailer plan`` prints."""
    c = data["min_clearance"]
    where = (
        f"{c:.3f} m (unit {data['min_clearance_unit']}, {data['min_clearance_obstacle']})"
        if c is not None
        else "no obstacle"
    )
    cusps = f"{data['cusps']} cusp" + ("" if data["cusps"] == 1 else "s")
    return (
        f"ntrailer plan\n"
        f"  manoeuvre time        {data['manoeuvre_time']:.2f} s\n"
        f"  length                {data['length']:.2f} m (last trailer), "
        f"{data['tractor_travel']:.2f} m (tractor)\n"
        f"  cusps                 {cusps}\n"
        f"  least clearance       {where}\n"
        f"  planning time         {data['planning_time']:.3f} s (wall, "
        f"{data['expansions']} states expanded)"
    )


def plan_figure(searched: SearchPlan, config: Any) -> Any:
    """The yard, the footprints along the plan and every axle's swept path (m)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Circle, Polygon, Rectangle

    fig, ax = plt.subplots(figsize=(8, 6.5))
    yard = config.yard if config.yard is not None else Yard()
    for poly in yard.polygons:
        ax.add_patch(Polygon(poly, closed=True, fc="0.6", ec="0.3"))
    for x, y, r in yard.circles:
        ax.add_patch(Circle((x, y), r, fc="0.6", ec="0.3"))
    if yard.bounds is not None:
        x0, x1, y0, y1 = yard.bounds
        ax.add_patch(Rectangle((x0, y0), x1 - x0, y1 - y0, fill=False, ec="k", lw=2))
    veh = config.vehicle
    L = np.array(veh.L, dtype=float)
    Lh = np.array(veh.Lh, dtype=float)
    w, f, r = config.footprint.arrays()
    path = searched.path
    every = max(1, len(path) // 40)
    for k in list(range(0, len(path), every)) + [len(path) - 1]:
        C = unit_corners(np.ascontiguousarray(path[k]), L, Lh, w, f, r)
        for i in range(C.shape[0]):
            colour = "tab:blue" if i == 0 else "tab:orange"
            ax.add_patch(Polygon(C[i], closed=True, fill=False, ec=colour, lw=0.5, alpha=0.6))
    from ..model.geometry import axle_points

    P = np.empty((len(path), veh.n + 1, 2))
    for k in range(len(path)):
        axle_points(np.ascontiguousarray(path[k]), L, Lh, P[k])
    for i in range(veh.n + 1):
        ax.plot(P[:, i, 0], P[:, i, 1], lw=1.2, label="tractor" if i == 0 else f"trailer {i}")
    xg, yg, thg = config.goal
    ax.plot([xg], [yg], "k*", ms=12, label="goal (last trailer)")
    ax.arrow(xg, yg, math.cos(thg), math.sin(thg), width=0.02, color="k")
    plan = searched.plan
    ax.set_title(
        f"searched plan: {plan.duration:.1f} s, {plan.cusps} cusps, "
        f"{searched.length:.1f} m, planned in {searched.planning_time:.2f} s"
    )
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_aspect("equal")
    ax.autoscale_view()
    ax.legend(loc="best", fontsize=8)
    fig.tight_layout()
    return fig

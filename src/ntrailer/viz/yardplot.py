"""Pictures of yards: obstacles, the wall, every unit's footprint, the swept path, clearance.

:func:`ntrailer.viz.plot.run_figure` and :mod:`ntrailer.viz.animate` call these for a run
with a yard (:attr:`ntrailer.Result.yard`); ``ntrailer yards --plot`` draws the
shipped yards with them. Every length is in metres.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..model.geometry import Footprint, Yard, unit_corners
from ..model.vehicle import Vehicle

__all__ = ["clearance_panel", "draw_footprints", "draw_swept", "draw_yard", "footprint_corners"]

FloatArray = NDArray[np.float64]

OBSTACLE_FACE = "0.55"
WALL_COLOR = "0.15"


def draw_yard(ax: Any, yard: Yard, labels: bool = True, zorder: float = 3.8) -> list[Any]:
    """The yard's obstacles (grey, numbered by their index) and its wall (a thick frame).

    Drawn over the vehicle (``zorder``), a little transparent, so that an overlap
    shows. Returns the artists. The clearance is drawn as a dotted margin around each
    obstacle and inside the wall when it is > 0.
    """
    from matplotlib.patches import Circle, Rectangle
    from matplotlib.patches import Polygon as PolygonPatch

    artists: list[Any] = []
    k = len(yard.polygons)
    first = True
    for p, poly in enumerate(yard.polygons):
        patch = PolygonPatch(
            np.asarray(poly),
            closed=True,
            facecolor=OBSTACLE_FACE,
            edgecolor="0.2",
            lw=0.8,
            alpha=0.85,
            zorder=zorder,
            label="obstacle" if first else None,
        )
        first = False
        artists.append(ax.add_patch(patch))
        if labels:
            c = np.asarray(poly).mean(axis=0)
            artists.append(ax.text(*c, str(yard.ids[p]), ha="center", va="center", fontsize=7,
                                   color="white", zorder=zorder + 0.1))  # fmt: skip
    for j, (x, y, r) in enumerate(yard.circles):
        disc = Circle(
            (x, y),
            r,
            facecolor=OBSTACLE_FACE,
            edgecolor="0.2",
            lw=0.8,
            alpha=0.85,
            zorder=zorder,
            label="obstacle" if first else None,
        )
        first = False
        artists.append(ax.add_patch(disc))
        if labels:
            artists.append(ax.text(x, y, str(yard.ids[k + j]), ha="center", va="center",
                                   fontsize=6, color="white", zorder=zorder + 0.1))  # fmt: skip
        if yard.clearance > 0:
            artists.append(ax.add_patch(Circle((x, y), r + yard.clearance, fill=False, ls=":",
                                               lw=0.7, ec="0.4", zorder=zorder)))  # fmt: skip
    if yard.bounds is not None:
        x0, x1, y0, y1 = yard.bounds
        wall = Rectangle((x0, y0), x1 - x0, y1 - y0, fill=False, lw=2.5, ec=WALL_COLOR,
                         zorder=zorder, label="wall (bounds)")  # fmt: skip
        artists.append(ax.add_patch(wall))
        c = yard.clearance
        if c > 0 and x1 - x0 > 2 * c and y1 - y0 > 2 * c:
            inner = Rectangle((x0 + c, y0 + c), x1 - x0 - 2 * c, y1 - y0 - 2 * c, fill=False,
                              ls=":", lw=0.7, ec="0.4", zorder=zorder)  # fmt: skip
            artists.append(ax.add_patch(inner))
    return artists


def footprint_corners(q: Any, vehicle: Vehicle, footprint: Footprint) -> FloatArray:
    """Every unit's rectangle at state ``q``: corners, shape (n + 1, 4, 2) (m)."""
    w, f, r = footprint.arrays()
    return unit_corners(
        np.ascontiguousarray(q, dtype=float), np.array(vehicle.L), np.array(vehicle.Lh), w, f, r
    )


def draw_footprints(
    ax: Any,
    q: Any,
    vehicle: Vehicle,
    footprint: Footprint,
    color: Any = "tab:red",
    alpha: float = 0.9,
    zorder: float = 3.5,
    label: str | None = None,
) -> Any:
    """Every unit's footprint rectangle at state ``q``, outlined (dashed); the artist."""
    from matplotlib.collections import PolyCollection

    rects = PolyCollection(
        list(footprint_corners(q, vehicle, footprint)),
        facecolors="none",
        edgecolors=color,
        linewidths=0.9,
        linestyles="--",
        alpha=alpha,
        zorder=zorder,
        label=label,
    )
    return ax.add_collection(rects)


def draw_swept(
    ax: Any,
    states: Any,
    vehicle: Vehicle,
    footprint: Footprint,
    count: int = 150,
    color: Any = "tab:blue",
    zorder: float = 1.2,
) -> Any:
    """The area the footprints swept: every unit's rectangle at ``count`` samples, faint."""
    from matplotlib.collections import PolyCollection

    states = np.asarray(states, dtype=float)
    idx = np.unique(np.linspace(0, len(states) - 1, min(count, len(states))).round().astype(int))
    polys = [c for k in idx for c in footprint_corners(states[k], vehicle, footprint)]
    swept = PolyCollection(
        polys, facecolors=color, edgecolors="none", alpha=0.04, zorder=zorder, label="swept path"
    )
    return ax.add_collection(swept)


def clearance_panel(ax: Any, result: Any) -> None:
    """The clearance over time (m): the least distance of any footprint to the yard."""
    c = result.clearances
    t = result.t
    d = c[:, 0]
    finite = np.isfinite(d)
    ax.plot(t[finite], d[finite], color="tab:green", lw=1.2, label="min distance to the yard")
    keep = float(result.config.get("clearance", 0.0) or 0.0)
    if keep > 0:
        ax.axhline(keep, color="crimson", lw=0.8, ls=":", label=f"clearance {keep:g} m")
    hit = finite & (d <= 0.0)
    if hit.any():
        top = float(np.max(d[finite])) if finite.any() else 1.0
        ax.fill_between(t, 0.0, top, where=hit, color="crimson", alpha=0.2, lw=0,
                        label="collision (overlap)")  # fmt: skip
    s = result.summary
    if s.get("min_clearance") is not None:
        ax.plot([s["min_clearance_time"]], [s["min_clearance"]], "v", color="k", ms=5,
                label=f"least {s['min_clearance']:.3g} m")  # fmt: skip
    ax.set_ylim(bottom=min(0.0, ax.get_ylim()[0]))
    ax.set_ylabel("clearance (m)")
    ax.legend(fontsize=8, loc="best")

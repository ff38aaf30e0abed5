"""What a 3D viewer shows of a run: frames, unit poses, footprints, goal, obstacles, paths.

The ROS 2 bag writer (:mod:`ntrailer.io.rosbag`) and the Foxglove MCAP writer
(:mod:`ntrailer.io.foxglove`) both draw a :class:`~ntrailer.io.result.Result` from these
functions, so the two files show the same scene (``docs/ros.md``). Conventions: REP 103
(x forward, y left, z up, SI units, angles in radians, yaw about +z) and REP 105 frame
names where they fit: the fixed frame is ``world``, each unit's frame ``unit_i`` sits at
its axle midpoint ``P_i`` with x along its heading ``θ_i`` (unit 0 the tractor, unit n
the last trailer).

Footprints are the result's own (``result.footprint``, the rectangles a yard's clearance
is measured from) when it has them, else the boxes that ``--plot`` draws
(:func:`ntrailer.viz.plot.vehicle_shape`); obstacles and the wall come from the result's
yard (``result.yard``) when it has one.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..model.vehicle import state_derivative

__all__ = [
    "WORLD",
    "Footprint",
    "footprints",
    "goal_pose",
    "joint_rates",
    "obstacles",
    "paths",
    "planned_poses",
    "second_rows",
    "stamps_ns",
    "time_order",
    "unit_frame",
    "unit_poses",
    "yaw_quaternion",
]

FloatArray = NDArray[np.floating[Any]]

WORLD = "world"
"""The fixed frame (REP 105's ``map``/``odom`` role; a simulated run has one world)."""


def unit_frame(i: int) -> str:
    """The frame of unit ``i`` (its axle midpoint, x along its heading): ``unit_<i>``."""
    return f"unit_{i}"


def stamps_ns(t: FloatArray) -> NDArray[np.int64]:
    """Sample times (s) as integer nanoseconds, rounded to the nearest (ROS time)."""
    return np.rint(np.asarray(t, dtype=float) * 1e9).astype(np.int64)


def yaw_quaternion(yaw: FloatArray) -> tuple[FloatArray, FloatArray]:
    """The ``(z, w)`` of the unit quaternion of a rotation by ``yaw`` (rad) about +z.

    ``x = y = 0``; ``w = cos(yaw / 2) >= 0`` after the yaw is wrapped to ``(-π, π]``, so a
    heading and the same heading plus a turn give one quaternion.
    """
    a = np.asarray(yaw, dtype=float)
    wrapped = np.pi - np.remainder(np.pi - a, 2 * np.pi)
    return np.sin(0.5 * wrapped), np.cos(0.5 * wrapped)


def unit_poses(result: Any) -> FloatArray:
    """Every unit's pose along a run, shape (K+1, n+1, 3): ``x, y`` (m) of ``P_i``, ``θ_i``.

    Unit 0 (the tractor) first; the headings are the state's, unwrapped.
    """
    axles = result.axles
    th = np.asarray(result.state)[:, 2:]
    return np.concatenate([axles, th[:, :, None]], axis=2)


def joint_rates(result: Any) -> FloatArray:
    """``dβ_i/dt`` (rad/s) at each recorded sample, shape (K+1, n), from eqs. (1)-(4).

    Row ``k`` is the rate at ``t_k`` under the input held from ``t_k`` (``tractor_input[k]``)
    and the slip of that interval; the last row uses the last interval's input.
    """
    state = np.asarray(result.state, dtype=float)
    n = state.shape[1] - 3
    if n == 0:
        return np.zeros((len(state), 0))
    v0 = np.asarray(result.tractor_input, dtype=float)
    slip = np.asarray(result.slip, dtype=float)
    v0 = np.vstack([v0, v0[-1:]])
    slip = np.vstack([slip, slip[-1:]])
    dq = state_derivative(state, v0, result.vehicle, slip)
    dth = dq[:, 2:]
    return dth[:, :-1] - dth[:, 1:]


@dataclass(frozen=True)
class Footprint:
    """A unit's rectangle in its own frame (m).

    From ``rear`` behind the axle to ``front`` ahead of it, ``width`` wide; ``height``
    tall for the 3D box only.
    """

    front: float
    rear: float
    width: float
    height: float

    @property
    def length(self) -> float:
        """``front + rear`` (m)."""
        return self.front + self.rear

    @property
    def center(self) -> float:
        """The box centre's x in the unit's frame (m)."""
        return 0.5 * (self.front - self.rear)


def footprints(result: Any) -> list[Footprint]:
    """One :class:`Footprint` per unit, tractor first.

    The result's own footprint when it has one (``result.footprint``: the rectangles
    a yard's clearance is measured from, ``width``, ``front`` and ``rear`` per unit);
    otherwise the boxes that ``--plot`` draws from the geometry.
    """
    from ..viz.plot import _extents

    front, rear, width = _extents(result.vehicle)
    count = len(front)
    own = getattr(result, "footprint", None)
    sizes = [getattr(own, a, None) for a in ("front", "rear", "width")]
    if all(v is not None and len(v) == count for v in sizes):
        f, r, w = (np.asarray(v, dtype=float) for v in sizes)
        return [
            Footprint(float(f[i]), float(r[i]), float(w[i]), 0.5 * float(w[i]))
            for i in range(count)
        ]
    return [Footprint(float(front[i]), float(rear[i]), width, 0.5 * width) for i in range(count)]


CIRCLE_SIDES = 48  # a circular obstacle drawn as a polygon of this many sides


def obstacles(result: Any) -> list[FloatArray]:
    """The yard's obstacles and wall as closed outlines ``(N, 2)`` (m, world frame).

    From ``result.yard`` when the run has one: each polygon, each circle (as a
    :data:`CIRCLE_SIDES`-gon) and the outer wall (``bounds``) as a rectangle; none
    without a yard.
    """
    yard = getattr(result, "yard", None)
    if yard is None:
        return []
    out = [np.asarray(p, dtype=float).reshape(-1, 2) for p in getattr(yard, "polygons", ())]
    a = np.linspace(0.0, 2.0 * math.pi, CIRCLE_SIDES, endpoint=False)
    for cx, cy, r in getattr(yard, "circles", ()):
        out.append(np.column_stack([cx + r * np.cos(a), cy + r * np.sin(a)]))
    b = getattr(yard, "bounds", None)
    if b is not None:
        x0, x1, y0, y1 = (float(v) for v in b)
        out.append(np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]]))
    return [p for p in out if len(p) >= 2 and np.isfinite(p).all()]


def paths(result: Any, plan: FloatArray | None = None) -> dict[str, FloatArray]:
    """The run's paths as ``(N, 3)`` poses ``x, y, θ`` of the last trailer (m, m, rad).

    ``"path"``: strategy ``follow``'s reference path (the last trailer's heading along
    it, reversed where it reverses); ``"plan"``: a planned manoeuvre's reference (``plan``,
    or the result's ``plan`` attribute when it has one). Absent keys: no such path.
    """
    out: dict[str, FloatArray] = {}
    ref = getattr(result, "reference_path", None)
    if ref is not None:
        from ..model.path import Path

        ref = np.asarray(ref, dtype=float)
        heading = np.asarray(Path.from_arrays(ref[:, :2], ref[:-1, 2]).trailer_heading)
        heading = np.r_[heading, heading[-1:].repeat(len(ref) - len(heading))]  # per point
        out["path"] = np.column_stack([ref[:, :2], heading])
    if plan is None:
        plan = getattr(result, "plan", None)
        plan = getattr(plan, "poses", plan)
    if plan is not None:
        arr = np.asarray(plan, dtype=float)
        if arr.ndim == 2 and arr.shape[1] >= 3 and len(arr) >= 2:
            out["plan"] = arr[:, :3]
    return out


def planned_poses(config: Any) -> FloatArray | None:
    """A planned dock's reference as last-trailer poses ``(N, 3)``, or None without one.

    The reference table of :func:`ntrailer.planning.planner.reference_table` holds the state
    ``q`` in its first ``n + 3`` columns: ``x_n, y_n`` and the last heading ``θ_n``.
    """
    planned = getattr(config, "dock_plan", None)
    if planned is None:
        return None
    table = np.asarray(planned[1], dtype=float)
    n = config.vehicle.n
    return np.column_stack([table[:, 0], table[:, 1], table[:, n + 2]])


def goal_pose(result: Any) -> tuple[float, float, float]:
    """The goal pose ``(x, y, θ)`` of the last trailer (m, m, rad)."""
    x, y, th = result.goal
    return float(x), float(y), float(th)


def time_order(stamps: list[NDArray[np.int64]]) -> list[tuple[int, int]]:
    """``(batch, item)`` pairs of several stamped batches, merged in time order (stable).

    A file written in this order has chunks that do not overlap in time, which viewers
    play back without seeking; at equal stamps the earlier batch comes first.
    """
    if not stamps:
        return []
    batch = np.concatenate([np.full(len(s), j) for j, s in enumerate(stamps)])
    item = np.concatenate([np.arange(len(s)) for s in stamps])
    order = np.argsort(np.concatenate(stamps), kind="stable")
    return list(zip(batch[order].tolist(), item[order].tolist()))


def second_rows(t: FloatArray) -> NDArray[np.intp]:
    """The recorded rows at which the static content is republished: one per whole second.

    Row 0 and then the first row at or after each whole second of the run.
    """
    t = np.asarray(t, dtype=float)
    marks = np.arange(0.0, math.floor(float(t[-1])) + 1.0)
    rows = np.searchsorted(t, marks - 1e-9 * max(1.0, float(t[-1])))
    return np.unique(np.clip(rows, 0, len(t) - 1))

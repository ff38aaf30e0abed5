r"""Yards and footprints: exact, compiled distances from every unit's body to obstacles.

A **footprint** gives each unit ``i = 0..n`` a rectangle around its axle midpoint
``P_i``, along its heading ``θ_i``: ``width_i`` wide, reaching ``front_i`` ahead of
``P_i`` and ``rear_i`` behind it (m). A **yard** is a set of obstacles (simple
polygons, any orientation, and circles), an optional outer wall ``bounds = (x0, x1,
y0, y1)`` that every unit stays inside, and the ``clearance`` (m) every footprint
must keep from them.

The distances are exact, not sampled: a rectangle's distance to a polygon is the
least of its edges' distances to the polygon's edges (segment to segment), 0 when an
edge crosses another or one shape holds the other; to a circle, the distance of the
centre to the rectangle less the radius; to the wall, the least distance of a corner
to the inside of the box (a convex body's least distance to the boundary of a box
around it is at a corner). Every distance is **>= 0, and exactly 0 when the shapes
overlap or touch** (no penetration depth).

The train's own units ``i, j`` with ``|i - j| >= 2`` must not overlap (a folded train
hits itself); neighbours share a hitch and may. A self-overlap counts as distance 0
to the other unit; a train that is not folded onto itself adds nothing (clearance is
kept from the yard, not between the units).

Obstacle codes returned by :func:`train_clearance` (:data:`WALL`, :func:`self_code`):
``>= 0``: the obstacle's index in the yard (the order of the ``obstacles`` key);
``-1``: the wall; ``-2 - j``: unit ``j`` of the train itself.

The compiled functions take the state ``q = (x_n, y_n, θ_0, …, θ_n)``, the lengths
``L``, ``Lh`` (shape (n,)), the footprint as three arrays of shape (n + 1,) and the
packed yard (:meth:`Yard.pack`).

Why one module, over 800 lines: footprints, yards and their exact, compiled distances
(polygon-polygon, circles, walls, unit to unit) are one computation that the engine, the
planner and the checks all call; a fifth of it is documentation.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from functools import lru_cache
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .._jit import jit
from ..errors import InputError
from .vehicle import axle_points

__all__ = [
    "NOTHING",
    "WALL",
    "Footprint",
    "PackedYard",
    "Yard",
    "CLEARANCE",
    "axle_points",
    "clearance",
    "clearance_sample",
    "clearance_start",
    "clearance_summary",
    "describe_obstacle",
    "rect_polygon_distance",
    "self_code",
    "states_clearance",
    "states_free",
    "train_clearance",
    "train_free",
    "unit_corners",
    "yard_array",
    "yard_views",
]

FloatArray = NDArray[np.float64]

WALL = -1
"""Obstacle code of the yard's outer wall (``bounds``)."""
NOTHING = -(2**31)
"""Obstacle code when there is nothing to measure against (distance ``inf``)."""


def self_code(j: int) -> int:
    """The obstacle code of unit ``j`` of the train itself: ``-2 - j``."""
    return -2 - j


# --- Footprints ---------------------------------------------------------------------


def _broadcast(
    name: str, values: float | Sequence[float] | None, n: int
) -> tuple[float, ...] | None:
    if values is None:
        return None
    if isinstance(values, (int, float)) and not isinstance(values, bool):
        items = [float(values)] * (n + 1)
    else:
        items = [float(v) for v in values]  # type: ignore[union-attr]
        if len(items) == 1:
            items = items * (n + 1)
        elif len(items) != n + 1:
            raise InputError(
                f"{name} has {len(items)} values; give 1 (for every unit) or n + 1 = {n + 1}"
            )
    for i, value in enumerate(items):
        if not math.isfinite(value):
            raise InputError(f"{name}_{i} = {value} is not a finite number")
    return tuple(items)


def _gaps(L: Sequence[float], Lh: Sequence[float]) -> list[float]:
    """Axle-to-axle distance ``L_i + Lh_i`` of each joint, straight (``L_i`` if that is <= 0)."""
    return [lv + lh if lv + lh > 0.0 else lv for lv, lh in zip(L, Lh, strict=True)]


@dataclass(frozen=True)
class Footprint:
    """The rectangle of every unit ``i = 0..n`` around its axle midpoint ``P_i``.

    Parameters
    ----------
    width : tuple of float, shape (n + 1,)
        Width of each unit's rectangle, across its heading (m), > 0.
    front : tuple of float, shape (n + 1,)
        How far each rectangle reaches ahead of ``P_i`` along ``e(θ_i)`` (m).
    rear : tuple of float, shape (n + 1,)
        How far it reaches behind ``P_i`` (m); ``front_i + rear_i > 0``.

    Notes
    -----
    :meth:`default` derives a footprint from the joint lengths: with the straight
    axle-to-axle distance of joint ``i``, ``g_i = L_i + Lh_i`` (``L_i`` where that
    is <= 0), unit ``i``'s front and unit ``i - 1``'s rear each reach half of it, so
    neighbours touch but do not overlap when the train is straight; the tractor's
    front equals its rear and the last trailer's rear its front; every width is
    ``0.8 * mean(g)``. With no trailer, the tractor is 1 m long (0.5 m ahead, 0.5 m
    behind its axle) and 0.8 m wide.

    Examples
    --------
    >>> Footprint.default((0.05, 0.05), (0.17, 0.17)).front
    (0.11, 0.11, 0.11)
    """

    width: tuple[float, ...]  # m
    front: tuple[float, ...]  # m
    rear: tuple[float, ...]  # m

    def __post_init__(self) -> None:
        m = len(self.width)
        if len(self.front) != m or len(self.rear) != m:
            raise InputError(
                f"footprint has {m} widths, {len(self.front)} fronts and {len(self.rear)} rears; "
                "give one of each per unit"
            )
        for name in ("width", "front", "rear"):
            object.__setattr__(self, name, tuple(float(v) for v in getattr(self, name)))
            for i, v in enumerate(getattr(self, name)):
                if not math.isfinite(v):
                    raise InputError(f"footprint_{name}_{i} = {v} is not a finite number")
        for i in range(m):
            if self.width[i] <= 0.0:
                raise InputError(f"footprint_width_{i} = {self.width[i]:g} m must be > 0")
            if self.front[i] + self.rear[i] <= 0.0:
                raise InputError(
                    f"footprint_front_{i} + footprint_rear_{i} = "
                    f"{self.front[i] + self.rear[i]:g} m must be > 0 (unit {i}'s rectangle "
                    "needs a length)"
                )

    @classmethod
    def default(cls, L: Sequence[float], Lh: Sequence[float]) -> Footprint:
        """The footprint derived from the joint lengths (see Notes of the class)."""
        n = len(L)
        if n == 0:
            return cls(width=(0.8,), front=(0.5,), rear=(0.5,))
        g = _gaps(L, Lh)
        half = [round(v / 2.0, 12) for v in g]
        front = (half[0], *half)
        rear = (*half, half[-1])
        width = round(0.8 * sum(g) / n, 12)
        return cls(width=(width,) * (n + 1), front=front, rear=rear)

    @classmethod
    def build(
        cls,
        L: Sequence[float],
        Lh: Sequence[float],
        width: float | Sequence[float] | None = None,
        front: float | Sequence[float] | None = None,
        rear: float | Sequence[float] | None = None,
    ) -> Footprint:
        """The default footprint with any of ``width``, ``front``, ``rear`` given (1 or n + 1)."""
        n = len(L)
        base = cls.default(L, Lh)
        w = _broadcast("footprint_width", width, n) or base.width
        f = _broadcast("footprint_front", front, n) or base.front
        r = _broadcast("footprint_rear", rear, n) or base.rear
        return cls(width=w, front=f, rear=r)

    @property
    def n(self) -> int:
        """Number of trailers (units less one)."""
        return len(self.width) - 1

    def arrays(self) -> tuple[FloatArray, FloatArray, FloatArray]:
        """``(width, front, rear)`` as float arrays of shape (n + 1,), for the compiled calls."""
        return (
            np.array(self.width, dtype=float),
            np.array(self.front, dtype=float),
            np.array(self.rear, dtype=float),
        )


# --- Yards --------------------------------------------------------------------------


class PackedYard(NamedTuple):
    """A yard as flat arrays for compiled code (:meth:`Yard.pack`).

    Attributes
    ----------
    verts : ndarray, shape (V, 2)
        Every polygon's vertices, one polygon after another (m).
    starts : ndarray of int64, shape (k + 1,)
        Polygon ``p``'s vertices are ``verts[starts[p]:starts[p + 1]]``.
    pbound : ndarray, shape (k, 4)
        Each polygon's bounding box ``(x0, x1, y0, y1)`` (m), to skip far polygons.
    circles : ndarray, shape (c, 3)
        Circle obstacles ``(x, y, r)`` (m).
    ids : ndarray of int64, shape (k + c,)
        The yard index of polygon ``p`` (``ids[p]``) and of circle ``c`` (``ids[k + c]``).
    bounds : ndarray, shape (4,)
        The wall ``(x0, x1, y0, y1)`` (m); ``(-inf, inf, -inf, inf)`` when there is none.
    """

    verts: FloatArray
    starts: NDArray[np.int64]
    pbound: FloatArray
    circles: FloatArray
    ids: NDArray[np.int64]
    bounds: FloatArray


def _orient(ax: float, ay: float, bx: float, by: float, cx: float, cy: float) -> float:
    return (bx - ax) * (cy - ay) - (by - ay) * (cx - ax)


def _segments_cross(a: Any, b: Any, c: Any, d: Any) -> bool:
    """Whether closed segments ``ab`` and ``cd`` share a point (numpy-free, exact predicates)."""
    d1 = _orient(c[0], c[1], d[0], d[1], a[0], a[1])
    d2 = _orient(c[0], c[1], d[0], d[1], b[0], b[1])
    d3 = _orient(a[0], a[1], b[0], b[1], c[0], c[1])
    d4 = _orient(a[0], a[1], b[0], b[1], d[0], d[1])
    if ((d1 > 0 > d2) or (d1 < 0 < d2)) and ((d3 > 0 > d4) or (d3 < 0 < d4)):
        return True

    def on(p: Any, q: Any, r: Any, o: float) -> bool:
        return (
            o == 0.0
            and min(p[0], q[0]) <= r[0] <= max(p[0], q[0])
            and min(p[1], q[1]) <= r[1] <= max(p[1], q[1])
        )

    return on(c, d, a, d1) or on(c, d, b, d2) or on(a, b, c, d3) or on(a, b, d, d4)


def check_polygon(points: ArrayLike, index: int) -> FloatArray:
    """A polygon's vertices as a (k, 2) array, or InputError naming what is wrong with it.

    Refused: fewer than 3 vertices, a non-finite coordinate, a repeated vertex (the
    closing vertex may repeat the first: it is dropped), a zero area, a spike (an edge
    that folds back along the previous one) or two edges that cross or touch.
    """
    try:
        p = np.asarray(points, dtype=float)
    except (TypeError, ValueError):
        raise InputError(
            f"obstacles[{index}]: polygon must be a list of [x, y] pairs (m)"
        ) from None
    if p.ndim != 2 or p.shape[1] != 2:
        raise InputError(f"obstacles[{index}]: polygon must be a list of [x, y] pairs (m)")
    if len(p) >= 2 and np.array_equal(p[0], p[-1]):
        p = p[:-1]
    k = len(p)
    if k < 3:
        raise InputError(
            f"obstacles[{index}]: a polygon needs at least 3 distinct vertices, got {k}"
        )
    if not np.all(np.isfinite(p)):
        raise InputError(f"obstacles[{index}]: polygon has a non-finite coordinate")
    pts = [tuple(v) for v in p]
    if len(set(pts)) != k:
        raise InputError(f"obstacles[{index}]: polygon repeats a vertex")
    for i in range(k):
        a, b, c = pts[i - 1], pts[i], pts[(i + 1) % k]
        cross = _orient(a[0], a[1], b[0], b[1], c[0], c[1])
        dot = (b[0] - a[0]) * (c[0] - b[0]) + (b[1] - a[1]) * (c[1] - b[1])
        if cross == 0.0 and dot < 0.0:
            raise InputError(
                f"obstacles[{index}]: polygon folds back on itself at vertex {i} "
                f"({b[0]:g}, {b[1]:g})"
            )
    for i in range(k):
        for j in range(i + 2, k):
            if i == 0 and j == k - 1:
                continue  # neighbours through the closing vertex
            if _segments_cross(pts[i], pts[(i + 1) % k], pts[j], pts[(j + 1) % k]):
                raise InputError(
                    f"obstacles[{index}]: polygon is self-intersecting (edges {i} and {j} cross)"
                )
    area = 0.5 * float(np.sum(p[:, 0] * np.roll(p[:, 1], -1) - np.roll(p[:, 0], -1) * p[:, 1]))
    scale = float(np.max(np.abs(p - p.mean(axis=0)))) or 1.0
    if abs(area) <= 1e-12 * scale * scale:
        raise InputError(f"obstacles[{index}]: polygon is degenerate (zero area)")
    return p


@lru_cache(maxsize=4096)
def _checked_polygon(points: tuple[tuple[float, float], ...], index: int) -> Any:
    return tuple((float(x), float(y)) for x, y in check_polygon(points, index))


def _polygon(points: Any, index: int) -> tuple[tuple[float, float], ...]:
    """:func:`check_polygon` as tuples, remembered (a sweep's runs share their yard)."""
    try:
        key = tuple((float(x), float(y)) for x, y in points)
    except (TypeError, ValueError):
        key = None
    if key is None:  # not pairs of numbers: the check says what is wrong
        return tuple((float(x), float(y)) for x, y in check_polygon(points, index))
    result: tuple[tuple[float, float], ...] = _checked_polygon(key, index)
    return result


@dataclass(frozen=True)
class Yard:
    """Obstacles, the outer wall and the clearance that every footprint keeps from them.

    Parameters
    ----------
    polygons : tuple of tuple of (x, y)
        Simple polygons, at least 3 vertices, any orientation (m).
    circles : tuple of (x, y, r)
        Circles (m), ``r > 0``.
    bounds : (x0, x1, y0, y1) or None
        The outer wall: every unit stays inside ``[x0, x1] × [y0, y1]`` (m).
    clearance : float
        Least distance every footprint keeps from every obstacle and the wall (m), >= 0.
    ids : tuple of int
        The index of each polygon, then each circle, in the ``obstacles`` key (the
        order a user wrote them; :meth:`from_obstacles` sets it). Empty: polygons
        ``0..k-1``, then circles.

    Examples
    --------
    >>> yard = Yard.from_obstacles([{"circle": [3, 0, 1]}], bounds=(-5, 5, -5, 5))
    >>> yard.circles, yard.ids
    (((3.0, 0.0, 1.0),), (0,))
    """

    polygons: tuple[tuple[tuple[float, float], ...], ...] = ()  # m
    circles: tuple[tuple[float, float, float], ...] = ()  # m
    bounds: tuple[float, float, float, float] | None = None  # m
    clearance: float = 0.0  # m
    ids: tuple[int, ...] = field(default=())

    def __post_init__(self) -> None:
        k = len(self.polygons)
        count = k + len(self.circles)
        ids = tuple(int(i) for i in self.ids) if self.ids else tuple(range(count))
        if len(ids) != count or len(set(ids)) != count:
            raise InputError(f"yard ids {ids} must number its {count} obstacles once each")
        object.__setattr__(self, "ids", ids)
        polys = tuple(_polygon(p, ids[i]) for i, p in enumerate(self.polygons))
        object.__setattr__(self, "polygons", polys)
        circles = []
        for i, c in enumerate(self.circles):
            try:
                vals = tuple(float(v) for v in c)
            except (TypeError, ValueError):
                raise InputError(f"obstacles[{ids[k + i]}]: circle must be [x, y, r] (m)") from None
            if len(vals) != 3 or not all(math.isfinite(v) for v in vals):
                raise InputError(f"obstacles[{ids[k + i]}]: circle must be [x, y, r] (m), finite")
            if vals[2] <= 0.0:
                raise InputError(
                    f"obstacles[{ids[k + i]}]: circle radius {vals[2]:g} m must be > 0"
                )
            circles.append(vals)
        object.__setattr__(self, "circles", tuple(circles))
        if self.bounds is not None:
            b = tuple(float(v) for v in self.bounds)
            if len(b) != 4 or not all(math.isfinite(v) for v in b):
                raise InputError("bounds must be 4 finite numbers [x0, x1, y0, y1] (m)")
            if not (b[0] < b[1] and b[2] < b[3]):
                raise InputError(f"bounds = {list(b)} must have x0 < x1 and y0 < y1 (m)")
            object.__setattr__(self, "bounds", b)
        keep = float(self.clearance)
        if not (math.isfinite(keep) and keep >= 0.0):
            raise InputError(f"clearance = {self.clearance} m must be a finite number >= 0")
        object.__setattr__(self, "clearance", keep)

    @classmethod
    def from_obstacles(
        cls,
        obstacles: Sequence[Mapping[str, Any]] = (),
        bounds: Sequence[float] | None = None,
        clearance: float = 0.0,
    ) -> Yard:
        """A yard from the ``obstacles`` key.

        Each entry is ``{polygon = [[x, y], ...]}`` or ``{circle = [x, y, r]}`` (m).
        """
        polygons: list[Any] = []
        circles: list[Any] = []
        pids: list[int] = []
        cids: list[int] = []
        for i, entry in enumerate(obstacles):
            if (
                not isinstance(entry, Mapping)
                or len(entry) != 1
                or next(iter(entry)) not in ("polygon", "circle")
            ):
                raise InputError(
                    f"obstacles[{i}]: must be {{ polygon = [[x, y], ...] }} or "
                    f"{{ circle = [x, y, r] }}, got {entry!r}"
                )
            if "polygon" in entry:  # checked by the constructor, named by i
                polygons.append(entry["polygon"])
                pids.append(i)
            else:
                c = entry["circle"]
                if isinstance(c, (str, bytes)) or not isinstance(c, Sequence | np.ndarray):
                    raise InputError(f"obstacles[{i}]: circle must be [x, y, r] (m)")
                circles.append(c)
                cids.append(i)
        return cls(
            polygons=tuple(polygons),
            circles=tuple(circles),
            bounds=None if bounds is None else tuple(bounds),  # type: ignore[arg-type]
            clearance=clearance,
            ids=tuple(pids + cids),
        )

    @property
    def empty(self) -> bool:
        """True when the yard has no obstacle and no wall."""
        return not self.polygons and not self.circles and self.bounds is None

    def obstacles(self) -> list[dict[str, Any]]:
        """The ``obstacles`` key of this yard, in its users' order (TOML/JSON-ready)."""
        entries: list[tuple[int, dict[str, Any]]] = []
        k = len(self.polygons)
        for p, poly in enumerate(self.polygons):
            entries.append((self.ids[p], {"polygon": [list(v) for v in poly]}))
        for c, circ in enumerate(self.circles):
            entries.append((self.ids[k + c], {"circle": list(circ)}))
        return [e for _, e in sorted(entries, key=lambda t: t[0])]

    def pack(self) -> PackedYard:
        """The yard as flat arrays for the compiled calls (:class:`PackedYard`).

        Computed once per yard and shared: do not write into them. (Not flagged
        read-only, so that numba compiles one version of the kernels, not two.)
        """
        packed = vars(self).get("_packed")
        if packed is None:
            packed = self._pack()
            object.__setattr__(self, "_packed", packed)
        return packed

    def _pack(self) -> PackedYard:
        k = len(self.polygons)
        starts = np.zeros(k + 1, dtype=np.int64)
        for p, poly in enumerate(self.polygons):
            starts[p + 1] = starts[p] + len(poly)
        verts = np.array([v for poly in self.polygons for v in poly], dtype=float).reshape(-1, 2)
        pbound = np.empty((k, 4))
        for p, poly in enumerate(self.polygons):
            a = np.asarray(poly, dtype=float)
            pbound[p] = a[:, 0].min(), a[:, 0].max(), a[:, 1].min(), a[:, 1].max()
        circles = np.array(self.circles, dtype=float).reshape(-1, 3)
        ids = np.array(self.ids, dtype=np.int64)
        b = self.bounds
        bounds = np.array(
            b if b is not None else (-math.inf, math.inf, -math.inf, math.inf), dtype=float
        )
        return PackedYard(verts, starts, pbound, circles, ids, bounds)


def describe_obstacle(code: int) -> str:
    """Words for an obstacle code of :func:`train_clearance`: ``"obstacle 3"``, ``"unit 2"``..."""
    if code >= 0:
        return f"obstacle {code}"
    if code == WALL:
        return "the wall (bounds)"
    if code == NOTHING:
        return "nothing"
    return f"unit {-2 - code}"


# --- Compiled kernels ---------------------------------------------------------------


@jit
def _corners_into(q, L, Lh, width, front, rear, C):
    """Every unit's rectangle corners into ``C`` (shape (n + 1, 4, 2)), counter-clockwise.

    The axle midpoints from :func:`ntrailer.model.vehicle.axle_points` (eq. 5), then each
    rectangle around ``P_i`` along ``θ_i``.
    """
    m = width.shape[0]
    P = np.empty((m, 2))
    axle_points(q, L, Lh, P)
    for i in range(m):
        c, s = math.cos(q[2 + i]), math.sin(q[2 + i])
        x, y = P[i, 0], P[i, 1]
        hw = 0.5 * width[i]
        f, r = front[i], -rear[i]
        # (along, across): rear-right, front-right, front-left, rear-left
        C[i, 0, 0] = x + r * c + hw * s
        C[i, 0, 1] = y + r * s - hw * c
        C[i, 1, 0] = x + f * c + hw * s
        C[i, 1, 1] = y + f * s - hw * c
        C[i, 2, 0] = x + f * c - hw * s
        C[i, 2, 1] = y + f * s + hw * c
        C[i, 3, 0] = x + r * c - hw * s
        C[i, 3, 1] = y + r * s + hw * c


@jit
def unit_corners(q, L, Lh, width, front, rear):
    """The corners of every unit's rectangle, shape (n + 1, 4, 2) (m), counter-clockwise.

    Corner order: rear-right, front-right, front-left, rear-left (right of the heading first).
    """
    C = np.empty((width.shape[0], 4, 2))
    _corners_into(q, L, Lh, width, front, rear, C)
    return C


@jit
def _point_segment(px, py, ax, ay, bx, by):
    dx, dy = bx - ax, by - ay
    ll = dx * dx + dy * dy
    t = 0.0
    if ll > 0.0:
        t = ((px - ax) * dx + (py - ay) * dy) / ll
        t = min(1.0, max(0.0, t))
    ex, ey = ax + t * dx - px, ay + t * dy - py
    return math.sqrt(ex * ex + ey * ey)


@jit
def _segment_segment(ax, ay, bx, by, cx, cy, dx, dy):
    """Least distance between closed segments ``ab`` and ``cd``; 0 when they cross or touch."""
    d1 = (dx - cx) * (ay - cy) - (dy - cy) * (ax - cx)
    d2 = (dx - cx) * (by - cy) - (dy - cy) * (bx - cx)
    d3 = (bx - ax) * (cy - ay) - (by - ay) * (cx - ax)
    d4 = (bx - ax) * (dy - ay) - (by - ay) * (dx - ax)
    if ((d1 > 0.0 and d2 < 0.0) or (d1 < 0.0 and d2 > 0.0)) and (
        (d3 > 0.0 and d4 < 0.0) or (d3 < 0.0 and d4 > 0.0)
    ):
        return 0.0
    # not crossing: the least distance is at an endpoint of one of them
    r = _point_segment(ax, ay, cx, cy, dx, dy)
    r = min(r, _point_segment(bx, by, cx, cy, dx, dy))
    r = min(r, _point_segment(cx, cy, ax, ay, bx, by))
    return min(r, _point_segment(dx, dy, ax, ay, bx, by))


@jit
def _inside_polygon(px, py, verts, a, b):
    """Crossing-number test: is ``(px, py)`` inside polygon ``verts[a:b]``."""
    inside = False
    j = b - 1
    for i in range(a, b):
        xi, yi = verts[i, 0], verts[i, 1]
        xj, yj = verts[j, 0], verts[j, 1]
        if (yi > py) != (yj > py):
            xc = xi + (py - yi) * (xj - xi) / (yj - yi)
            if px < xc:
                inside = not inside
        j = i
    return inside


@jit
def _point_rect(px, py, C, i):
    """Distance from ``(px, py)`` to the rectangle ``C[i]`` (0 inside or on it)."""
    ox, oy = C[i, 0, 0], C[i, 0, 1]
    ux, uy = C[i, 1, 0] - ox, C[i, 1, 1] - oy  # along, full length
    vx, vy = C[i, 3, 0] - ox, C[i, 3, 1] - oy  # across, full width
    lu = math.sqrt(ux * ux + uy * uy)
    lv = math.sqrt(vx * vx + vy * vy)
    dx, dy = px - ox, py - oy
    a = (dx * ux + dy * uy) / lu
    b = (dx * vx + dy * vy) / lv
    da = max(0.0, max(-a, a - lu))
    db = max(0.0, max(-b, b - lv))
    return math.sqrt(da * da + db * db)


@jit
def _cross(ax, ay, bx, by, cx, cy, dx, dy):
    """Do segments ``ab`` and ``cd`` cross at a point inside both (a proper crossing)."""
    d1 = (dx - cx) * (ay - cy) - (dy - cy) * (ax - cx)
    d2 = (dx - cx) * (by - cy) - (dy - cy) * (bx - cx)
    d3 = (bx - ax) * (cy - ay) - (by - ay) * (cx - ax)
    d4 = (bx - ax) * (dy - ay) - (by - ay) * (dx - ax)
    return ((d1 > 0.0 and d2 < 0.0) or (d1 < 0.0 and d2 > 0.0)) and (
        (d3 > 0.0 and d4 < 0.0) or (d3 < 0.0 and d4 > 0.0)
    )


@jit
def rect_polygon_distance(C, i, verts, a, b, best):
    """Exact distance from rectangle ``C[i]`` to polygon ``verts[a:b]``, or ``best`` if not less.

    Two closed polygons that neither cross nor hold one another are nearest at a
    vertex of one and an edge of the other, so the distance is the least of each
    polygon vertex's distance to the rectangle (0: inside it) and each corner's
    distance to the polygon's edges; 0 when edges cross (a proper crossing; touching
    is a distance 0 already) or the polygon holds the rectangle. Edges farther from
    the rectangle's circumscribed circle than the distance found so far are skipped.
    """
    d = best
    for v in range(a, b):
        e = _point_rect(verts[v, 0], verts[v, 1], C, i)
        if e < d:
            d = e
            if d <= 0.0:
                return 0.0
    cx, cy = _centre(C, i)
    R = 0.5 * math.sqrt((C[i, 2, 0] - C[i, 0, 0]) ** 2 + (C[i, 2, 1] - C[i, 0, 1]) ** 2)
    j = b - 1
    for v in range(a, b):
        px, py, qx, qy = verts[j, 0], verts[j, 1], verts[v, 0], verts[v, 1]
        j = v
        if _point_segment(cx, cy, px, py, qx, qy) - R >= d:
            continue  # neither nearer nor crossing
        for k in range(4):
            k2 = (k + 1) % 4
            e = _point_segment(C[i, k, 0], C[i, k, 1], px, py, qx, qy)
            if e < d:
                d = e
                if d <= 0.0:
                    return 0.0
            if _cross(C[i, k, 0], C[i, k, 1], C[i, k2, 0], C[i, k2, 1], px, py, qx, qy):
                return 0.0
    # no vertex inside the rectangle, no crossing: the polygon holds it, or they are apart
    if _inside_polygon(C[i, 0, 0], C[i, 0, 1], verts, a, b):
        return 0.0
    return d


@jit
def _rect_circle(C, i, cx, cy, r):
    """Distance from rectangle ``C[i]`` to a circle (0 when they overlap)."""
    return max(0.0, _point_rect(cx, cy, C, i) - r)


@jit
def _rects_overlap(C, i, j):
    """Do the rectangles ``C[i]`` and ``C[j]`` overlap (separating-axis test; touching: no)."""
    for s in range(2):
        A = i if s == 0 else j
        for k in range(2):
            ax = C[A, k + 1, 0] - C[A, k, 0]
            ay = C[A, k + 1, 1] - C[A, k, 1]
            lo1, hi1, lo2, hi2 = math.inf, -math.inf, math.inf, -math.inf
            for c in range(4):
                p1 = C[i, c, 0] * ax + C[i, c, 1] * ay
                p2 = C[j, c, 0] * ax + C[j, c, 1] * ay
                lo1, hi1 = min(lo1, p1), max(hi1, p1)
                lo2, hi2 = min(lo2, p2), max(hi2, p2)
            if hi1 <= lo2 or hi2 <= lo1:
                return False
    return True


@jit
def _centre(C, i):
    return 0.25 * (C[i, 0, 0] + C[i, 1, 0] + C[i, 2, 0] + C[i, 3, 0]), 0.25 * (
        C[i, 0, 1] + C[i, 1, 1] + C[i, 2, 1] + C[i, 3, 1]
    )


@jit
def _clearance_of(C, yard, limit, self_check):
    """The least distance of the rectangles ``C`` to the yard (and self-overlap).

    ``yard``: the :class:`PackedYard`. Returns ``(distance, unit, obstacle code)``;
    stops as soon as a distance < ``limit`` is found (``limit = -inf``: the exact least
    over everything).
    """
    verts, starts, pbound, circles, ids, bounds = yard
    m = C.shape[0]
    k = starts.shape[0] - 1
    best, bu, bo = math.inf, -1, -(2**31)
    for i in range(m):
        # the wall: least distance of a corner to the inside of the box
        for c in range(4):
            x, y = C[i, c, 0], C[i, c, 1]
            w = min(min(x - bounds[0], bounds[1] - x), min(y - bounds[2], bounds[3] - y))
            w = max(w, 0.0)
            if w < best:
                best, bu, bo = w, i, -1
        if best < limit or best <= 0.0:
            return best, bu, bo
        # the unit's bounding box: lower bounds that skip far obstacles
        x0 = min(min(C[i, 0, 0], C[i, 1, 0]), min(C[i, 2, 0], C[i, 3, 0]))
        x1 = max(max(C[i, 0, 0], C[i, 1, 0]), max(C[i, 2, 0], C[i, 3, 0]))
        y0 = min(min(C[i, 0, 1], C[i, 1, 1]), min(C[i, 2, 1], C[i, 3, 1]))
        y1 = max(max(C[i, 0, 1], C[i, 1, 1]), max(C[i, 2, 1], C[i, 3, 1]))
        for p in range(k):
            cut = min(best, limit) if limit > -math.inf else best  # train_free: to its clearance
            dx = max(0.0, max(pbound[p, 0] - x1, x0 - pbound[p, 1]))
            dy = max(0.0, max(pbound[p, 2] - y1, y0 - pbound[p, 3]))
            lower = math.sqrt(dx * dx + dy * dy)
            if lower >= cut and lower > 0.0:
                continue
            cap = cut if cut > 0.0 else best  # the distance as far as it matters
            d = rect_polygon_distance(C, i, verts, starts[p], starts[p + 1], cap)
            if d < best:
                best, bu, bo = d, i, ids[p]
                if best < limit or best <= 0.0:
                    return best, bu, bo
        for c in range(circles.shape[0]):
            cut = min(best, limit) if limit > -math.inf else best
            dx = max(0.0, max(x0 - circles[c, 0], circles[c, 0] - x1))
            dy = max(0.0, max(y0 - circles[c, 1], circles[c, 1] - y1))
            lower = math.sqrt(dx * dx + dy * dy) - circles[c, 2]
            if lower >= cut and lower > 0.0:
                continue
            d = _rect_circle(C, i, circles[c, 0], circles[c, 1], circles[c, 2])
            if d < best:
                best, bu, bo = d, i, ids[k + c]
                if best < limit or best <= 0.0:
                    return best, bu, bo
    if self_check:
        for i in range(m):
            for j in range(i + 2, m):
                if _rects_overlap(C, i, j):
                    return 0.0, i, -2 - j
    return best, bu, bo


@jit
def train_clearance(q, L, Lh, width, front, rear, yard):
    """The train's exact least distance to the yard: ``(distance, unit, obstacle)``.

    ``distance`` (m) is the least distance from any unit's rectangle to any obstacle
    or the inside of the wall, >= 0 and 0 when they overlap or touch; a train folded
    onto itself (units ``|i - j| >= 2`` overlapping) gives 0 with ``unit = i`` and
    ``obstacle = -2 - j``. ``obstacle``: the obstacle's yard index, ``-1`` the wall.
    An empty yard (and no self-overlap) gives ``(inf, -1, NOTHING)``.

    Parameters
    ----------
    q : ndarray, shape (n + 3,)
        ``(x_n, y_n, θ_0, …, θ_n)`` (m, m, rad…).
    L, Lh : ndarray, shape (n,)
        Joint lengths (m).
    width, front, rear : ndarray, shape (n + 1,)
        The footprint (:meth:`Footprint.arrays`) (m).
    yard : PackedYard
        The packed yard (:meth:`Yard.pack`).
    """
    C = np.empty((width.shape[0], 4, 2))
    _corners_into(q, L, Lh, width, front, rear, C)
    return _clearance_of(C, yard, -math.inf, True)


@jit
def train_free(q, L, Lh, width, front, rear, yard, clearance):
    """True when every unit keeps ``clearance`` (m) from the yard and the train is not folded.

    The planner's check: the same exact distances as :func:`train_clearance`, stopping
    at the first one below ``clearance`` (a distance of 0, an overlap, always fails).
    """
    C = np.empty((width.shape[0], 4, 2))
    _corners_into(q, L, Lh, width, front, rear, C)
    d, _, _ = _clearance_of(C, yard, clearance, True)
    return d >= clearance and d > 0.0


@jit
def states_clearance(Q, L, Lh, width, front, rear, yard):
    """:func:`train_clearance` of every row of ``Q`` (shape (K, n + 3)): (K, 3) array.

    Columns: distance (m), unit, obstacle code, as :func:`train_clearance` returns them.
    """
    out = np.empty((Q.shape[0], 3))
    for k in range(Q.shape[0]):
        d, u, o = train_clearance(Q[k], L, Lh, width, front, rear, yard)
        out[k, 0] = d
        out[k, 1] = u
        out[k, 2] = o
    return out


@jit
def states_free(Q, L, Lh, width, front, rear, yard, clearance):
    """The first row of ``Q`` (shape (K, n + 3)) that is not :func:`train_free`; -1 if none.

    A motion primitive's check: its states in order, stopping at the first that comes
    closer than ``clearance`` (m) to the yard or folds the train onto itself.
    """
    for k in range(Q.shape[0]):
        if not train_free(Q[k], L, Lh, width, front, rear, yard, clearance):
            return k
    return -1


def clearance(
    yard: Yard, q: ArrayLike, L: Sequence[float], Lh: Sequence[float], footprint: Footprint
) -> tuple[float, int, int]:
    """:func:`train_clearance` of one state (a convenience over the packed arrays).

    Examples
    --------
    >>> yard = Yard.from_obstacles([{"circle": [3.0, 0.0, 1.0]}])
    >>> fp = Footprint(width=(1.0,), front=(0.5,), rear=(0.5,))
    >>> clearance(yard, [0.0, 0.0, 0.0], (), (), fp)
    (1.5, 0, 0)
    """
    w, f, r = footprint.arrays()
    packed = yard.pack()
    d, u, o = train_clearance(
        np.asarray(q, dtype=float),
        np.asarray(L, dtype=float).reshape(-1),
        np.asarray(Lh, dtype=float).reshape(-1),
        w,
        f,
        r,
        packed,
    )
    return float(d), int(u), int(o)


# --- Clearance accounting of a run (the engine's per-sample call) -------------------

CLEARANCE = (
    "min_clearance",
    "min_clearance_unit",
    "min_clearance_obstacle",
    "min_clearance_time",
    "collision",
)
"""Columns of a run's clearance row: the least distance (m), its unit, its obstacle code,
the first sample time it was reached (s), and 1.0 if any sample overlapped (distance 0)."""


def yard_array(yard: Yard, footprint: Footprint) -> FloatArray:
    """A yard and a footprint as one flat float array, a row the engine takes per run.

    Layout: ``1`` (a yard is there), ``k, c, V, n + 1``, ``bounds`` (4), ``width``,
    ``front``, ``rear`` (n + 1 each), ``verts`` (2V), ``starts`` (k + 1), ``pbound``
    (4k), ``circles`` (3c), ``ids`` (k + c). A row of zeros means no yard.
    """
    p = yard.pack()
    k, c, V, m = len(p.starts) - 1, len(p.circles), len(p.verts), footprint.n + 1
    parts = [
        np.array([1.0, k, c, V, m], dtype=float),
        p.bounds,
        *footprint.arrays(),
        p.verts.ravel(),
        p.starts.astype(float),
        p.pbound.ravel(),
        p.circles.ravel(),
        p.ids.astype(float),
    ]
    return np.concatenate(parts)


@jit
def yard_views(Y):
    """The packed arrays of a :func:`yard_array` row, the int arrays copied.

    ``(width, front, rear, packed)``, ``packed`` a :class:`PackedYard`; empty ones
    when ``Y[0] == 0`` (no yard).
    """
    if Y.shape[0] == 0 or Y[0] == 0.0:
        e = np.empty(0)
        z = np.empty(0, dtype=np.int64)
        return e, e, e, PackedYard(np.empty((0, 2)), z, np.empty((0, 4)), np.empty((0, 3)), z, e)
    k, c, V, m = int(Y[1]), int(Y[2]), int(Y[3]), int(Y[4])
    o = 5
    bounds = Y[o : o + 4].copy()
    o += 4
    width = Y[o : o + m].copy()
    front = Y[o + m : o + 2 * m].copy()
    rear = Y[o + 2 * m : o + 3 * m].copy()
    o += 3 * m
    verts = Y[o : o + 2 * V].copy().reshape((V, 2))
    o += 2 * V
    starts = np.empty(k + 1, dtype=np.int64)
    for i in range(k + 1):
        starts[i] = int(Y[o + i])
    o += k + 1
    pbound = Y[o : o + 4 * k].copy().reshape((k, 4))
    o += 4 * k
    circles = Y[o : o + 3 * c].copy().reshape((c, 3))
    o += 3 * c
    ids = np.empty(k + c, dtype=np.int64)
    for i in range(k + c):
        ids[i] = int(Y[o + i])
    return width, front, rear, PackedYard(verts, starts, pbound, circles, ids, bounds)


@jit
def clearance_start(clr):
    """Reset a clearance row (:data:`CLEARANCE`): nothing measured yet."""
    clr[0] = math.inf
    clr[1] = -1.0
    clr[2] = float(NOTHING)
    clr[3] = np.nan
    clr[4] = 0.0


@jit
def clearance_sample(clr, q, t, L, Lh, views):
    """Account for the clearance of the state ``q`` at time ``t`` (s) in the row ``clr``.

    ``views`` is :func:`yard_views` of the run's yard row; ``L``, ``Lh`` the joint
    lengths (m). The least distance is kept with its unit, obstacle and first time;
    a distance of 0 (an overlap) marks the run as a collision.
    """
    width, front, rear, packed = views
    d, u, o = train_clearance(q, L, Lh, width, front, rear, packed)
    if d < clr[0]:
        clr[0] = d
        clr[1] = u
        clr[2] = o
        clr[3] = t
    if d <= 0.0:
        clr[4] = 1.0


def clearance_summary(clr: ArrayLike) -> dict[str, Any]:
    """The summary's clearance keys from a clearance row (``docs/result-schema.md``).

    ``min_clearance`` (m, None when nothing was measured, e.g. an empty yard and a
    train never folded), ``min_clearance_unit``, ``min_clearance_obstacle`` (the
    obstacle's index, ``"wall"``, or ``"unit j"`` for the train itself),
    ``min_clearance_time`` (s) and ``collision``.
    """
    row = np.asarray(clr, dtype=float)
    d = float(row[0])
    code = int(row[2])
    if not math.isfinite(d):
        return {
            "min_clearance": None,
            "min_clearance_unit": None,
            "min_clearance_obstacle": None,
            "min_clearance_time": None,
            "collision": bool(row[4]),
        }
    obstacle: int | str = code if code >= 0 else ("wall" if code == WALL else f"unit {-2 - code}")
    return {
        "min_clearance": d,
        "min_clearance_unit": int(row[1]),
        "min_clearance_obstacle": obstacle,
        "min_clearance_time": float(row[3]),
        "collision": bool(row[4]),
    }

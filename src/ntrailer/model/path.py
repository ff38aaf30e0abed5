r"""Paths for the last trailer to follow: polylines, their files, their checks, their errors.

A :class:`Path` is a polyline of ``N >= 2`` points with a direction of travel per
segment: ``+1`` forward, ``-1`` reverse, the direction in which the **last trailer**
moves along the segment from point ``i`` to point ``i + 1``. Where the direction
flips (a *cusp*) the trailer stops and sets off the other way; its heading does not
jump there, so a smooth cusp folds the polyline back on itself.

* :func:`load_path` reads a CSV file (header ``x,y`` and an optional ``direction``
  column), :meth:`Path.from_arrays` takes arrays; both refuse a bad path with a
  one-line :class:`~ntrailer.errors.InputError` that names the line (or point) and
  the value.
* :attr:`Path.table` is the ``(N, 4)`` array that the compiled follower reads.
* :func:`min_follow_radius` is the tightest radius the train should be asked to
  follow, from the steady turn of the geometry (:func:`steady_turn`).
* :func:`lateral_errors`, :func:`nearest` and :func:`tracking_metrics` measure how
  well a run followed a path.

Units are SI throughout: metres, radians. The heading of the last trailer along a
segment is the segment's heading (:attr:`Path.heading`) when it moves forward and
that plus π when it reverses (:attr:`Path.trailer_heading`).

Examples
--------
>>> p = Path.from_arrays([[0.0, 0.0], [-1.0, 0.0], [-2.0, 0.5]])
>>> p.table.shape, round(p.length, 4), p.directions.tolist()
((3, 4), 2.118, [-1, -1])
>>> p.trailer_heading.round(4).tolist()  # reversing towards -x: heading 0, then turning
[0.0, -0.4636]
>>> float(lateral_errors(p, [[-0.5, 0.2]])[0])
0.2

Why one module, over 800 lines: a path, its file format, its checks and the measures of
how well it was followed belong together (the checks name the file's line), and 40 % of
the module is docstrings and examples.
"""

from __future__ import annotations

import csv
import math
import os
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..engine.metrics import STATE_LIMIT
from ..errors import InputError
from .vehicle import Vehicle

__all__ = [
    "DEFAULT_FOLLOW_BETA",
    "MAX_POINTS",
    "MIN_SEGMENT",
    "TABLE_COLUMNS",
    "Path",
    "follow_path_for",
    "lateral_errors",
    "load_path",
    "min_follow_radius",
    "nearest",
    "steady_turn",
    "tracking_metrics",
]

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]

TABLE_COLUMNS = ("x", "y", "s", "direction")
"""The columns of :attr:`Path.table`."""

MIN_SEGMENT = 1e-9  # m
"""A segment shorter than this (m) is a repeated point, refused."""

MAX_POINTS = 1_000_000
"""The most points a path may have (1 km at 1 mm spacing); more is refused."""

DEFAULT_FOLLOW_BETA = math.pi / 6  # rad
"""The default bound (rad) on the steady joint angles of :func:`min_follow_radius`."""

_COLUMNS = ("x", "y", "direction")
_BLOCK = 1 << 15  # point-segment pairs per block of the distance arrays (cache-sized)


def _wrap(a: FloatArray) -> FloatArray:
    """Wrap angles (rad) to ``(-π, π]``, elementwise."""
    return np.pi - np.mod(np.pi - a, 2.0 * np.pi)


def _read_only(a: NDArray[Any]) -> NDArray[Any]:
    a.setflags(write=False)
    return a


def _point_label(i: int) -> str:
    return f"path point {i}"


def _check_direction(value: object, what: str) -> int:
    """``value`` as ``+1`` or ``-1``, or InputError naming it."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(
        value, (int, float, np.integer, np.floating)
    ):
        raise InputError(f"{what} = {value!r} is not +1 or -1")
    if value not in (1, -1):
        raise InputError(f"{what} = {value:g} is not +1 or -1")
    return int(value)


def _check_geometry(
    points: FloatArray,
    directions: IntArray,
    min_radius: float | None,
    name: str,
    label: Callable[[int], str],
) -> None:
    """Refuse a polyline that no train can follow; ``name`` names it, ``label(i)`` point ``i``.

    Checks: at least 2 points, finite coordinates, no zero-length segment,
    directions ±1, and (with ``min_radius``) no turn tighter than ``min_radius``.
    """
    n = points.shape[0]
    if n < 2:
        raise InputError(f"{name} has {n} point(s); a path needs at least 2")
    if n > MAX_POINTS:
        raise InputError(f"{name} has {n} points; at most {MAX_POINTS} are allowed")
    bad = ~np.isfinite(points)
    if bad.any():
        i, j = (int(k) for k in np.argwhere(bad)[0])
        raise InputError(f"{label(i)}: {'xy'[j]} = {points[i, j]} is not a finite number")
    far = np.abs(points) > STATE_LIMIT
    if far.any():
        i, j = (int(k) for k in np.argwhere(far)[0])
        raise InputError(
            f"{label(i)}: {'xy'[j]} = {points[i, j]:g} m is beyond ±{STATE_LIMIT:g} m, "
            "where a run counts as diverged"
        )
    if directions.shape != (n - 1,):
        raise InputError(
            f"{name} has {n} points but {directions.shape[0]} directions; give one per "
            f"segment ({n - 1}), or to Path.from_arrays one per point ({n})"
        )
    wrong = (directions != 1) & (directions != -1)
    if wrong.any():
        i = int(np.argmax(wrong))
        raise InputError(f"{label(i)}: direction = {directions[i]} is not +1 or -1")
    seg = np.hypot(*np.diff(points, axis=0).T)
    short = seg < MIN_SEGMENT
    if short.any():
        i = int(np.argmax(short)) + 1
        x, y = points[i]
        raise InputError(
            f"{label(i)}: ({x:g}, {y:g}) repeats the point before it "
            f"(a zero-length segment); remove one of them"
        )
    if min_radius is not None and min_radius > 0.0 and n > 2:
        kappa = np.abs(_curvature(points, directions))
        tight = kappa > 1.0 / min_radius
        if tight.any():
            k = int(np.argmax(tight))  # the first, as for every other check
            i = k + 1
            x, y = points[i]
            radius = 1.0 / kappa[k]
            raise InputError(
                f"{label(i)}: the path turns at ({x:g}, {y:g}) with a radius of {radius:.3g} m, "
                f"tighter than the {min_radius:.3g} m the train can follow (min_radius)"
            )


def _trailer_heading(points: FloatArray, directions: IntArray) -> tuple[FloatArray, FloatArray]:
    """Per segment the last trailer's heading (rad, continuous) and its turn at each joint."""
    d = np.diff(points, axis=0)
    psi = np.arctan2(d[:, 1], d[:, 0]) + np.where(directions < 0, np.pi, 0.0)
    turn = _wrap(np.diff(psi))
    start = _wrap(psi[:1])
    return np.concatenate([start, start[0] + np.cumsum(turn)]), turn


def _curvature(points: FloatArray, directions: IntArray) -> FloatArray:
    """Turning-angle curvature (1/m) at the interior points: see :attr:`Path.curvature`."""
    seg = np.hypot(*np.diff(points, axis=0).T)
    _, turn = _trailer_heading(points, directions)
    return turn / (0.5 * (seg[:-1] + seg[1:]))


def _as_points(xy: ArrayLike, label: str = "path") -> FloatArray:
    try:
        points = np.array(xy, dtype=float)
    except (TypeError, ValueError) as exc:
        raise InputError(f"{label}: the points are not an array of numbers ({exc})") from None
    if points.ndim != 2 or points.shape[1] != 2:
        raise InputError(f"{label}: the points have shape {points.shape}; give (N, 2): x, y in m")
    return points


def _as_directions(values: ArrayLike) -> IntArray:
    raw = np.asarray(values)
    if raw.ndim != 1 or not (
        np.issubdtype(raw.dtype, np.integer) or np.issubdtype(raw.dtype, np.floating)
    ):
        raise InputError(
            f"path directions of shape {raw.shape} and type {raw.dtype}: give a 1-D array "
            "of +1 and -1"
        )
    out = np.zeros(raw.shape, dtype=np.int64)
    fine = (raw == 1) | (raw == -1)
    out[fine] = raw[fine].astype(np.int64)
    if not fine.all():
        i = int(np.argmin(fine))
        raise InputError(f"path point {i}: direction = {raw[i]} is not +1 or -1")
    return out


@dataclass(frozen=True, eq=False, repr=False)
class Path:
    r"""A polyline for the last trailer, with a direction of travel per segment.

    Build one with :meth:`from_arrays` or :func:`load_path`; the constructor takes
    the two fields as they are documented and checks them the same way (but cannot
    check the curvature against a train: that takes ``min_radius``).

    Attributes
    ----------
    points : ndarray, shape (N, 2)
        ``x, y`` (m) of the points, ``N >= 2``, no two consecutive ones equal.
        Read-only.
    directions : ndarray of int64, shape (N - 1,)
        Per segment ``i`` (from point ``i`` to point ``i + 1``) the direction in
        which the last trailer moves along it: ``+1`` forward, ``-1`` reverse.
        Read-only.

    Notes
    -----
    Equal when both arrays are equal; hashable.
    """

    points: FloatArray
    directions: IntArray

    def __post_init__(self) -> None:
        points = _as_points(self.points)
        directions = _as_directions(self.directions)
        _check_geometry(points, directions, None, "path", _point_label)
        object.__setattr__(self, "points", _read_only(points))
        object.__setattr__(self, "directions", _read_only(directions))

    @classmethod
    def from_arrays(
        cls,
        xy: ArrayLike,
        directions: ArrayLike | None = None,
        direction: int = -1,
        min_radius: float | None = None,
    ) -> Path:
        """A path from arrays, with the checks of :func:`load_path`.

        Parameters
        ----------
        xy : array_like, shape (N, 2)
            Points ``x, y`` (m).
        directions : array_like of ±1, shape (N - 1,) or (N,), optional
            Direction of each segment (``+1`` forward, ``-1`` reverse), or one per
            point as in a file's ``direction`` column: the direction of the segment
            that starts at the point, the last value equal to the one before it.
            Default: every segment takes ``direction``.
        direction : {-1, +1}
            The direction of every segment when ``directions`` is not given
            (default reverse).
        min_radius : float, optional
            Smallest radius (m) of a turn the train can follow, e.g.
            :func:`min_follow_radius`; a tighter one is refused. Default: no check.

        Returns
        -------
        Path

        Raises
        ------
        InputError
            Naming the point and the value: fewer than 2 points, a non-finite
            coordinate, a repeated point, a direction not ±1, a turn tighter than
            ``min_radius``.

        Examples
        --------
        >>> Path.from_arrays([[0, 0], [1, 0], [1, 1e-12]])
        Traceback (most recent call last):
        ...
        ntrailer.errors.InputError: path point 2: (1, 1e-12) repeats the point before it \
(a zero-length segment); remove one of them
        """
        points = _as_points(xy)
        _check_min_radius(min_radius)
        n = points.shape[0]
        if directions is None:
            dirs = np.full(max(n - 1, 0), _check_direction(direction, "direction"), dtype=np.int64)
        else:
            dirs = _as_directions(directions)
            if n >= 2 and dirs.shape == (n,):
                if dirs[-1] != dirs[-2]:
                    raise InputError(
                        f"path point {n - 1}: direction = {dirs[-1]} differs from the last "
                        f"segment's ({dirs[-2]}); a last point's direction must match the "
                        "one before it"
                    )
                dirs = dirs[:-1]
        _check_geometry(points, dirs, min_radius, "path", _point_label)
        return cls(points, dirs)

    def __repr__(self) -> str:
        kinds = sorted({"forward" if d > 0 else "reverse" for d in self.directions.tolist()})
        return (
            f"Path({self.points.shape[0]} points, {self.length:.4g} m, "
            f"{' and '.join(kinds)}, {len(self.cusps)} cusp(s))"
        )

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Path):
            return NotImplemented
        return bool(
            np.array_equal(self.points, other.points)
            and np.array_equal(self.directions, other.directions)
        )

    def __hash__(self) -> int:
        return hash((self.points.tobytes(), self.directions.tobytes()))

    @property
    def segment_lengths(self) -> FloatArray:
        """Length (m) of each segment, shape (N - 1,)."""
        return np.hypot(*np.diff(self.points, axis=0).T)

    @property
    def arc_length(self) -> FloatArray:
        """Cumulative arc length ``s`` (m) at each point, shape (N,), ``s[0] = 0``."""
        return np.concatenate([[0.0], np.cumsum(self.segment_lengths)])

    @property
    def length(self) -> float:
        """Total length (m) of the polyline, reverse and forward sections alike."""
        return float(self.arc_length[-1])

    @property
    def table(self) -> FloatArray:
        """The path as the compiled follower reads it, shape (N, 4), float64, C order.

        Row ``i`` is point ``i``; the columns (:data:`TABLE_COLUMNS`) are:

        ``x``, ``y`` (m)
            The point.
        ``s`` (m)
            Cumulative arc length from point 0 (``s = 0``) along the polyline;
            strictly increasing, the last row's is :attr:`length`.
        ``direction`` (±1.0)
            The direction of the segment that **starts** at point ``i`` (``+1``
            forward, ``-1`` reverse); the last row repeats the last segment's. A
            row whose direction differs from the row before it is a cusp: the
            trailer stops at that point, then moves the other way.

        A fresh writable array each call; the path itself is not changed.
        """
        out = np.empty((self.points.shape[0], 4))
        out[:, :2] = self.points
        out[:, 2] = self.arc_length
        out[:-1, 3] = self.directions
        out[-1, 3] = self.directions[-1]
        return out

    @property
    def heading(self) -> FloatArray:
        """Heading (rad, in ``(-π, π]``) of each segment, from point ``i`` to ``i + 1``."""
        d = np.diff(self.points, axis=0)
        return np.arctan2(d[:, 1], d[:, 0])

    @property
    def trailer_heading(self) -> FloatArray:
        """The last trailer's heading θ_n (rad) along each segment, shape (N - 1,).

        The segment's :attr:`heading` when it moves forward, that plus π when it
        reverses, made continuous from segment to segment (the first in ``(-π, π]``);
        at a cusp it turns only by what the path turns beyond the fold.
        """
        return _trailer_heading(self.points, self.directions)[0]

    @property
    def curvature(self) -> FloatArray:
        r"""Signed curvature (1/m) at each interior point ``1..N-2``, shape (N - 2,).

        The turning-angle curvature: the turn of the last trailer's heading
        (:attr:`trailer_heading`) from segment ``i - 1`` to segment ``i``, wrapped
        to ``(-π, π]``, over the mean of the two segments' lengths,

        .. math::

            \kappa_i = \frac{\operatorname{wrap}(\psi_i - \psi_{i-1})}
                            {(\ell_{i-1} + \ell_i) / 2}.

        Positive turns left (counter-clockwise). Away from cusps ``ψ`` turns as the
        segments' headings do; at a cusp it discounts the fold, so a path that
        goes straight back on itself has zero curvature there. For a circle of
        radius ``R`` sampled every ``δ`` rad, ``κ = δ / (2 R sin(δ/2))``: within
        1 % of ``1/R`` for ``δ < 0.49`` rad, within 1e-5 at 1 cm on a 1 m circle.
        """
        return _curvature(self.points, self.directions)

    @property
    def cusps(self) -> IntArray:
        """Indices of the points where the direction flips, ascending, int64."""
        d = self.directions
        return (np.flatnonzero(d[1:] != d[:-1]) + 1).astype(np.int64)

    @property
    def sections(self) -> tuple[tuple[int, int], ...]:
        """The runs of constant direction as ``(first, last)`` point indices.

        Both ends included: consecutive sections share their cusp point. The
        direction of a section is ``directions[first]``. One section
        ``((0, N - 1),)`` when there is no cusp.
        """
        bounds = [0, *self.cusps.tolist(), self.points.shape[0] - 1]
        return tuple((a, b) for a, b in zip(bounds[:-1], bounds[1:]))

    def start_state(self, n: int) -> FloatArray:
        """A straight train at the path's start, its last trailer facing along it.

        Parameters
        ----------
        n : int
            Number of trailers.

        Returns
        -------
        q : ndarray, shape (n + 3,)
            ``(x_0, y_0, ψ_0, ..., ψ_0)``: the first point and, for every unit,
            the last trailer's heading on the first segment (rad).

        Examples
        --------
        >>> Path.from_arrays([[0, 0], [-1, 0]]).start_state(2).tolist()
        [0.0, 0.0, 0.0, 0.0, 0.0]
        """
        return np.concatenate([self.points[0], np.full(n + 1, self.trailer_heading[0])])


def _check_min_radius(min_radius: float | None) -> None:
    if min_radius is None:
        return
    if isinstance(min_radius, bool) or not isinstance(
        min_radius, (int, float, np.integer, np.floating)
    ):
        raise InputError(f"min_radius = {min_radius!r} is not a number (m)")
    if not (math.isfinite(min_radius) and min_radius >= 0.0):
        raise InputError(f"min_radius = {min_radius} m must be a finite number >= 0")


FOLLOW_BEHIND_MAX = 1.0
"""How far (m) the path's first point may lie behind the last trailer's start, against
its direction of travel on the first section: the follower drives towards the path and
cannot turn round (measured, paper geometry, ``s_curve.csv`` reversing: 1 m behind is
followed to 0.06 mm of its end, 2 m jackknifes, 5 m ends 1.7 m short, 20 m and 140 m
never move; ahead or to the side, 50 m is reached)."""


def check_reach(path: Path, start: Any, u_max: float | None, duration: float) -> None:
    """Refuse a follow run whose last trailer cannot reach the path's first point.

    Parameters
    ----------
    path : Path
    start : sequence of float
        The run's initial state ``(x_n, y_n, θ_0..θ_n)``.
    u_max : float or None
        The speed limit (m/s); ``None``: no limit, no check of the distance.
    duration : float
        The run's length (s).

    Raises
    ------
    InputError
        The first point is farther than ``u_max · duration`` by more than 1 m (the run
        could not get there), or more than :data:`FOLLOW_BEHIND_MAX` behind the last trailer against
        its first section's direction of travel.
    """
    q = np.asarray(start, dtype=float)
    first = path.points[0]
    dx, dy = first[0] - q[0], first[1] - q[1]
    far = math.hypot(dx, dy)
    if u_max is not None and far > u_max * duration + FOLLOW_BEHIND_MAX:  # 1 m to spare
        raise InputError(
            f"the path's first point ({first[0]:g}, {first[1]:g}) is {far:.3g} m from the last "
            f"trailer's start, farther than the run can drive (u_max {u_max:g} m/s x "
            f"duration {duration:g} s = {u_max * duration:.3g} m); start nearer the path "
            "or give a longer --duration"
        )
    heading = q[-1] + (0.0 if path.directions[0] > 0 else math.pi)  # the way it moves
    along = dx * math.cos(heading) + dy * math.sin(heading)
    if along < -FOLLOW_BEHIND_MAX:
        way = "forward" if path.directions[0] > 0 else "reversing"
        raise InputError(
            f"the path's first point ({first[0]:g}, {first[1]:g}) is {-along:.3g} m behind the "
            f"last trailer's start, against its direction of travel ({way}); the follower "
            f"only drives towards the path (at most {FOLLOW_BEHIND_MAX:g} m behind): start "
            "the train facing it"
        )


def load_path(
    file: str | os.PathLike[str], direction: int = -1, min_radius: float | None = None
) -> Path:
    """Read a path file: CSV with a header ``x,y`` and an optional ``direction`` column.

    The format:

    * the first line is the header: the column names ``x``, ``y`` and optionally
      ``direction``, in any order, separated by commas (case and spaces ignored);
    * then one point per line: ``x`` and ``y`` in metres, and the direction
      (``1``, ``+1`` or ``-1``) of the segment that **starts** at this point:
      ``+1`` the last trailer moves forward to the next point, ``-1`` in reverse.
      The last row starts no segment: its direction may be left empty, and if
      given must equal the row before it;
    * blank lines are skipped; there are no comments.

    Without a ``direction`` column every segment takes ``direction``.

    Parameters
    ----------
    file : str or path-like
        The CSV file.
    direction : {-1, +1}
        The direction of every segment when the file has no ``direction`` column
        (default reverse).
    min_radius : float, optional
        Smallest radius (m) of a turn the train can follow, e.g.
        :func:`min_follow_radius`; a tighter one is refused. Default: no check.

    Returns
    -------
    Path

    Raises
    ------
    InputError
        One line naming the file, the line and the value: a missing or
        unreadable file, no or a bad header, a row of the wrong width or not
        CSV, a value that is not a number, NaN, infinite or beyond ±1e9 m, a
        direction not ±1 (or empty before the last row), fewer than 2 points, a
        repeated point (a zero-length segment), more than :data:`MAX_POINTS`
        points, a turn tighter than ``min_radius``.
    """
    name = f"path file {os.fspath(file)!r}"
    default = _check_direction(direction, "direction")
    _check_min_radius(min_radius)
    try:
        with open(file, encoding="utf-8-sig", newline="") as handle:
            rows, lines, has_direction = _parse(handle, name)
    except FileNotFoundError:
        raise InputError(f"{name} does not exist") from None
    except IsADirectoryError:
        raise InputError(f"{name} is a folder; give a CSV file") from None
    except UnicodeDecodeError as exc:
        raise InputError(f"{name} is not UTF-8 text (byte {exc.start})") from None
    except OSError as exc:
        raise InputError(f"{name} cannot be read: {exc.strerror or exc}") from None

    def label(i: int) -> str:
        return f"{name}, line {lines[i]}"

    n = len(rows)
    if n < 2:
        _check_geometry(np.zeros((n, 2)), np.zeros(0, np.int64), None, name, label)
    table = np.array(rows, dtype=float).reshape(n, 3)
    points = np.ascontiguousarray(table[:, :2])
    if has_direction:
        last = table[-1, 2]
        if not math.isnan(last) and last != table[-2, 2]:
            raise InputError(
                f"{label(n - 1)}: direction = {last:+g} differs from the row before it "
                f"({table[-2, 2]:+g}); the last row starts no segment, so its direction "
                "must match or be empty"
            )
        dirs = table[:-1, 2].astype(np.int64)
    else:
        dirs = np.full(n - 1, default, dtype=np.int64)
    _check_geometry(points, dirs, min_radius, name, label)
    return Path(points, dirs)


def _parse(handle: Any, name: str) -> tuple[list[tuple[float, float, float]], list[int], bool]:
    """Rows ``(x, y, direction or NaN)``, their line numbers, and whether a direction column."""
    reader = csv.reader(handle, skipinitialspace=True)
    header: list[str] | None = None
    rows: list[tuple[float, float, float]] = []
    lines: list[int] = []
    index: dict[str, int] = {}
    empty = 0  # the line of a row whose direction is empty: allowed on the last row only
    records = iter(reader)
    while True:
        try:
            record = next(records)
        except StopIteration:
            break
        except csv.Error as exc:
            raise InputError(f"{name}, line {reader.line_num}: not CSV ({exc})") from None
        fields = [f.strip() for f in record]
        if not any(fields):
            continue
        line = reader.line_num
        if header is None:
            header = [f.lower() for f in fields]
            _check_header(header, fields, name, line)
            index = {c: header.index(c) for c in header}
            continue
        if len(fields) != len(header):
            raise InputError(
                f"{name}, line {line}: {len(fields)} value(s) but the header has "
                f"{len(header)} column(s) ({','.join(header)})"
            )
        if empty:
            raise InputError(
                f"{name}, line {empty}: direction is empty; give +1 or -1 "
                "(only the last row may leave it empty)"
            )
        if len(rows) >= MAX_POINTS:
            raise InputError(f"{name} has more than {MAX_POINTS} points; at most that many")
        x = _number(fields[index["x"]], "x", name, line)
        y = _number(fields[index["y"]], "y", name, line)
        d = math.nan
        if "direction" in index:
            d = _direction(fields[index["direction"]], name, line)
            empty = line if math.isnan(d) else 0
        rows.append((x, y, d))
        lines.append(line)
    if header is None:
        raise InputError(
            f"{name} is empty; its first line must be the header 'x,y' or 'x,y,direction'"
        )
    return rows, lines, "direction" in index


def _check_header(header: list[str], fields: list[str], name: str, line: int) -> None:
    where = f"{name}, line {line}"
    expected = "the first line must be the header 'x,y' or 'x,y,direction'"
    if all(_is_number(f) for f in fields):
        raise InputError(f"{where}: no header, found {','.join(fields)!r}; {expected}")
    for k, column in enumerate(header):
        if column not in _COLUMNS:
            raise InputError(
                f"{where}: unknown column {fields[k]!r}; the columns are x, y and "
                "optionally direction"
            )
        if header.index(column) != k:
            raise InputError(f"{where}: column {column!r} appears twice")
    for column in ("x", "y"):
        if column not in header:
            raise InputError(f"{where}: no column {column!r}; {expected}")


def _is_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def _number(text: str, column: str, name: str, line: int) -> float:
    try:
        value = float(text)
    except ValueError:
        raise InputError(f"{name}, line {line}: {column} = {text!r} is not a number") from None
    if not math.isfinite(value):
        raise InputError(f"{name}, line {line}: {column} = {text!r} is not a finite number")
    return value


def _direction(text: str, name: str, line: int) -> float:
    if not text:
        return math.nan
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if value not in (1.0, -1.0):
        raise InputError(f"{name}, line {line}: direction = {text!r} is not +1 or -1")
    return value


# --- the train's side: how tight a turn it can follow ----------------------------------


def steady_turn(vehicle: Vehicle, radius: ArrayLike) -> tuple[FloatArray, FloatArray]:
    r"""Joint angles and radii of the whole train on a steady turn of the last trailer.

    On a steady turn every unit rotates about one centre ``C`` at one rate. The
    axle of unit ``i`` moves only along its heading, so ``C`` lies on its axle
    line at a distance ``R_i``, and the hitch ``H_i = P_i + L_i e(θ_i)`` is at
    ``|C H_i|² = R_i² + L_i²``; seen from unit ``i - 1``,
    ``H_i = P_{i-1} - Lh_i e(θ_{i-1})``, at ``R_{i-1}² + Lh_i²``. Hence, from the
    last trailer's ``R_n`` forward,

    .. math::

        R_{i-1} = \sqrt{R_i^2 + L_i^2 - L_{h,i}^2}, \qquad
        \beta_i = \arctan\frac{L_i}{R_i} + \arctan\frac{L_{h,i}}{R_{i-1}},

    with ``β_i`` of the sign of the turn (positive for a left turn). This is the
    fixed point of the inverse chain (eq. 9) for ``ω_n = u_n / R_n``, forward or
    reverse. Linearized there, each joint on its own, joint ``i`` relaxes at the
    rate ``-u_{i-1} / Lh_i`` (``u_{i-1} = u_n R_{i-1} / R_n``): reversing, stable
    while ``Lh_i > 0`` and ``R_{i-1} > 0``; forward, only with ``Lh_i < 0``.
    When ``R_i² + L_i² <= Lh_i²`` no steady turn exists (the tractor would have to
    turn about a point ahead of its own axle): the angles and radii from there on
    are NaN.

    Parameters
    ----------
    vehicle : Vehicle
    radius : array_like, shape (...)
        ``R_n``: radius (m) of the last trailer's circle, > 0.

    Returns
    -------
    beta : ndarray, shape (..., n)
        Steady joint angles ``β_1..β_n`` (rad) of a left turn, NaN where none exists.
    radii : ndarray, shape (..., n + 1)
        ``R_0..R_n`` (m): the radius of each unit's axle midpoint.

    Examples
    --------
    >>> beta, radii = steady_turn(Vehicle.uniform(1, L=1.0, Lh=0.0), 1.0)
    >>> round(float(beta[0]), 6), round(float(radii[0]), 6)  # on-axle: atan(L/R)
    (0.785398, 1.414214)
    """
    R = np.asarray(radius, dtype=float)
    n = vehicle.n
    beta = np.empty(R.shape + (n,))
    radii = np.empty(R.shape + (n + 1,))
    radii[..., n] = R
    r = R
    for i in range(n, 0, -1):
        L, Lh = vehicle.L[i - 1], vehicle.Lh[i - 1]
        square = r * r + L * L - Lh * Lh
        with np.errstate(invalid="ignore", divide="ignore"):
            prev = np.where(square > 0.0, np.sqrt(np.maximum(square, 0.0)), np.nan)
            beta[..., i - 1] = np.arctan(L / r) + np.arctan2(Lh, prev)
        radii[..., i - 1] = prev
        r = prev
    return beta, radii


def min_follow_radius(
    vehicle: Vehicle, beta_max: float = DEFAULT_FOLLOW_BETA, tractor_radius: float = 0.0
) -> float:
    r"""The tightest radius (m) the last trailer should be asked to follow in reverse.

    The smallest ``R`` such that on every steady turn of radius ``R`` or more
    (:func:`steady_turn`) every joint satisfies ``|β_i| <= beta_max`` and the
    tractor's axle turns with a radius of at least ``tractor_radius``.

    Why this bound. Reversing the last trailer along a path through the inverse
    chain, the joints are internal dynamics that settle, at the rate
    ``|u_{i-1}| / Lh_i``, on the steady turn of the path's curvature. Measured
    (``tests/test_path.py``) on the paper's train and the trains of
    ``docs/strategy.md``, reversing along arcs of radius ``R``: from straight onto
    the arc the joints approach the steady turn without overshoot; where the
    curvature flips sign (an S-curve) they overshoot it, the largest joint reaching
    1.04 ``beta_max`` on the paper's train and up to 1.56 ``beta_max`` on the n = 5
    train with ``L = (0.3, 0.2, 0.25, 0.2, 0.3)``; a slalom of shorter arcs stays
    below that. The default ``beta_max = π/6`` (30°) therefore keeps the joints of
    the tightest allowed path below 47°, under the 60° that a path-following run
    must never exceed (issue 10), with the rest left for the follower's
    corrections. The bound also keeps every unit's radius ``R_{i-1} > 0``, where the
    steady turn, and with it the stability of the reverse, ceases to exist.

    For the paper's train (n = 3, ``L_i = 0.05``, ``Lh_i = 0.17`` m) this is 0.48 m;
    the safe strategy's ``train_radius`` (twice the longest unit) is 0.44 m, where
    the steady joints reach 34°.

    Parameters
    ----------
    vehicle : Vehicle
    beta_max : float
        Bound (rad) on every steady ``|β_i|``, in ``(0, π/2)``.
    tractor_radius : float
        Smallest turning radius (m) of the tractor's axle midpoint, e.g.
        ``wheelbase / tan(steer_max)`` for a car-like tractor; 0 for one that turns
        in place.

    Returns
    -------
    float
        ``R`` (m); ``tractor_radius`` for a tractor alone (``n = 0``).

    Notes
    -----
    Reversing is stable in joint ``i`` only with ``Lh_i > 0``
    (``docs/paper-notes.md``, internal dynamics); this bound is geometric and
    does not check it. Since ``|β_i(R)|`` need not be monotone when some
    ``Lh_i < 0``, the radius is found on a geometric grid (256 steps per decade,
    from 1e-6 of a radius known to pass), refined by bisection to 1e-9 relative.

    Examples
    --------
    >>> round(min_follow_radius(Vehicle()), 4)
    0.4846
    """
    if isinstance(beta_max, bool) or not (
        isinstance(beta_max, (int, float)) and 0.0 < beta_max < math.pi / 2
    ):
        raise InputError(f"beta_max = {beta_max!r} rad must be in (0, pi/2)")
    if isinstance(tractor_radius, bool) or not (
        isinstance(tractor_radius, (int, float))
        and math.isfinite(tractor_radius)
        and tractor_radius >= 0.0
    ):
        raise InputError(f"tractor_radius = {tractor_radius!r} m must be a finite number >= 0")
    if vehicle.n == 0:
        return float(tractor_radius)

    def fails(R: FloatArray) -> NDArray[np.bool_]:
        beta, radii = steady_turn(vehicle, R)
        with np.errstate(invalid="ignore"):
            bent = ~(np.abs(beta) <= beta_max).all(axis=-1)
            tight = ~(radii[..., 0] >= tractor_radius)
        return np.asarray(bent | tight)

    scale = sum(L + abs(lh) for L, lh in zip(vehicle.L, vehicle.Lh)) + tractor_radius
    hi = scale
    while fails(np.array([hi]))[0] or fails(np.array([2.0 * hi]))[0]:
        hi *= 2.0
    grid = hi * np.geomspace(1e-6, 1.0, 1537)
    bad = np.flatnonzero(fails(grid))
    if bad.size == 0:
        return float(grid[0])
    lo, hi = grid[bad[-1]], grid[bad[-1] + 1]
    while hi - lo > 1e-9 * hi:
        mid = 0.5 * (lo + hi)
        if fails(np.array([mid]))[0]:
            lo = mid
        else:
            hi = mid
    return float(hi)


# --- errors of a run against a path ----------------------------------------------------


def nearest(path: Path, xy: ArrayLike) -> tuple[FloatArray, FloatArray, IntArray]:
    """The nearest point of the polyline to each point: distance, arc length, segment.

    Exact point-to-segment distances over all segments (a point is not matched
    to its progress along the path: near a cusp or where the path passes close
    to itself, the nearest part counts). Vectorized in blocks of about 3e4
    point-segment pairs (about 13 ns a pair: 0.3 s for 60 000 samples of a
    400-point path).

    Parameters
    ----------
    path : Path
    xy : array_like, shape (..., 2)
        Points ``x, y`` (m).

    Returns
    -------
    distance : ndarray, shape (...)
        Distance (m) to the polyline.
    s : ndarray, shape (...)
        Arc length (m) of the nearest point of the polyline.
    segment : ndarray of int64, shape (...)
        Index of the segment it lies on (the first, on a tie).
    """
    P = np.asarray(xy, dtype=float)
    if P.ndim == 0 or P.shape[-1] != 2:
        raise InputError(f"points of shape {P.shape}: give (..., 2), x and y in m")
    shape = P.shape[:-1]
    P = P.reshape(-1, 2)
    ax, ay = path.points[:-1, 0], path.points[:-1, 1]
    dx, dy = np.diff(path.points[:, 0]), np.diff(path.points[:, 1])
    seg_len = path.segment_lengths
    inv2 = 1.0 / (seg_len * seg_len)
    s0 = path.arc_length[:-1]
    dist = np.empty(P.shape[0])
    s = np.empty(P.shape[0])
    seg = np.empty(P.shape[0], dtype=np.int64)
    step = max(1, _BLOCK // ax.shape[0])
    for k in range(0, P.shape[0], step):
        qx = P[k : k + step, 0, None] - ax  # (b, m): from each segment's start
        qy = P[k : k + step, 1, None] - ay
        t = qx * dx
        t += qy * dy
        t *= inv2
        np.clip(t, 0.0, 1.0, out=t)  # the nearest point's fraction along the segment
        qx -= t * dx
        qy -= t * dy
        qx *= qx
        qy *= qy
        qx += qy  # squared distance
        j = np.argmin(qx, axis=1)
        rows = np.arange(j.shape[0])
        dist[k : k + step] = np.sqrt(qx[rows, j])
        s[k : k + step] = s0[j] + t[rows, j] * seg_len[j]
        seg[k : k + step] = j
    return dist.reshape(shape), s.reshape(shape), seg.reshape(shape)


def lateral_errors(path: Path, xy: ArrayLike) -> FloatArray:
    """Distance (m) of each point from the polyline: the nearest over all segments.

    Parameters
    ----------
    path : Path
    xy : array_like, shape (..., 2)
        Points ``x, y`` (m), e.g. the last trailer's axle midpoint ``q[:, :2]``.

    Returns
    -------
    ndarray, shape (...)
        Exact point-to-segment distance (m) to the nearest segment: 0 on the path;
        beyond an end, the distance to that end point.

    Examples
    --------
    >>> p = Path.from_arrays([[0, 0], [2, 0]])
    >>> lateral_errors(p, [[1, 0], [1, -0.5], [3, 0], [-3, 4]]).tolist()
    [0.0, 0.5, 1.0, 5.0]
    """
    return nearest(path, xy)[0]


def tracking_metrics(path: Path, state: ArrayLike) -> dict[str, float]:
    """How well a run followed a path: the summary's tracking errors.

    Parameters
    ----------
    path : Path
    state : array_like, shape (T, n + 3)
        The run's states ``q = (x_n, y_n, θ_0..θ_n)``, one per sample (T >= 1); only
        the last trailer's axle midpoint ``q[:, :2]`` is used.

    Returns
    -------
    dict
        ``tracking_error_rms`` (m)
            Root mean square over the samples of :func:`lateral_errors` of
            ``q[:, :2]`` (a time average for evenly spaced samples).
        ``tracking_error_max`` (m)
            Its maximum.
        ``end_error`` (m)
            Distance of the final ``q[-1, :2]`` from the path's last point.

        NaN where the state is not finite.

    Examples
    --------
    >>> p = Path.from_arrays([[0, 0], [-1, 0]])
    >>> m = tracking_metrics(p, [[0, 0.03, 0, 0], [-0.5, 0.04, 0, 0], [-1.0, 0.0, 0, 0]])
    >>> {k: round(v, 6) for k, v in m.items()}  # rms = sqrt((0.03² + 0.04²) / 3)
    {'tracking_error_rms': 0.028868, 'tracking_error_max': 0.04, 'end_error': 0.0}
    """
    q = np.asarray(state, dtype=float)
    if q.ndim != 2 or q.shape[0] < 1 or q.shape[1] < 2:
        raise InputError(f"state of shape {q.shape}: give (T, n + 3) with T >= 1")
    xy = q[:, :2]
    e = lateral_errors(path, xy) if np.isfinite(xy).all() else np.full(q.shape[0], np.nan)
    end = float(np.hypot(*(xy[-1] - path.points[-1])))
    return {
        "tracking_error_rms": float(np.sqrt(np.mean(e * e))),
        "tracking_error_max": float(np.max(e)),
        "end_error": end,
    }


def follow_path_for(config: Any) -> Path:
    """The checked path of a run of strategy ``follow`` (:attr:`ntrailer.RunConfig.follow_path`).

    ``config.path`` (a :class:`Path`, or a file for :func:`load_path` in its
    ``direction``), checked against the tightest turn the train follows
    (:func:`min_follow_radius`, a car-like tractor's own turn included).
    """
    turn = 0.0
    if config.wheelbase is not None and config.steer_max is not None:
        turn = config.wheelbase / math.tan(config.steer_max)
    radius = min_follow_radius(config.vehicle, tractor_radius=turn)
    if isinstance(config.path, Path):
        return Path.from_arrays(config.path.points, config.path.directions, min_radius=radius)
    return load_path(config.path, config.direction, min_radius=radius)

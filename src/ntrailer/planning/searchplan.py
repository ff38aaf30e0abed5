r"""``--planner search``: plan a dock through a yard by hybrid A*, then time-parametrise it.

:func:`plan_search` sets up the compiled search (:mod:`ntrailer.planning.search`) for a run:
primitive lengths and cells scaled to the train, the tractor's curvature limit
(car-like: ``tan φ_max / ℓ``), the reverse's steady turns and LQ gains and the
connector's (:func:`gains`), the heuristic's grid around the yard's obstacles, the
budget of ``plan_time_max``. It
then rebuilds the chosen primitives finely and gives the path a speed profile within
the limits (:func:`time_parametrise`): ``|u_0| ≤ u_max``, ``|du_0/dt| ≤ du_max``,
``|dφ/dt| ≤ steer_rate_max`` (slowing where the curvature changes, steering while
standing at cusps), starting and ending at rest. The result is a
:class:`ntrailer.planning.planner.Plan` on a uniform time grid, which the dock tracks as it
tracks ``--planner ocp``'s (:func:`ntrailer.planning.planner.reference_table`).

Units: SI, angles in radians.

Why one module, over 800 lines: it turns one search into one plan: the search's set-up
from a run, the goal's exits, the time parametrisation and the plan's checks all read
the same scaled primitives.
"""

from __future__ import annotations

import math
import time
from concurrent.futures import FIRST_COMPLETED, ThreadPoolExecutor, wait
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..control._offsets import (
    SR_CLEAR,
    SR_CONB,
    SR_CONY,
    SR_CUSP,
    SR_EPS,
    SR_K0,
    SR_KN,
    SR_KTH,
    SR_KY,
    SR_LEN,
    SR_MAXN,
    SR_NCMD,
    SR_RATE0,
    SR_RATEN,
    SR_RES,
    SR_RESB,
    SR_RESTH,
    SR_SIZE,
    SR_STEP,
    SR_TOL,
    SR_WREV,
    SR_XHI,
    SR_XLO,
)
from ..errors import InputError
from ..model.geometry import Footprint, PackedYard, Yard, train_clearance, train_free
from ..model.vehicle import Vehicle
from . import search as K
from .planner import Plan, PlanError

__all__ = ["NoPlan", "SearchPlan", "plan_search", "time_parametrise"]

FloatArray = NDArray[np.float64]

CONNECT = (0.03, 0.1, 0.2, 1.0)
"""The connector's LQ scales: lateral offset (in train lengths), heading (rad), joints (rad),
and the weight of the curvature's rate (per its limit squared)."""

CREEP = 0.25
"""The plan's speed over its last metres (a fraction of ``u_max``), so that the tracker
settles on the goal (``docs/yards-planner.md``)."""

MARGIN = 0.9
"""The plan's limits (speed, acceleration, steering, its rate, joints) are the run's
times this, leaving the tracker some authority (as ``--planner ocp``)."""

VIRTUAL_WHEELBASE = 1.0
"""m: a tractor that is not car-like is tracked as one of this wheelbase, its steering
angle standing for its curvature (``κ_0 = tan φ / ℓ``)."""


EXIT_JOINT = 0.05
"""rad: the exits' straightening law weighs each joint at this scale (:func:`gains`)."""

EXIT_TARGETS = 12
"""The most exits kept as the search's targets besides the goal (:func:`exits`)."""

EXIT_STARTS = (0.0, 0.25, 0.5, 0.75, 1.0, 1.5)
"""The exits' straight run out of the goal before they turn, in train lengths Λ."""

EXIT_TURNS = (1.0, 0.7, 0.45, 0.25)
"""The exits' tractor curvatures, as fractions of its limit κ_0max (each sign)."""

EXIT_ANGLES = (0.25 * math.pi, 0.5 * math.pi, 0.75 * math.pi, math.pi)
"""How far (rad) the exits' tractor turns before the train is straightened."""

EXIT_FREE = (0.6, 0.7, 0.8, 0.9)
"""More straight runs: these fractions of the straight train's free run out of the goal
(where it ends within :data:`EXIT_RUN` Λ: a bay opening onto an aisle; else of 1.5 Λ)."""

EXIT_RUN = 4.0
"""Train lengths Λ: how far the straight train's free run out of the goal is measured
(:data:`EXIT_FREE`): a bay deeper than the train opens onto an aisle beyond 1.5 Λ (the
aisle's bay for 2 carts, Λ = 3 m: the rack across the aisle 7.3 m ahead)."""

DIRECT_POINTS = 9
"""The goal is a target of its own when the straight train is clear at these many
points evenly through the connector's range on its axis (:func:`exits`)."""

EXIT_MARGIN = 0.02
"""m: an exit keeps the clearance plus this, so that the connector's end may join it
(their difference is blended into the exit, :func:`_join`)."""

STEP_MAX = 0.3
"""m: the primitives' RK4 step at most (and at most a fifth of a primitive, at least
0.1 m unless the primitive is shorter): 30 seeded starts per yard planned in 5.3, 6.3
and 28.4 s at the truck yards with it against 21.0, 7.5 and 37.6 s with 0.1 m, the
same share planned; the aisle's tug, whose primitives are 0.45 m, keeps 0.09 m."""

SEARCH_TIME_MAX = 10.0
"""s: the search's planning budget when ``plan_time_max`` is unset (issue 23's 10 s; the
OCP keeps 60 s, :data:`ntrailer.planning.planner.OCP_TIME_MAX`)."""


def time_budget(config: Any) -> float:
    """The search's planning budget (s): ``plan_time_max``, or :data:`SEARCH_TIME_MAX` unset."""
    return SEARCH_TIME_MAX if config.plan_time_max is None else float(config.plan_time_max)


PORTFOLIO = ((2.0, 0.0), (3.0, 1.0))
"""The search's settings, each searched in its own thread at once (:func:`_portfolio`):
the heuristic's weight ε and whether it has the Dubins term. Each alone fits some
yards and not others (the aisle plans in 3851 expansions with the first and not in 6000
with the second, the parking lot in 2876 with the second and not in 6000 with the
first, on their own starts). ε = 3 for the first too needs fewer expansions in every
yard but turns the aisle's plans from 1 cusp into 2 or 3 (docs/yards-planner.md)."""

POSE_HEADINGS = 72
"""Heading bins of the heuristic's pose term (:func:`_pose_grid`)."""

POSE_PENALTY = 6.0
"""Train lengths added to the grid distance where the pose term finds no way."""

_POSES: dict[bytes, FloatArray] = {}
_DEBUG = False
_EXITS: dict[bytes, tuple[FloatArray, FloatArray, FloatArray, list[FloatArray]]] = {}
_compiled = False  # whether this process has compiled the search (its first call)
_prepared = False  # ... and the kernels of the exits and the grids (its first plan)


def _set_prepared() -> None:
    global _prepared
    _prepared = True


class NoPlan(PlanError):
    """The search found no manoeuvre; the message says why (start boxed in, unreachable)."""


@dataclass(frozen=True, eq=False)
class SearchPlan:
    """A searched manoeuvre, before and after its time parametrisation.

    Attributes
    ----------
    plan : Plan
        The reference on a uniform time grid (:class:`ntrailer.planning.planner.Plan`).
    path : ndarray, shape (K, n + 3)
        The fine path's states (m, m, rad...), every RK4 step of the search.
    planning_time : float
        Wall time of the search and the parametrisation (s).
    length : float
        Distance the last trailer travels (m).
    expansions, nodes : int
        The search's expanded and generated nodes.
    """

    plan: Plan
    path: FloatArray
    planning_time: float
    length: float
    expansions: int
    nodes: int

    @property
    def cusps(self) -> int:
        """How many times the tractor changes direction."""
        return self.plan.cusps


def _length(veh: Vehicle) -> float:
    """The train's length Λ = Σ (L_i + |Lh_i|) (m), 1 m without trailers."""
    return sum(a + abs(b) for a, b in zip(veh.L, veh.Lh, strict=True)) or 1.0


def _curvatures(veh: Vehicle, drive: Any, margin: float) -> tuple[float, float, float]:
    """``(κ_0max, κ_nmax, ℓ)``: the tractor's limit, the last trailer's steady turn at it."""
    lam = sum(a + abs(b) for a, b in zip(veh.L, veh.Lh, strict=True)) or 1.0
    if drive.steer_max is not None and drive.wheelbase is not None:
        ell = float(drive.wheelbase)
        k0 = math.tan(margin * drive.steer_max) / ell
    else:  # turns in place: a turn of a fifth of the train's length (the plan's choice)
        ell = VIRTUAL_WHEELBASE
        k0 = 1.0 / max(0.2, 0.2 * lam)
    r2 = 1.0 / k0**2
    for a, b in zip(veh.L, veh.Lh, strict=True):
        r2 += b * b - a * a  # steady turn: R_i² = R_{i-1}² + Lh_i² - L_i²
    rn = max(math.sqrt(max(r2, 0.0)), veh.L[-1] + abs(veh.Lh[-1])) if veh.n else 1.0 / k0
    return k0, 0.85 / rn, ell


def _grid(
    yard: Yard,
    fp: Footprint,
    TP: FloatArray,
    TG: FloatArray,
    S: FloatArray,
    q0: FloatArray,
    turn: float,
) -> tuple[FloatArray, FloatArray]:
    """The heuristic's grid: the last trailer's distances to the connector's starts.

    The seeds are the cells along each target's axis (``TP``: the goal and the exits'
    ends) from ``SR_XLO`` to ``SR_XHI`` in front of it, each at its distance to the
    target plus the target's exit (``TG[:, 0]``). A cell is free when a square of half
    the last trailer's width around its centre keeps the clearance from the yard
    (:func:`ntrailer.model.geometry.train_free`). Returns the distances (m) and ``(x0, y0,
    cell, turn, x_lo, x_mid, x_hi, headings, penalty, cony, dubins)``: the grid's
    corner, its cell (m), the turn term's radius (m), the connector's range (m), the
    pose term's heading bins and penalty (m), the connector's lateral and heading cone,
    and whether the turn term is used (:data:`PORTFOLIO` sets it per search).
    """
    cell = S[SR_RES]
    packed = yard.pack()
    b = yard.bounds
    if b is None:  # the box around the start, the targets and the obstacles, padded
        ax = np.column_stack(
            [TP[:, 0] + S[SR_XHI] * np.cos(TP[:, 2]), TP[:, 1] + S[SR_XHI] * np.sin(TP[:, 2])]
        )
        pts = [q0[:2], TP[:, :2], ax]
        if packed.verts.size:
            pts.append(packed.verts)
        if packed.circles.size:
            pts.append(packed.circles[:, :2] - packed.circles[:, 2:3])
            pts.append(packed.circles[:, :2] + packed.circles[:, 2:3])
        a = np.vstack([np.atleast_2d(p) for p in pts])
        pad = 20.0 * cell
        b = (a[:, 0].min() - pad, a[:, 0].max() + pad, a[:, 1].min() - pad, a[:, 1].max() + pad)
    x0, x1, y0, y1 = b
    cellsize = max(cell, (x1 - x0) / 600.0, (y1 - y0) / 600.0)
    nx = max(2, int(math.ceil((x1 - x0) / cellsize)))
    ny = max(2, int(math.ceil((y1 - y0) / cellsize)))
    half = 0.25 * fp.width[-1]
    w = np.array([2.0 * half])
    f = np.array([half])
    none = np.zeros(0)
    free = np.zeros((nx, ny), dtype=np.bool_)
    q = np.zeros(3)
    for i in range(nx):
        for j in range(ny):
            q[0] = x0 + (i + 0.5) * cellsize
            q[1] = y0 + (j + 0.5) * cellsize
            free[i, j] = train_free(q, none, none, w, f, f, packed, yard.clearance)
    xs = np.arange(S[SR_XLO], S[SR_XHI] + 1e-9, 0.5 * cellsize)
    seeds = np.vstack(
        [
            np.column_stack(
                [
                    np.floor((tp[0] + xs * math.cos(tp[2]) - x0) / cellsize),
                    np.floor((tp[1] + xs * math.sin(tp[2]) - y0) / cellsize),
                    xs + tg[0],
                ]
            )
            for tp, tg in zip(TP, TG, strict=True)
        ]
    )
    i0 = int((q0[0] - x0) / cellsize)
    j0 = int((q0[1] - y0) / cellsize)
    if 0 <= i0 < nx and 0 <= j0 < ny:
        free[i0, j0] = True  # the start's own cell (its body may reach over the wall's)
    D = K.grid_distance(free, seeds, cellsize)
    xm = 0.5 * (S[SR_XLO] + S[SR_XHI])
    lam = S[SR_XLO]  # the connector's range starts one train length out
    return D, np.array(
        [
            x0,
            y0,
            cellsize,
            turn,
            S[SR_XLO],
            xm,
            S[SR_XHI],
            POSE_HEADINGS,
            POSE_PENALTY * lam,
            S[SR_CONY],
            1.0,
        ]
    )


def _pose_grid(
    HG: FloatArray,
    H: FloatArray,
    TP: FloatArray,
    TG: FloatArray,
    S: FloatArray,
    L: FloatArray,
    Lh: FloatArray,
    FP: FloatArray,
    packed: Any,
    kn: float,
) -> FloatArray:
    """The pose term of the heuristic (:func:`ntrailer.planning.search.pose_distance`), cached.

    Over the 2-D grid's squares and :data:`POSE_HEADINGS` headings, seeded like the grid
    along each target's axis at the target's heading; the straight train is held to half
    the clearance (it stands for a train that bends).
    """
    key = b"".join(
        np.ascontiguousarray(a, dtype=float).tobytes() for a in (HG, TP, TG, S, L, Lh, FP, *packed)
    )
    if key in _POSES:
        return _POSES[key]
    nx, ny = H.shape
    nt = int(POSE_HEADINGS)
    x0, y0, cell = HG[0], HG[1], HG[2]
    free = K.pose_free(nx, ny, nt, x0, y0, cell, L, Lh, FP, 0.5 * S[SR_CLEAR], packed)
    xs = np.arange(S[SR_XLO], S[SR_XHI] + 1e-9, 0.5 * cell)
    seeds = np.vstack(
        [
            np.column_stack(
                [
                    np.floor((tp[0] + xs * math.cos(tp[2]) - x0) / cell),
                    np.floor((tp[1] + xs * math.sin(tp[2]) - y0) / cell),
                    np.full(len(xs), round((tp[2] % (2 * math.pi)) / (2 * math.pi / nt)) % nt),
                    xs + tg[0],
                ]
            )
            for tp, tg in zip(TP, TG, strict=True)
        ]
    )
    D = K.pose_distance(free, seeds, cell, kn, S[SR_WREV])
    if len(_POSES) > 16:
        _POSES.clear()
    _POSES[key] = D
    return D


def exits(
    goal: FloatArray, S: FloatArray, model: K.Model
) -> tuple[FloatArray, FloatArray, FloatArray, list[FloatArray]]:
    """The search's targets: the goal, and the ends of clear forward exits out of it.

    Each exit (:func:`ntrailer.planning.search.exit_path`) drives the train forward out of the
    goal (the train straight there): straight for a few of :data:`EXIT_STARTS`, a turn
    of :data:`EXIT_TURNS` × κ_0max by :data:`EXIT_ANGLES`, then straightens the train.
    Run backwards it reverses onto the goal, so its end is a target for the connector:
    a train that can reverse straight onto the goal's own axis needs none (target 0),
    one that must turn into a bay from an aisle uses an exit. Of the clear exits whose
    end leaves room in front for the connector (the straight train at ``SR_XLO`` or
    midway to ``SR_XHI`` clear), the shortest per end cell (Λ, 0.5 rad) are kept, at
    most :data:`EXIT_TARGETS`. Cached per goal, settings, train and yard.

    Returns
    -------
    TP : ndarray, shape (T, 3)
        The targets' poses of the last trailer.
    TQ : ndarray, shape (T, n + 3)
        Their states.
    TG : ndarray, shape (T, 2)
        The exit's length (m) and its margin beyond the clearance (m; ``inf`` for the goal).
    paths : list of ndarray
        The exits' rows (``time_parametrise``'s path format), forward from the goal
        (``paths[0]`` empty).
    """
    G, L, Lh, FP, BMAX, KF, packed = (
        model.G,
        model.L,
        model.Lh,
        model.FP,
        model.BMAX,
        model.KF,
        model.yard,
    )
    key = b"".join(
        np.ascontiguousarray(a, dtype=float).tobytes()
        for a in (goal, S, G, L, Lh, FP, BMAX, KF, *packed)
    )
    if key in _EXITS:
        return _EXITS[key]
    n = L.shape[0]
    m = n + 3
    lam = float(np.sum(L + np.abs(Lh))) or 1.0
    qg = np.concatenate([goal[:2], np.full(n + 1, goal[2])])
    h, k0, r = S[SR_STEP], S[SR_K0], S[SR_RATE0]

    def straight_free(x: float, base: FloatArray, th: float) -> bool:
        return _straight_free(x, base, th, S, L, Lh, FP, packed)

    run = 0.0  # the straight train's free run forward out of the goal
    while run < EXIT_RUN * lam and straight_free(run + 0.05 * lam, goal[:2], goal[2]):
        run += 0.05 * lam
    if run >= EXIT_RUN * lam:  # nothing ahead: the fractions of 1.5 Λ
        run = 1.5 * lam
    starts = sorted({*(f * lam for f in EXIT_STARTS), *(f * run for f in EXIT_FREE)})
    found = []
    for s1 in starts:
        for frac in EXIT_TURNS:
            for sign in (1.0, -1.0):
                kap = sign * frac * k0
                for psi in EXIT_ANGLES:
                    far = s1 + psi / abs(kap) + 2.0 * abs(kap) / r + 6.0 * lam
                    cap = int(math.ceil(far / h)) + 2
                    buf = np.empty((cap, m + 3))
                    ok, steps, margin = K.exit_path(qg, s1, kap, psi, cap, S, model, buf)
                    if ok and margin >= EXIT_MARGIN:
                        found.append((steps * h, margin, buf[:steps].copy()))
    found.sort(key=lambda e: e[0])
    xlo = S[SR_XLO]
    # the goal itself is a target when the straight train fits on its axis from the
    # connector's range's start to half a train beyond its middle: a connector leaves
    # from there with the train straight, which takes a run behind it (else the search
    # hunts for a way onto an axis that only an exit reaches: the aisle's bay, whose
    # axis for 2 carts is clear to 2.4 Λ, across the aisle: 95 % of 82 000 expansions
    # were spent at the bay's mouth; the loading dock's is clear to 2.8 Λ)
    reach = np.linspace(xlo, 0.5 * (xlo + S[SR_XHI]) + 0.5 * lam, DIRECT_POINTS)
    direct = all(straight_free(x, goal[:2], goal[2]) for x in reach)
    if _DEBUG:
        print("exits", len(found), "direct", direct)
    TP, TQ, TG, paths = [goal[:3].copy()], [qg], [(0.0, math.inf)], [np.zeros((0, m + 3))]
    seen = set()
    for length, margin, path in found:
        y = path[-1, :m]
        th = y[m - 1]
        cell = (math.floor(y[0] / lam), math.floor(y[1] / lam), round(K.wrap(th) / 0.5))
        if not straight_free(xlo, y[:2], th) or cell in seen:
            continue
        seen.add(cell)
        TP.append(np.array([y[0], y[1], th]))
        TQ.append(y.copy())
        TG.append((length, margin))
        paths.append(path)
        if len(paths) > EXIT_TARGETS:
            break
    if not direct and len(paths) > 1:
        TP, TQ, TG, paths = TP[1:], TQ[1:], TG[1:], paths[1:]
    out = (np.array(TP), np.array(TQ), np.array(TG, dtype=float), paths)
    if len(_EXITS) > 16:
        _EXITS.clear()
    _EXITS[key] = out
    return out


def _straight_free(
    x: float,
    base: FloatArray,
    th: float,
    S: FloatArray,
    L: FloatArray,
    Lh: FloatArray,
    FP: FloatArray,
    packed: PackedYard,
) -> bool:
    """Whether the straight train keeps the clearance ``S[SR_CLEAR]`` there.

    Its last axle ``x`` m ahead of ``base`` along the heading ``th`` (m, rad), every unit
    at that heading (:func:`ntrailer.model.geometry.train_free`).
    """
    q = np.concatenate(
        [base + x * np.array([math.cos(th), math.sin(th)]), np.full(L.shape[0] + 1, th)]
    )
    return bool(train_free(q, L, Lh, FP[0], FP[1], FP[2], packed, S[SR_CLEAR]))


def time_parametrise(
    path: FloatArray,
    *,
    u_max: float,
    a_max: float,
    steer_max: float,
    steer_rate: float,
    wheelbase: float,
    step: float = 0.05,
    creep: float = 0.0,
) -> Plan:
    """A speed profile along a searched path, sampled every ``step`` s (module docstring).

    Parameters
    ----------
    path : ndarray, shape (K, n + 6)
        Row ``k``: the state after step ``k``, the tractor's curvature ``κ_0`` (1/m), its
        speed per unit speed of the leading unit, and the step's signed length (m; the
        sign is the direction). Row 0 is the start (step length 0).
    u_max, a_max : float
        Bounds on ``|u_0|`` (m/s) and ``|du_0/dt|`` (m/s²).
    steer_max, steer_rate : float
        ``|φ|`` (rad) and ``|dφ/dt|`` (rad/s) bounds (``inf``: none).
    wheelbase : float
        ``ℓ`` (m) of ``φ = atan(ℓ κ_0)``.
    step : float
        The time grid (s).
    creep : float
        The last this many metres go at :data:`CREEP` times ``u_max`` at most.
    """
    m = path.shape[1] - 3
    q = path[:, :m]
    phi = np.clip(np.arctan(wheelbase * path[:, m]), -steer_max, steer_max)
    ratio = np.maximum(np.abs(path[:, m + 1]), 1e-3)
    ds = np.abs(path[:, m + 2])
    sign = np.sign(path[:, m + 2])
    sign[0] = sign[1] if len(sign) > 1 else 1.0
    # where the direction changes (a cusp) the speed is 0; segments between
    stops = np.zeros(len(ds), dtype=bool)
    stops[0] = stops[-1] = True
    stops[:-1] |= np.r_[sign[1:] != sign[:-1]]
    vmax = u_max / ratio  # the leading unit's speed limit
    # the last ``creep`` m at a fraction of it: the tracker's time to settle on the goal
    to_end = np.cumsum(ds[::-1])[::-1] - ds
    vmax = np.where(to_end <= creep, np.minimum(vmax, CREEP * u_max), vmax)
    if math.isfinite(steer_rate):
        dphi = np.abs(np.diff(phi, prepend=phi[0]))
        dphi[1:][sign[1:] != sign[:-1]] = 0.0  # a cusp: turned while standing
        dphi[:2] = 0.0  # the start likewise
        with np.errstate(divide="ignore"):
            per_m = np.where(ds > 0, dphi / np.maximum(ds, 1e-12), 0.0)
        lim = np.where(per_m > 1e-9, steer_rate / np.maximum(per_m, 1e-12), np.inf)
        vmax = np.minimum(vmax, lim)
        vmax[:-1] = np.minimum(vmax[:-1], lim[1:])
    acc = a_max / ratio
    v = np.where(stops, 0.0, vmax)
    for k in range(1, len(v)):  # forward pass, then backward
        v[k] = min(v[k], math.sqrt(v[k - 1] ** 2 + 2.0 * min(acc[k], acc[k - 1]) * ds[k]))
        if stops[k - 1] and k > 1 and sign[k] != sign[k - 1]:
            v[k] = min(v[k], vmax[k])
    for k in range(len(v) - 2, -1, -1):
        v[k] = min(v[k], math.sqrt(v[k + 1] ** 2 + 2.0 * min(acc[k], acc[k + 1]) * ds[k + 1]))
    # at the start and at each cusp the steering turns while standing: a sample of its
    # own (the same state, no distance, the new steering angle) before the motion
    rows = []
    for k in range(len(v)):
        if k >= 1 and (k == 1 or sign[k] != sign[k - 1]):
            rows.append((k - 1, phi[k]))  # standing, steered for the motion ahead
        rows.append((k, phi[k]))
    idx = np.array([r[0] for r in rows])
    phi_r = np.array([r[1] for r in rows])
    stand = np.r_[False, idx[1:] == idx[:-1]]
    q, v, ratio = q[idx], v[idx], ratio[idx]
    ds = np.where(stand, 0.0, ds[idx])
    ds[0] = 0.0
    sign = sign[idx]
    phi = phi_r
    phi[0] = 0.0  # the tractor starts with its wheels straight
    t = np.zeros(len(v))
    for k in range(1, len(v)):
        vv = v[k] + v[k - 1]
        if stand[k]:
            dt = abs(phi[k] - phi[k - 1]) / steer_rate if math.isfinite(steer_rate) else 0.0
        else:
            dt = 2.0 * ds[k] / vv if vv > 0 else 0.0
        t[k] = t[k - 1] + dt
    # the samples on the uniform grid: each step of the path at constant acceleration
    # (its speed linear in time), so the distance into it is quadratic in time and the
    # states are interpolated linearly in distance, consistent with the speed
    total = float(t[-1])
    N = max(4, int(math.ceil(total / step)))
    grid = np.linspace(0.0, total, N + 1)
    seg = np.clip(np.searchsorted(t, grid, side="right"), 1, len(t) - 1)
    span = t[seg] - t[seg - 1]
    tau = np.clip(grid - t[seg - 1], 0.0, np.maximum(span, 0.0))
    moving = (span > 0.0) & (ds[seg] > 0.0)
    acc_k = np.where(moving, (v[seg] - v[seg - 1]) / np.where(span > 0.0, span, 1.0), 0.0)
    gone = v[seg - 1] * tau + 0.5 * acc_k * tau**2
    frac = np.where(moving, np.clip(gone / np.where(ds[seg] > 0.0, ds[seg], 1.0), 0.0, 1.0), 0.0)
    frac = np.where(span > 0.0, frac, 1.0)
    states = q[seg - 1] + frac[:, None] * (q[seg] - q[seg - 1])
    lead = np.where(moving, v[seg - 1] + acc_k * tau, 0.0)
    speed = sign[seg] * ratio[seg] * lead
    steering = phi[seg - 1] + np.where(span > 0.0, tau / np.where(span > 0.0, span, 1.0), 1.0) * (
        phi[seg] - phi[seg - 1]
    )
    speed[0] = speed[-1] = 0.0
    h = total / N
    return Plan(
        times=grid,
        states=states,
        speed=speed,
        steering=steering,
        accel=np.diff(speed) / h,
        steering_rate=np.diff(steering) / h,
        wheelbase=wheelbase,
        solve_time=0.0,
        iterations=0,
    )


def _settings(
    veh: Vehicle, k0: float, kn: float, yard: Yard, steer_rate: float, u: float, ell: float
) -> FloatArray:
    n = veh.n
    lam = sum(a + abs(b) for a, b in zip(veh.L, veh.Lh, strict=True)) or 1.0
    r0 = 1.0 / k0
    length = max(0.1, min(0.5 * r0, 0.35 * lam))
    S = np.zeros(SR_SIZE)
    S[SR_LEN] = length
    S[SR_STEP] = length / max(3, math.ceil(length / max(0.1, min(STEP_MAX, length / 5))))
    S[SR_K0] = k0
    S[SR_KN] = kn
    # commands move at the steering rate at the plan's speed, or over a primitive
    per_m0 = k0 / length
    if math.isfinite(steer_rate):
        per_m0 = min(per_m0 * 2.0, steer_rate / (ell * max(u, 1e-3)))
    S[SR_RATE0] = per_m0
    S[SR_RATEN] = per_m0 * kn / k0
    S[SR_RES] = length
    S[SR_RESTH] = 0.15
    S[SR_RESB] = 0.3
    S[SR_CLEAR] = yard.clearance
    S[SR_WREV] = 1.2
    S[SR_CUSP] = 2.0 * length + 0.5 * lam
    S[SR_EPS] = 2.0
    S[SR_KY] = 3.0 / lam
    S[SR_KTH] = 8.0 / lam
    S[SR_XLO] = 1.0 * lam
    S[SR_XHI] = 3.0 * lam
    S[SR_TOL] = 0.006
    S[SR_NCMD] = 5
    S[SR_CONB] = 0.35
    S[SR_CONY] = 0.35
    S[SR_MAXN] = 400000
    del n
    return S


def _step_fn(G: FloatArray, h: float, mode: int = -1) -> Any:
    W = np.empty((5, G.shape[0] + 3))
    T = np.empty(2 * G.shape[0] + 1)
    out = np.empty(G.shape[0] + 3)

    def f(q: FloatArray, k0: float) -> FloatArray:
        K.rk4(q, mode, k0, k0, h, G, W, T, out)
        return out.copy()

    return f


def _state(y: float, e: float, beta: FloatArray) -> FloatArray:
    """The state of goal-frame ``(y, e, β)`` (the goal at the origin, heading 0)."""
    n = beta.shape[0]
    th = np.empty(n + 1)
    th[n] = e
    for i in range(n, 0, -1):
        th[i - 1] = th[i] + beta[i - 1]
    return np.concatenate([[0.0, y], th])


def _lq(A: FloatArray, B: FloatArray, Q: FloatArray, R: float) -> FloatArray:
    """The infinite-horizon discrete LQ gain (Riccati iterated to convergence)."""
    P = Q.copy()
    for _ in range(5000):
        BtP = B.T @ P
        Kg = np.linalg.solve(R + BtP @ B, BtP @ A)
        Pn = Q + A.T @ P @ (A - B @ Kg)
        if np.max(np.abs(Pn - P)) <= 1e-10 * max(1.0, float(np.max(np.abs(P)))):
            P = Pn
            break
        P = Pn
    BtP = B.T @ P
    return np.asarray(np.linalg.solve(R + BtP @ B, BtP @ A)).ravel()


def gains(
    G: FloatArray, S: FloatArray, BMAX: FloatArray
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """The reverse primitives' gains ``KG``, the connector's ``KC``, the exits' ``KF``.

    ``KG``: each reverse primitive's steady turn and its gain on the joints; ``KF``: the
    exits' straightening gain.

    Linearised by central differences of one RK4 step of the reverse (per metre of the
    tractor), about each steady turn (found by Newton) and about the straight train;
    LQ weights: joints 0.2 rad, lateral offset a fifth of the train, heading 0.2 rad,
    the tractor's curvature its limit. ``KF``: forward, about the straight train, the
    joints and the tractor's curvature the state, its rate (per metre) the input.
    """
    n = G.shape[0]
    h = S[SR_STEP]
    f = _step_fn(G, h)
    k0max = S[SR_K0]
    ncmd = int(S[SR_NCMD])
    eps = 1e-6

    def beta_of(q: FloatArray) -> FloatArray:
        return q[2:-1] - q[3:]

    def jac_beta(b: FloatArray, k0: float) -> tuple[FloatArray, FloatArray, FloatArray]:
        base = beta_of(f(_state(0.0, 0.0, b), k0))
        A = np.empty((n, n))
        for i in range(n):
            d = np.zeros(n)
            d[i] = eps
            A[:, i] = (
                beta_of(f(_state(0.0, 0.0, b + d), k0)) - beta_of(f(_state(0.0, 0.0, b - d), k0))
            ) / (2 * eps)
        Bv = (
            beta_of(f(_state(0.0, 0.0, b), k0 + eps)) - beta_of(f(_state(0.0, 0.0, b), k0 - eps))
        ) / (2 * eps)
        return base, A, Bv.reshape(n, 1)

    # the reverse targets: tractor curvatures whose steady turn keeps every joint
    # within 0.6 of its bound
    span = k0max
    for _ in range(40):
        b = np.zeros(n)
        ok = True
        for _it in range(60):
            nxt, A, _ = jac_beta(b, span)
            r = nxt - b
            if np.max(np.abs(r)) < 1e-12:
                break
            try:
                b = b - np.linalg.solve(A - np.eye(n), r)
            except np.linalg.LinAlgError:
                ok = False
                break
            if not np.all(np.isfinite(b)) or np.any(np.abs(b) > 0.6 * BMAX):
                ok = False
                break
        if ok and np.max(np.abs(jac_beta(b, span)[0] - b)) < 1e-9:
            break
        span *= 0.85
    KG = np.zeros((ncmd, 1 + 2 * n))
    Qb = np.eye(n) / 0.3**2 * h
    Rk = 1.0 / k0max**2
    for j in range(ncmd):
        k0 = span * (2.0 * j / (ncmd - 1) - 1.0) if ncmd > 1 else 0.0
        b = np.zeros(n)
        for _it in range(60):
            nxt, A, _ = jac_beta(b, k0)
            r = nxt - b
            if np.max(np.abs(r)) < 1e-13:
                break
            b = b - np.linalg.solve(A - np.eye(n), r)
        _, A, Bv = jac_beta(b, k0)
        KG[j, 0] = k0
        KG[j, 1 : 1 + n] = b
        KG[j, 1 + n :] = _lq(A, Bv, Qb, 4.0 * Rk * h)
    # the connector: (y, e, β) about the straight train
    lam = float(np.sum(G[:, 0] + np.abs(G[:, 1]))) or 1.0

    def z_of(q: FloatArray) -> FloatArray:
        return np.concatenate([[q[1], q[-1]], beta_of(q)])

    def g(z: FloatArray, k0: float) -> FloatArray:
        return z_of(f(_state(z[0], z[1], z[2:]), k0))

    z0 = np.zeros(n + 2)
    A = np.empty((n + 2, n + 2))
    for i in range(n + 2):
        d = np.zeros(n + 2)
        d[i] = eps
        A[:, i] = (g(z0 + d, 0.0) - g(z0 - d, 0.0)) / (2 * eps)
    Bv = ((g(z0, eps) - g(z0, -eps)) / (2 * eps)).reshape(-1, 1)
    # the tractor's curvature is a state too, its rate (per metre) the input: the
    # steering rate limit then enters the design, not only the saturation
    Aa = np.zeros((n + 3, n + 3))
    Aa[: n + 2, : n + 2] = A
    Aa[: n + 2, n + 2] = Bv[:, 0]
    Aa[n + 2, n + 2] = 1.0
    Ba = np.zeros((n + 3, 1))
    Ba[n + 2, 0] = h
    scales = [CONNECT[0] * lam, CONNECT[1]] + [CONNECT[2]] * n + [k0max]
    Qc = np.diag(np.array(scales) ** -2.0)
    KC = _lq(Aa, Ba, Qc * h, CONNECT[3] * h / S[SR_RATE0] ** 2)
    # the exits' tail: forward, straighten the joints (β, κ_0) by the curvature's rate
    ff = _step_fn(G, h, 1)
    bs = np.zeros(n)
    Af = np.empty((n, n))
    for i in range(n):
        d = np.zeros(n)
        d[i] = eps
        Af[:, i] = (
            beta_of(ff(_state(0.0, 0.0, d), 0.0)) - beta_of(ff(_state(0.0, 0.0, -d), 0.0))
        ) / (2 * eps)
    Bf = (beta_of(ff(_state(0.0, 0.0, bs), eps)) - beta_of(ff(_state(0.0, 0.0, bs), -eps))) / (
        2 * eps
    )
    Fa = np.zeros((n + 1, n + 1))
    Fa[:n, :n] = Af
    Fa[:n, n] = Bf
    Fa[n, n] = 1.0
    Fb = np.zeros((n + 1, 1))
    Fb[n, 0] = h
    Qf = np.diag(np.array([EXIT_JOINT] * n + [k0max]) ** -2.0)
    KF = _lq(Fa, Fb, Qf * h, CONNECT[3] * h / S[SR_RATE0] ** 2) if n else np.zeros(1)
    return KG, KC, KF


def plan_search(
    vehicle: Vehicle,
    q0: ArrayLike,
    goal: tuple[float, float, float],
    *,
    drive: Any,
    u_max: float,
    du_max: float,
    beta_max: ArrayLike,
    yard: Yard | None = None,
    footprint: Footprint | None = None,
    time_max: float = 10.0,
    margin: float = MARGIN,
) -> SearchPlan:
    """Search a manoeuvre from ``q0`` to ``goal`` through ``yard`` (module docstring).

    Raises
    ------
    NoPlan
        With the reason: the start or goal not clear, the goal unreachable, or the
        budget ``time_max`` (s) used up.
    """
    started = time.perf_counter()
    veh = vehicle
    n, m = veh.n, veh.n + 3
    yard = yard if yard is not None else Yard()
    fp = footprint if footprint is not None else Footprint.default(veh.L, veh.Lh)
    q0 = np.array(q0, dtype=float)
    goal_ = np.array(goal, dtype=float)
    if not (math.isfinite(u_max) and math.isfinite(du_max)):
        raise InputError("planner 'search' needs finite u_max and du_max")
    k0, kn, ell = _curvatures(veh, drive, margin)
    steer_max = drive.steer_max if drive.steer_max is not None else math.atan(ell * k0 / margin)
    rate_ = drive.steer_rate_max if drive.steer_rate_max is not None else math.inf
    S = _settings(veh, k0, kn, yard, margin * rate_, margin * u_max, ell)
    L = np.array(veh.L, dtype=float)
    Lh = np.array(veh.Lh, dtype=float)
    FP = np.array(fp.arrays())
    FP = np.ascontiguousarray(FP)
    RHO = np.hypot(np.maximum(FP[1], FP[2]), 0.5 * FP[0])
    BMAX = margin * np.broadcast_to(np.asarray(beta_max, dtype=float), (n,)).copy()
    packed = yard.pack()
    G = veh.coefficients
    c0, unit0, obst0 = train_clearance(q0, L, Lh, FP[0], FP[1], FP[2], packed)
    if c0 < yard.clearance or (yard.clearance == 0.0 and c0 <= 0.0):
        from ..model.geometry import describe_obstacle

        raise NoPlan(
            f"start boxed in: unit {unit0} is {c0:.3g} m from {describe_obstacle(obst0)}, "
            f"closer than the clearance {yard.clearance:g} m"
        )
    qg = np.concatenate([goal_[:2], np.full(n + 1, goal_[2])])
    cg, unitg, obstg = train_clearance(qg, L, Lh, FP[0], FP[1], FP[2], packed)
    if cg < yard.clearance or (yard.clearance == 0.0 and cg <= 0.0):
        from ..model.geometry import describe_obstacle

        raise NoPlan(
            f"goal unreachable: there unit {unitg} is {cg:.3g} m from "
            f"{describe_obstacle(obstg)}, closer than the clearance {yard.clearance:g} m"
        )
    for i in range(n):
        if abs(q0[2 + i] - q0[3 + i]) > BMAX[i]:
            q0b = abs(q0[2 + i] - q0[3 + i])
            raise NoPlan(f"start folded: beta_{i + 1} = {q0b:.3g} rad is past the plan's bound")
    KG, KC, KF = _gains_cached(G, S, BMAX)
    model = K.Model(G, L, Lh, FP, RHO, BMAX, KG, KC, KF, packed)
    first = not _prepared  # this process's first plan: its kernels compile (or load)
    t_first = time.perf_counter()
    TP, TQ, TG, exit_paths = exits(goal_, S, model)
    if len(exit_paths) == 1:  # the goal alone: is there room for the connector at all?
        axis = np.linspace(S[SR_XLO], S[SR_XHI], DIRECT_POINTS)
        if not any(_straight_free(x, goal_[:2], goal_[2], S, L, Lh, FP, packed) for x in axis):
            raise NoPlan(
                f"goal unreachable: no way out of the goal is clear for this train, and the "
                f"straight train does not fit on the goal's axis where a reverse onto it would "
                f"start ({S[SR_XLO]:.3g}-{S[SR_XHI]:.3g} m out): the bay is too tight for it"
            )
    H, HG = _grid(yard, fp, TP, TG, S, q0, 1.0 / kn)
    H3 = _pose_grid(HG, H, TP, TG, S, L, Lh, FP, packed, kn)
    if not math.isfinite(K.heuristic(q0, TP, TG, H, H3, HG)):
        raise NoPlan(_unreachable(H, HG, q0, veh, yard, fp))
    if first:  # compiling the exits' and the grids' kernels is not the budget's time
        started += time.perf_counter() - t_first
        _set_prepared()
    flag, node, nodes, expansions, won, started = _portfolio(
        q0, TP, TQ, TG, S, model, H, H3, HG, time_max, started
    )
    if flag == K.F_BUDGET:
        raise NoPlan(
            f"no plan within plan_time_max = {time_max:g} s ({expansions} states expanded)"
        )
    S, NQ, NCMD, NDIR, NPAR, NTGT, NCL, STATS = won
    if flag == K.F_EXHAUSTED:
        reach = float(np.max(np.hypot(NQ[:nodes, 0] - q0[0], NQ[:nodes, 1] - q0[1])))
        if reach < 2.0 * S[SR_LEN]:
            raise NoPlan(
                f"start boxed in: within the limits and the clearance the last trailer "
                f"gets at most {reach:.2g} m from its start ({nodes} states reachable)"
            )
        raise NoPlan(
            f"goal unreachable: every reachable state searched ({expansions}, the last "
            f"trailer up to {reach:.3g} m from its start), no clear way onto the goal"
        )
    target = int(STATS[3])
    path = _rebuild(node, q0, TP[target], S, model, NQ, NCMD, NDIR, NPAR, NTGT, NCL)
    if len(exit_paths[target]):  # the exit backwards: from its end (the connector's) on
        path = np.vstack([path, _join(path[-1, :m], exit_paths[target], qg)])
    plan = time_parametrise(
        path,
        u_max=margin * u_max,
        a_max=margin * du_max,
        steer_max=margin * steer_max,
        steer_rate=margin * rate_,
        wheelbase=ell,
        creep=0.5 * _length(veh),
    )
    spent = time.perf_counter() - started
    plan = Plan(**{**vars(plan), "solve_time": spent, "iterations": int(expansions)})
    length = float(np.sum(np.hypot(np.diff(path[:, 0]), np.diff(path[:, 1]))))
    return SearchPlan(plan, path[:, :m].copy(), spent, length, int(expansions), int(nodes))


def _portfolio(
    q0: FloatArray,
    TP: FloatArray,
    TQ: FloatArray,
    TG: FloatArray,
    S: FloatArray,
    model: K.Model,
    H: FloatArray,
    H3: FloatArray,
    HG: FloatArray,
    time_max: float,
    started: float,
) -> tuple[int, int, int, int, tuple[Any, ...], float]:
    """Run the search once per setting of :data:`PORTFOLIO`, side by side, and pick one.

    Each setting searches in its own thread (the compiled search releases the GIL) with
    its own nodes, and all share one expansion limit: the first to find the goal lowers
    it to its own count, so the others stop as soon as they can no longer find it in
    fewer. The winner is the one that found it in the fewest expansions, the earlier
    setting on a tie: the same plan however the threads are scheduled, on one core or
    two. With no plan by ``started + time_max`` (wall s) every search is stopped.

    Returns
    -------
    (flag, node, nodes, expansions, arrays, started)
        The winner's (or, with no plan, the most telling: exhausted before out of
        budget), ``arrays`` its ``(S, NQ, NCMD, NDIR, NPAR, NTGT, NCL, STATS)``;
        ``started`` moved on by the time a first call spent compiling the search.
    """
    global _compiled
    m = q0.shape[0]
    cap = int(S[SR_MAXN])
    limit = np.array([np.iinfo(np.int64).max], dtype=np.int64)
    runs = []
    for eps, dubins in PORTFOLIO:
        Si, HGi = S.copy(), HG.copy()
        Si[SR_EPS], HGi[10] = eps, dubins
        arrays = (
            Si,
            np.empty((cap, m)),
            np.empty(cap),
            np.empty(cap, dtype=np.int64),
            np.empty(cap, dtype=np.int64),
            np.empty(cap),
            np.empty(cap),
            np.zeros(4, dtype=np.int64),  # connectors tried, primitives tried, clear, target
        )
        runs.append((HGi, arrays))

    def call(HGi: FloatArray, arrays: tuple[Any, ...], lim: NDArray[np.int64]) -> Any:
        Si, NQ, NCMD, NDIR, NPAR, NTGT, NCL, STATS = arrays
        tail = (H, H3, HGi, NQ, NCMD, NDIR, NPAR, NTGT, NCL, STATS, lim)
        return K.search(q0, TP, TQ, TG, Si, model, *tail)

    if not _compiled:  # compile (or load) the search: one expansion, not the budget's time
        t0 = time.perf_counter()
        call(*runs[0], np.zeros(1, dtype=np.int64))
        started += time.perf_counter() - t0
        _compiled = True
    futures = [_pool().submit(call, HGi, arrays, limit) for HGi, arrays in runs]
    try:
        pending = set(futures)
        while pending:
            left = time_max - (time.perf_counter() - started)
            done, pending = wait(pending, timeout=max(left, 0.0), return_when=FIRST_COMPLETED)
            if any(f.result()[0] == K.F_FOUND for f in done):
                break  # the others stop by the limit
            if not done and left <= 0.0:
                limit[0] = -1  # out of time with no plan: stop every search
                wait(pending)
                break
        results = [f.result() for f in futures]
    finally:
        if not all(f.done() for f in futures):
            limit[0] = -1
            wait(futures)
    order = {K.F_FOUND: 0, K.F_EXHAUSTED: 1, K.F_BUDGET: 2}
    best = min(range(len(runs)), key=lambda i: (order[results[i][0]], results[i][3], i))
    flag, node, nodes, expansions = results[best]
    if _DEBUG:
        for (eps, dubins), r, (_, arrays) in zip(PORTFOLIO, results, runs, strict=True):
            print("search", eps, dubins, r, arrays[-1], f"{time.perf_counter() - started:.3f}")
    return int(flag), int(node), int(nodes), int(expansions), runs[best][1], started


_POOL: ThreadPoolExecutor | None = None


def _pool() -> ThreadPoolExecutor:
    """The threads the portfolio's searches run in (one per setting), made once."""
    global _POOL
    if _POOL is None:
        _POOL = ThreadPoolExecutor(len(PORTFOLIO), thread_name_prefix="ntrailer-search")
    return _POOL


_GAINS: dict[bytes, tuple[FloatArray, FloatArray, FloatArray]] = {}


def _gains_cached(
    G: FloatArray, S: FloatArray, BMAX: FloatArray
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """:func:`gains`, kept per vehicle and settings in the process (a plan's first 0.07 s)."""
    key = b"".join(np.ascontiguousarray(a, dtype=float).tobytes() for a in (G, S, BMAX))
    if key not in _GAINS:
        if len(_GAINS) > 16:
            _GAINS.clear()
        _GAINS[key] = gains(G, S, BMAX)
    return _GAINS[key]


def _join(end: FloatArray, ex: FloatArray, qg: FloatArray) -> FloatArray:
    """An exit's rows backwards, from the connector's ``end`` onto the goal state ``qg``.

    Row ``k`` of the forward exit ``ex`` is the state after its step ``k``; backwards,
    each row is the state before, its curvature and the step reversed, the last row the
    goal. The connector ends within ``SR_TOL`` of the exit's end, not on it: that
    difference is blended out linearly along the exit, so the path is
    continuous and still ends on the goal; every blended state is within the difference
    of the exit's own, which kept :data:`EXIT_MARGIN` more than the clearance (the
    search accepted the join only when the difference moves no footprint point further,
    :func:`ntrailer.planning.search.search`).
    """
    m = qg.shape[0]
    back = ex[::-1].copy()
    back[:-1, :m] = ex[-2::-1, :m]
    back[:-1, m] = ex[-2::-1, m]
    back[-1, :m] = qg
    back[-1, m] = 0.0
    back[:, m + 1] = 1.0
    back[:, m + 2] = -ex[::-1, m + 2]
    gap = end - ex[-1, :m]
    w = 1.0 - np.arange(1, len(back) + 1) / len(back)
    back[:, :m] += w[:, None] * gap
    return back


def _unreachable(
    H: FloatArray, HG: FloatArray, q0: FloatArray, veh: Vehicle, yard: Yard, fp: Footprint
) -> str:
    """Why the grid finds no way: the start shut in (its free area too small), or the goal."""
    free = np.isfinite(H)  # cells that reach the goal: none reach the start
    packed = yard.pack()
    cell = HG[2]
    nx, ny = H.shape
    half = 0.25 * fp.width[-1]
    w, f, none = np.array([2.0 * half]), np.array([half]), np.zeros(0)
    q = np.zeros(3)
    for i in range(nx):
        for j in range(ny):
            q[0] = HG[0] + (i + 0.5) * cell
            q[1] = HG[1] + (j + 0.5) * cell
            free[i, j] = train_free(q, none, none, w, f, f, packed, yard.clearance)
    i0 = min(max(int((q0[0] - HG[0]) / cell), 0), nx - 1)
    j0 = min(max(int((q0[1] - HG[1]) / cell), 0), ny - 1)
    free[i0, j0] = True
    seeds = np.array([[i0, j0, 0.0]])
    area = float(np.count_nonzero(np.isfinite(K.grid_distance(free, seeds, cell)))) * cell**2
    body = sum((a + b) * c for a, b, c in zip(fp.front, fp.rear, fp.width, strict=True))
    if area < 4.0 * body:
        return (
            f"start boxed in: the last trailer's free area around the start is {area:.3g} m², "
            f"no way out to the goal"
        )
    del veh
    return "goal unreachable: no way round the obstacles for the last trailer"


def _rebuild(node, q0, goal, S, model, NQ, NCMD, NDIR, NPAR, NTGT, NCL) -> FloatArray:
    """The fine path of the found node's primitives and the connector onto ``goal``.

    ``goal`` is the reached target's pose (see time_parametrise for the rows).
    """
    m = q0.shape[0]
    chain = []
    k = node
    while k > 0:
        chain.append(k)
        k = int(NPAR[k])
    chain.reverse()
    rows = [np.concatenate([q0, [0.0, 1.0, 0.0]])]
    cap = int(math.ceil(S[SR_LEN] / S[SR_STEP])) + 2
    out = np.empty(m)
    for k in chain:
        par = int(NPAR[k])
        mode = int(NDIR[k])
        target = float(NTGT[k])
        c0 = float(NCMD[par])
        if int(NDIR[par]) != mode:
            c0 = target if mode > 0 else K.steady(NQ[par], int(target), model.KG, S[SR_K0])
        buf = np.empty((cap, m + 3))
        q, d0, length = NQ[par], NCL[par], S[SR_LEN]
        ok, _, steps, _ = K.primitive(q, d0, mode, c0, target, length, S, model, out, buf, True)
        if not ok:  # the search accepted it: the same call cannot fail
            raise RuntimeError("a primitive of the found path failed when rebuilt")
        rows.extend(buf[:steps])
    buf = np.empty((200000, m + 3))
    standing = int(NDIR[node]) != -1
    end = np.empty(m)
    q, d0, c0 = NQ[node], NCL[node], float(NCMD[node])
    ok, steps = K.connector(q, d0, c0, standing, goal, S, model, buf, True, end)
    if not ok:
        raise RuntimeError("the connector of the found path failed when rebuilt")
    rows.extend(buf[:steps])
    return np.array(rows)


def plan_for(config: Any, q0: ArrayLike | None = None) -> SearchPlan:
    """:func:`plan_search` for a run: its vehicle, start (or ``q0``), goal, limits and yard.

    Raises
    ------
    NoPlan
        As :func:`plan_search`.
    """
    lim = config.limits
    return plan_search(
        config.vehicle,
        config.initial if q0 is None else q0,
        tuple(config.goal),
        drive=config.drive,
        u_max=lim.u_max,
        du_max=lim.du_max,
        beta_max=config.beta_max,
        yard=config.yard,
        footprint=config.footprint,
        time_max=time_budget(config),
    )


def reference_table(plan: Plan, config: Any) -> tuple[FloatArray, float]:
    """:func:`ntrailer.planning.planner.reference_table` of a searched plan (any tractor).

    A tractor that is not car-like is tracked as one of :data:`VIRTUAL_WHEELBASE`, its
    steering bounded by the plan's curvature limit.
    """
    from types import SimpleNamespace

    from . import planner

    drive = config.drive
    if drive.steer_max is None or drive.wheelbase is None:
        k0, _, ell = _curvatures(config.vehicle, drive, 1.0)
        drive = SimpleNamespace(wheelbase=ell, steer_max=math.atan(ell * k0), steer_rate_max=None)
    shim = SimpleNamespace(vehicle=config.vehicle, limits=config.limits, drive=drive)
    return planner.reference_table(plan, shim)

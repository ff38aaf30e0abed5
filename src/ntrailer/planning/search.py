r"""A compiled hybrid-A* search over motion primitives of the n-trailer model (eqs. 1-9).

The search (``--planner search``; ``docs/yards-planner.md``) looks for a collision-free
manoeuvre of the whole train from a start to the last trailer at its goal, the train
straight. Its moves are short **motion primitives**, each integrated by RK4 over the
exact kinematics (:func:`ntrailer.model.vehicle.rate`, eqs. 1-4):

* **forward**, tractor-led: the tractor's curvature ``κ_0 = ω_0 / u_0`` moves to one of
  a few targets in ``[-κ_0max, κ_0max]`` (a car-like tractor: ``tan φ_max / ℓ``) at a
  bounded rate per metre, and the trailers follow (stable);
* **reverse**: towards one of a few **steady turns** (the tractor's curvature ``κ_0*``
  and the joint angles ``β*`` at which the train turns rigidly), the tractor's curvature
  ``κ_0 = κ_0* - K (β - β*)`` by an LQ gain on the joints of the reverse, linearised
  about that turn, saturated at ``κ_0max`` and rate-limited (reversing with the steering
  held would fold the train).

A state is kept per cell of the last trailer's pose, every joint angle, the direction
and the curvature (the steady-turn states of a lattice, in continuous form). Every
primitive checks every unit's footprint against the yard with its exact clearance
(:func:`ntrailer.model.geometry.train_clearance`) wherever a bound on how far the footprints
moved since the last exact check no longer proves it (:func:`_guard`: clear between the
samples too, ``docs/yards-planner.md``), and every joint against ``beta_max``. The
heuristic is the larger of a 2-D grid distance of the last trailer around the obstacles
(:func:`grid_distance`) and a Dubins path of its turn radius (:func:`dubins`), both to
the connector's starts. The goal is reached through the **connector**
(:func:`connector`): from a node in front of the goal on its axis, an LQ law in the
goal's frame reverses the last trailer onto the axis and stops it on the goal's line;
it counts only if it is clear and ends within the tolerances, the train straight.

Everything here is compiled (``ntrailer._jit.jit``); :mod:`ntrailer.planning.searchplan` sets it
up and turns the result into a time-parametrised plan. Units: SI, angles in radians.

Why one module, over 800 lines: the search's compiled kernels (primitives, collision
guard, heuristics, connector, the A* loop) call each other and are compiled together.
"""

from __future__ import annotations

import heapq
import math
from typing import Any, NamedTuple

import numpy as np
from numba import types
from numba.typed import Dict
from numpy.typing import NDArray

from .._jit import jit
from ..control._offsets import (
    SR_CLEAR,
    SR_CONB,
    SR_CONY,
    SR_CUSP,
    SR_EPS,
    SR_K0,
    SR_LEN,
    SR_NCMD,
    SR_RATE0,
    SR_RES,
    SR_RESB,
    SR_RESTH,
    SR_STEP,
    SR_TOL,
    SR_WREV,
    SR_XHI,
    SR_XLO,
)
from ..model.geometry import axle_points, train_clearance, train_free
from ..model.vehicle import rate

FloatArray = NDArray[np.float64]

# the search's settings vector: ntrailer.control.layout.SEARCH (SR_... in ntrailer.control._offsets)

CMD_IN_CELL = True  # the tractor's curvature is part of a cell (without: more expansions, measured)
F_NONE = 0
F_FOUND = 1
F_EXHAUSTED = 2  # every reachable cell expanded: the goal cannot be reached
F_BUDGET = 3  # nodes or expansions used up


class Model(NamedTuple):
    """What the search's compiled functions know of the train and its yard (one argument).

    Attributes
    ----------
    G : ndarray, shape (n, 8)
        The vehicle's coefficients (:attr:`ntrailer.model.vehicle.Vehicle.coefficients`).
    L, Lh : ndarray, shape (n,)
        Joint lengths (m).
    FP : ndarray, shape (3, n + 1)
        The footprint's widths, fronts and rears (m).
    RHO : ndarray
        How far each unit's footprint points lie from its axle (m; :func:`_moved`).
    BMAX : ndarray, shape (n,)
        The plan's joint bounds (rad).
    KG, KC, KF : ndarray
        The reverse's steady-turn gains, the connector's LQ gains and the exits' gains
        (:func:`ntrailer.planning.searchplan.gains`).
    yard : PackedYard
        The yard (:meth:`ntrailer.model.geometry.Yard.pack`).
    """

    G: FloatArray
    L: FloatArray
    Lh: FloatArray
    FP: FloatArray
    RHO: FloatArray
    BMAX: FloatArray
    KG: FloatArray
    KC: FloatArray
    KF: FloatArray
    yard: Any


@jit
def wrap(a: float) -> float:
    """``a`` wrapped to ``[-π, π)`` (rad)."""
    return (a + math.pi) % (2.0 * math.pi) - math.pi


@jit
def derivative(
    q: FloatArray, mode: int, cmd: float, G: FloatArray, OUT: FloatArray, T: FloatArray
) -> tuple[float, float]:
    """``dq/ds`` per metre of the tractor into ``OUT``: ``(ω_0, u_0) = (mode κ_0, mode)``.

    ``mode`` +1 forward, -1 reverse; ``cmd`` is the tractor's curvature ``κ_0`` (1/m).
    Returns ``(κ_0, 1)`` (the tractor's curvature and speed per unit of its own).
    """
    rate(q, 0, mode * cmd, float(mode), G, 0.0, 0.0, OUT, 0)
    return cmd, 1.0


@jit
def steady(q: FloatArray, j: int, KG: FloatArray, k0max: float) -> float:
    """The reverse primitive ``j``'s tractor curvature: its steady turn, stabilised.

    ``KG[j] = (κ_0*, β_1*..β_n*, K_1..K_n)``: the steady turn's tractor curvature and
    joint angles, and the LQ gain on the joint angles of the reverse (per metre), so
    ``κ_0 = κ_0* - K (β - β*)``, saturated at ``±k0max``.
    """
    n = q.shape[0] - 3
    k = KG[j, 0]
    for i in range(n):
        k -= KG[j, 1 + n + i] * (q[2 + i] - q[3 + i] - KG[j, 1 + i])
    return min(k0max, max(-k0max, k))


@jit
def rk4(
    q: FloatArray,
    mode: int,
    c0: float,
    c1: float,
    h: float,
    G: FloatArray,
    W: FloatArray,
    T: FloatArray,
    OUT: FloatArray,
) -> tuple[float, float]:
    """One RK4 step of ``h`` m from ``q`` into ``OUT``, the command linear from c0 to c1.

    ``W`` (5, n + 3) is scratch. Returns the larger ``|κ_0|`` of the stages and the least
    ``u_0`` sign-corrected (negative: the tractor turned round).
    """
    m = q.shape[0]
    cm = 0.5 * (c0 + c1)
    kmax = 0.0
    umin = math.inf
    for stage in range(4):
        if stage == 0:
            for j in range(m):
                W[4, j] = q[j]
            c = c0
        elif stage == 3:
            for j in range(m):
                W[4, j] = q[j] + h * W[2, j]
            c = c1
        else:
            for j in range(m):
                W[4, j] = q[j] + 0.5 * h * W[stage - 1, j]
            c = cm
        k0, u0 = derivative(W[4], mode, c, G, W[stage], T)
        kmax = max(kmax, abs(k0))
        umin = min(umin, u0)
    for j in range(m):
        OUT[j] = q[j] + h / 6.0 * (W[0, j] + 2.0 * W[1, j] + 2.0 * W[2, j] + W[3, j])
    return kmax, umin


@jit
def _guard(cur, nxt, last, GS, model, A0, A1, c):
    """Whether the step from ``cur`` to ``nxt`` keeps clearance ``c`` (m), continuously.

    ``GS = (d, s)``: the exact clearance ``d`` of the last state checked by the yard's
    :func:`ntrailer.model.geometry.train_clearance`, and ``s``, how far any footprint point
    can have moved since (:func:`_moved`, plus 5 %). The clearance is 1-Lipschitz in
    the points' movement, so while ``d - s >= c`` every state since is clear and no
    check is needed. Otherwise (and at the ``last`` step, which also checks the train
    against itself) the new state is checked exactly (and ``cur`` too, when its bound
    is not enough), and the step counts as clear when both ends keep ``c`` plus half
    the step's movement: every point between is within that of one end.
    """
    G, L, Lh, FP, RHO, BMAX, KG, KC, KF, yard = model  # the train and its yard
    delta = 1.05 * _moved(cur, nxt, L, Lh, RHO, A0, A1)
    GS[1] += delta
    if not last and GS[0] - GS[1] >= c:
        return True
    d, _, _ = train_clearance(nxt, L, Lh, FP[0], FP[1], FP[2], yard)
    since = GS[1] - delta  # how far any point can have moved from the last check to cur
    before = GS[0] - since  # the bound at cur; if too low, cur's exact value
    if before < c + 0.5 * delta and since > 0.0:  # (since = 0: GS[0] is cur's, exactly)
        before, _, _ = train_clearance(cur, L, Lh, FP[0], FP[1], FP[2], yard)
    GS[0] = d
    GS[1] = 0.0
    if d <= 0.0 or min(before, d) < c:
        return False
    if min(before, d) >= c + 0.5 * delta:
        return True
    return _between(cur, nxt, before, d, c, model, A0, A1) >= 0.0


@jit
def _between(cur, nxt, da, db, c, model, A0, A1):
    """How far beyond ``c`` the step from ``cur`` (clearance ``da``) to ``nxt`` (``db``) stays.

    The plan's reference runs linearly between its fine states
    (``ntrailer.planning.searchplan.time_parametrise``); where :func:`_guard`'s half-movement
    bound of the whole step is not enough, the step is cut into 2, 4, then 8 pieces,
    each new point checked exactly, and it counts when every piece keeps ``c`` plus
    half its own movement (+5 %); a point closer than ``c`` fails it at once. Returns
    the least margin of the pieces beyond ``c`` (m), ``-1`` when the step fails.
    """
    G, L, Lh, FP, RHO, BMAX, KG, KC, KF, yard = model  # the train and its yard
    m = cur.shape[0]
    q = np.empty(m)
    prev = np.empty(m)
    D = np.empty(9)
    D[0] = da
    D[8] = db
    for level in range(1, 4):
        pieces = 1 << level
        stride = 8 // pieces
        ok = True
        for k in range(1, pieces, 2):  # the new points of this level
            a = k / pieces
            for j in range(m):
                q[j] = cur[j] + a * (nxt[j] - cur[j])
            D[k * stride], _, _ = train_clearance(q, L, Lh, FP[0], FP[1], FP[2], yard)
            if D[k * stride] < c:
                return -1.0
        worst = math.inf
        for k in range(pieces):
            a0, a1 = k / pieces, (k + 1) / pieces
            for j in range(m):
                prev[j] = cur[j] + a0 * (nxt[j] - cur[j])
                q[j] = cur[j] + a1 * (nxt[j] - cur[j])
            delta = 1.05 * _moved(prev, q, L, Lh, RHO, A0, A1)
            mg = min(D[k * stride], D[(k + 1) * stride]) - c - 0.5 * delta
            worst = min(worst, mg)
            if mg < 0.0:
                ok = False
                break
        if ok:
            return worst
    return -1.0


@jit
def _moved(q0, q1, L, Lh, RHO, A0, A1):
    """A bound on how far any footprint point moves from ``q0`` to ``q1`` (m).

    For a rigid unit, a point at distance ``ρ`` from ``P_i`` moves at most ``|ΔP_i| +
    ρ |Δθ_i|``; the step is short, so that bounds its path too (up to second order,
    covered by a 5 % allowance where it is used).
    """
    axle_points(q0, L, Lh, A0)
    axle_points(q1, L, Lh, A1)
    best = 0.0
    for i in range(RHO.shape[0]):
        d = math.hypot(A1[i, 0] - A0[i, 0], A1[i, 1] - A0[i, 1]) + RHO[i] * abs(
            q1[2 + i] - q0[2 + i]
        )
        best = max(best, d)
    return best


@jit
def primitive(
    q,
    d0,
    mode,
    cmd0,
    target,
    length,
    S,
    model,
    OUT,
    PATH,
    keep,
):
    """Integrate one primitive from ``q`` into ``OUT``: ``(ok, command at its end, steps)``.

    ``mode`` +1 forward (the tractor's curvature, from ``cmd0`` towards ``target`` at
    ``S[SR_RATE0]`` per metre), -1 reverse (towards :func:`steady` turn ``target``, an
    index of ``KG``), over ``length`` m of the tractor in RK4 steps of at most
    ``S[SR_STEP]``. Fails on a
    joint past ``BMAX``, a tractor past ``κ_0max`` or turning round, or a footprint
    closer than ``S[SR_CLEAR]`` plus half its movement over the step. With ``keep``,
    the states after each step go to ``PATH`` rows ``0..steps-1``, then the tractor's
    curvature, its speed per metre (1) and the signed step (m).
    """
    G, L, Lh, FP, RHO, BMAX, KG, KC, KF, yard = model  # the train and its yard
    m = q.shape[0]
    n = m - 3
    steps = max(1, int(math.ceil(length / S[SR_STEP] - 1e-9)))
    h = length / steps
    rate_ = S[SR_RATE0]
    k0max = S[SR_K0] * (1.0 + 1e-9)
    W = np.empty((5, m))
    T = np.empty(2 * n + 1)
    A0 = np.empty((n + 1, 2))
    A1 = np.empty((n + 1, 2))
    cur = q.copy()
    nxt = np.empty(m)
    GS = np.array([d0, 0.0])  # the start's exact clearance (the guard's)
    c = cmd0
    k0lim = S[SR_K0]
    for k in range(steps):
        want = target if mode > 0 else steady(cur, int(target), KG, k0lim)
        if c < want:
            c1 = min(want, c + rate_ * h)
        else:
            c1 = max(want, c - rate_ * h)
        kmax, umin = rk4(cur, mode, c, c1, h, G, W, T, nxt)
        if kmax > k0max or umin <= 0.05:
            return False, c1, k, 0.0
        for i in range(n):
            if abs(nxt[2 + i] - nxt[3 + i]) > BMAX[i]:
                return False, c1, k, 0.0
        last = k == steps - 1
        if not _guard(cur, nxt, last, GS, model, A0, A1, S[SR_CLEAR]):
            return False, c1, k, 0.0
        if keep:  # the state, the tractor's curvature and speed per metre, the step
            for j in range(m):
                PATH[k, j] = nxt[j]
            k0, u0 = derivative(nxt, mode, c1, G, W[0], T)
            PATH[k, m] = k0
            PATH[k, m + 1] = u0
            PATH[k, m + 2] = h * mode
        for j in range(m):
            cur[j] = nxt[j]
        c = c1
    for j in range(m):
        OUT[j] = cur[j]
    return True, c, steps, GS[0]


@jit
def goal_frame(q, goal):
    """The last trailer's pose in the goal's frame: ``(x, y, heading error)``."""
    m = q.shape[0]
    dx, dy = q[0] - goal[0], q[1] - goal[1]
    c, s = math.cos(goal[2]), math.sin(goal[2])
    return c * dx + s * dy, -s * dx + c * dy, wrap(q[m - 1] - goal[2])


@jit
def connector(
    q,
    d0,
    cmd0,
    standing,
    goal,
    S,
    model,
    PATH,
    keep,
    END,
):
    """Reverse from ``q`` onto the goal by the dock's law in the goal's frame (docs/dock.md).

    Per metre of the tractor's reverse, its curvature is the LQ feedback ``κ_0 = -KC ·
    (y, e_θ, β_1..β_n)`` of the goal-frame offset, heading error and joints (linearised
    about the straight train, :func:`ntrailer.planning.searchplan.gains`), saturated at ``κ_0max``
    and moved at most ``S[SR_RATE0]`` per metre; the last step is cut to end on the
    goal's line. Checks as :func:`primitive`. Returns
    ``(ok, steps)``: ok when clear and within ``S[SR_TOL]`` of the goal (m, rad), every
    joint too; with ``keep`` the states and tractor curvatures go to ``PATH``. The end
    state goes to ``END``.
    """
    G, L, Lh, FP, RHO, BMAX, KG, KC, KF, yard = model  # the train and its yard
    m = q.shape[0]
    n = m - 3
    h0 = S[SR_STEP]
    W = np.empty((5, m))
    T = np.empty(2 * n + 1)
    A0 = np.empty((n + 1, 2))
    A1 = np.empty((n + 1, 2))
    cur = q.copy()
    nxt = np.empty(m)
    c = cmd0
    GS = np.array([d0, 0.0])
    cap = PATH.shape[0] if keep else 100000
    k = 0
    while k < cap:
        x, y, e = goal_frame(cur, goal)
        if x <= 1e-9:
            break
        ce = math.cos(e)
        if ce <= 0.3:
            return False, k
        h = h0 if x > h0 * ce else x / ce
        if standing and k == 0:
            c = 0.0  # standing: the steering starts straight
        v = -(KC[0] * y + KC[1] * e + KC[n + 2] * c)  # the curvature's rate (1/m per m)
        for i in range(n):
            v -= KC[2 + i] * (cur[2 + i] - cur[3 + i])
        step_ = S[SR_RATE0] * h
        c1 = min(S[SR_K0], max(-S[SR_K0], c + min(step_, max(-step_, v * h))))
        kmax, umin = rk4(cur, -1, c1, c1, h, G, W, T, nxt)
        if kmax > S[SR_K0] * (1.0 + 1e-9) or umin <= 0.05:
            return False, k
        for i in range(n):
            if abs(nxt[2 + i] - nxt[3 + i]) > BMAX[i]:
                return False, k
        last = h < h0  # the step onto the goal's line
        if not _guard(cur, nxt, last, GS, model, A0, A1, S[SR_CLEAR]):
            return False, k
        if keep:
            for j in range(m):
                PATH[k, j] = nxt[j]
            k0, u0 = derivative(nxt, -1, c1, G, W[0], T)
            PATH[k, m] = k0
            PATH[k, m + 1] = u0
            PATH[k, m + 2] = -h
        for j in range(m):
            cur[j] = nxt[j]
        c = c1
        k += 1
        if h < h0 and x - h * ce < 1e-6:
            x, y, e = goal_frame(cur, goal)
            if x <= 1e-6:
                break
    for j in range(m):
        END[j] = cur[j]
    d, _, _ = train_clearance(cur, L, Lh, FP[0], FP[1], FP[2], yard)
    if d <= 0.0 or d < S[SR_CLEAR]:  # the end, and the train against itself
        return False, k
    x, y, e = goal_frame(cur, goal)
    tol = S[SR_TOL]
    if abs(x) > tol or abs(y) > tol or abs(e) > tol:
        return False, k
    for i in range(n):
        if abs(cur[2 + i] - cur[3 + i]) > tol:
            return False, k
    return True, k


@jit
def exit_path(qg, s1, kappa, psi, cap, S, model, PATH):
    """Drive **forward** out of the goal ``qg``: straight, a turn, then straighten the train.

    The kinematics (eqs. 1-4) are driftless, so this path run backwards is a reverse
    manoeuvre onto the goal: an exit's end ``Y`` (a straight train) is a target the
    :func:`connector` can reverse onto, and the exit reversed finishes the dock. The
    tractor's curvature stays 0 for ``s1`` m, moves to ``kappa`` (1/m) at ``S[SR_RATE0]``
    per metre and back to 0 when the tractor has turned ``psi`` (rad), then follows the
    forward LQ law ``dκ_0/ds = -KF · (β, κ_0)`` (clipped to the same rate) until every
    joint is within ``S[SR_TOL] / 2`` of straight and at least ``S[SR_LEN]`` m of it have
    passed. Every state is checked exactly (every unit, the yard and the train itself)
    and a step counts when both ends keep the clearance plus half its movement
    (:func:`_guard`'s rule). Row ``k`` of ``PATH``: the state after step ``k``, the
    tractor's curvature, 1, the step (m). Returns ``(ok, steps, margin)``: ``margin``
    (m) is how far beyond the clearance the exit stayed (its steps' worst).
    """
    G, L, Lh, FP, RHO, BMAX, KG, KC, KF, yard = model  # the train and its yard
    m = qg.shape[0]
    n = m - 3
    h = S[SR_STEP]
    r = S[SR_RATE0]
    k0 = S[SR_K0]
    clear = S[SR_CLEAR]
    btol = 0.5 * S[SR_TOL]
    W = np.empty((5, m))
    T = np.empty(2 * n + 1)
    A0 = np.empty((n + 1, 2))
    A1 = np.empty((n + 1, 2))
    cur = qg.copy()
    nxt = np.empty(m)
    c = 0.0
    d_prev, _, _ = train_clearance(cur, L, Lh, FP[0], FP[1], FP[2], yard)
    margin = d_prev - clear
    th0 = qg[2]
    sg = 1.0 if kappa >= 0.0 else -1.0
    phase = 0
    s = 0.0
    tail = 0.0
    for k in range(cap):
        if phase == 0 and s >= s1 - 1e-9:
            phase = 1 if kappa != 0.0 else 2
        if phase == 1 and sg * (cur[2] - th0) + c * c / (2.0 * r) >= psi:
            phase = 3  # back to straight steering, then the LQ law
        if phase == 3 and c == 0.0:
            phase = 2
        if phase == 2:
            v = -KF[n] * c
            for i in range(n):
                v -= KF[i] * (cur[2 + i] - cur[3 + i])
            c1 = c + min(r * h, max(-r * h, v * h))
        else:
            want = kappa if phase == 1 else 0.0
            c1 = min(want, c + r * h) if c < want else max(want, c - r * h)
        c1 = min(k0, max(-k0, c1))
        kmax, umin = rk4(cur, 1, c, c1, h, G, W, T, nxt)
        if kmax > k0 * (1.0 + 1e-9) or umin <= 0.05:
            return False, k, margin
        for i in range(n):
            if abs(nxt[2 + i] - nxt[3 + i]) > BMAX[i]:
                return False, k, margin
        d, _, _ = train_clearance(nxt, L, Lh, FP[0], FP[1], FP[2], yard)
        delta = 1.05 * _moved(cur, nxt, L, Lh, RHO, A0, A1)
        mg = min(d_prev, d) - 0.5 * delta - clear
        if d <= 0.0 or min(d_prev, d) < clear:
            return False, k, margin
        if mg < 0.0:  # the bound of the whole step is not enough: its pieces, exactly
            mg = _between(cur, nxt, d_prev, d, clear, model, A0, A1)
            if mg < 0.0:
                return False, k, margin
        margin = min(margin, mg)
        for j in range(m):
            PATH[k, j] = nxt[j]
        PATH[k, m] = c1
        PATH[k, m + 1] = 1.0
        PATH[k, m + 2] = h
        for j in range(m):
            cur[j] = nxt[j]
        c = c1
        d_prev = d
        s += h
        if phase == 2:
            tail += h
            done = tail >= S[SR_LEN] and abs(c) <= 0.02 * k0
            for i in range(n):
                if abs(cur[2 + i] - cur[3 + i]) > btol:
                    done = False
            if done:
                return True, k + 1, margin
    return False, cap, margin


@jit
def _cell(q, dirn, cmd, S, n):
    """The node's cell: last trailer's position and heading, joints, direction, command."""
    key = np.int64(int(math.floor(q[0] / S[SR_RES])) + 100003)
    key = key * np.int64(200011) + np.int64(int(math.floor(q[1] / S[SR_RES])) + 100003)
    key = key * np.int64(1031) + np.int64(int(math.floor(wrap(q[n + 2]) / S[SR_RESTH])) + 500)
    for i in range(n):
        b = q[2 + i] - q[3 + i]
        key = key * np.int64(131) + np.int64(int(round(b / S[SR_RESB])) + 60)
    key = key * np.int64(3) + np.int64(dirn + 1)
    ncmd = int(S[SR_NCMD])
    span = S[SR_K0]
    ic = int(round((cmd / span + 1.0) * 0.5 * (ncmd - 1))) if span > 0.0 else 0
    key = key * np.int64(97) + np.int64(ic if S[SR_NCMD] > 0 and CMD_IN_CELL else 0)
    return key


@jit
def _mod2pi(a: float) -> float:
    return a - 2.0 * math.pi * math.floor(a / (2.0 * math.pi))


@jit
def dubins(x0: float, y0: float, t0: float, x1: float, y1: float, t1: float, R: float) -> float:
    """Length (m) of the shortest Dubins path of radius ``R`` (the words LSL, RSR, LSR, RSL).

    Forward only, without obstacles (Shkel and Lumelsky's closed forms); ``inf`` if no
    word applies. The heuristic's turn term.
    """
    dx, dy = (x1 - x0) / R, (y1 - y0) / R
    d = math.hypot(dx, dy)
    th = math.atan2(dy, dx) if d > 0.0 else 0.0
    a = _mod2pi(t0 - th)
    b = _mod2pi(t1 - th)
    sa, ca, sb, cb = math.sin(a), math.cos(a), math.sin(b), math.cos(b)
    cab = math.cos(a - b)
    best = math.inf
    p2 = 2.0 + d * d - 2.0 * cab + 2.0 * d * (sa - sb)  # LSL
    if p2 >= 0.0:
        g = math.atan2(cb - ca, d + sa - sb)
        best = min(best, _mod2pi(-a + g) + math.sqrt(p2) + _mod2pi(b - g))
    p2 = 2.0 + d * d - 2.0 * cab + 2.0 * d * (sb - sa)  # RSR
    if p2 >= 0.0:
        g = math.atan2(ca - cb, d - sa + sb)
        best = min(best, _mod2pi(a - g) + math.sqrt(p2) + _mod2pi(-b + g))
    p2 = -2.0 + d * d + 2.0 * cab + 2.0 * d * (sa + sb)  # LSR
    if p2 >= 0.0:
        p = math.sqrt(p2)
        g = math.atan2(-ca - cb, d + sa + sb) - math.atan2(-2.0, p)
        best = min(best, _mod2pi(-a + g) + p + _mod2pi(-b + g))
    p2 = -2.0 + d * d + 2.0 * cab - 2.0 * d * (sa + sb)  # RSL
    if p2 >= 0.0:
        p = math.sqrt(p2)
        g = math.atan2(ca + cb, d - sa - sb) - math.atan2(2.0, p)
        best = min(best, _mod2pi(a - g) + p + _mod2pi(b - g))
    return best * R


@jit
def heuristic(q, TP, TG, H, H3, HG):
    """The last trailer's cost-to-go (m): the largest of the grid's, the pose's, the turn's.

    ``H`` holds the grid distances (m) over cells of ``HG[2]`` m from ``(HG[0], HG[1])``
    to the connector's starts on the targets' axes (``TP``: :func:`grid_distance`), plus
    the connector's and the exit's length (``TG[:, 0]``); the pose term is ``H3``
    (:func:`pose_distance`: the turn and the obstacles) at the last trailer's heading,
    or the grid's plus ``HG[8]`` m where the straight train finds no way there; the turn
    term is the shortest Dubins path of radius ``HG[3]`` to one of the connector's starts
    at ``HG[4..6]`` m in front of a target, forward or in reverse, plus that distance and
    the exit, or inside a target's connector range (``HG[9]``: ``SR_CONY``) the distance
    along its axis (a Dubins path to a point just behind would loop round); only with
    ``HG[10]`` > 0. ``inf``
    outside the grid or where no way leads.
    """
    i = int(math.floor((q[0] - HG[0]) / HG[2]))
    j = int(math.floor((q[1] - HG[1]) / HG[2]))
    if not (0 <= i < H.shape[0] and 0 <= j < H.shape[1]):
        return math.inf
    if not math.isfinite(H[i, j]):
        return math.inf
    th = q[q.shape[0] - 1]
    nt = H3.shape[2]
    k = int(round(_mod2pi(th) / (2.0 * math.pi / nt))) % nt
    pose = H3[i, j, k] if math.isfinite(H3[i, j, k]) else H[i, j] + HG[8]
    base = max(H[i, j], pose)
    if HG[10] <= 0.0:
        return base
    # the turn term, the least over the targets' starts; it only matters where it is
    # more than ``base``, and a Dubins path is no shorter than the straight line, so a
    # start whose line is already longer than the least so far is skipped, and the
    # search stops once the least is at most ``base`` (the same value, a fraction of
    # the Dubins paths: 15.5 us a call in the parking lot with every one of them)
    turn = math.inf
    for t in range(TP.shape[0]):
        x, y, e = goal_frame(q, TP[t])
        if HG[4] <= x <= HG[6] and abs(y) <= HG[9] * x and abs(e) <= HG[9]:
            turn = min(turn, x + TG[t, 0])  # in the connector's range: it goes from here
            if turn <= base:
                return base
            continue
        c, s = math.cos(TP[t, 2]), math.sin(TP[t, 2])
        for kk in range(4, 7):
            x = HG[kk]
            sx, sy = TP[t, 0] + x * c, TP[t, 1] + x * s
            if math.hypot(sx - q[0], sy - q[1]) + x + TG[t, 0] >= turn + 1e-9:
                continue
            fw = dubins(q[0], q[1], th, sx, sy, TP[t, 2], HG[3])
            bw = dubins(q[0], q[1], th + math.pi, sx, sy, TP[t, 2] + math.pi, HG[3])
            turn = min(turn, min(fw, bw) + x + TG[t, 0])
            if turn <= base:
                return base
    return max(base, turn)


@jit
def grid_distance(FREE, SEEDS, cell):
    """Distances (m) of every free cell to the nearest seed, over free cells.

    ``SEEDS`` rows ``(i, j, d)``: cell ``(i, j)`` starts at distance ``d``. Dijkstra over
    the 8 neighbours; cells not reached are ``inf``.
    """
    nx, ny = FREE.shape
    D = np.full((nx, ny), np.inf)
    heap = [(0.0, 0)]
    heap.pop()
    for r in range(SEEDS.shape[0]):
        gi, gj = int(SEEDS[r, 0]), int(SEEDS[r, 1])
        if 0 <= gi < nx and 0 <= gj < ny and FREE[gi, gj] and SEEDS[r, 2] < D[gi, gj]:
            D[gi, gj] = SEEDS[r, 2]
            heapq.heappush(heap, (SEEDS[r, 2], gi * ny + gj))
    diag = cell * math.sqrt(2.0)
    while len(heap) > 0:
        d, k = heapq.heappop(heap)
        i, j = k // ny, k % ny
        if d > D[i, j]:
            continue
        for di in range(-1, 2):
            for dj in range(-1, 2):
                if di == 0 and dj == 0:
                    continue
                a, b = i + di, j + dj
                if 0 <= a < nx and 0 <= b < ny and FREE[a, b]:
                    nd = d + (diag if di != 0 and dj != 0 else cell)
                    if nd < D[a, b]:
                        D[a, b] = nd
                        heapq.heappush(heap, (nd, a * ny + b))
    return D


@jit
def pose_free(nx, ny, nt, x0, y0, cell, L, Lh, FP, clear, yard):
    """Which ``(x, y, θ)`` cells of the last trailer hold the **straight** train clear.

    Cell ``(i, j, k)``: the last trailer's axle at the centre of the square ``(i, j)`` of
    ``cell`` m from ``(x0, y0)``, heading ``2π k / nt``, every unit straight ahead of it;
    free when :func:`ntrailer.model.geometry.train_free` keeps ``clear`` (m).
    """
    n = L.shape[0]
    FREE = np.zeros((nx, ny, nt), dtype=np.bool_)
    q = np.empty(n + 3)
    for k in range(nt):
        th = 2.0 * math.pi * k / nt
        for j in range(n + 1):
            q[2 + j] = th
        for i in range(nx):
            q[0] = x0 + (i + 0.5) * cell
            for j in range(ny):
                q[1] = y0 + (j + 0.5) * cell
                FREE[i, j, k] = train_free(q, L, Lh, FP[0], FP[1], FP[2], yard, clear)
    return FREE


@jit
def pose_distance(FREE, SEEDS, cell, kn, wrev):
    """Cost-to-go (m) of every free ``(x, y, θ)`` cell of the last trailer (:func:`pose_free`).

    A backward Dijkstra from ``SEEDS`` rows ``(i, j, k, d)`` over arcs of one cell's
    length of the last trailer, each turning a whole number of heading bins up to the
    turn ``kn`` (1/m) allows (at least one), forward (cost
    1 per m) or in reverse (``wrev`` per m), between free cells: the turn and the
    obstacles together, for a rigid straight train (a train that bends turns tighter:
    used as a heuristic, not a bound). Cells not reached are ``inf``.
    """
    nx, ny, nt = FREE.shape
    D = np.full((nx, ny, nt), np.inf)
    heap = [(0.0, 0)]
    heap.pop()
    for r in range(SEEDS.shape[0]):
        a, b, c = int(SEEDS[r, 0]), int(SEEDS[r, 1]), int(SEEDS[r, 2]) % nt
        if 0 <= a < nx and 0 <= b < ny and FREE[a, b, c] and SEEDS[r, 3] < D[a, b, c]:
            D[a, b, c] = SEEDS[r, 3]
            heapq.heappush(heap, (SEEDS[r, 3], (a * ny + b) * nt + c))
    dth = 2.0 * math.pi / nt
    turns = max(1, int(round(cell * kn / dth)))
    while len(heap) > 0:
        d, key = heapq.heappop(heap)
        c = key % nt
        b = (key // nt) % ny
        a = key // (nt * ny)
        if d > D[a, b, c]:
            continue
        x, y, th = (a + 0.5) * cell, (b + 0.5) * cell, c * dth
        for dirn in (1, -1):  # the move that led here: undo it
            s = -dirn * cell
            cost = cell * (1.0 if dirn > 0 else wrev)
            for turn in range(-turns, turns + 1):
                kap = turn * dth / cell
                if turn == 0:
                    px, py, pth = x + s * math.cos(th), y + s * math.sin(th), th
                else:
                    pth = th + s * kap
                    px = x + (math.sin(pth) - math.sin(th)) / kap
                    py = y - (math.cos(pth) - math.cos(th)) / kap
                i = int(math.floor(px / cell))
                j = int(math.floor(py / cell))
                k = int(round(pth / dth)) % nt
                if 0 <= i < nx and 0 <= j < ny and FREE[i, j, k] and d + cost < D[i, j, k]:
                    D[i, j, k] = d + cost
                    heapq.heappush(heap, (d + cost, (i * ny + j) * nt + k))
    return D


@jit
def search(
    q0,
    TP,
    TQ,
    TG,
    S,
    model,
    H,
    H3,
    HG,
    NQ,
    NCMD,
    NDIR,
    NPAR,
    NTGT,
    NCL,
    STATS,
    LIMIT,
):
    """Hybrid A* from ``q0`` to the goal (module docstring).

    The targets: ``TP[t]`` the last trailer's pose of target ``t`` (``t = 0`` the goal,
    others the ends of exits, :func:`exit_path`), ``TQ[t]`` its state, ``TG[t]`` its
    exit's length (m) and margin (m: how far the connector's end may be from ``TQ[t]``
    in any footprint point's movement). ``STATS[3]`` gets the target reached. The nodes
    go to ``NQ`` (state), ``NCMD`` (command at the node), ``NDIR`` (direction
    that reached it: +1, -1, 0 at the start), ``NPAR`` (parent) and ``NTGT`` (the
    primitive's target), at most ``NQ.shape[0]`` of them.

    ``LIMIT[0]`` is the most expansions the search may make; it is read at every
    expansion, so another thread may lower it while the search runs (the portfolio of
    :func:`ntrailer.planning.searchplan.plan_search`: a search that finds the goal
    lowers it to its own count, so the other stops once it can no longer find it in
    fewer; ``-1`` stops it at once).

    Returns
    -------
    (flag, node, nodes, expansions) : tuple of int
        ``flag``: :data:`F_FOUND` (``node`` is the node the connector leaves from),
        :data:`F_EXHAUSTED` or :data:`F_BUDGET`.
    """
    G, L, Lh, FP, RHO, BMAX, KG, KC, KF, yard = model  # the train and its yard
    m = q0.shape[0]
    n = m - 3
    cap = NQ.shape[0]
    ncmd = int(S[SR_NCMD])
    best = Dict.empty(key_type=types.int64, value_type=types.float64)
    G_ = np.empty(cap)
    closed = np.zeros(cap, dtype=np.bool_)
    for j in range(m):
        NQ[0, j] = q0[j]
    NCMD[0] = 0.0
    NDIR[0] = 0
    NPAR[0] = -1
    NTGT[0] = 0.0
    NCL[0], _, _ = train_clearance(q0, L, Lh, FP[0], FP[1], FP[2], yard)
    G_[0] = 0.0
    count = 1
    heap = [(S[SR_EPS] * heuristic(q0, TP, TG, H, H3, HG), 0)]
    out = np.empty(m)
    end = np.empty(m)
    dummy = np.empty((1, m + 3))
    A0 = np.empty((n + 1, 2))
    A1 = np.empty((n + 1, 2))
    expansions = 0
    while len(heap) > 0:
        _, node = heapq.heappop(heap)
        if closed[node]:
            continue
        closed[node] = True
        expansions += 1
        if expansions > LIMIT[0]:
            return F_BUDGET, -1, count, expansions
        q = NQ[node]
        for t in range(TP.shape[0]):
            x, y, e = goal_frame(q, TP[t])
            if not (
                S[SR_XLO] <= x <= S[SR_XHI] and abs(y) <= S[SR_CONY] * x and abs(e) <= S[SR_CONY]
            ):
                continue
            straight = True
            for i in range(n):
                if abs(q[2 + i] - q[3 + i]) > S[SR_CONB]:
                    straight = False
            if not straight:
                continue
            STATS[0] += 1
            ok, _ = connector(
                q,
                NCL[node],
                NCMD[node],
                NDIR[node] != -1,
                TP[t],
                S,
                model,
                dummy,
                False,
                end,
            )
            if ok and math.isfinite(TG[t, 1]):  # an exit: the connector's end joins it
                ok = 1.05 * _moved(end, TQ[t], L, Lh, RHO, A0, A1) <= TG[t, 1]
            if ok:
                STATS[3] = t
                if expansions < LIMIT[0]:
                    LIMIT[0] = expansions
                return F_FOUND, node, count, expansions
        for mode in (1, -1):
            span = S[SR_K0]
            for j in range(ncmd):
                target = span * (2.0 * j / (ncmd - 1) - 1.0) if ncmd > 1 else 0.0
                if mode < 0:
                    target = float(j)  # the steady turn KG[j]
                cusp = NDIR[node] != mode
                c0 = NCMD[node]
                if cusp:  # standing, the steering turns to what the primitive wants first
                    c0 = target if mode > 0 else steady(q, j, KG, S[SR_K0])
                ok, c1, _, dend = primitive(
                    q,
                    NCL[node],
                    mode,
                    c0,
                    target,
                    S[SR_LEN],
                    S,
                    model,
                    out,
                    dummy,
                    False,
                )
                STATS[1] += 1
                if not ok:
                    continue
                STATS[2] += 1
                g = G_[node] + S[SR_LEN] * (1.0 if mode > 0 else S[SR_WREV])
                if cusp and NDIR[node] != 0:
                    g += S[SR_CUSP]
                key = _cell(out, mode, c1, S, n)
                if key in best and best[key] <= g + 1e-9:
                    continue  # (before the heuristic, which a pruned node does not need)
                hval = heuristic(out, TP, TG, H, H3, HG)
                if not math.isfinite(hval):
                    continue
                if count >= cap:
                    return F_BUDGET, -1, count, expansions
                best[key] = g
                for k in range(m):
                    NQ[count, k] = out[k]
                NCMD[count] = c1
                NDIR[count] = mode
                NPAR[count] = node
                NTGT[count] = target
                NCL[count] = dend
                G_[count] = g
                heapq.heappush(heap, (g + S[SR_EPS] * hval, count))
                count += 1
    return F_EXHAUSTED, -1, count, expansions

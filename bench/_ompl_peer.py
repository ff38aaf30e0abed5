"""The peer planner of ``bench_yards.py``: OMPL's control-based KPIECE1 on our model.

The state is ``q = (x_n, y_n, θ_0..θ_n)``; the control is the tractor's speed ``u_0``
(``|u_0| ≤ u_max``) and curvature ``κ_0`` (the car-like limit ``tan φ_max / ℓ``, as the
search's); the propagator integrates eqs. (1)-(4) by the same compiled RK4 step as the
search (:func:`ntrailer.planning.search.rk4`, steps of at most 0.1 m); a state is valid when
every joint is within ``beta_max`` and the yard's exact checker
(:func:`ntrailer.model.geometry.train_free`) finds every footprint ``clearance`` clear. The goal
is the goal state (the train straight) within ``threshold`` in OMPL's distance (the
Euclidean norm over ``q``: metres and radians), the only goal a sampling-based control
planner reaches; KPIECE1 (OMPL 2.0's Python bindings do not construct SST). Planning
stops at ``time_max`` s of wall time; an approximate solution counts as none.
"""

from __future__ import annotations

import math
import time
from typing import Any

import numpy as np

from ntrailer.model.geometry import train_free
from ntrailer.planning import search as K
from ntrailer.planning.searchplan import MARGIN, _curvatures


def peer_plan(config: Any, q0: Any, time_max: float, threshold: float = 0.5) -> dict[str, Any]:
    """One OMPL plan from ``q0``: ``{"solved": bool, "time": s, "length": m, "distance": ...}``."""
    from ompl import base as ob
    from ompl import control as oc

    veh = config.vehicle
    n, m = veh.n, veh.n + 3
    G = veh.coefficients
    L, Lh = np.array(veh.L), np.array(veh.Lh)
    w, f, r = config.footprint.arrays()
    packed = config.yard.pack()
    clearance = config.yard.clearance
    bmax = np.broadcast_to(np.asarray(config.beta_max, dtype=float), (n,))
    k0, _, _ = _curvatures(veh, config.drive, MARGIN)
    u_max = config.limits.u_max
    x0, x1, y0, y1 = config.yard.bounds
    space = ob.RealVectorStateSpace(m)
    b = ob.RealVectorBounds(m)
    for i, (lo, hi) in enumerate([(x0, x1), (y0, y1)] + [(-3 * math.pi, 3 * math.pi)] * (n + 1)):
        b.setLow(i, lo)
        b.setHigh(i, hi)
    space.setBounds(b)
    cspace = oc.RealVectorControlSpace(space, 2)
    cb = ob.RealVectorBounds(2)
    cb.setLow(0, -u_max)
    cb.setHigh(0, u_max)
    cb.setLow(1, -k0)
    cb.setHigh(1, k0)
    cspace.setBounds(cb)
    ss = oc.SimpleSetup(cspace)
    W = np.empty((5, m))
    T = np.empty(2 * n + 1)
    qa = np.empty(m)
    qb = np.empty(m)

    def valid(s: Any) -> bool:
        for j in range(m):
            qa[j] = s[j]
        for i in range(n):
            if abs(qa[2 + i] - qa[3 + i]) > bmax[i]:
                return False
        return bool(train_free(qa, L, Lh, w, f, r, packed, clearance))

    def propagate(start: Any, control: Any, duration: float, out: Any) -> None:
        for j in range(m):
            qa[j] = start[j]
        u, kappa = control[0], control[1]
        dist = abs(u) * duration
        mode = 1 if u >= 0 else -1
        steps = max(1, math.ceil(dist / 0.1))
        for _ in range(steps):
            K.rk4(qa, mode, kappa, kappa, dist / steps, G, W, T, qb)
            qa[:] = qb
        for j in range(m):
            out[j] = float(qa[j])

    ss.setStateValidityChecker(valid)
    ss.setStatePropagator(propagate)
    start = space.allocState()
    goal = space.allocState()
    q0 = np.asarray(q0, dtype=float)
    xg, yg, thg = config.goal
    thg = thg + 2 * math.pi * round((q0[-1] - thg) / (2 * math.pi))
    for j in range(m):
        start[j] = float(q0[j])
        goal[j] = float((xg, yg)[j]) if j < 2 else float(thg)
    ss.setStartAndGoalStates(start, goal, threshold)
    si = ss.getSpaceInformation()
    si.setPropagationStepSize(0.5)
    si.setMinMaxControlDuration(1, 10)
    ss.setPlanner(oc.KPIECE1(si))
    t0 = time.perf_counter()
    ss.solve(time_max)
    spent = time.perf_counter() - t0
    exact = bool(ss.haveExactSolutionPath())
    length = math.nan
    if exact:
        path = ss.getSolutionPath()
        pts = np.array(
            [[path.getState(i)[0], path.getState(i)[1]] for i in range(path.getStateCount())]
        )
        length = float(np.sum(np.hypot(*np.diff(pts, axis=0).T)))
    return {"solved": exact, "time": spent, "length": length}

"""The lane engine: the batch loop with the plant of a block of vehicles in SIMD lanes.

The scalar engine (:mod:`ntrailer.engine.scalar`) runs each vehicle's loop on its own;
its RK4 plant costs about half of a vehicle-step, most of it the ``n + 1`` sines and
cosines of every stage, libm calls that LLVM cannot vectorise. Here a block of
``L`` vehicles advances together: their states are kept as structure-of-arrays,
``X[i, b]`` (state component ``i`` of lane ``b``), and every loop of the plant
(:func:`rate_lanes`, :func:`advance_lanes`) runs over the lanes innermost, with the
project's branch-free :func:`ntrailer._trig.sincos`, so that LLVM turns it into SIMD
code (on this project's machine AVX2: ymm registers, four float64 lanes at once).

A block of the paper's law alone (strategy ``paper``, estimator ``none``, closed loop,
a differential-drive tractor: :func:`law_alone`) runs :data:`run_law_block`, the loop of
:func:`run_block` compiled without the strategies (:data:`LAW_ALONE`), where every part of
the step is a loop over the lanes: the goal frame and the law (:func:`law_lanes`:
:func:`ntrailer.control.law.to_goal_frame` and :func:`ntrailer.control.law.law`
themselves, branch-free, with the project's ``sincos`` and ``atan2``), the limits
(:func:`command_lanes`: :func:`ntrailer.model.limits.limit`), the inverse chain of eq. 9
(:func:`tractor_lanes`), the plant, and the summary's accounting on structure-of-arrays
accumulators (:func:`ntrailer.engine.metrics.sample_lanes` and friends).
Any other block (:func:`run_block`) keeps the state, the plant and the accounting in
lanes too, and steps each lane either itself (:func:`lane_modes`: strategies ``paper``,
``safe`` and ``dock`` with estimator ``none``, from the first sample: the phase
decision, then the law or the dock's reverse through the inverse chain, the dock's
stop, or the tractor-led approach, and the limits, leaving the controller state as
``step_into`` would) or by :func:`ntrailer.control.controller.step_into` on its lane (every
other controller). Either way the lanes call the very functions of the scalar engine
or do exactly the operations of :func:`ntrailer.plants.kinematic.advance`,
:func:`ntrailer.model.vehicle.tractor_input` and :func:`ntrailer.control.strategy.pose_of_tractor` in
the same order (no fused multiply-adds, no reassociation: ``fastmath`` is off), so the
metrics rows are bit for bit those of the scalar engine (``tests/test_lanes.py``).

Supported (:func:`ntrailer.engine.batch.lanes_support`): every strategy, law, estimator,
filter, limit and named slip profile, without noise or delay, without a slip or
open-loop callable, and without a record (summaries only);
:func:`ntrailer.engine.batch.run_engine` falls back to the scalar engine for anything else.
Blocks of at most :data:`LANES` vehicles (:func:`lane_width`) go to threads:
:func:`ntrailer.engine.batch.run_engine` calls :data:`run_law_block`,
:data:`run_lane_stepped_block` or :func:`run_block` (three compiles of one loop) for each block on
a pool of Python threads (the kernels release the GIL).

Why one module, over 800 lines: the lanes' step, plant and accounting are compiled into
the same block kernels and must stay beside each other for numba to inline and vectorise
them (``docs/performance.md``).
"""

# ruff: noqa: D103, E501

from __future__ import annotations

import math

import numpy as np

from .. import _trig
from .._jit import _compile, inlined, jit, variant
from ..control import controller, strategy
from ..control import law as control
from ..control._offsets import (
    ACC_FAIL_T,
    ACC_JK_T,
    ACC_SIZE,
    ACC_STATUS,
    DOCKING_SIZE,
    ESTIMATOR_NONE,
    GF_SIZE,
    GF_THETA,
    GF_X,
    GF_Y,
    GOAL_SIZE,
    LANE_APPROACH,
    LANE_CHAIN,
    LANE_STEP_INTO,
    LANE_STOP,
    LL_DUMAX,
    LL_DWMAX,
    LL_PARK_UMAX,
    LL_PARK_WMAX,
    LL_SCALE,
    LL_SIZE,
    LL_UMAX,
    LL_WMAX,
    LP_AU,
    LP_AW,
    LP_CG,
    LP_LAW,
    LP_SG,
    LP_SIZE,
    LP_THD,
    LP_XD,
    LP_YD,
    P_AU,
    P_AW,
    P_CAR,
    P_CG,
    P_DOCK,
    P_DT,
    P_DUMAX,
    P_DWMAX,
    P_EST,
    P_LAW,
    P_OLU,
    P_OLW,
    P_OPEN,
    P_PKU,
    P_PKW,
    P_PLAN,
    P_REV,
    P_SAFE,
    P_SCALE,
    P_SG,
    P_STRAT,
    P_SUB,
    P_THD,
    P_UMAX,
    P_WMAX,
    P_XD,
    P_YD,
    PHASE_APPROACH,
    PHASE_PARK,
    PHASE_REVERSE,
    PHASE_STOP,
    S_DU,
    S_DW,
    S_K,
    S_OUTU,
    S_OUTW,
    S_PHASE,
    S_PTIME,
    S_QPREV,
    S_RAWU,
    S_RAWW,
    S_UN,
    S_WANTU,
    S_WANTW,
    S_WN,
    SAFE_ACCEL,
    SAFE_LOOKAHEAD,
    SAFE_RADIUS,
    SAFE_SPEED,
    SAFE_STEER_RATE,
    STATUS_STOPPED_ON_JACKKNIFE,
    STRATEGY_DOCK,
    STRATEGY_FOLLOW,
    STRATEGY_PAPER,
    STRATEGY_SAFE,
)
from ..control.controller import (
    init_into,
    step_into,
)
from ..control.strategy import approach_from_pose
from ..model import limits, vehicle
from ..model.slip import slip_value
from . import metrics as mt

# the scalar step's functions, as twins that numba inlines into the lanes' loops
sincos = inlined(_trig.sincos)
joint_step = inlined(vehicle.joint_step)
law = inlined(control.law)
to_goal_frame = inlined(control.to_goal_frame)
limit = inlined(limits.limit)
sample_lanes = inlined(mt.sample_lanes)
applied_lanes = inlined(mt.applied_lanes)
bad_lanes = inlined(mt.bad_lanes)
staged_phase = inlined(controller.staged_phase)
reverse_command = inlined(strategy.reverse_command)

jit_lanes = _compile(dict(cache=True, nogil=True, fastmath=False, error_model="numpy"))
"""Compile a loop over lanes: numpy's error model, without the check of every division
by zero that Python's model puts in the loop (a branch: LLVM would not vectorise it);
the kernels never divide by zero (:func:`ntrailer._trig.atan2`, :func:`law_lanes`)."""

LANES = 128
"""Vehicles per block (about 50 kB of state and scratch at n = 3: L1 and L2 cache)."""


def lane_width(vehicles: int, threads: int) -> int:
    """Lanes per block: at most :data:`LANES`, and as many blocks for every thread.

    A batch that is a few blocks long would leave a thread idle while the other ends
    its last block; the blocks are made narrower so that each thread gets the same
    number (400 vehicles on 2 threads: 8 blocks of 50).
    """
    per_thread = -(-vehicles // (threads * LANES))  # blocks per thread
    return max(1, -(-vehicles // (threads * per_thread)))


@jit
def rate_lanes(X, w0, u0, GT, lo, dw, du, OUT, w, u, nl, TRIG, known):
    """:func:`ntrailer.model.vehicle.rate` of ``nl`` lanes: ``X[:, b]`` to ``OUT[:, b]``.

    ``GT[i, c, lo + b]`` is lane ``b``'s :attr:`~ntrailer.model.vehicle.Vehicle.coefficients`
    ``[i, c]``; ``w0, u0, dw, du`` are per lane; ``w, u`` are scratch of ``nl``. With
    ``known``, ``TRIG`` (2n, nl) holds the sines (rows ``i``) and cosines (rows ``n + i``)
    of ``X``'s joint angles (:func:`inverse_joint` computed them), as the scalar plant
    reuses its inverse chain's: the same bits, three ``sincos`` fewer a step at n = 3.
    """
    m = X.shape[0]
    n = m - 3
    for b in range(nl):
        OUT[2, b] = w0[b]
        w[b] = w0[b]
        u[b] = u0[b]
    for i in range(n):
        if known:
            for b in range(nl):
                s, c = TRIG[i, b], TRIG[n + i, b]
                wb, ub = w[b], u[b]
                g = lo + b
                wn, un = joint_step(GT[i, 2, g], GT[i, 3, g], GT[i, 4, g], s, c, wb, ub)
                w[b] = wn
                u[b] = un
                OUT[3 + i, b] = wn
        else:
            for b in range(nl):
                s, c = sincos(X[2 + i, b] - X[3 + i, b])
                wb, ub = w[b], u[b]
                g = lo + b
                wn, un = joint_step(GT[i, 2, g], GT[i, 3, g], GT[i, 4, g], s, c, wb, ub)
                w[b] = wn
                u[b] = un
                OUT[3 + i, b] = wn
    for b in range(nl):
        wb = w[b] + dw[b]
        ub = u[b] + du[b]
        OUT[n + 2, b] = wb
        s, c = sincos(X[n + 2, b])
        OUT[0, b] = ub * c
        OUT[1, b] = ub * s


@jit
def inverse_joint(X, i, GT, lo, w, u, nl, TRIG):
    """Joint ``i`` of :func:`tractor_lanes`: ``(ω_{i+1}, u_{i+1})`` to ``(ω_i, u_i)`` in ``w, u``.

    The joint angle's sine and cosine go to ``TRIG[i]`` and ``TRIG[n + i]`` (:func:`rate_lanes`).
    """
    n = X.shape[0] - 3
    for b in range(nl):
        s, c = sincos(X[2 + i, b] - X[3 + i, b])
        TRIG[i, b] = s
        TRIG[n + i, b] = c
        wb, ub = w[b], u[b]
        g = lo + b
        w[b], u[b] = joint_step(GT[i, 5, g], GT[i, 6, g], GT[i, 7, g], s, c, wb, ub)


@jit
def tractor_lanes(X, wn, un, GT, lo, w, u, nl, TRIG):
    """:func:`ntrailer.model.vehicle.tractor_input` of ``nl`` lanes: ``(ω_0, u_0)`` to ``w, u``.

    One call of :func:`inverse_joint` a joint: with the joints' loop around the lanes'
    loop in one function, LLVM hoists the check that the arrays do not overlap out of
    both loops, and that check fails for a loop that counts down (the joints go from
    the last to the first), so the lanes ran scalar code (35 ns a lane instead of 10 at
    n = 3).
    """
    n = X.shape[0] - 3
    for b in range(nl):
        w[b] = wn[b]
        u[b] = un[b]
    for i in range(n - 1, -1, -1):
        inverse_joint(X, i, GT, lo, w, u, nl, TRIG)


@jit
def law_alone(P):
    """Whether a controller is the paper's law alone (the lanes' own controller step).

    Strategy ``paper``, estimator ``none``, closed loop, a differential-drive tractor.
    """
    return (
        P[P_STRAT] == STRATEGY_PAPER
        and P[P_EST] == ESTIMATOR_NONE
        and P[P_OPEN] == 0.0
        and P[P_CAR] == 0.0
    )


@jit
def advance_lanes(
    X,
    t,
    w0,
    u0,
    GT,
    lo,
    kind,
    p,
    sub,
    h,
    DW,
    DU,
    K1,
    K2,
    K3,
    K4,
    XS,
    w,
    u,
    nl,
    slipped,
    TRIG,
    known,
):
    """:func:`ntrailer.plants.kinematic.advance` of ``nl`` lanes over one sample, in place on ``X``.

    Lane ``b`` has slip code ``kind[lo + b]`` and parameters ``p[4 (lo + b):]``
    (named profiles only); ``DW, DU`` (3, nl) take the slip of the three stage times.
    Without ``slipped`` (every lane's slip is ``none``), ``DW, DU`` must be zeros. With
    ``known``, ``TRIG`` holds the trigonometry of ``X``'s joints (:func:`rate_lanes`).
    """
    m = X.shape[0]
    h2 = 0.5 * h
    h6 = h / 6.0
    later = sub < 0  # False, typed bool: the stages after the first (a literal: two compiles)
    for j in range(sub):
        ts = t + j * h
        for b in range(nl if slipped else 0):  # DW, DU stay zero in a slip-free block
            kd = kind[lo + b]
            po = 4 * (lo + b)
            if kd != 5:  # piecewise constant: held at the step's midpoint
                dw, du = slip_value(kd, p, po, ts + 0.5 * h)
                DW[0, b], DU[0, b] = dw, du
                DW[1, b], DU[1, b] = dw, du
                DW[2, b], DU[2, b] = dw, du
            else:
                DW[0, b], DU[0, b] = slip_value(kd, p, po, ts)
                DW[1, b], DU[1, b] = slip_value(kd, p, po, ts + h2)
                DW[2, b], DU[2, b] = slip_value(kd, p, po, ts + h)
        rate_lanes(X, w0, u0, GT, lo, DW[0], DU[0], K1, w, u, nl, TRIG, known and j == 0)
        for i in range(m):
            for b in range(nl):
                XS[i, b] = X[i, b] + h2 * K1[i, b]
        rate_lanes(XS, w0, u0, GT, lo, DW[1], DU[1], K2, w, u, nl, TRIG, later)
        for i in range(m):
            for b in range(nl):
                XS[i, b] = X[i, b] + h2 * K2[i, b]
        rate_lanes(XS, w0, u0, GT, lo, DW[1], DU[1], K3, w, u, nl, TRIG, later)
        for i in range(m):
            for b in range(nl):
                XS[i, b] = X[i, b] + h * K3[i, b]
        rate_lanes(XS, w0, u0, GT, lo, DW[2], DU[2], K4, w, u, nl, TRIG, later)
        for i in range(m):
            for b in range(nl):
                X[i, b] = X[i, b] + h6 * (K1[i, b] + 2.0 * (K2[i, b] + K3[i, b]) + K4[i, b])


FALLBACK = True
"""Whether :func:`run_block` steps lanes by :func:`ntrailer.control.controller.step_into`: a
compile-time constant; :data:`run_lane_stepped_block` is its copy without (see there)."""

LAW_ALONE = False
"""Whether every lane of :func:`run_block` is the paper's law alone (:func:`law_alone`): a
compile-time constant, true in :data:`run_law_block`, which then leaves out the
strategies' phases (:func:`lane_modes`), the approach and the controller state."""


@jit
def run_block(lo, hi, batch, K, ssize):
    """The loop of :func:`ntrailer.engine.scalar.run_one` for vehicles ``lo`` to ``hi - 1`` at once.

    A block of the paper's law alone (:func:`law_alone`) runs :data:`run_law_block`, this
    loop without the strategies (:func:`ntrailer.engine.batch.run_engine` chooses). Here the state, the plant and
    the summary's accounting are in lanes, as there, and each sample every lane's
    controller step is either the lanes' own (:func:`lane_modes`: the law or the dock's
    reverse through the inverse chain, the dock's stop, or the approach; then the
    limits in lanes, :func:`command_lanes`) or :func:`ntrailer.control.controller.step_into` on
    its lane. The lanes' own step leaves the controller state exactly as ``step_into``
    would (:func:`keep_state`), so that a lane can change from one to the other at any
    sample. ``batch``: :class:`ntrailer.engine.arrays.BatchArrays`; ``ssize``: the
    controller state's size.
    """
    P, G, GT, beta_max, goal, q0 = batch.P, batch.G, batch.GT, batch.beta_max, batch.goal, batch.q0
    kind, p, stop_on_jackknife, paths = (
        batch.kind,
        batch.p.reshape(-1),
        batch.stop_on_jackknife,
        batch.paths,
    )
    rows, max_beta, final = batch.rows, batch.max_beta, batch.final
    nl = hi - lo
    m = q0.shape[1]
    n = m - 3
    dt = P[lo, P_DT]
    sub = int(P[lo, P_SUB])
    h = dt / sub
    X = np.empty((m, nl))
    XP = np.empty((m, nl))  # the state before the sample's step (a failing lane ends there)
    Q = np.empty((nl, m))  # a lane's state, contiguous, for step_into and the follower
    S = np.empty((nl, ssize))
    W = np.empty((nl, 10 * m + 12 + 2 * n))  # controller.work_size(n)
    PL = np.empty((PL_ROWS, nl))
    E = np.empty((GF_SIZE, nl))  # each lane's last trailer in its goal frame
    GL = np.empty((GOAL_SIZE, nl))
    LIM = np.empty((LL_SIZE, nl))
    BM, OFF, MB = np.empty((n, nl)), np.empty((n, nl)), np.empty((n, nl))
    A = np.empty((ACC_SIZE, nl))
    acc = np.empty(ACC_SIZE)
    K1, K2, K3, K4, XS = (
        np.empty((m, nl)),
        np.empty((m, nl)),
        np.empty((m, nl)),
        np.empty((m, nl)),
        np.empty((m, nl)),
    )
    DW, DU = np.zeros((3, nl)), np.zeros((3, nl))
    TRIG = np.empty((2 * n, nl))
    wl, ul, BAD = np.empty(nl), np.empty(nl), np.empty(nl)
    w, u = np.empty(nl), np.empty(nl)
    cw, cu = np.zeros(nl), np.zeros(nl)  # the commands of step_into and of the approach
    ZERO = np.zeros(nl)
    aw, au = np.zeros(nl), np.zeros(nl)  # the tractor input applied over the sample
    mode, spd = np.zeros(nl), np.zeros(nl)  # this sample's controller step (lane_modes)
    OWN = np.empty(nl)  # the strategy of a lane that lane_modes steps, else -1
    SD = np.empty((nl, SD_SIZE))  # the strategies' parameters (no views of P in the loop)
    alive = np.ones(nl, dtype=np.bool_)
    npts = np.zeros(nl, dtype=np.int64)
    slipped = stops = limited = nl < 0  # False, typed bool (a literal would compile callees twice)
    for b in range(nl):
        v = lo + b
        for i in range(m):
            X[i, b] = q0[v, i]
        init_into(P[v], q0[v], S[b])
        start_lane(A, MB, OFF, b, q0[v], acc)
        for i in range(n):
            BM[i, b] = beta_max[v, i]
        for j, c in enumerate((P_XD, P_YD, P_THD, P_CG, P_SG, P_LAW, P_AU, P_AW)):
            PL[j, b] = P[v, c]  # the order of LANE_PARAMETERS (LP_XD ... LP_AW)
        for j in range(GOAL_SIZE):
            GL[j, b] = goal[v, j]
        # the limits of the lanes' own steps; the safe strategy's park bounds its speeds
        for j, c in enumerate((P_WMAX, P_UMAX, P_DWMAX, P_DUMAX, P_SCALE, P_WMAX, P_UMAX)):
            LIM[j, b] = P[v, c]  # the order of LANE_LIMITS (LL_WMAX ... LL_PARK_UMAX)
        if P[v, P_STRAT] == STRATEGY_SAFE:
            LIM[LL_PARK_WMAX, b], LIM[LL_PARK_UMAX, b] = P[v, P_PKW], P[v, P_PKU]
        if P[v, P_STRAT] == STRATEGY_FOLLOW:
            npts[b] = mt.path_points(paths[v])
        OWN[b] = P[v, P_STRAT] if steps_in_lanes(P[v]) else -1.0
        for j in range(SD_SIZE):
            SD[b, j] = P[v, P_SAFE + j]
        slipped |= kind[v] != 0
        stops |= stop_on_jackknife[v]
        limited |= P[v, P_WMAX] < np.inf or P[v, P_UMAX] < np.inf
        limited |= P[v, P_DWMAX] < np.inf or P[v, P_DUMAX] < np.inf
        mode[b] = LANE_CHAIN  # a block of the law alone keeps it (LAW_ALONE: lane_modes is not run)
    limited |= not LAW_ALONE  # without limits, limit() returns the command: a block of the
    # law alone skips it (2-3 % of its step); the others' lanes may each have limits
    left = nl
    for k in range(K + 1):
        t = k * dt
        account_lanes(A, MB, OFF, X, k, t, GL, BM, nl)
        for b in range(nl):
            if FALLBACK and npts[b] >= 2 and alive[b]:  # the follower's distance from its path
                for j in range(ACC_SIZE):
                    acc[j] = A[j, b]
                for i in range(m):
                    Q[b, i] = X[i, b]
                mt.track(acc, paths[lo + b], npts[b], Q[b])
                for j in range(ACC_SIZE):
                    A[j, b] = acc[j]
        if k == K:
            break
        if stops:
            left -= end_stopped(
                A, MB, X, alive, stop_on_jackknife, S, lo, goal, dt, rows, max_beta, final, acc
            )
            if left == 0:
                break
        law_lanes(X, PL, E, wl, ul, nl)
        approaching = 0
        if not LAW_ALONE:  # a block of the law alone: every lane stays in mode LANE_CHAIN
            approaching = lane_modes(OWN, SD, S, X, E, au, alive, nl, t, dt, mode, wl, ul, spd)
        if FALLBACK:  # run_lane_stepped_block: no lane needs step_into (numba drops the branch)
            for b in range(nl):
                v, md = lo + b, mode[b]
                if md == 0.0 and alive[b]:
                    for i in range(m):
                        Q[b, i] = X[i, b]
                    cw[b], cu[b], _ = step_into(
                        P[v],
                        G[v],
                        S[b],
                        W[b],
                        t,
                        Q[b],
                        aw[b],
                        au[b],
                        P[v, P_OLW],
                        P[v, P_OLU],
                        paths[v],
                    )
        tractor_lanes(X, wl, ul, GT, lo, w, u, nl, TRIG)
        if not LAW_ALONE and approaching:
            approach_lanes(X, GT, lo, PL, SD, mode, spd, aw, au, dt, cw, cu, nl)
            known = approaching > 0  # a bool, as advance_lanes passes (not a literal: one compile)
            last_velocity_lanes(
                X, mode, cw, cu, GT, lo, ZERO, K1, K2[0], K2[1], nl, TRIG, known, wl, ul
            )
        if limited:
            command_lanes(mode, w, u, cw, cu, aw, au, LIM, dt, nl)
        else:
            copy_lanes(w, u, aw, au, nl)
        if not LAW_ALONE:  # the law alone reads no controller state but the park time
            keep_state(S, mode, w, u, aw, au, wl, ul, nl)
        applied_and_copy(A, aw, au, X, XP, nl)
        advance_lanes(
            X,
            t,
            aw,
            au,
            GT,
            lo,
            kind,
            p,
            sub,
            h,
            DW,
            DU,
            K1,
            K2,
            K3,
            K4,
            XS,
            w,
            u,
            nl,
            slipped,
            TRIG,
            True,
        )
        if any_bad(X, BAD, alive, nl):
            left -= end_failed(
                A, MB, X, XP, BAD, alive, S, lo, goal, t, dt, rows, max_beta, final, acc
            )
            if left == 0:
                break
        if left < nl:
            for i in range(m):
                for b in range(nl):
                    X[i, b] = X[i, b] if alive[b] else 0.0  # a harmless lane until the block ends
    for b in range(nl):
        if alive[b]:
            finish_lane(
                A, MB, b, X[:, b], lo + b, goal, dt, S[b, S_PTIME], rows, max_beta, final, acc
            )


SD_SIZE = P_DOCK + DOCKING_SIZE - P_SAFE
"""The strategies' parameters of a lane: ``P[P_SAFE : P_DOCK + DOCKING_SIZE]``
(``SafeStrategy``'s, then ``DockStrategy``'s)."""


@jit
def steps_in_lanes(P):
    """Whether :func:`lane_modes` steps a controller (else :func:`ntrailer.control.controller.step_into`)."""
    own = P[P_EST] == ESTIMATOR_NONE and P[P_OPEN] == 0.0 and P[P_CAR] == 0.0
    own = own and P[P_STRAT] <= STRATEGY_DOCK
    return own and P[P_PLAN] == 0.0 and P[P_REV] == 0.0


@jit
def lane_modes(OWN, SD, S, X, E, au, alive, nl, t, dt, mode, wl, ul, spd):
    """Each lane's controller step this sample (``mode[b]``), and its phase, as ``step_into``'s.

    For a controller with estimator ``none``, closed loop, a differential-drive tractor
    and strategy ``paper``, ``safe`` or ``dock`` (unplanned: :func:`steps_in_lanes`; ``OWN[b]``
    is its strategy code, else -1), from the first sample on, the phase decision of
    :func:`ntrailer.control.controller.step_into` (step 3, into ``S``), and its command (step 4):
    1.0, the last trailer's command ``wl[b], ul[b]`` through the inverse chain (the law
    of :func:`law_lanes` in ``park``; the dock's reverse replaces it); 2.0, the
    dock's stop, ``(0, 0)``; 3.0, the tractor-led approach at speed ``spd[b]`` (0 in
    the dock's brake before it reverses). 0.0: a lane that has ended, or any other
    controller (which runs ``step_into`` itself). ``SD`` holds the strategies' parameters
    (:data:`SD_SIZE` a lane). Returns how many lanes approach.
    """
    m = X.shape[0]
    n = m - 3
    offsets = S_QPREV + m
    approaching = 0
    sd, state = SD.reshape(-1), S.reshape(-1)
    for b in range(nl):
        mode[b] = LANE_STEP_INTO
        phase = int(S[b, S_PHASE])
        if not alive[b] or OWN[b] < 0.0:
            continue
        strategy = int(OWN[b])
        so, do = b * SD_SIZE, b * SD_SIZE + P_DOCK - P_SAFE
        ex, ey, eth = E[GF_X, b], E[GF_Y, b], E[GF_THETA, b]
        parked = strategy == STRATEGY_SAFE and phase == PHASE_PARK  # it stays parked
        if (strategy == STRATEGY_SAFE or strategy == STRATEGY_DOCK) and not parked:
            bmax = 0.0  # controller.joint_bend, on the lane (a stopped dock needs none)
            for i in range(n if phase != PHASE_STOP else 0):
                bb = abs(X[2 + i, b] - X[3 + i, b] - S[b, offsets + i])
                if bb > bmax:
                    bmax = bb
            at = b * S.shape[1]  # the lane's state in the block's flat state
            phase = staged_phase(
                phase, strategy, ex, ey, eth, bmax, False, sd, so, do, t, dt, state, at
            )
            S[b, S_PHASE] = phase
        if phase == PHASE_APPROACH:
            mode[b], spd[b] = LANE_APPROACH, sd[so + SAFE_SPEED]
            approaching += 1
        elif phase == PHASE_REVERSE and au[b] > 0.0 and S[b, S_UN] >= 0.0:
            mode[b], spd[b] = LANE_APPROACH, 0.0
            approaching += 1
        elif phase == PHASE_STOP:
            mode[b] = LANE_STOP
        else:
            mode[b] = LANE_CHAIN
            if phase == PHASE_REVERSE:
                ww, uu = reverse_command(ex, ey, eth, S[b, S_UN] + S[b, S_DU], sd, do, dt)
                wl[b] = ww - 0.0  # the estimate of estimator none: exactly zero
                ul[b] = uu - 0.0
    return approaching


@jit
def approach_lanes(X, GT, lo, PL, SD, mode, spd, aw, au, dt, cw, cu, nl):
    """:func:`ntrailer.control.strategy.approach` of the lanes of mode 3 (:func:`lane_modes`) to ``cw, cu``.

    The tractor's pose by the operations of :func:`ntrailer.control.strategy.pose_of_tractor`
    (libm's cosines and sines, lane by lane), then
    :func:`~ntrailer.control.strategy.approach_from_pose`; ``aw, au`` is the input applied over
    the previous sample.
    """
    m = X.shape[0]
    n = m - 3
    for b in range(nl):
        if mode[b] != 3.0:
            continue
        g = lo + b
        x, y = X[0, b], X[1, b]
        c, s = math.cos(X[2 + n, b]), math.sin(X[2 + n, b])
        for i in range(n, 0, -1):
            th_prev = X[1 + i, b]
            cp, sp = math.cos(th_prev), math.sin(th_prev)
            x += GT[i - 1, 0, g] * c + GT[i - 1, 1, g] * cp
            y += GT[i - 1, 0, g] * s + GT[i - 1, 1, g] * sp
            c, s = cp, sp
        cw[b], cu[b] = approach_from_pose(
            x,
            y,
            X[2, b],
            PL[LP_XD, b],
            PL[LP_YD, b],
            PL[LP_THD, b],
            PL[LP_CG, b],
            PL[LP_SG, b],
            SD[b, SAFE_RADIUS],
            SD[b, SAFE_LOOKAHEAD],
            SD[b, SAFE_ACCEL],
            SD[b, SAFE_STEER_RATE],
            spd[b],
            aw[b],
            au[b],
            dt,
        )


@jit_lanes
def last_velocity_lanes(X, mode, cw, cu, GT, lo, ZERO, OUT, w, u, nl, TRIG, known, wl, ul):
    """:func:`ntrailer.model.vehicle.last_velocity` of the approach's ``cw, cu`` into ``wl, ul``.

    Only in the lanes of mode 3 (:func:`lane_modes`); with ``known``, ``TRIG`` holds the
    joints' trigonometry (:func:`tractor_lanes`); ``ZERO`` zeros, ``OUT, w, u`` are scratch.
    """
    rate_lanes(X, cw, cu, GT, lo, ZERO, ZERO, OUT, w, u, nl, TRIG, known)
    m = X.shape[0]
    for b in range(nl):
        s, c = sincos(X[m - 1, b])
        own = mode[b] == LANE_APPROACH
        wl[b] = OUT[m - 1, b] if own else wl[b]
        ul[b] = OUT[0, b] * c + OUT[1, b] * s if own else ul[b]


@jit_lanes
def command_lanes(mode, w, u, cw, cu, aw, au, LIM, dt, nl):
    """The lanes' tractor input, in place on ``aw, au`` (the previous one): see :func:`lane_modes`.

    Through :func:`ntrailer.model.limits.limit`: the inverse chain's ``w, u`` (mode 1, with
    the park's bounds ``LIM[LL_PARK_WMAX], LIM[LL_PARK_UMAX]``), ``(0, 0)`` (2) or the approach's ``cw, cu`` (3);
    ``step_into``'s ``cw, cu`` as they are (0). ``w, u`` become the commands before the
    limits.
    """
    for b in range(nl):
        md = mode[b]
        chain = md == LANE_CHAIN
        w0 = w[b] if chain else (cw[b] if md == LANE_APPROACH else 0.0)
        u0 = u[b] if chain else (cu[b] if md == LANE_APPROACH else 0.0)
        lw, lu = limit(
            w0,
            u0,
            aw[b],
            au[b],
            LIM[LL_PARK_WMAX, b] if chain else LIM[LL_WMAX, b],
            LIM[LL_PARK_UMAX, b] if chain else LIM[LL_UMAX, b],
            LIM[LL_DWMAX, b],
            LIM[LL_DUMAX, b],
            LIM[LL_SCALE, b] == 1.0,
            dt,
        )
        w[b], u[b] = w0, u0
        aw[b] = lw if md != 0.0 else cw[b]
        au[b] = lu if md != 0.0 else cu[b]


@jit
def keep_state(S, mode, w, u, aw, au, wl, ul, nl):
    """Write what :func:`ntrailer.control.controller.step_into` writes in the lanes' own steps.

    ``w, u`` the commands before the limits, ``aw, au`` after them, ``wl, ul`` the last
    trailer's (zeros for the stop); the slip estimates of estimator ``none`` are zeros.
    """
    for b in range(nl):
        if mode[b] == LANE_STEP_INTO:
            continue
        stop = mode[b] == LANE_STOP
        S[b, S_K] += 1.0
        S[b, S_DW], S[b, S_DU] = 0.0, 0.0
        S[b, S_RAWW], S[b, S_RAWU] = 0.0, 0.0
        S[b, S_WANTW], S[b, S_WANTU] = w[b], u[b]
        S[b, S_OUTW], S[b, S_OUTU] = aw[b], au[b]
        S[b, S_WN] = 0.0 if stop else wl[b]
        S[b, S_UN] = 0.0 if stop else ul[b]


@jit
def start_lane(A, MB, OFF, b, q0, acc):
    """:func:`ntrailer.engine.metrics.start` of lane ``b``'s accumulators (``acc``: scratch)."""
    n = MB.shape[0]
    mb1, off1 = np.empty(n), np.empty(n)
    mt.start(acc, mb1, off1, q0)
    for j in range(ACC_SIZE):
        A[j, b] = acc[j]
    for i in range(n):
        OFF[i, b] = off1[i]
        MB[i, b] = mb1[i]


@jit_lanes
def law_lanes(X, PL, E, wl, ul, nl):
    """The law of every lane (``PL``: :data:`PL_ROWS` rows of lane parameters) to ``wl, ul``.

    :func:`ntrailer.control.law.to_goal_frame` and :func:`ntrailer.control.law.law` themselves,
    in a loop that LLVM vectorises (both are branch-free and inlined); ``- 0.0`` is
    :func:`ntrailer.control.controller.step_into`'s estimate of estimator ``none``. Each lane's
    goal frame ``(x, y, θ)`` goes to ``E`` (3, nl), for the strategies' decisions.
    """
    m = X.shape[0]
    for b in range(nl):
        ex, ey, eth = to_goal_frame(
            X[0, b],
            X[1, b],
            X[m - 1, b],
            PL[LP_XD, b],
            PL[LP_YD, b],
            PL[LP_THD, b],
            PL[LP_CG, b],
            PL[LP_SG, b],
        )
        E[GF_X, b], E[GF_Y, b], E[GF_THETA, b] = ex, ey, eth
        cw, cu = law(PL[LP_LAW, b], ex, ey, eth, PL[LP_AU, b], PL[LP_AW, b])
        wl[b] = cw - 0.0
        ul[b] = cu - 0.0


@jit_lanes
def account_lanes(A, MB, OFF, X, k, t, GL, BM, nl):
    """:func:`ntrailer.engine.metrics.sample_lanes`, compiled on its own (no division checks)."""
    sample_lanes(A, MB, OFF, X, k, t, GL, BM, nl)


@jit_lanes
def applied_and_copy(A, aw, au, X, XP, nl):
    """:func:`ntrailer.engine.metrics.applied_lanes`, and ``X`` copied to ``XP`` (before the step)."""
    applied_lanes(A, aw, au, nl)
    x, xp = X.reshape(-1), XP.reshape(-1)
    for j in range(x.shape[0]):
        xp[j] = x[j]


@jit_lanes
def any_bad(X, BAD, alive, nl):
    """:func:`ntrailer.engine.metrics.bad_lanes`; whether a live lane has failed."""
    bad_lanes(X, BAD, nl)
    s = 0.0
    for b in range(nl):
        s += BAD[b] if alive[b] else 0.0
    return s > 0.0


PL_ROWS = LP_SIZE
"""Rows of a block's lane parameters (:data:`ntrailer.control.layout.LANE_PARAMETERS`)."""


@jit
def end_stopped(A, MB, X, alive, stop_on_jackknife, S, lo, goal, dt, rows, max_beta, final, acc):
    """End every live lane that stops on a jackknife and has had one; how many it ended.

    Its summary's status becomes "stopped" (:func:`ntrailer.engine.metrics.stop`), and its row is
    written from its state ``X`` with the park time ``S[b, S_PTIME]``.
    """
    ended = 0
    for b in range(alive.shape[0]):
        v = lo + b
        if alive[b] and stop_on_jackknife[v] and not np.isnan(A[ACC_JK_T, b]):
            A[ACC_STATUS, b] = STATUS_STOPPED_ON_JACKKNIFE  # metrics.stop
            park = S[b, S_PTIME]
            finish_lane(A, MB, b, X[:, b], v, goal, dt, park, rows, max_beta, final, acc)
            alive[b] = False
            ended += 1
    return ended


@jit
def end_failed(A, MB, X, XP, BAD, alive, S, lo, goal, t, dt, rows, max_beta, final, acc):
    """End every live lane that :func:`any_bad` marked in ``BAD``; how many it ended.

    Its summary gets the status and failure time of :func:`ntrailer.engine.metrics.check_state`
    on its state after the sample (``X``); its row is written from the state before
    (``XP``), with the park time ``S[b, S_PTIME]``, as the scalar engine's.
    """
    ended = 0
    for b in range(alive.shape[0]):
        if alive[b] and BAD[b] != 0.0:
            for j in range(ACC_SIZE):
                acc[j] = A[j, b]
            mt.check_state(acc, X[:, b].copy(), t + dt)
            A[ACC_STATUS, b], A[ACC_FAIL_T, b] = acc[ACC_STATUS], acc[ACC_FAIL_T]
            park = S[b, S_PTIME]
            finish_lane(A, MB, b, XP[:, b], lo + b, goal, dt, park, rows, max_beta, final, acc)
            alive[b] = False
            ended += 1
    return ended


@jit
def finish_lane(A, MB, b, q, v, goal, dt, park_time, rows, max_beta, final, acc):
    """Write lane ``b``'s (vehicle ``v``'s) metrics row, largest joint angles and final state ``q``."""
    for j in range(ACC_SIZE):
        acc[j] = A[j, b]
    mt.finish(acc, q, goal[v], dt, park_time, rows[v])
    for i in range(MB.shape[0]):
        max_beta[v, i] = MB[i, b]
    for i in range(q.shape[0]):
        final[v, i] = q[i]


@jit_lanes
def copy_lanes(w, u, aw, au, nl):
    """The lanes' commands ``w, u`` as the applied input ``aw, au`` (a block without limits)."""
    for b in range(nl):
        aw[b], au[b] = w[b], u[b]


run_law_block = variant(run_block, "law", FALLBACK=False, LAW_ALONE=True)
""":func:`run_block` for a block of the paper's law alone (:func:`law_alone`): every lane's
step is the law of :func:`law_lanes` through the inverse chain, then the limits if a
lane has some; numba drops the strategies' phases, the approach, ``step_into`` and the
controller state (:data:`LAW_ALONE`), so every part of the step is a loop over the lanes."""

run_lane_stepped_block = variant(run_block, "lane_stepped", FALLBACK=False)
""":func:`run_block` for a block whose every lane the lanes' own step runs
(:func:`steps_in_lanes`: the paper's law, ``safe`` and ``dock`` with estimator ``none``, closed
loop, a differential-drive tractor, no planner): the same code with :data:`FALLBACK`
false, so that numba drops the calls of :func:`ntrailer.control.controller.step_into` and of
the follower's accounting, and a first sweep of such a strategy does not compile them
(the whole controller step, about 9 s)."""

r"""The whole control stack as one component: law, estimator, filter, strategy, limits.

A controller turns a measured state into a tractor command, sample by sample. It
is written once, as compiled scalar functions, and every path calls it: a user's
own real-time loop (:class:`Controller`), :func:`ntrailer.simulate` and
:func:`ntrailer.engine.batch.simulate_batch` (:mod:`ntrailer.engine.scalar`).

Its state is explicit, as in drake's Context and Gymnasium's functional API:

>>> import ntrailer as nt
>>> params = nt.control.controller.params(nt.RunConfig(slip="paper", estimator="model"))
>>> state = nt.control.controller.init(params, params.q0)
>>> command, state, info = nt.control.controller.step(params, state, 0.0, params.q0)
>>> [round(v, 9) for v in command], info["phase"]
([-0.070778691, -7.5], 'park')

One step, at sample ``k`` and time ``t``, with the measured state ``q(k)``
(``docs/controller.md`` has the details, the state vector and the parameters):

0. (:func:`step` and :class:`Controller`) checks the measurement and moves each
   heading by the multiple of 2π that brings it within π of the previous
   measurement's, so that a sensor's yaw wrapped to ``(-π, π]`` reads as the
   continuous heading;
1. records the tractor input actually applied over the previous sample
   (``applied``; by default the controller's own last command);
2. estimates the slip from the previous measurement (``paper``: eqs. 17-19, against
   the last trailer's command of then; ``model``: a one-sample prediction under the
   tractor input applied then, :mod:`ntrailer.model.slip`), pairing each measurement with
   the sample that moved the plant into it when the measurement is ``delay``
   samples old, and filters the ``model`` estimate with bandwidth ``k_z``:
   ``δ̂ ← δ̂ + (1 - e^{-k_z Δt})(δ̂_raw - δ̂)``;
3. decides the strategy's phase (:mod:`ntrailer.control.strategy`);
4. computes the last trailer's command ``v_n = law(q) - δ̂`` (eqs. 16, 21) and the
   tractor command ``v_0 = J_1⁻¹ ⋯ J_n⁻¹ v_n`` (eq. 9), or the approach's input;
5. applies the actuator and rate limits (:mod:`ntrailer.model.limits`).

Units: SI, angles in radians. State order ``q = (x_n, y_n, θ_0 … θ_n)``;
velocities ``(ω, u)``, angular first.

Why one module, over 800 lines: the controller's step, its measurement gate and
:class:`Controller` are written once, beside the compiled functions that the step calls,
so that a user's loop and the engines run the same code; a quarter of it is
documentation.
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field, replace
from functools import cached_property
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .._jit import jit, variant
from ..config.run import CONTROLLER_KEYS, RunConfig
from ..engine.metrics import STATE_LIMIT
from ..errors import InputError
from ..model.limits import car_like, limit
from ..model.slip import ESTIMATOR_CODES, estimate_model_into, paper_estimate
from ..model.vehicle import last_velocity, tractor_input
from ..plants.kinematic import advance
from ._offsets import (
    DOCKING_ACCEL,
    DOCKING_DECEL,
    DOCKING_SIZE,
    DOCKING_SPEED,
    ESTIMATOR_NONE,
    ESTIMATOR_PAPER,
    P_AU,
    P_AW,
    P_CAR,
    P_CG,
    P_DELAY,
    P_DOCK,
    P_DROPOUT_MAX,
    P_DT,
    P_DUMAX,
    P_DWMAX,
    P_ELL,
    P_EST,
    P_GATE_ANGLE,
    P_GATE_POSITION,
    P_KZ,
    P_KZG,
    P_LAW,
    P_N,
    P_OLU,
    P_OLW,
    P_OPEN,
    P_PHIMAX,
    P_PHIRATE,
    P_PKU,
    P_PKW,
    P_PLAN,
    P_PLANH,
    P_PLANK,
    P_REV,
    P_SAFE,
    P_SCALE,
    P_SG,
    P_SIZE,
    P_STOPDU,
    P_STOPDW,
    P_STRAT,
    P_SUB,
    P_THD,
    P_TRACK,
    P_UMAX,
    P_WMAX,
    P_XD,
    P_YD,
    PHASE_APPROACH,
    PHASE_FORWARD,
    PHASE_PARK,
    PHASE_PLAN,
    PHASE_REVERSE,
    PHASE_STOP,
    PHASE_UNDECIDED,
    S_AGE,
    S_DU,
    S_DW,
    S_INNOVA,
    S_INNOVP,
    S_K,
    S_KGATE,
    S_MEAS,
    S_NCONF,
    S_NDROP,
    S_NPRED,
    S_NREJ,
    S_NSTOP,
    S_OUTU,
    S_OUTW,
    S_PHASE,
    S_PHI,
    S_PTIME,
    S_QPREV,
    S_RAWU,
    S_RAWW,
    S_REJ,
    S_SHORT,
    S_STEP,
    S_TLAST,
    S_TMEAS,
    S_TPRED,
    S_UN,
    S_WANTU,
    S_WANTW,
    S_WN,
    SAFE_SIZE,
    STRATEGY_DOCK,
    STRATEGY_FOLLOW,
    STRATEGY_PAPER,
    STRATEGY_SAFE,
)
from .law import LAW_CODES, law, to_goal_frame, wrap_angle
from .layout import STATE, NamedView, parameters
from .strategy import (
    PHASES,
    STRATEGIES,
    DockStrategy,
    SafeStrategy,
    approach,
    dock_phase_after,
    follow_frame,
    follow_segment,
    follow_table,
    follow_tractor,
    phase_after,
    pose_of_tractor,
    reverse_command,
    reverse_gains,
    stop_resumes,
)

__all__ = ["Controller", "ControllerParams", "init", "params", "step"]

FloatArray = NDArray[np.float64]

# --- the parameter vector P and the state vector S: declared in ntrailer.control.layout -------
# (the offsets P_..., S_... and the codes come from the generated ntrailer.control._offsets)
PLAN_DOCKED = 0.01  # m, and PLAN_DOCKED rad: the plan ended docked; else the dock stages
PLAN_LOST = 0.1  # m, and 3 PLAN_LOST rad: off the plan by this, the dock stages instead
STAGE_DECAYS = 5.0  # the LQ reverse stages this many of its slowest decay lengths out

# --- the scratch vector W (offsets in units of m = n + 3) --------------------------------
# [0, 6m): RK4 work; [6m, 9m): the model estimator's three predictions; [9m, 10m): a
# buffer; [10m, 10m + 12): slip parameters (zero, unit ω, unit u); then cos β_i, sin β_i.


def work_size(n: int) -> int:
    """Length of the scratch vector of the step for ``n`` trailers."""
    return 10 * (n + 3) + 12 + 2 * n


@jit
def trig_offset(m: int) -> int:
    """Where ``cos β_i`` (then ``sin β_i``) of the last inverse chain are in the scratch."""
    return 10 * m + 12


def state_size(n: int, delay: int) -> int:
    """Length of the controller state for ``n`` trailers and a ``delay`` (samples).

    The last entry is the follower's path segment (strategy ``follow``); before it, the
    gate's two vectors (:func:`gate_offset`; :data:`ntrailer.control.layout.STATE`).
    """
    return STATE.size(n=n, delay=delay)


@jit
def gate_offset(S: FloatArray, m: int) -> int:
    """Where the gate's estimate ``q̂`` is in the state (then the last raw measurement)."""
    return S.shape[0] - 1 - 2 * m


@jit
def init_into(P: FloatArray, q0: FloatArray, S: FloatArray) -> None:
    """Fill ``S`` with the state of a controller that starts at ``q0`` (compiled)."""
    m = q0.shape[0]
    n = m - 3
    for i in range(S.shape[0]):
        S[i] = 0.0
    staged = P[P_STRAT] != STRATEGY_PAPER  # safe and dock decide their phase at the first sample
    S[S_PHASE] = PHASE_UNDECIDED if staged else PHASE_PARK
    S[S_PTIME] = np.nan if staged else 0.0
    for i in range(m):
        S[S_QPREV + i] = q0[i]
    S[S_KGATE] = -1.0
    qe = gate_offset(S, m)
    for i in range(m):  # the gate's estimate and last measurement: the start
        S[qe + i] = q0[i]
        S[qe + m + i] = q0[i]
    off = S_QPREV + m
    for i in range(n):
        b0 = q0[2 + i] - q0[3 + i]
        # the same multiple of 2 pi that the metrics remove (ntrailer.engine.metrics.start)
        S[off + i] = b0 - wrap_angle(b0)


# --- the measurement gate (issue 24; docs/faults.md) -----------------------------------
MEASUREMENT = ("measured", "predicted", "stopped: sensor dropout")
"""The measurement status of a step by code (``S[S_MEAS]``): every entry measured and
accepted; some or all entries predicted (missing or rejected); predicted for longer
than ``dropout_max``, so the train is brought to a controlled stop."""
JUMP_CONFIRM = 5
"""Consecutive rejected samples, each within the gate of the one before, after which
the gate accepts them: the vehicle really moved (relocalised, or the prediction drifted
over a long dropout)."""
TIME_SNAP = 1e-9  # s: an elapsed time within this of dt is dt (rounding of k dt)
RATE_SPAN = 2.0  # the rate limits allow at most this many dt of change after a gap
STOP_DECEL = 1.0  # m/s^2: the controlled stop's deceleration without du_max
VIRTUAL_PHI_MAX = 1.4  # rad: the steering of a planned manoeuvre's virtual car at most
STOP_TURN = 2.0  # rad/s^2: how fast a turn in place stops without dw_max
PREDICT_ALWAYS = False
"""Whether :func:`gate_into` predicts at every sample (the pure :func:`step`, whose
``info["innovation"]`` is then exact), or only when :func:`within_gate` cannot accept
the sample without the prediction (:class:`Controller`, the engines): the same
verdicts, the same bits, without an RK4 step per sample (``docs/faults.md``)."""
BOUND_MARGIN = 1e-9
"""The relative margin of :func:`within_gate`'s bound (and ``BOUND_MARGIN`` times the
entries' own size as an absolute one): it covers the rounding of the prediction and of
the distances, many orders of magnitude below it."""


BOUND_SUBSTEPS = 8
"""At most this many RK4 steps in a prediction are bounded (:func:`within_gate`); a longer
one (a gap of many samples) is predicted."""


@jit
def stage_rate_bounds(
    G: FloatArray,
    S: FloatArray,
    qe: int,
    aw: float,
    au: float,
    W: FloatArray,
    dev: int,
    prev: int,
    tau: float,
    cur: int,
) -> None:
    """Bounds on the model's rates at any state an RK4 stage can reach (compiled; eqs. 1-5).

    The stage's state is the gate's estimate ``q̂`` (``S[qe:]``) moved by at most
    ``W[dev + j]`` (the substep's start) plus ``tau`` times the previous stage's bounds
    ``W[prev + j]`` in each heading ``θ_j`` (``tau = 0``: the substep's first stage;
    ``cur`` must not be ``prev``).
    So each joint angle ``β_i = θ_{i-1} - θ_i`` is within the sum ``δ_i`` of the two of
    ``β̂_i``, and ``|sin β_i| <= min(1, |β̂_i| + δ_i)``, ``|cos β_i| <= 1`` in the
    recurrence of eq. 5 give ``|ω_i| <= |G_i2| |ω_{i-1}| + |G_i3| s_i |u_{i-1}|``,
    ``|u_i| <= |G_i4| s_i |ω_{i-1}| + |u_{i-1}|`` from ``(|aw|, |au|)``. Written to
    ``W[cur + j]``: the bound on ``θ̇_j`` (the last trailer's plus ``|δ̂_ω|``), then
    on the last trailer's speed (plus ``|δ̂_u|``) at ``W[cur + n + 1]``.
    """
    n = G.shape[0]
    w, u = abs(aw), abs(au)
    W[cur] = w
    for i in range(n):
        d = W[dev + i] + W[dev + i + 1]
        if tau != 0.0:  # (else W[prev:] is not read: the first stage has none before it)
            d += tau * (W[prev + i] + W[prev + i + 1])
        sb = min(1.0, abs(S[qe + 2 + i] - S[qe + 3 + i]) + d)
        w, u = abs(G[i, 2]) * w + abs(G[i, 3]) * sb * u, abs(G[i, 4]) * sb * w + u
        W[cur + i + 1] = w
    W[cur + n] = w + abs(S[S_DW])
    W[cur + n + 1] = u + abs(S[S_DU])


@jit
def within_gate(
    P: FloatArray,
    G: FloatArray,
    S: FloatArray,
    W: FloatArray,
    qm: FloatArray,
    step: float,
    aw: float,
    au: float,
) -> tuple[bool, float, float]:
    """Whether every entry of ``qm`` is within the gate of the prediction, without it (compiled).

    The prediction (:func:`judge_into`) moves the gate's estimate ``q̂`` by RK4 steps
    under the input ``(aw, au)`` and the slip estimate; each step adds ``h/6`` of its
    four stages' rates, ``k_1 + 2 k_2 + 2 k_3 + k_4``, each at a state near ``q̂``.
    :func:`stage_rate_bounds` bounds every stage's rates, stage after stage, from how far
    that stage can have moved; their weighted sum bounds how far the prediction is from
    ``q̂``, heading by heading and in position. By the triangle inequality a measurement
    whose distance from ``q̂`` plus that bound is within the gate is within the gate of
    the prediction: the gate's verdict is "accepted" for every entry, without computing
    the prediction. The distances are bounded too, to save their cost (``|Δx| + |Δy|``
    for the position's, ``|Δθ_j|`` unwrapped for a heading's), and every bound grows by
    :data:`BOUND_MARGIN` for rounding. A missing entry, one the bound cannot clear or a
    prediction of more than :data:`BOUND_SUBSTEPS` RK4 steps returns False (the gate
    then predicts). Scratch: ``W[6m:10m]``, the prediction's and the verdicts' area.

    Returns
    -------
    (accepted, position, heading) : (bool, float, float)
        Whether every entry is accepted, and the bounds on the position's and the worst
        heading's innovation (m, rad).
    """
    m = qm.shape[0]
    n = m - 3
    qe = gate_offset(S, m)
    dt = P[P_DT]
    nsub = int(P[P_SUB]) * min(max(1, int(math.ceil(step / dt - 1e-9))), 100)
    if nsub > BOUND_SUBSTEPS:
        return False, 0.0, 0.0
    h = step / nsub
    # the deviation so far, the stages' weighted sum, two stages' bounds (n + 2 each)
    dev, tot, ka, kb = 6 * m, 7 * m, 8 * m, 9 * m
    for j in range(n + 2):
        W[dev + j] = 0.0
    for _ in range(nsub):
        stage_rate_bounds(G, S, qe, aw, au, W, dev, ka, 0.0, ka)  # k_1, at the start
        for j in range(n + 2):
            W[tot + j] = W[ka + j]
        stage_rate_bounds(G, S, qe, aw, au, W, dev, ka, 0.5 * h, kb)  # k_2, at h/2 k_1
        for j in range(n + 2):
            W[tot + j] += 2.0 * W[kb + j]
        stage_rate_bounds(G, S, qe, aw, au, W, dev, kb, 0.5 * h, ka)  # k_3, at h/2 k_2
        for j in range(n + 2):
            W[tot + j] += 2.0 * W[ka + j]
        stage_rate_bounds(G, S, qe, aw, au, W, dev, ka, h, kb)  # k_4, at h k_3
        for j in range(n + 2):
            W[dev + j] += h / 6.0 * (W[tot + j] + W[kb + j])
    gm, ga = P[P_GATE_POSITION], P[P_GATE_ANGLE]
    grow = 1.0 + BOUND_MARGIN
    worst = 0.0
    for j in range(n + 1):  # the headings θ_0 .. θ_n (|wrap(a)| <= |a|: not wrapped)
        d = abs(qm[2 + j] - S[qe + 2 + j]) + grow * W[dev + j]
        d += BOUND_MARGIN * (1.0 + abs(qm[2 + j]) + abs(S[qe + 2 + j]))
        if not d <= ga:  # (a NaN entry fails too)
            return False, 0.0, 0.0
        worst = max(worst, d)
    d = abs(qm[0] - S[qe]) + abs(qm[1] - S[qe + 1]) + grow * W[dev + n + 1]  # >= hypot
    d += BOUND_MARGIN * (1.0 + abs(qm[0]) + abs(qm[1]) + abs(S[qe]) + abs(S[qe + 1]))
    if not d <= gm:
        return False, 0.0, 0.0
    return True, d, worst


@jit
def judge_into(
    P: FloatArray,
    G: FloatArray,
    S: FloatArray,
    W: FloatArray,
    t: float,
    qm: FloatArray,
    aw: float,
    au: float,
    step: float,
) -> tuple[int, int, bool]:
    """The gate's prediction and verdicts, its missing and rejected entries replaced (compiled).

    :func:`gate_into`'s steps 2-4 (``docs/faults.md``): ``q̂`` advanced over ``step``
    (s) under ``(aw, au)`` and the slip estimate into ``W[6m:7m]``, each entry's
    verdict (``W[9m:10m]``: 0 accepted, 1 missing, 2 rejected), a true jump after
    :data:`JUMP_CONFIRM` consistent samples, and the last raw measurement in ``S``.
    Returns the entries replaced by the prediction, the entries rejected and whether
    the rejected ones were taken as a true jump.
    """
    m = qm.shape[0]
    zero = m - m
    dt = P[P_DT]
    qe = gate_offset(S, m)
    qc = qe + m
    nrep, nrej = 0, 0
    jumped = False
    # the prediction q̂(t) into W[6m:7m] (the estimator's area, free until step 2)
    u = 10 * m
    W[u], W[u + 1], W[u + 2], W[u + 3] = S[S_DW], S[S_DU], 0.0, 0.0
    sub = int(P[P_SUB])
    nsub = sub * min(max(1, int(math.ceil(step / dt - 1e-9))), 100)
    no_table = np.zeros((1, 3, 2))
    advance(
        S,
        qe,
        t - step,
        aw,
        au,
        G,
        zero + 2,
        W,
        u,
        no_table,
        zero,
        nsub,
        step / nsub,
        W,
        W,
        6 * m,
        zero > 0,
        W,
        trig_offset(m),
    )
    pr = 6 * m
    gm, ga = P[P_GATE_POSITION], P[P_GATE_ANGLE]
    # the verdict per entry into W[9m:10m]: 0 accepted, 1 missing, 2 rejected
    v = 9 * m
    for i in range(m):
        W[v + i] = 1.0 if qm[i] != qm[i] else 0.0
    dpos = 0.0
    if W[v] + W[v + 1] > 0.0:  # a position fix is both coordinates or neither
        W[v], W[v + 1] = 1.0, 1.0
    else:
        dpos = math.hypot(qm[0] - W[pr], qm[1] - W[pr + 1])
        if dpos > gm:
            W[v], W[v + 1] = 2.0, 2.0
    S[S_INNOVP], S[S_INNOVA] = dpos, 0.0  # what the gate saw (0 for a missing entry)
    for i in range(2, m):
        if W[v + i] == 0.0:
            d = abs(wrap_angle(qm[i] - W[pr + i]))
            S[S_INNOVA] = max(S[S_INNOVA], d)
            if d > ga:
                W[v + i] = 2.0
    consistent = True  # every rejected entry within the gate of the last measurement
    for i in range(m):
        if W[v + i] == 2.0:
            nrej += 1
            if i >= 2 and abs(wrap_angle(qm[i] - S[qc + i])) > ga:
                consistent = False
    if W[v] == 2.0 and math.hypot(qm[0] - S[qc], qm[1] - S[qc + 1]) > gm:
        consistent = False
    if nrej == 0:
        S[S_NCONF] = 0.0
    else:
        S[S_NCONF] = S[S_NCONF] + 1.0 if consistent else 1.0
        if S[S_NCONF] >= JUMP_CONFIRM:  # a true jump: take it (the age runs on)
            S[S_NCONF] = 0.0
            nrej = 0
            jumped = True
            for i in range(m):
                if W[v + i] == 2.0:
                    W[v + i] = 0.0
    for i in range(m):
        S[qc + i] = W[pr + i] if W[v + i] == 1.0 else qm[i]  # the raw one, or q̂
        if W[v + i] != 0.0:
            nrep += 1
            qm[i] = W[pr + i]
    if nrej > 0:
        S[S_NREJ] += 1.0
    return nrep, nrej, jumped


@jit
def gate_into(
    P: FloatArray,
    G: FloatArray,
    S: FloatArray,
    W: FloatArray,
    t: float,
    qm: FloatArray,
    aw: float,
    au: float,
) -> tuple[float, bool]:
    """Gate the measurement ``qm`` against the model's prediction, in place (compiled).

    The prediction is the gate's last estimate ``q̂`` (in ``S``) advanced by the
    model (:func:`ntrailer.plants.kinematic.advance`, the plant's own RK4 step) over the real
    elapsed time under the input applied ``(aw, au)`` and the slip estimate
    (:func:`judge_into`); it is computed only when :func:`within_gate` cannot show
    every entry within the gate of it without (unless :data:`PREDICT_ALWAYS`). A missing
    entry (NaN), a position further than ``P[P_GATE_POSITION]`` from the prediction or a heading
    further than ``P[P_GATE_ANGLE]`` is replaced by the prediction, unless it is the
    :data:`JUMP_CONFIRM`-th consistent rejected sample in a row (then accepted). The
    status (:data:`MEASUREMENT`), the age and the counters go to ``S``. At the first
    step, or after steps the gate did not see (the lane engine's own), every measured
    entry is accepted. Returns the elapsed time (s; exactly ``dt`` within
    :data:`TIME_SNAP`) and whether the estimators may use this sample (measured, after
    a measured sample, no gap beyond ``dropout_max``). A measurement that is accepted
    whole leaves ``qm`` bit for bit.
    """
    m = qm.shape[0]
    dt = P[P_DT]
    k = int(S[S_K])
    qe = gate_offset(S, m)
    qc = qe + m
    continuous = k > 0 and S[S_KGATE] == k - 1
    prev = S[S_MEAS] if continuous else 0.0
    step = dt
    if continuous:
        step = t - S[S_TLAST]
        if abs(step - dt) <= TIME_SNAP:
            step = dt
    S[S_KGATE] = k
    S[S_TLAST] = t
    nrep, nrej = 0, 0  # entries replaced by the prediction, entries rejected
    jumped = False  # rejected entries taken as a true jump this step
    if not continuous:  # nothing to predict from: the start (or the last state) stands in
        S[S_NCONF] = 0.0
        for i in range(m):
            if qm[i] != qm[i]:
                qm[i] = S[qe + i]
                nrep += 1
            S[qc + i] = qm[i]
    else:
        # the input that moved the plant into this measurement: with a delay D, the
        # one applied at sample k - 1 - D (in the ring; at rest before it)
        D = int(P[P_DELAY])
        if D > 0:
            aw, au = 0.0, 0.0
            if k - 1 - D >= 0:
                at = S_QPREV + 2 * m - 3 + 4 * (k % (D + 1))  # the ring's slot k - 1 - D
                aw, au = S[at], S[at + 1]
        fast, bound_p, bound_a = False, 0.0, 0.0
        if PREDICT_ALWAYS:
            pass
        elif P[P_GATE_POSITION] == math.inf and P[P_GATE_ANGLE] == math.inf:
            fast, bound_p, bound_a = True, math.inf, math.inf  # open: every entry passes,
            for i in range(m):  # none predicted unless missing
                if qm[i] != qm[i]:
                    fast = False
        else:
            fast, bound_p, bound_a = within_gate(P, G, S, W, qm, step, aw, au)
        if fast:  # within the gate of any prediction: every entry accepted, none predicted
            S[S_NCONF] = 0.0
            S[S_INNOVP], S[S_INNOVA] = bound_p, bound_a  # (bounds on the innovations)
            for i in range(m):
                S[qc + i] = qm[i]
        else:  # the prediction, the verdicts, a true jump
            nrep, nrej, jumped = judge_into(P, G, S, W, t, qm, aw, au, step)
    # measured whole, and consistent with the model: a jump is trusted from the next
    # sample that agrees with it (a sensor that keeps disagreeing ends in the stop)
    full = nrep == 0 and not jumped
    if full or not continuous:  # (the first step's age counts from it)
        S[S_TMEAS] = t
    age = t - S[S_TMEAS]
    mode = 0.0 if full else (2.0 if age > P[P_DROPOUT_MAX] else 1.0)
    gap = continuous and step > P[P_DROPOUT_MAX]  # no sample for too long: a dropout too
    if mode != 0.0 or gap:
        S[S_NPRED] += 1.0
        S[S_TPRED] += step
    if (mode != 0.0 and prev == 0.0) or gap:
        S[S_NDROP] += 1.0
    if mode == 2.0 and prev != 2.0:
        S[S_NSTOP] += 1.0
    S[S_MEAS], S[S_AGE], S[S_REJ], S[S_STEP] = mode, age, nrej, step
    for i in range(m):
        S[qe + i] = qm[i]
    return step, mode == 0.0 and prev == 0.0 and not gap


@jit
def stop_factor(w0: float, u0: float, aw: float, au: float, P: FloatArray, dt: float) -> float:
    """The factor that brings the command ``(w0, u0)`` within the controlled stop (compiled).

    The stop lets ``|u_0|`` fall from the applied ``|au|`` by ``P[P_STOPDU] dt``
    (``du_max``, or :data:`STOP_DECEL`) a sample, and scales the law's whole command
    (on the prediction) down to it: the command keeps the curvature ``ω_0 / u_0`` the
    law asks for, so the law still holds the joints while the train slows, and the
    steering moves only as the law and the rate limits let it.
    """
    if u0 == 0.0:
        return 1.0
    cap = max(abs(au) - P[P_STOPDU] * dt, 0.0)
    return min(1.0, cap / abs(u0))


@jit
def joint_bend(qm: FloatArray, S: FloatArray, offsets: int, n: int) -> float:
    """The largest ``|β_i|`` of the measurement, less the start's multiples of 2π (rad)."""
    bmax = 0.0
    for i in range(n):
        bb = abs(qm[2 + i] - qm[3 + i] - S[offsets + i])
        if bb > bmax:
            bmax = bb
    return bmax


@jit
def staged_phase(
    phase: int,
    strategy: int,
    ex: float,
    ey: float,
    eth: float,
    bmax: float,
    planned: bool,
    params: FloatArray,
    safe_at: int,
    dock_at: int,
    t: float,
    dt: float,
    S: FloatArray,
    state_at: int,
) -> int:
    """The phase of a staged strategy after this sample: step 3 of :func:`step_into`.

    ``safe`` (until it parks) by :func:`~ntrailer.control.strategy.phase_after`, ``dock``
    (outside its stop and its plan) by :func:`~ntrailer.control.strategy.dock_phase_after`,
    with the last trailer at ``(ex, ey, eth)`` in the goal frame (eq. 10) and the
    largest joint angle ``bmax`` (:func:`joint_bend`); the strategies' parameters at
    ``params[safe_at:]`` and ``params[dock_at:]``. A final manoeuvre that begins (park,
    reverse) sets the park time ``S[state_at + S_PTIME] = t``; an unplanned dock's stop
    may resume its reverse (:func:`~ntrailer.control.strategy.stop_resumes`,
    ``S[state_at + S_SHORT]``). Any other phase is returned as it is. The lanes' own step
    calls it too, on the flat state of a block (``state_at``: a lane's first slot).
    """
    staging = strategy == STRATEGY_DOCK and phase != PHASE_STOP and phase != PHASE_PLAN
    if (strategy == STRATEGY_SAFE and phase != PHASE_PARK) or staging:
        before = phase
        if strategy == STRATEGY_SAFE:
            phase = phase_after(phase, ex, ey, eth, bmax, params, safe_at)
        else:
            phase = dock_phase_after(phase, ex, ey, eth, bmax, params, dock_at)
        if (phase == PHASE_PARK or phase == PHASE_REVERSE) and before != phase:
            S[state_at + S_PTIME] = t  # the final manoeuvre (park, reverse) begins
    elif strategy == STRATEGY_DOCK and phase == PHASE_STOP and not planned:
        resume, S[state_at + S_SHORT] = stop_resumes(ex, S[state_at + S_SHORT], dt)
        if resume:  # a stop taken on a bad measurement: the reverse goes on
            phase = PHASE_REVERSE
            S[state_at + S_SHORT] = 0.0
    return phase


@jit
def step_into(
    P: FloatArray,
    G: FloatArray,
    S: FloatArray,
    W: FloatArray,
    t: float,
    qm: FloatArray,
    aw: float,
    au: float,
    olw: float,
    olu: float,
    T: FloatArray,
) -> tuple[float, float, bool]:
    """One controller step on the state ``S``, in place (compiled; see the module docstring).

    Parameters
    ----------
    P, G : ndarray
        Parameters (:func:`params`) and :attr:`Vehicle.coefficients`.
    S, W : ndarray
        State (changed in place) and scratch (:func:`work_size`).
    t : float
        Time of the sample (s).
    qm : ndarray, shape (n + 3,)
        Measured state.
    aw, au : float
        Tractor input actually applied over the previous sample (rad/s, m/s).
    olw, olu : float
        Open-loop input at this sample, used when ``P[P_OPEN]`` is set.
    T : ndarray, shape (N, C)
        The path of strategy ``follow`` (:func:`ntrailer.control.strategy.follow_table`, C = 5),
        or a planned dock's reference and gains (:func:`ntrailer.planning.planner.reference_table`).

    Returns
    -------
    (omega_0, u_0, known) : (float, float, bool)
        The command after the limits, and whether the scratch holds ``cos β_i,
        sin β_i`` of ``qm`` at :func:`trig_offset` (the inverse chain computed them).
    """
    m = qm.shape[0]
    n = m - 3
    # offsets and codes as run-time ints: numba compiles a callee once per literal value
    # passed to it (``last_velocity(S, S_QPREV, ...)`` beside ``(qm, 0, ...)``: twice)
    zero = m - m
    qprev, safe, track = zero + S_QPREV, zero + P_SAFE, zero + P_TRACK
    # 0. the measurement gate: missing or rejected entries become the prediction, and
    #    dt is the real elapsed time (exactly P[P_DT] on schedule; issue 24)
    dt, fresh = gate_into(P, G, S, W, t, qm, aw, au)
    stopping = S[S_MEAS] == 2.0
    k = int(S[S_K])
    D = int(P[P_DELAY])
    R = D + 1
    ring = S_QPREV + m + n
    offsets = S_QPREV + m
    to = trig_offset(m)
    est = int(P[P_EST])
    # 1. the input applied over the previous sample (the estimators' memory, and the
    #    gate's with a delay)
    if k > 0 and (est != ESTIMATOR_NONE or D > 0):
        slot = 0 if D == 0 else (k - 1) % R
        S[ring + 4 * slot] = aw
        S[ring + 4 * slot + 1] = au
        if est == ESTIMATOR_PAPER:
            # the paper's estimator compares the motion with the last trailer's velocity
            # under the input actually applied (the command, unless a limit cut it)
            wa, ua = last_velocity(S, qprev, aw, au, G, W, 9 * m)
            S[ring + 4 * slot + 2] = wa
            S[ring + 4 * slot + 3] = ua
    # 2. the slip estimate, from the previous measurement and the input that moved
    #    the plant into this one (applied `delay` samples before the previous one)
    raw_w, raw_u = 0.0, 0.0
    j = k - 1 - D
    if k > 0 and est != ESTIMATOR_NONE and j >= 0 and fresh:
        slot = 0 if D == 0 else j % R
        if est == ESTIMATOR_PAPER:
            raw_w, raw_u = paper_estimate(
                qm, 0, S, S_QPREV, m, S[ring + 4 * slot + 2], S[ring + 4 * slot + 3], dt
            )
        else:
            sub = int(P[P_SUB])
            h = dt / sub
            vw, vu = S[ring + 4 * slot], S[ring + 4 * slot + 1]
            t0 = j * dt
            u = 10 * m
            for i in range(12):
                W[u + i] = 0.0
            W[u + 4] = 1.0
            W[u + 9] = 1.0
            no_table = np.zeros((1, 3, 2))  # named profiles only (as the engine's, writable)
            for e in range(3):  # slip-free, unit slip in omega, unit slip in u
                advance(
                    S,
                    qprev,
                    t0,
                    vw,
                    vu,
                    G,
                    zero + 2,  # slip "constant": its parameters at W[u + 4 e:]
                    W,
                    u + 4 * e,
                    no_table,
                    zero,
                    sub,
                    h,
                    W,
                    W,
                    (6 + e) * m,
                    zero > 0,
                    W,
                    to,
                )
            raw_w, raw_u = estimate_model_into(qm, zero, W, 6 * m, 7 * m, 8 * m, m, dt, True)
    g = P[P_KZG]
    if g != 1.0 and dt != P[P_DT]:  # an irregular sample: the filter over its real length
        g = 1.0 - math.exp(-P[P_KZ] * dt)
    if not fresh:  # a predicted sample (or the one after it): the estimate is held
        raw_w, raw_u = S[S_RAWW], S[S_RAWU]
        dh_w, dh_u = S[S_DW], S[S_DU]
    elif g == 1.0:
        dh_w, dh_u = raw_w, raw_u
    else:
        dh_w = S[S_DW] + g * (raw_w - S[S_DW])
        dh_u = S[S_DU] + g * (raw_u - S[S_DU])
    dt = min(dt, RATE_SPAN * P[P_DT])  # the command may change by at most 2 dt's worth
    # 3. the strategy's phase (once parked, it stays)
    ex, ey, eth = to_goal_frame(
        qm[0], qm[1], qm[m - 1], P[P_XD], P[P_YD], P[P_THD], P[P_CG], P[P_SG]
    )
    phase = int(S[S_PHASE])
    strategy = int(P[P_STRAT])
    seg_at = S.shape[0] - 1
    d_left, y_l, th_l, kappa = 0.0, 0.0, 0.0, 0.0
    if strategy == STRATEGY_FOLLOW and phase != PHASE_STOP:
        # the follower: the last trailer's segment, its section, the next section at a cusp
        if phase == PHASE_UNDECIDED:
            S[seg_at] = 0.0
            phase = PHASE_REVERSE if T[0, 3] < 0.0 else PHASE_FORWARD
            S[S_PTIME] = t
        seg = follow_segment(T, int(S[seg_at]), qm[0], qm[1])
        d_left, y_l, th_l, kappa = follow_frame(T, seg, qm[0], qm[1], qm[m - 1])
        if d_left <= 0.0 and abs(S[S_UN]) <= P[P_DOCK + DOCKING_ACCEL] * dt:  # arrived, standing
            last = int(T[seg, 4])
            if last >= T.shape[0] - 1:
                phase = PHASE_STOP
            else:  # a cusp: on along the next section
                seg = last
                phase = PHASE_REVERSE if T[seg, 3] < 0.0 else PHASE_FORWARD
                d_left, y_l, th_l, kappa = follow_frame(T, seg, qm[0], qm[1], qm[m - 1])
        S[seg_at] = seg
    planned = strategy == STRATEGY_DOCK and P[P_PLAN] != 0.0
    if planned and (phase == PHASE_UNDECIDED or phase == PHASE_PLAN):
        if phase == PHASE_UNDECIDED:
            phase = PHASE_PLAN
            S[S_PTIME] = t
        elif plan_lost(qm, P, T, t - S[S_PTIME]):
            # too far off the plan for its linear feedback: stage and reverse
            phase = PHASE_UNDECIDED
        elif t - S[S_PTIME] >= P[P_PLANK] * P[P_PLANH] and abs(S[S_OUTU]) == 0.0:
            # the plan is over and the tractor stands: docked, or stage and reverse
            phase = PHASE_UNDECIDED
            tol = PLAN_DOCKED
            bmax = joint_bend(qm, S, offsets, n)
            if math.hypot(ex, ey) <= tol and abs(eth) <= tol and bmax <= tol:
                phase = PHASE_STOP
    if strategy == STRATEGY_SAFE or strategy == STRATEGY_DOCK:
        bmax = joint_bend(qm, S, offsets, n)
        phase = staged_phase(
            phase, strategy, ex, ey, eth, bmax, planned, P, P_SAFE, P_DOCK, t, dt, S, 0
        )
    # 4. the command: the approach, the law through the inverse chain, or open loop
    known = False
    if phase == PHASE_APPROACH:
        w0, u0 = approach(
            qm,
            zero,
            G,
            P[P_XD],
            P[P_YD],
            P[P_THD],
            P[P_CG],
            P[P_SG],
            P,
            safe,
            P[P_SAFE],
            aw,
            au,
            dt,
        )
        wn, un = last_velocity(qm, zero, w0, u0, G, W, 9 * m)
    elif phase == PHASE_REVERSE and au > 0.0 and S[S_UN] >= 0.0:
        # staged while driving forward: brake along the line, tractor-led, before the
        # last trailer reverses (pulled forward, the joints would fold)
        w0, u0 = approach(
            qm, zero, G, P[P_XD], P[P_YD], P[P_THD], P[P_CG], P[P_SG], P, safe, 0.0, aw, au, dt
        )
        wn, un = last_velocity(qm, zero, w0, u0, G, W, 9 * m)
    elif phase == PHASE_STOP:  # stopped at the goal: hold still
        w0, u0, wn, un = 0.0, 0.0, 0.0, 0.0
    elif phase == PHASE_FORWARD:
        # a forward section: tractor-led along the path (pulled, the joints fold)
        seg = int(S[seg_at])
        x0, y0, th0 = pose_of_tractor(qm, zero, G)
        j = follow_tractor(T, seg, x0, y0)
        xa, ya, psi = T[j, 0], T[j, 1], math.atan2(T[j + 1, 1] - T[j, 1], T[j + 1, 0] - T[j, 0])
        braking = math.sqrt(2.0 * P[P_DOCK + DOCKING_DECEL] * max(d_left, 0.0))
        speed = min(P[P_DOCK + DOCKING_SPEED], braking)
        w0, u0 = approach(
            qm, zero, G, xa, ya, psi, math.cos(psi), math.sin(psi), P, track, speed, aw, au, dt
        )
        if d_left <= 0.0:
            w0, u0 = 0.0, 0.0
        wn, un = last_velocity(qm, zero, w0, u0, G, W, 9 * m)
    elif phase == PHASE_PLAN:  # the planned manoeuvre, by its time-varying LQ regulator
        virtual = P[P_CAR] != 1.0  # a tractor that turns in place, tracked as a car
        if virtual and S[S_PTIME] == t:  # whose steering starts where the plan's does
            S[S_PHI] = T[0, m + 1]
        w0, u0, phi = plan_command(qm, P, T, t - S[S_PTIME], au, S[S_PHI], dt)
        if virtual:  # ... and moves as commanded (a car-like one's: car_like below)
            S[S_PHI] = phi
        wn, un = last_velocity(qm, zero, w0, u0, G, W, 9 * m)
    elif phase == PHASE_REVERSE and P[P_REV] == 1.0:
        # the dock's reverse by the LQ steering feedback
        w0, u0 = lq_reverse(qm, P, S[S_PHI], ex, ey, eth, au, dt)
        wn, un = last_velocity(qm, zero, w0, u0, G, W, 9 * m)
    elif P[P_OPEN] == 0.0:
        if phase == PHASE_REVERSE and strategy == STRATEGY_FOLLOW:  # a reverse section of the path
            wl, ul = reverse_command(d_left, y_l, th_l, S[S_UN] + S[S_DU], P, P_DOCK, dt)
            wl += kappa * abs(ul)  # the path turns under the trailer
        elif phase == PHASE_REVERSE:
            wl, ul = reverse_command(ex, ey, eth, S[S_UN] + S[S_DU], P, P_DOCK, dt)
        else:
            wl, ul = law(int(P[P_LAW]), ex, ey, eth, P[P_AU], P[P_AW])
        wn, un = wl - dh_w, ul - dh_u
        w0, u0 = tractor_input(qm, zero, wn, un, G, W, to)
        known = True
    else:
        w0, u0 = olw, olu
        wn, un = last_velocity(qm, zero, w0, u0, G, W, 9 * m)
    if stopping:  # predicted for longer than dropout_max: the controlled stop (issue 24)
        c = stop_factor(w0, u0, aw, au, P, dt)
        w0, u0, wn, un = c * w0, c * u0, c * wn, c * un
        if u0 == 0.0 and c == 1.0:  # a turn in place stops too
            w0 = math.copysign(min(abs(w0), max(abs(aw) - P[P_STOPDW] * dt, 0.0)), w0)
    # 5. the limits (the safe strategy bounds its parking speeds too)
    S[S_WANTW] = w0
    S[S_WANTU] = u0
    w_max, u_max = P[P_WMAX], P[P_UMAX]
    if phase == PHASE_PARK and P[P_STRAT] == STRATEGY_SAFE:
        w_max, u_max = P[P_PKW], P[P_PKU]
    w0, u0 = limit(w0, u0, aw, au, w_max, u_max, P[P_DWMAX], P[P_DUMAX], P[P_SCALE] == 1.0, dt)
    if P[P_CAR] == 1.0:  # a car-like tractor cannot turn in place, nor steer at once
        w0, u0, S[S_PHI] = car_like(w0, u0, S[S_PHI], P[P_ELL], P[P_PHIMAX], P[P_PHIRATE], dt)
    # the new state (the measurement and the command are kept for the estimators)
    if est != ESTIMATOR_NONE:
        slot = 0 if D == 0 else k % R
        S[ring + 4 * slot + 2] = wn
        S[ring + 4 * slot + 3] = un
        for i in range(m):
            S[S_QPREV + i] = qm[i]
    S[S_K] = k + 1
    S[S_PHASE] = phase
    S[S_DW], S[S_DU] = dh_w, dh_u
    S[S_RAWW], S[S_RAWU] = raw_w, raw_u
    S[S_OUTW], S[S_OUTU] = w0, u0
    S[S_WN], S[S_UN] = wn, un
    return w0, u0, known


@dataclass(frozen=True, eq=False)
class ControllerParams:
    """The compiled step's parameters, built from a :class:`~ntrailer.config.run.RunConfig`.

    Attributes
    ----------
    config : RunConfig
        The configuration they were built from.
    P : ndarray, shape (64 + n + 3,)
        Flat parameter vector (goal, gains, law, estimator and filter gain, strategy,
        limits, delay, the strategies' parameters, a car-like tractor's, the LQ
        reverse's gains), read-only (``docs/controller.md``).
    G : ndarray, shape (n, 8)
        :attr:`Vehicle.coefficients`.
    T : ndarray, shape (N, C)
        The path of strategy ``follow`` (:func:`ntrailer.control.strategy.follow_table`), a
        planned dock's reference and gains (:func:`ntrailer.planning.planner.reference_table`);
        two rows of zeros for the other strategies.
    """

    config: RunConfig
    P: FloatArray
    G: FloatArray
    T: FloatArray = field(default_factory=lambda: np.zeros((2, 5)))

    @property
    def n(self) -> int:
        """Number of trailers."""
        return self.config.vehicle.n

    @property
    def q0(self) -> FloatArray:
        """The configured initial state ``q(0)``."""
        return np.array(self.config.initial, dtype=float)

    @property
    def view(self) -> NamedView:
        """The parameters by name (:func:`ntrailer.control.layout.parameters`), over :attr:`P`."""
        return parameters().view(self.P, n=self.n)

    @property
    def state_size(self) -> int:
        """Length of the controller's state vector."""
        return state_size(self.n, self.config.delay)

    @cached_property
    def measured_size(self) -> int:
        """Entries of a measurement, ``n + 3`` (cached: every step checks it)."""
        return self.n + 3

    @cached_property
    def keeps_measurement(self) -> bool:
        """Whether the step's check keeps the measurement (no estimator keeps it)."""
        return bool(self.P[P_EST] == ESTIMATOR_NONE)


def params(config: RunConfig | None = None, /, **changes: Any) -> ControllerParams:
    """The controller parameters of a run configuration (:class:`~ntrailer.config.run.RunConfig`).

    Only the controller's keys matter: goal, gains, law, estimator, ``kz``,
    strategy, limits, ``delay`` (the measurement's age, in samples), ``dt`` and
    ``substeps`` (of the estimator's one-sample prediction), ``open_loop``.
    """
    if config is None:
        config = RunConfig(**changes)
    elif changes:
        config = config.replace(**changes)
    veh = config.vehicle
    P = np.zeros(P_SIZE + veh.n + 3)
    dt = config.dt
    xd, yd, thd = config.goal
    P[P_N] = veh.n
    P[P_DT] = dt
    P[P_SUB] = config.substeps
    P[P_XD], P[P_YD], P[P_THD] = xd, yd, thd
    P[P_CG], P[P_SG] = math.cos(thd), math.sin(thd)
    P[P_AU], P[P_AW] = config.gains.alpha_u, config.gains.alpha_w
    P[P_LAW] = LAW_CODES[config.law]
    P[P_EST] = ESTIMATOR_CODES[config.estimator]
    kz = math.inf if config.kz is None else config.kz
    P[P_KZG] = 1.0 - math.exp(-kz * dt) if config.estimator == "model" else 1.0
    P[P_STRAT] = STRATEGIES.index(config.strategy)
    lim = config.limits
    P[P_WMAX], P[P_UMAX], P[P_DWMAX], P[P_DUMAX] = lim.w_max, lim.u_max, lim.dw_max, lim.du_max
    P[P_SCALE] = 1.0 if lim.mode == "scale" else 0.0
    P[P_DELAY] = config.delay
    P[P_PKW], P[P_PKU] = lim.w_max, lim.u_max
    # the measurement gate and the controlled stop (issue 24)
    P[P_KZ] = kz
    stop = config.stop_deceleration  # how hard the controlled stop brakes (m/s²)
    if stop is None:
        stop = lim.du_max if lim.du_max < math.inf else STOP_DECEL
    P[P_STOPDU] = stop
    P[P_STOPDW] = lim.dw_max if lim.dw_max < math.inf else STOP_TURN
    car = config.strategy in ("dock", "follow") and config.steer_max is not None
    turn = 0.0  # the tightest turn of a car-like tractor (m)
    if car:
        drive = config.drive
        assert drive.wheelbase is not None and drive.steer_max is not None
        P[P_CAR], P[P_ELL], P[P_PHIMAX] = 1.0, drive.wheelbase, drive.steer_max
        P[P_PHIRATE] = math.inf if drive.steer_rate_max is None else drive.steer_rate_max
        turn = drive.wheelbase / math.tan(drive.steer_max)
    if config.strategy in ("safe", "dock", "follow"):
        safe = SafeStrategy.for_vehicle(veh, lim.u_max, lim.w_max, min_radius=turn)
        P[P_SAFE : P_SAFE + SAFE_SIZE] = safe.as_array()
    if config.strategy == "safe":
        P[P_PKW], P[P_PKU] = min(lim.w_max, safe.park_w_max), min(lim.u_max, safe.park_u_max)
    if config.strategy in ("dock", "follow"):
        dock = DockStrategy.for_vehicle(veh, lim.u_max, lim.du_max)
        if config.strategy == "dock" and car and _chain_oversteers(veh, dock, P):
            K, decay = reverse_gains(veh, P[P_ELL], P[P_PHIMAX], P[P_PHIRATE], dock.speed)
            P[P_REV] = 1.0
            P[P_SIZE:] = K
            dock = replace(dock, x_stage=max(dock.x_stage, STAGE_DECAYS / decay))
        P[P_DOCK : P_DOCK + DOCKING_SIZE] = dock.as_array()
    if config.strategy == "follow":
        # forward along a path the tractor leads; it looks ahead less than the approach,
        # which only has to reach a line (the path's curvature is bounded by the file check)
        track = replace(safe, lookahead=max(0.3, 2.0 * turn), radius=max(0.3, turn))
        P[P_TRACK : P_TRACK + SAFE_SIZE] = track.as_array()
    if config.open_loop is not None:
        P[P_OPEN] = 1.0
        if not callable(config.open_loop):
            P[P_OLW], P[P_OLU] = config.open_loop
    planned = config.dock_plan
    if planned is not None:  # the dock tracks a planned manoeuvre (ntrailer.planning.planner)
        P[P_PLAN] = 1.0
        P[P_PLANH] = planned[2]
        P[P_PLANK] = planned[1].shape[0] - 1
        if not car:  # a searched plan's virtual wheelbase (ntrailer.planning.searchplan)
            P[P_ELL] = planned[0].wheelbase
    for key in CONTROLLER_KEYS:  # the keys that reach the step as they are (Key.controller)
        P[parameters().offset(key.name)] = key.packed(getattr(config, key.name))
    P.setflags(write=False)
    path = config.follow_path
    if planned is not None:
        T = planned[1]
    else:
        T = follow_table(path) if path is not None else np.zeros((2, 5))
        T.setflags(write=False)
    return ControllerParams(config, P, veh.coefficients, T)


@jit
def plan_lost(qm: FloatArray, P: FloatArray, T: FloatArray, tau: float) -> bool:
    """Whether the measurement is :data:`PLAN_LOST` off the plan's reference at ``tau``."""
    m = qm.shape[0]
    k = min(max(int(round(tau / P[P_PLANH])), 0), int(P[P_PLANK]))
    if math.hypot(qm[0] - T[k, 0], qm[1] - T[k, 1]) > PLAN_LOST:
        return True
    for i in range(2, m):
        if abs(qm[i] - T[k, i]) > 3.0 * PLAN_LOST:
            return True
    return False


@jit
def plan_command(
    qm: FloatArray,
    P: FloatArray,
    T: FloatArray,
    tau: float,
    au: float,
    phi: float,
    dt: float,
) -> tuple[float, float, float]:
    """The command of the planned manoeuvre at ``tau`` s into it (compiled).

    ``T`` is :func:`ntrailer.planning.planner.reference_table`: at its row ``k = ⌊tau / h⌋`` the
    reference ``z_ref = (q, u_0, φ)`` (interpolated linearly to ``tau``), the input
    ``v_ref = (du_0/dt, dφ/dt)`` and the gain ``K_k``. The input ``v = v_ref - K_k (z -
    z_ref)`` moves the tractor's speed from ``au`` (applied over the previous sample) and
    its steering from ``phi`` over one sample; past the plan's end it stops. Returns
    ``(ω_0, u_0, φ)``, ``φ`` the steering it commands (within :data:`VIRTUAL_PHI_MAX`):
    a car-like tractor's own comes from the limits (:func:`ntrailer.model.limits.car_like`),
    a tractor that turns in place keeps this one as its virtual car's.
    """
    m = qm.shape[0]
    h = P[P_PLANH]
    last = int(P[P_PLANK])
    if tau >= last * h:  # after the plan: stop where it ended (the limits ramp u_0 down)
        return 0.0, 0.0, phi
    r = tau / h
    k = max(int(math.floor(r)), 0)
    a = r - k
    va = T[k, m + 2]
    vs = T[k, m + 3]
    g = m + 4
    for i in range(m + 2):
        ref = T[k, i] + a * (T[k + 1, i] - T[k, i])
        if i < m:
            e = qm[i] - ref
        elif i == m:
            e = au - ref
        else:
            e = phi - ref
        va -= T[k, g + i] * e
        vs -= T[k, g + m + 2 + i] * e
    u = au + va * dt
    phi = max(-VIRTUAL_PHI_MAX, min(VIRTUAL_PHI_MAX, phi + vs * dt))
    return u * math.tan(phi) / P[P_ELL], u, phi


@jit
def lq_reverse(
    qm: FloatArray,
    P: FloatArray,
    phi: float,
    ex: float,
    ey: float,
    eth: float,
    au: float,
    dt: float,
) -> tuple[float, float]:
    """The dock's reverse for a car-like tractor: the LQ steering feedback (``reverse_gains``).

    The tractor reverses at the dock's speed profile (on the last trailer's distance
    to go, from the applied ``au``), and its turn per metre ``κ = ω_0 / |u_0|`` moves
    by ``dκ/ds = -K z`` over the distance it covers this sample.
    """
    m = qm.shape[0]
    _, u = reverse_command(ex, ey, eth, au, P, P_DOCK, dt)
    kappa = -math.tan(phi) / P[P_ELL]  # reversing: ω_0 = u_0 tan φ / ℓ = κ |u_0|
    g = P_SIZE
    dk = P[g] * ey + P[g + m - 1] * kappa
    for i in range(m - 2):
        dk += P[g + 1 + i] * wrap_angle(qm[2 + i] - P[P_THD])
    kappa -= dk * abs(u) * dt
    return kappa * abs(u), u


def _chain_oversteers(vehicle: Any, dock: DockStrategy, P: FloatArray) -> bool:
    """Whether the dock's reverse through the inverse chain asks a car-like tractor too much.

    From a straight train the chain turns the tractor ``Π L_i / Lh_i`` times as
    tightly as the last trailer (eq. 9 at ``β = 0``), and at the staging tolerances
    the reverse law asks the last trailer for up to
    ``k_θ (arctan(k_y lateral) + heading)`` per metre. If that exceeds
    ``tan φ_max / ℓ``, the steering limit would cut the chain (``docs/dock.md``).
    """
    amplification = 1.0
    for L, lh in zip(vehicle.L, vehicle.Lh):
        amplification *= L / lh
    wanted = dock.k_heading * (math.atan(dock.k_lateral * dock.lateral) + dock.heading)
    return amplification * wanted > math.tan(P[P_PHIMAX]) / P[P_ELL]


def _measurement(
    params: ControllerParams, q: ArrayLike, S: FloatArray | None = None, t: float | None = None
) -> FloatArray:
    """``q`` as a new float array of the right length and finite, or InputError.

    Only real numbers are measurements: text (even ``"1.0"``), booleans and ``None``
    are refused, where numpy would convert them. Given the controller state ``S``,
    the headings are also unwrapped against its last measurement
    (:func:`check_and_unwrap`), and, without an estimator, stored as its last
    measurement: call it after every other check of a step. Given the step's time
    ``t`` too, a ``t`` that repeats or precedes the last step's is refused first
    (:func:`check_step`), the state unchanged.
    """
    m = params.measured_size
    if type(q) is np.ndarray and q.dtype == np.float64 and q.shape == (m,):
        arr = q.copy()  # the common case, fast
    elif q is None and S is not None:  # a dropout: nothing measured (issue 24)
        arr = np.full(m, np.nan)
    else:
        try:
            raw = np.asarray(q)
        except (TypeError, ValueError):
            raise InputError(f"the measured state must be {m} numbers, got {q!r}") from None
        if raw.dtype.kind not in "iuf" and not (raw.dtype.kind == "O" and _all_real(raw)):
            raise InputError(f"the measured state must be {m} real numbers, got {q!r}")
        if not isinstance(q, np.ndarray) and raw.ndim:  # numpy reads True as 1 in a list
            plain = isinstance(q, (list, tuple)) and _PLAIN_NUMBERS.issuperset(map(type, q))
            if not plain and not _all_real(np.array(q, dtype=object)):
                raise InputError(f"the measured state must be {m} real numbers, got {q!r}")
        arr = np.array(raw, dtype=float)
        if arr.shape != (m,):
            raise InputError(
                f"the measured state must have n + 3 = {m} entries (x_n, y_n, theta_0..theta_"
                f"{params.n}), got shape {arr.shape}"
            )
    if S is None:
        bad = check_and_unwrap(arr, _NO_STATE, False, False)
    elif t is None:
        bad = check_and_unwrap(arr, S, True, params.keeps_measurement)
    else:
        bad = check_step(arr, S, t, params.keeps_measurement)
        if bad == TIME_REFUSED:
            raise InputError(
                f"t = {t!r} s is not after the last step's t = {float(S[S_TLAST])!r} s: a "
                "repeated or backwards time is refused (the controller's state is unchanged)"
            )
    if bad >= 0:
        raise InputError(
            f"the measured state's entry {bad} is {arr[bad]}, not a finite number within "
            f"|q_i| <= {STATE_LIMIT:g} (m, rad)" + (" or NaN (missing)" if S is not None else "")
        )
    return arr


_NO_STATE = np.zeros(0)
_PLAIN_NUMBERS = frozenset((float, int))


def _all_real(raw: NDArray[Any]) -> bool:
    """Whether every element of an object array is a real number (not text, bool or None)."""
    return all(
        isinstance(v, (int, float, np.integer, np.floating)) and not isinstance(v, (bool, np.bool_))
        for v in raw.ravel()
    )


def _real(name: str, value: Any) -> float:
    """``value`` as a finite float, or InputError (text, booleans and None refused)."""
    if type(value) is float and math.isfinite(value):
        return value  # the common case, fast
    if isinstance(value, (bool, np.bool_)) or not isinstance(
        value, (int, float, np.integer, np.floating)
    ):
        raise InputError(f"{name} = {value!r} must be a real number")
    v = float(value)
    if not math.isfinite(v):
        raise InputError(f"{name} = {v} must be finite")
    return v


@jit
def check_and_unwrap(q: FloatArray, S: FloatArray, unwrap: bool, keep: bool) -> int:
    """The index of the first entry of ``q`` not finite within ``|q_i| <= 1e9``, or -1 (compiled).

    If every entry is finite and ``unwrap`` is set, each heading of ``q`` moves, in
    place, by the multiple of 2π that brings it within π of the last measurement's
    (in the state ``S``); a heading that changed by at most π stays exactly as it
    is. A sensor's yaw wrapped to ``(-π, π]`` then reads as the continuous heading
    that the joint angles, the estimators and the strategy difference. With
    ``keep``, ``q`` then becomes the state's last measurement: :func:`step_into`
    keeps it only for its estimators, and without one the unwrapping needs it.
    """
    m = q.shape[0]
    for i in range(m):
        if not abs(q[i]) <= STATE_LIMIT:  # not finite, or past the model's range
            if unwrap and q[i] != q[i]:
                continue  # NaN in a step: a missing entry, for the gate (issue 24)
            return i
    if unwrap:
        two_pi = 2.0 * math.pi
        qe = gate_offset(S, m)  # against the gate's estimate: the last (merged) measurement
        for i in range(2, m):
            d = q[i] - S[qe + i]
            if abs(d) > math.pi:
                q[i] -= two_pi * round(d / two_pi)
        if keep:
            for i in range(m):
                if q[i] == q[i]:
                    S[S_QPREV + i] = q[i]
    return -1


TIME_REFUSED = -2
""":func:`check_step`'s answer for a time that repeats or precedes the last step's."""


@jit
def check_step(q: FloatArray, S: FloatArray, t: float, keep: bool) -> int:
    """:func:`check_and_unwrap` of a step at time ``t``, after the time's own check (compiled).

    A ``t`` that is not after the last step's (the gate's ``S[S_TLAST]``, when the gate
    saw the last step) gives :data:`TIME_REFUSED` and changes nothing; else the index
    of ``q``'s first bad entry, or -1, as :func:`check_and_unwrap` with ``unwrap``.
    """
    if S[S_K] > 0 and S[S_KGATE] == S[S_K] - 1 and not t > S[S_TLAST]:
        return TIME_REFUSED
    return check_and_unwrap(q, S, True, keep)


def init(params: ControllerParams, q0: ArrayLike | None = None) -> FloatArray:
    """The state of a controller that starts at ``q0`` (default: the configured ``initial``).

    The state is a plain float vector (:func:`state_size` entries): the sample
    count, the phase, the slip estimate, the last command, the previous
    measurement, the joint offsets and a ring of the inputs applied and commanded
    over the last ``delay + 1`` samples. It is never modified by :func:`step`.
    """
    q = params.q0 if q0 is None else _measurement(params, q0)
    S = np.empty(params.state_size)
    init_into(params.P, q, S)
    return S


def _info(S: FloatArray) -> dict[str, Any]:
    phase = int(S[S_PHASE])
    return {
        "phase": PHASES[phase] if phase >= 0 else "undecided",
        "slip_estimate": (float(S[S_DW]), float(S[S_DU])),
        "slip_estimate_raw": (float(S[S_RAWW]), float(S[S_RAWU])),
        "trailer_command": (float(S[S_WN]), float(S[S_UN])),
        "tractor_command": (float(S[S_WANTW]), float(S[S_WANTU])),
        "sample": int(S[S_K]),
        "measurement": MEASUREMENT[int(S[S_MEAS])],
        "measurement_age": float(S[S_AGE]),
        "innovation": (float(S[S_INNOVP]), float(S[S_INNOVA])),
    }


def fault_counts(S: FloatArray) -> dict[str, Any]:
    """What the gate has seen since the start (issue 24; ``docs/faults.md``).

    ``predicted_samples`` and ``predicted_time`` (s): steps controlled on a full or
    partial prediction; ``rejected_samples``: steps with an entry rejected by the gate;
    ``dropouts``: runs of predicted steps (and gaps longer than ``dropout_max``);
    ``controlled_stops``: how often a dropout outlasted ``dropout_max``.
    """
    return {
        "predicted_samples": int(S[S_NPRED]),
        "predicted_time": float(S[S_TPRED]),
        "rejected_samples": int(S[S_NREJ]),
        "dropouts": int(S[S_NDROP]),
        "controlled_stops": int(S[S_NSTOP]),
    }


def step(
    params: ControllerParams,
    state: FloatArray,
    t: float,
    q_measured: ArrayLike,
    applied: tuple[float, float] | None = None,
    open_loop: tuple[float, float] | None = None,
) -> tuple[tuple[float, float], FloatArray, dict[str, Any]]:
    """One controller step, pure: ``(command, new_state, info) = step(params, state, t, q)``.

    Parameters
    ----------
    params : ControllerParams
    state : ndarray
        From :func:`init` or a previous step; not modified.
    t : float
        Time of the measurement (s); steps are ``dt`` apart.
    q_measured : array_like, shape (n + 3,), or None
        ``(x_n, y_n, θ_0..θ_n)`` (m, m, rad...); headings may be wrapped; None or NaN
        entries are missing (:meth:`Controller.step`).
    applied : (ω_0, u_0), optional
        The input the tractor actually applied over the previous sample (rad/s, m/s),
        where it differs from the last command (default: the last command); see
        :meth:`Controller.step`.
    open_loop : (ω_0, u_0), optional
        The open-loop input at ``t``, for a configuration with a callable ``open_loop``.

    Returns
    -------
    command : (ω_0, u_0)
        The tractor command (rad/s, m/s), within the limits.
    new_state : ndarray
    info : dict
        ``phase``, ``slip_estimate``, ``slip_estimate_raw``, ``trailer_command``
        ``(ω_n, u_n)``, ``tractor_command`` (before the limits), ``sample``.

    Raises
    ------
    InputError
        For a measurement of the wrong length, not real numbers or not finite, a
        bad ``t``, ``applied`` or ``open_loop``, or a state of the wrong length.
    """
    tk = _real("t", t)
    S = np.array(state, dtype=float)
    if S.shape != (params.state_size,):
        raise InputError(f"the controller state must have {params.state_size} entries")
    aw, au = (S[S_OUTW], S[S_OUTU]) if applied is None else _pair("applied", applied)
    olw, olu = (params.P[P_OLW], params.P[P_OLU])
    if open_loop is not None:
        olw, olu = _pair("open_loop", open_loop)
    q = _measurement(params, q_measured, S, tk)
    W = np.empty(work_size(params.n))
    w0, u0, _ = step_predicting(params.P, params.G, S, W, tk, q, aw, au, olw, olu, params.T)
    return (w0, u0), S, _info(S)


def _pair(name: str, value: Any) -> tuple[float, float]:
    """``(ω_0, u_0)`` as two finite floats, or InputError."""
    try:
        a, b = value
    except (TypeError, ValueError):
        raise InputError(f"{name} must be (omega_0, u_0), got {value!r}") from None
    return _real(f"{name}[0] (omega_0)", a), _real(f"{name}[1] (u_0)", b)


class Controller:
    """The controller for a user's own loop: ``w0, u0 = ctrl.step(t, q_measured)``.

    A thin stateful wrapper over :func:`init` and :func:`step` (the same compiled
    step that :func:`ntrailer.simulate` runs). After each step, :attr:`phase`,
    :attr:`slip_estimate`, :attr:`trailer_command` and :attr:`tractor_command`
    describe it, and :attr:`drive` gives wheel speeds or a steering angle when the
    configuration names a drive.

    Parameters
    ----------
    config : RunConfig, mapping, or str or path, optional
        The run configuration (only the controller's keys matter); a mapping is read
        with :meth:`RunConfig.from_mapping` (TOML keys), a string or path names a TOML
        file of run keys (as ``--config``, :func:`ntrailer.config.run.load_toml`).
    **changes
        Fields of :class:`RunConfig` (or run keys, as in TOML) to set or override. A
        name that is neither is refused by name (:class:`~ntrailer.errors.InputError`).

    Examples
    --------
    >>> import ntrailer as nt
    >>> ctrl = nt.Controller(trailers=1, L=0.5, Lh=0.2, initial=(1.0, 0.5, 0.0, 0.0))
    >>> ctrl.reset()
    >>> w0, u0 = ctrl.step(0.0, [1.0, 0.5, 0.0, 0.0])
    >>> ctrl.phase, round(u0, 6)
    ('park', -7.5)
    """

    def __init__(
        self, config: RunConfig | Mapping[str, Any] | str | os.PathLike[str] | None = None, /,
        **changes: Any,
    ):  # fmt: skip
        _check_changes("Controller", changes)
        if isinstance(config, (str, os.PathLike)):
            from ..config.run import load_toml

            config = load_toml(os.fspath(config))
        if config is not None and not isinstance(config, (RunConfig, Mapping)):
            raise InputError(
                f"Controller: config = {config!r} must be a RunConfig, a mapping of run keys "
                "or a TOML file's path"
            )
        vehicle_keys = "trailers" in changes or "L" in changes or "Lh" in changes
        if isinstance(config, RunConfig) and vehicle_keys:  # run keys, not fields
            config = RunConfig.from_mapping({**config.to_dict(), **_flat(changes)})
            changes = {}
        elif isinstance(config, Mapping):
            config = RunConfig.from_mapping({**config, **_flat(changes)})
            changes = {}
        elif config is None and vehicle_keys:
            config = RunConfig.from_mapping(_flat(changes))
            changes = {}
        self.params = params(config, **changes)
        from .._startup import controller_functions

        # the compiled functions, or (a first use: nothing compiled yet) their Python twins
        self._init, self._measure, self._step_into, _ = controller_functions()
        self._S = self._init(self.params)
        self._W = np.empty(work_size(self.params.n))
        self.replans: list[tuple[float, str | None]] = []
        """Each replanning of a searched dock: its time (s) and None, or why no plan
        (ntrailer.planning.replan: the trigger, the stop, the new plan)."""
        self._start_horizon(0.0)
        self._open_loop: Callable[[float], tuple[float, float]] | None = (
            self.config.open_loop if callable(self.config.open_loop) else None
        )

    @property
    def config(self) -> RunConfig:
        """The configuration."""
        return self.params.config

    def reset(self, q0: ArrayLike | None = None, t0: float = 0.0) -> None:
        """Start again from ``q0`` (default: the configured ``initial``) at time ``t0`` (s).

        Parameters
        ----------
        q0 : array_like, shape (n + 3,), optional
            The state at the start (m, m, rad...); it fixes the joint angles' branch
            (``β_i(0)`` in ``(-π, π]``) and is the first "previous measurement".
        t0 : float
            The time of ``q0`` (s), for the caller's bookkeeping: the commands do not
            depend on it (each :meth:`step` takes its own ``t``).

        Raises
        ------
        InputError
            For a bad ``q0`` or ``t0``; the controller's state is then unchanged.
        """
        t0 = _real("t0", t0)
        if q0 is not None and self.params.config.planner != "none":
            # a planned dock plans from where it starts (the measurement is checked first)
            start = self._measure(self.params, q0)
            if not np.array_equal(start, self.params.q0):
                self.params = params(self.params.config.replace(initial=tuple(start)))
        self._S = self._init(self.params, q0)
        self._t0 = t0
        self.replans = []
        self._start_horizon(t0)

    def _start_horizon(self, t0: float) -> None:
        """Start the planner's own loop: the receding horizon, or the searched plan's keeper.

        ``planner = "mpc"``: the receding horizon (ntrailer.planning.mpc) plans from the start;
        ``"search"``: the plan's keeper (ntrailer.planning.replan) plans again when it is lost.
        """
        self._P, self._T, self._horizon = self.params.P, self.params.T, None
        self._G = self.params.G
        self._olw, self._olu = self._P.item(P_OLW), self._P.item(P_OLU)
        self._keeper = None
        self.plan_failure: str | None = None
        """A searched dock with no plan from its start: why (the tractor then stands)."""
        if self.params.config.planner == "search" and self.params.P[P_PLAN] == 0.0:
            self.plan_failure = self.params.config.plan_failure
        if self.params.config.planner == "search" and self.params.P[P_PLAN] != 0.0:
            from ..planning.replan import PlanKeeper

            self._keeper = PlanKeeper(self.params.config, self.params.P, self.params.T)
            self.replans = self._keeper.replans
        if self.params.config.planner == "mpc":
            from ..planning.mpc import RecedingHorizon

            self._P = self.params.P.copy()
            self._horizon = RecedingHorizon(self.params.config, self._P)
            first = self._horizon.start(self._S, t0)
            self._T = self._T if first is None else first

    @property
    def state(self) -> FloatArray:
        """A copy of the controller's state vector (:func:`init`)."""
        return self._S.copy()

    def step(
        self, t: float, q_measured: ArrayLike, applied: tuple[float, float] | None = None
    ) -> tuple[float, float]:
        """The tractor command ``(ω_0, u_0)`` (rad/s, m/s) for a measurement at time ``t`` (s).

        Parameters
        ----------
        t : float
            Time of the measurement (s), nominally every ``dt``; the estimator, the
            rate limits and the prediction use the real elapsed time since the last
            step (a time within 1 ns of the schedule counts as ``dt`` exactly). A
            time that repeats or precedes the last step's is refused.
        q_measured : array_like, shape (n + 3,), or None
            ``(x_n, y_n, θ_0..θ_n)`` (m, m, rad...), ``delay`` samples old if the
            configuration says so. Headings may be wrapped (any multiple of 2π).
            ``None`` (nothing measured) or NaN entries (those missing) are a dropout:
            the controller predicts them from the model and its last input, and
            stops the train past ``dropout_max`` (:attr:`measurement`,
            ``docs/faults.md``).
        applied : (ω_0, u_0), optional
            What the tractor actually held over the previous sample (rad/s, m/s),
            where it differs from the last command (default: the last command). It
            feeds the rate limits, the ``model`` estimator and the safe strategy's
            approach; at the first step after :meth:`reset` it is the input held
            before the start (default ``(0, 0)``: at rest).

        Returns
        -------
        (omega_0, u_0) : (float, float)
            The tractor command within the limits (rad/s, m/s), to hold until the
            next step.

        Raises
        ------
        InputError
            For a measurement of the wrong length, not real numbers or not finite,
            or a bad ``t`` or ``applied``; the controller's state is then unchanged.
        """
        tk = _real("t", t)
        S = self._S
        P = self._P
        if applied is None:  # (Python floats: numba's dispatch types them fastest)
            aw, au = S.item(S_OUTW), S.item(S_OUTU)
        else:
            aw, au = _pair("applied", applied)
        olw, olu = self._olw, self._olu
        if self._open_loop is not None:
            olw, olu = _pair("open_loop", self._open_loop(tk))
        q = self._measure(self.params, q_measured, S, tk)  # the last check: it may store q
        if self.plan_failure is not None:  # a searched dock with no plan stands (no staging)
            S[S_OUTW] = S[S_OUTU] = 0.0
            return 0.0, 0.0
        if self._keeper is not None:  # a searched dock: plans again when it leaves its plan
            return self._keeper.step(self._step_into, self._G, S, self._W, tk, q, aw, au, olw, olu)
        if self._horizon is not None:  # replans when it is time (a solve, synchronously)
            table = self._horizon.update(tk, q, S)
            self._T = self._T if table is None else table
        w0, u0, _ = self._step_into(P, self._G, S, self._W, tk, q, aw, au, olw, olu, self._T)
        if self._step_into is not step_into:  # a first use: switch once it is compiled
            w0, u0 = float(w0), float(u0)  # as the compiled step returns them
            self._switch((P, self._G, S, self._W, tk, q, aw, au, olw, olu, self._T))
        return w0, u0

    def _switch(self, step_args: tuple[Any, ...]) -> None:
        """Call the compiled functions from now on, once they are loaded (a first use)."""
        from .._startup import poll_compiled

        functions = poll_compiled(self.params, step_args)
        if functions is not None:
            self._init, self._measure, self._step_into = functions

    @property
    def horizon(self) -> Any:
        """The receding horizon of ``planner = "mpc"`` since the last :meth:`reset` (else None).

        A :class:`ntrailer.planning.mpc.RecedingHorizon`: ``replans`` and ``failures`` (its
        ``summary()``: ``replans``, ``replan_failures`` and the solves' wall times, as a
        run's summary), ``history`` (the time and the predicted states of every plan taken,
        the first one the plan from the start), ``durations`` (each plan's time to go, s)
        and ``staged``. Each :meth:`reset` plans again from its start, in a new one.
        """
        return self._horizon

    @property
    def compiled(self) -> bool:
        """Whether :meth:`step` runs the compiled step (False on a first use, for a while).

        A Controller made before numba's cache held its compiled step runs the same
        source as plain Python (about 0.5 ms a step) while a detached process compiles
        it, and switches by itself when it is loaded; ``ntrailer compile`` compiles it
        ahead (``docs/performance.md``, "The first Controller").
        """
        return hasattr(self._step_into, "signatures")  # numba's dispatcher, not Python

    @property
    def phase(self) -> str:
        """The strategy's phase: ``approach`` or ``park`` (``undecided`` before a step)."""
        p = int(self._S[S_PHASE])
        return PHASES[p] if p >= 0 else "undecided"

    @property
    def measurement(self) -> str:
        """How the last step saw the state (:data:`MEASUREMENT`).

        ``measured``, ``predicted`` (an entry missing or rejected) or ``stopped: sensor
        dropout`` (predicted for longer than ``dropout_max``: the controlled stop).
        """
        return MEASUREMENT[int(self._S[S_MEAS])]

    @property
    def measurement_age(self) -> float:
        """Time (s) since the last step whose every entry was measured and accepted."""
        return float(self._S[S_AGE])

    @property
    def faults(self) -> dict[str, Any]:
        """The gate's counters since :meth:`reset` (:func:`fault_counts`)."""
        return fault_counts(self._S)

    @property
    def slip_estimate(self) -> tuple[float, float]:
        """The filtered slip estimate ``(δ̂_ω, δ̂_u)`` (rad/s, m/s) of the last step."""
        return float(self._S[S_DW]), float(self._S[S_DU])

    @property
    def trailer_command(self) -> tuple[float, float]:
        """The last trailer's command ``(ω_n, u_n)`` (rad/s, m/s) of the last step."""
        return float(self._S[S_WN]), float(self._S[S_UN])

    @property
    def tractor_command(self) -> tuple[float, float]:
        """``(ω_0, u_0)`` the law asked for in the last step, before the limits."""
        return float(self._S[S_WANTW]), float(self._S[S_WANTU])

    @property
    def command(self) -> tuple[float, float]:
        """The last command ``(ω_0, u_0)`` (rad/s, m/s), after the limits."""
        return float(self._S[S_OUTW]), float(self._S[S_OUTU])

    @property
    def drive(self) -> dict[str, tuple[float, float]]:
        """The last command as drive outputs, for the drives the configuration names.

        ``{"differential": (ω_left, ω_right)}`` (rad/s) with ``track`` and
        ``wheel_radius``; ``{"car_like": (steering angle, u_0)}`` (rad, m/s) with
        ``wheelbase``.
        """
        from ..model.drive import car_like, differential_drive

        c = self.config
        v0 = np.array(self.command)
        out: dict[str, tuple[float, float]] = {}
        if c.track is not None and c.wheel_radius is not None:
            a, b = differential_drive(v0, c.track, c.wheel_radius).tolist()
            out["differential"] = (a, b)
        if c.wheelbase is not None:
            a, b = car_like(v0, c.wheelbase).tolist()
            out["car_like"] = (a, b)
        return out


def _check_changes(what: str, changes: Mapping[str, Any]) -> None:
    """Refuse a keyword that is neither a field of :class:`RunConfig` nor a run key."""
    from dataclasses import fields

    from ..config.run import IGNORED_KEYS, KEYS
    from ..errors import did_you_mean

    names = [f.name for f in fields(RunConfig)]
    for name in changes:
        if name not in names and name not in KEYS and name not in IGNORED_KEYS:
            known = dict.fromkeys([*names, *KEYS])
            raise InputError(
                f"{what}: unknown key {name!r}{did_you_mean(name, known)} (fields of "
                "RunConfig or run keys, ntrailer.config.run.KEYS)"
            )


def _flat(changes: Mapping[str, Any]) -> dict[str, Any]:
    """Keyword changes in the flat TOML form (tuples become lists)."""
    return {k: list(v) if isinstance(v, tuple) else v for k, v in changes.items()}


step_predicting = variant(
    step_into, "predicting", gate_into=variant(gate_into, "predicting", PREDICT_ALWAYS=True)
)
""":func:`step_into` whose gate predicts at every sample (:data:`PREDICT_ALWAYS`): the
same commands and state but for the innovations, which are exact (the pure :func:`step`)."""

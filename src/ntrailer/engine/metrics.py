r"""One summary for every run: settling, joint angles, jackknife, inputs, status.

The summary is accumulated sample by sample by compiled functions
(:func:`start`, :func:`sample`, :func:`applied`, :func:`finish`) that the engine
calls for every vehicle of a batch, a single run being a batch of one, and that
:func:`ntrailer.simulate` calls the same way when it drives a plant of the user's.
:func:`summary` turns the accumulated row into the ``"summary"`` of a result
(``docs/result-schema.md``).

Definitions:

* **settled** at a sample: the last trailer within :data:`SETTLE_POSITION` (1 cm)
  and :data:`SETTLE_HEADING` (1°) of the goal. The *settling time* is the first
  sample time after which it stays settled to the end; none if the last sample is
  not settled.
* **joint angles** are tracked continuously: ``β_i = θ_{i-1} - θ_i`` minus the
  multiple of 2π that puts ``β_i(0)`` in ``(-π, π]``.
* **jackknife**: the first sample at which some ``|β_i| > beta_max_i``.
* **docked** at a sample: settled, every ``|β_i| <=`` :data:`DOCK_BETA` (1°), and the
  tractor input applied from that sample on exactly ``(0, 0)`` (at the last sample,
  the input applied last). The *dock time* is the first sample time after which the
  run stays docked to the end; ``docked`` says whether it is docked at the end.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .._jit import jit
from ..control._offsets import (
    ACC_FAIL_T,
    ACC_JK_A,
    ACC_JK_J,
    ACC_JK_T,
    ACC_LAST_OUT,
    ACC_LAST_U,
    ACC_LAST_UNDOCKED,
    ACC_LAST_W,
    ACC_MAX_U,
    ACC_MAX_W,
    ACC_POSED,
    ACC_SIZE,
    ACC_STATUS,
    ACC_STEPS,
    ACC_TRACK_END,
    ACC_TRACK_MAX,
    ACC_TRACK_N,
    ACC_TRACK_SUM,
    GOAL_COS,
    GOAL_SIN,
    GOAL_THETA,
    GOAL_X,
    GOAL_Y,
    M_DOCK_TIME,
    M_DOCKED,
    M_END_ERROR,
    M_FAILURE_TIME,
    M_FINAL_HEADING_ERROR,
    M_FINAL_POSITION_ERROR,
    M_JACKKNIFE_ANGLE,
    M_JACKKNIFE_JOINT,
    M_JACKKNIFE_TIME,
    M_MAX_ABS_U0,
    M_MAX_ABS_W0,
    M_PARK_TIME,
    M_SAMPLES,
    M_SETTLING_TIME,
    M_STATUS,
    M_STOPPED_ON_JACKKNIFE,
    M_TRACKING_ERROR_MAX,
    M_TRACKING_ERROR_RMS,
    STATUS_DIVERGED,
    STATUS_NO_PLAN,
    STATUS_NON_FINITE,
    STATUS_OK,
    STATUS_STOPPED_ON_JACKKNIFE,
    STATUS_UNSTABLE,
)
from ..control.law import wrap_angle
from ..control.layout import METRIC_ROW, names_of

__all__ = [
    "METRICS",
    "SETTLE_HEADING",
    "SETTLE_POSITION",
    "STATUS",
    "applied",
    "fail_unstable",
    "final_joint_angles",
    "finish",
    "sample",
    "start",
    "summary",
]

FloatArray = NDArray[np.float64]

SETTLE_POSITION = 0.01  # m
SETTLE_HEADING = math.radians(1.0)  # rad
DOCK_BETA = math.radians(1.0)  # rad: every joint within this of straight when docked
STATE_LIMIT = 1e9  # |q_i| beyond this (m or rad) is a diverged run

STATUS = names_of("STATUS_")
"""Run status by code: finished; ended at the first jackknife (``stop_on_jackknife``);
failed because the state stopped being finite, or left ``|q_i| <= 1e9``, or the
physics plant became unstable (:meth:`ntrailer.plants.mujoco.MujocoPlant.failure`)."""

METRICS = METRIC_ROW.names
"""Columns of a metrics row (:func:`finish`); NaN where a value does not exist (the
tracking errors exist only for strategy ``follow``: :func:`track`)."""

# the accumulator's slots: ntrailer.control.layout.ACCUMULATOR (ACC_... in
# ntrailer.control._offsets)
ACCUMULATOR = ACC_SIZE


@jit
def start(acc: FloatArray, max_beta: FloatArray, offsets: FloatArray, q0: FloatArray) -> None:
    """Reset the accumulator for a run from ``q0`` (the true initial state)."""
    n = offsets.shape[0]
    acc[ACC_LAST_OUT] = -1.0
    acc[ACC_JK_T] = np.nan
    acc[ACC_JK_J] = np.nan
    acc[ACC_JK_A] = np.nan
    acc[ACC_MAX_W] = 0.0
    acc[ACC_MAX_U] = 0.0
    acc[ACC_STATUS] = STATUS_OK
    acc[ACC_FAIL_T] = np.nan
    acc[ACC_STEPS] = 0.0
    acc[ACC_POSED] = 0.0
    acc[ACC_LAST_UNDOCKED] = -1.0
    acc[ACC_LAST_W] = 0.0
    acc[ACC_LAST_U] = 0.0
    acc[ACC_TRACK_SUM] = 0.0
    acc[ACC_TRACK_MAX] = 0.0
    acc[ACC_TRACK_N] = 0.0
    acc[ACC_TRACK_END] = np.nan
    for i in range(n):
        b0 = q0[2 + i] - q0[3 + i]
        offsets[i] = b0 - wrap_angle(b0)
        max_beta[i] = abs(b0 - offsets[i])


@jit
def sample(
    acc: FloatArray,
    max_beta: FloatArray,
    offsets: FloatArray,
    q: FloatArray,
    k: int,
    t: float,
    goal: FloatArray,
    beta_max: FloatArray,
) -> bool:
    """Account for the true state ``q`` at sample ``k`` (time ``t``); True at a jackknife.

    ``goal`` is ``(x_d, y_d, θ_d, cos θ_d, sin θ_d)``.
    """
    m = q.shape[0]
    n = m - 3
    dx, dy = q[0] - goal[GOAL_X], q[1] - goal[GOAL_Y]
    ex, ey = goal[GOAL_COS] * dx + goal[GOAL_SIN] * dy, -goal[GOAL_SIN] * dx + goal[GOAL_COS] * dy
    # the distance and the heading only near the goal (the square's test is only a
    # shortcut); sqrt, not hypot, which the lanes' loop of this test could not vectorise
    settled = False
    r2 = ex * ex + ey * ey
    if r2 <= 4.0 * SETTLE_POSITION * SETTLE_POSITION:
        eth = wrap_angle(q[m - 1] - goal[GOAL_THETA])
        settled = math.sqrt(r2) <= SETTLE_POSITION and abs(eth) <= SETTLE_HEADING
    if not settled:
        acc[ACC_LAST_OUT] = k
    straight = settled
    watch = math.isnan(acc[ACC_JK_T])
    for i in range(n):
        bt = q[2 + i] - q[3 + i] - offsets[i]
        b = abs(bt)
        straight = straight and b <= DOCK_BETA
        if k > 0 and b > max_beta[i]:
            max_beta[i] = b
        if watch and b > beta_max[i]:
            acc[ACC_JK_T] = t
            acc[ACC_JK_J] = i + 1.0
            acc[ACC_JK_A] = bt
            watch = False
    acc[ACC_POSED] = 1.0 if straight else 0.0
    return not math.isnan(acc[ACC_JK_T])


@jit
def sample_lanes(
    A: FloatArray,
    MB: FloatArray,
    OFF: FloatArray,
    X: FloatArray,
    k: int,
    t: float,
    GL: FloatArray,
    BM: FloatArray,
    nl: int,
) -> None:
    """:func:`sample` for ``nl`` lanes at once, without branches (:mod:`ntrailer.engine.lanes`).

    Column ``b`` of each array is lane ``b``'s: ``A`` (:data:`ACCUMULATOR`, nl) the
    accumulators, ``MB``, ``OFF``, ``BM`` (n, nl) the largest joint angles, the joint
    offsets and the jackknife limits, ``X`` (n + 3, nl) the states, ``GL`` (5, nl) the
    goals. The same operations as :func:`sample`, the decisions as selects (a lane has
    jackknifed when ``A[ACC_JK_T]`` is no longer NaN).
    """
    m = X.shape[0]
    n = m - 3
    for b in range(nl):
        dx, dy = X[0, b] - GL[GOAL_X, b], X[1, b] - GL[GOAL_Y, b]
        cg, sg = GL[GOAL_COS, b], GL[GOAL_SIN, b]
        ex, ey = cg * dx + sg * dy, -sg * dx + cg * dy
        eth = wrap_angle(X[m - 1, b] - GL[GOAL_THETA, b])
        settled = (math.sqrt(ex * ex + ey * ey) <= SETTLE_POSITION) & (abs(eth) <= SETTLE_HEADING)
        A[ACC_LAST_OUT, b] = A[ACC_LAST_OUT, b] if settled else k
        A[ACC_POSED, b] = 1.0 if settled else 0.0
    for i in range(n):
        for b in range(nl):
            bt = X[2 + i, b] - X[3 + i, b] - OFF[i, b]
            bb = abs(bt)
            A[ACC_POSED, b] = A[ACC_POSED, b] if bb <= DOCK_BETA else 0.0
            MB[i, b] = bb if (k > 0) & (bb > MB[i, b]) else MB[i, b]
            hit = np.isnan(A[ACC_JK_T, b]) & (bb > BM[i, b])
            A[ACC_JK_T, b] = t if hit else A[ACC_JK_T, b]
            A[ACC_JK_J, b] = i + 1.0 if hit else A[ACC_JK_J, b]
            A[ACC_JK_A, b] = bt if hit else A[ACC_JK_A, b]


@jit
def applied_lanes(A: FloatArray, W: FloatArray, U: FloatArray, nl: int) -> None:
    """:func:`applied` for ``nl`` lanes at once (``A`` as in :func:`sample_lanes`)."""
    for b in range(nl):
        w0, u0 = W[b], U[b]
        held = (A[ACC_POSED, b] == 1.0) & (w0 == 0.0) & (u0 == 0.0)
        A[ACC_LAST_UNDOCKED, b] = A[ACC_LAST_UNDOCKED, b] if held else A[ACC_STEPS, b]
        A[ACC_LAST_W, b] = w0
        A[ACC_LAST_U, b] = u0
        A[ACC_STEPS, b] += 1.0
        A[ACC_MAX_W, b] = abs(w0) if abs(w0) > A[ACC_MAX_W, b] else A[ACC_MAX_W, b]
        A[ACC_MAX_U, b] = abs(u0) if abs(u0) > A[ACC_MAX_U, b] else A[ACC_MAX_U, b]


@jit
def bad_lanes(X: FloatArray, BAD: FloatArray, nl: int) -> None:
    """``BAD[b] = 1.0`` where :func:`check_state` would fail lane ``b``'s state, else 0.0."""
    for b in range(nl):
        BAD[b] = 0.0
    for i in range(X.shape[0]):
        for b in range(nl):
            BAD[b] = BAD[b] if abs(X[i, b]) <= STATE_LIMIT else 1.0  # NaN too


@jit
def path_points(T: FloatArray) -> int:
    """How many points a follower's path table holds (its padding rows are zeros).

    Column 4 of :func:`ntrailer.control.strategy.follow_table` is the index of each point's
    section's last point, the path's last index on its last real row.
    """
    last = 0.0
    for i in range(T.shape[0]):
        last = max(last, T[i, 4])
    return int(last) + 1


@jit
def track(acc: FloatArray, T: FloatArray, npts: int, q: FloatArray) -> None:
    """Account for the distance of the last trailer's axle midpoint from the path.

    The exact point-to-segment distance to the nearest of the polyline's segments
    (:func:`ntrailer.model.path.lateral_errors`, which computes it vectorised from the
    recorded states), and the distance to the path's last point (``end_error`` if
    this sample is the run's last). ``T`` is the follower's path table with ``npts``
    points (:func:`path_points`).
    """
    x, y = q[0], q[1]
    best = np.inf
    for i in range(npts - 1):
        dx, dy = T[i + 1, 0] - T[i, 0], T[i + 1, 1] - T[i, 1]
        qx, qy = x - T[i, 0], y - T[i, 1]
        f = (qx * dx + qy * dy) * (1.0 / (dx * dx + dy * dy))
        f = min(max(f, 0.0), 1.0)
        ex, ey = qx - f * dx, qy - f * dy
        best = min(best, ex * ex + ey * ey)
    d = math.sqrt(best) if math.isfinite(x) and math.isfinite(y) else np.nan
    acc[ACC_TRACK_SUM] += d * d
    acc[ACC_TRACK_MAX] = max(acc[ACC_TRACK_MAX], d)
    acc[ACC_TRACK_N] += 1.0
    acc[ACC_TRACK_END] = math.hypot(x - T[npts - 1, 0], y - T[npts - 1, 1])


@jit
def applied(acc: FloatArray, w0: float, u0: float) -> None:
    """Account for the tractor input applied over a sample (after :func:`sample` of it)."""
    if not (acc[ACC_POSED] == 1.0 and w0 == 0.0 and u0 == 0.0):
        acc[ACC_LAST_UNDOCKED] = acc[ACC_STEPS]
    acc[ACC_LAST_W] = w0
    acc[ACC_LAST_U] = u0
    acc[ACC_STEPS] += 1.0
    if abs(w0) > acc[ACC_MAX_W]:
        acc[ACC_MAX_W] = abs(w0)
    if abs(u0) > acc[ACC_MAX_U]:
        acc[ACC_MAX_U] = abs(u0)


@jit
def check_state(acc: FloatArray, q: FloatArray, t: float) -> bool:
    """Mark the run failed at ``t`` if ``q`` is not finite or has diverged; True if so."""
    bad = False
    for i in range(q.shape[0]):
        bad |= not abs(q[i]) <= STATE_LIMIT  # true for NaN too
    if not bad:
        return False
    acc[ACC_STATUS] = STATUS_DIVERGED
    for i in range(q.shape[0]):
        if not math.isfinite(q[i]):
            acc[ACC_STATUS] = STATUS_NON_FINITE
    acc[ACC_FAIL_T] = t
    return True


def fail_no_plan(acc: FloatArray, t: float) -> None:
    """Mark the run failed at ``t``: a searched dock found no plan (status ``no_plan``)."""
    acc[ACC_STATUS] = STATUS_NO_PLAN
    acc[ACC_FAIL_T] = t


def fail_unstable(acc: FloatArray, t: float) -> None:
    """Mark the run failed at ``t``: its plant became unstable (status ``unstable``)."""
    acc[ACC_STATUS] = STATUS_UNSTABLE
    acc[ACC_FAIL_T] = t


@jit
def stop(acc: FloatArray) -> None:
    """Mark the run as ended at its first jackknife."""
    acc[ACC_STATUS] = STATUS_STOPPED_ON_JACKKNIFE


@jit
def finish(
    acc: FloatArray, q: FloatArray, goal: FloatArray, dt: float, park_time: float, row: FloatArray
) -> None:
    """Write the metrics row (:data:`METRICS`) of a run that ended at state ``q``."""
    m = q.shape[0]
    dx, dy = q[0] - goal[GOAL_X], q[1] - goal[GOAL_Y]
    ex, ey = goal[GOAL_COS] * dx + goal[GOAL_SIN] * dy, -goal[GOAL_SIN] * dx + goal[GOAL_COS] * dy
    row[M_FINAL_POSITION_ERROR] = math.hypot(ex, ey)
    row[M_FINAL_HEADING_ERROR] = wrap_angle(q[m - 1] - goal[GOAL_THETA])
    settled = row[M_FINAL_POSITION_ERROR] <= SETTLE_POSITION
    settled = settled and abs(row[M_FINAL_HEADING_ERROR]) <= SETTLE_HEADING
    if settled and acc[ACC_STATUS] < STATUS_NON_FINITE:
        row[M_SETTLING_TIME] = 0.0 if acc[ACC_LAST_OUT] < 0.0 else (acc[ACC_LAST_OUT] + 1.0) * dt
    else:
        row[M_SETTLING_TIME] = np.nan
    row[M_MAX_ABS_W0] = acc[ACC_MAX_W]
    row[M_MAX_ABS_U0] = acc[ACC_MAX_U]
    row[M_JACKKNIFE_TIME] = acc[ACC_JK_T]
    row[M_JACKKNIFE_JOINT] = acc[ACC_JK_J]
    row[M_JACKKNIFE_ANGLE] = acc[ACC_JK_A]
    row[M_STOPPED_ON_JACKKNIFE] = 1.0 if acc[ACC_STATUS] == STATUS_STOPPED_ON_JACKKNIFE else 0.0
    row[M_SAMPLES] = acc[ACC_STEPS]
    row[M_PARK_TIME] = park_time
    row[M_STATUS] = acc[ACC_STATUS]
    row[M_FAILURE_TIME] = acc[ACC_FAIL_T]
    # the last sample: docked if posed with the last input (0, 0) still held
    held = acc[ACC_LAST_W] == 0.0 and acc[ACC_LAST_U] == 0.0
    docked = acc[ACC_POSED] == 1.0 and held and acc[ACC_STATUS] < STATUS_NON_FINITE
    row[M_DOCKED] = 1.0 if docked else 0.0
    row[M_DOCK_TIME] = (acc[ACC_LAST_UNDOCKED] + 1.0) * dt if docked else np.nan
    tracked = acc[ACC_TRACK_N] > 0.0
    rms = math.sqrt(acc[ACC_TRACK_SUM] / acc[ACC_TRACK_N]) if tracked else np.nan
    row[M_TRACKING_ERROR_RMS] = rms
    row[M_TRACKING_ERROR_MAX] = acc[ACC_TRACK_MAX] if tracked else np.nan
    row[M_END_ERROR] = acc[ACC_TRACK_END]


def final_joint_angles(q0: FloatArray, q: FloatArray) -> list[float]:
    """The tracked joint angles ``β_i`` (rad) of the state ``q`` of a run that began at ``q0``."""
    out = []
    for i in range(len(q0) - 3):
        b0 = q0[2 + i] - q0[3 + i]
        out.append(float(q[2 + i] - q[3 + i] - (b0 - wrap_angle(b0))))
    return out


def summary(
    row: FloatArray, max_beta: FloatArray, final_beta: list[float] | None = None
) -> dict[str, Any]:
    """The ``"summary"`` of a result from a metrics row and the largest ``|β_i|``.

    Keys: ``final_position_error`` (m), ``final_heading_error`` (rad),
    ``max_joint_angle`` and ``max_joint_angles`` (rad), ``settling_time`` (s or
    None), ``jackknife`` (None or ``{"time", "joint", "angle"}``), ``max_abs_w0``
    (rad/s), ``max_abs_u0`` (m/s), ``stopped_on_jackknife``, ``status``
    (:data:`STATUS`), ``failure_time`` (s or None), ``docked``, ``dock_time`` (s or
    None), ``final_joint_angles`` (rad) and, for strategy ``follow`` only,
    ``tracking_error_rms``, ``tracking_error_max`` and ``end_error`` (m; :func:`track`).
    """
    m = dict(zip(METRICS, row.tolist()))
    jk = None
    if not math.isnan(m["jackknife_time"]):
        jk = {
            "time": m["jackknife_time"],
            "joint": int(m["jackknife_joint"]),
            "angle": m["jackknife_angle"],
        }
    beta = [float(b) for b in max_beta]
    return {
        "final_position_error": m["final_position_error"],
        "final_heading_error": m["final_heading_error"],
        "max_joint_angle": max(beta) if beta else 0.0,
        "max_joint_angles": beta,
        "settling_time": None if math.isnan(m["settling_time"]) else m["settling_time"],
        "jackknife": jk,
        "max_abs_w0": m["max_abs_w0"],
        "max_abs_u0": m["max_abs_u0"],
        "stopped_on_jackknife": bool(m["stopped_on_jackknife"]),
        "status": STATUS[int(m["status"])],
        "failure_time": None if math.isnan(m["failure_time"]) else m["failure_time"],
        "docked": bool(m["docked"]),
        "dock_time": None if math.isnan(m["dock_time"]) else m["dock_time"],
        "final_joint_angles": final_beta,
        **(
            {}
            if math.isnan(m["tracking_error_rms"])
            else {k: m[k] for k in ("tracking_error_rms", "tracking_error_max", "end_error")}
        ),
    }

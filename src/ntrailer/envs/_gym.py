"""The compiled step of the Gymnasium environments (:mod:`ntrailer.envs`), for B envs at once.

One env step holds the scaled, limited action over ``period`` engine samples of the
kinematic plant (:func:`ntrailer.plants.kinematic.advance`, the engine's own RK4 step), then
writes the observation and the flags of every env. :func:`step_serial` runs the
envs on the calling thread (the single env is a batch of one), :func:`step_parallel`
spreads them over numba's threads (the vector env); both call :func:`step_env`, so a
vector env's step is bit for bit that of its single envs.

This module needs no gymnasium: the spaces, seeding and autoreset live in
:mod:`ntrailer.envs`.
"""

# ruff: noqa: E501

from __future__ import annotations

import math
from typing import NamedTuple

import numba as nb
import numpy as np
from numpy.typing import NDArray

from .._jit import jit, parallel
from ..control._offsets import (
    E_CG,
    E_DOCKED,
    E_DT,
    E_DUMAX,
    E_DWMAX,
    E_PERIOD,
    E_POS_SCALE,
    E_SCALE,
    E_SG,
    E_SIZE,
    E_SUB,
    E_THD,
    E_TOL_HEAD,
    E_TOL_POS,
    E_UMAX,
    E_WMAX,
    E_XD,
    E_YD,
)
from ..control.law import to_goal_frame, wrap_angle
from ..engine.metrics import DOCK_BETA
from ..model.limits import limit
from ..model.slip import slip_value
from ..plants.kinematic import advance

__all__ = [
    "E_SIZE",
    "EnvArrays",
    "begin_env",
    "begin_serial",
    "features",
    "episode_outcome",
    "step_env",
    "step_parallel",
    "step_serial",
]

FloatArray = NDArray[np.float64]

# the env parameter vector E: ntrailer.control.layout.ENV (E_... in ntrailer.control._offsets)


class EnvArrays(NamedTuple):
    """The per-env arrays of a batch of ``B`` envs, row ``i`` env ``i``: the compiled step's state.

    One argument of the kernels (numba types a named tuple of arrays, fields by name);
    :meth:`zeros` makes them for ``m = n + 3`` state components.
    """

    Q: FloatArray
    """(B, m) the true state."""
    QM: FloatArray
    """(B, m) the measured state: ``Q`` plus ``NOISE`` when noisy."""
    OFF: FloatArray
    """(B, n) each joint's start in multiples of 2π (rad), removed from ``β_i``."""
    APP: FloatArray
    """(B, 2) the input ``(ω_0, u_0)`` applied over the last env step."""
    STEPS: NDArray[np.int64]
    """(B,) env steps since the episode began."""
    NOISE: FloatArray
    """(B, m) the noise of the next measurement."""
    WORK: FloatArray
    """(B, 6 m) the RK4 step's scratch."""
    OBS: FloatArray
    """(B, 6 + 2 n) the observation (:func:`features`)."""
    ACH: FloatArray
    """(B, 4) the achieved goal."""
    FLAGS: NDArray[np.bool_]
    """(B, 2) ``(success, jackknife)`` of the true state."""
    BETA: FloatArray
    """(B, n) the joint angles (rad)."""
    SLIP: FloatArray
    """(B, 2) the mean true slip over the last env step."""
    D: FloatArray
    """(B, 3 + n) the draws of a random start: the goal-frame pose, then every ``β_i``."""

    @classmethod
    def zeros(cls, count: int, m: int) -> EnvArrays:
        """Zeros for ``count`` envs of ``m`` state components (``WORK`` uninitialised)."""
        n = m - 3
        return cls(
            np.zeros((count, m)),
            np.zeros((count, m)),
            np.zeros((count, n)),
            np.zeros((count, 2)),
            np.zeros(count, dtype=np.int64),
            np.zeros((count, m)),
            np.empty((count, 6 * m)),
            np.zeros((count, 6 + 2 * n)),
            np.zeros((count, 4)),
            np.zeros((count, 2), dtype=np.bool_),
            np.zeros((count, n)),
            np.zeros((count, 2)),
            np.zeros((count, 3 + n)),
        )


_NO_TABLE = np.zeros((1, 3, 2))  # the env takes named slip profiles only


@jit
def features(
    qm: FloatArray, w0: float, u0: float, E: FloatArray, obs: FloatArray, ach: FloatArray
) -> None:
    """The observation and the achieved goal of the measured state ``qm`` (compiled).

    ``obs = (x/s, y/s, cos θ, sin θ, cos β_1, sin β_1, …, cos β_n, sin β_n, ω_0/ω_max,
    u_0/u_max)``: the last trailer's pose in the goal frame (position over the scale
    ``s``), the joint angles ``β_i = θ_{i-1} - θ_i`` and the last applied action, as a
    fraction of the limits. ``ach`` is its first four entries.
    """
    m = qm.shape[0]
    n = m - 3
    ex, ey, eth = to_goal_frame(
        qm[0], qm[1], qm[m - 1], E[E_XD], E[E_YD], E[E_THD], E[E_CG], E[E_SG]
    )
    s = E[E_POS_SCALE]
    obs[0] = ex / s
    obs[1] = ey / s
    obs[2] = math.cos(eth)
    obs[3] = math.sin(eth)
    for i in range(n):
        b = qm[2 + i] - qm[3 + i]
        obs[4 + 2 * i] = math.cos(b)
        obs[5 + 2 * i] = math.sin(b)
    obs[4 + 2 * n] = w0 / E[E_WMAX]
    obs[5 + 2 * n] = u0 / E[E_UMAX]
    for i in range(4):
        ach[i] = obs[i]


@jit
def episode_outcome(
    q: FloatArray, off: FloatArray, E: FloatArray, beta_max: FloatArray, beta: FloatArray
) -> tuple[bool, bool]:
    """``(success, jackknife)`` of the true state ``q``; the tracked ``β_i`` go to ``beta``.

    Success: the last trailer within ``E_TOL_POS`` (m) and ``E_TOL_HEAD`` (rad) of the
    goal, and, if ``E_DOCKED`` is set, every ``|β_i| <=`` :data:`~ntrailer.engine.metrics.DOCK_BETA`.
    Jackknife: some ``|β_i| > beta_max_i``.
    """
    m = q.shape[0]
    n = m - 3
    ex, ey, eth = to_goal_frame(q[0], q[1], q[m - 1], E[E_XD], E[E_YD], E[E_THD], E[E_CG], E[E_SG])
    success = math.hypot(ex, ey) <= E[E_TOL_POS] and abs(wrap_angle(eth)) <= E[E_TOL_HEAD]
    jack = False
    for i in range(n):
        b = q[2 + i] - q[3 + i] - off[i]
        beta[i] = b
        if abs(b) > beta_max[i]:
            jack = True
        if E[E_DOCKED] == 1.0 and abs(b) > DOCK_BETA:
            success = False
    return success, jack


@jit
def begin_env(
    i: int, drawn: bool, E: FloatArray, beta_max: FloatArray, noisy: bool, envs: EnvArrays
) -> None:
    """Start an episode of env ``i`` (compiled).

    If ``drawn``, the start comes from the draws ``D[i] = (x, y, θ, β_1..β_n)``: the last
    trailer at ``(x, y, θ)`` in the goal frame and ``θ_{i-1} = θ_i + β_i``; otherwise
    ``Q[i]`` already holds it. ``NOISE[i]`` is the first measurement's noise (arrays of
    :class:`EnvArrays`).
    """
    q = envs.Q[i]
    m = q.shape[0]
    n = m - 3
    if drawn:
        d = envs.D[i]
        x, y = d[0], d[1]
        c, s = E[E_CG], E[E_SG]
        q[0] = E[E_XD] + c * x - s * y
        q[1] = E[E_YD] + s * x + c * y
        q[2 + n] = E[E_THD] + d[2]
        for j in range(n, 0, -1):
            q[1 + j] = q[2 + j] + d[2 + j]
    for j in range(n):
        b0 = q[2 + j] - q[3 + j]
        envs.OFF[i, j] = b0 - wrap_angle(b0)
    envs.APP[i, 0] = 0.0
    envs.APP[i, 1] = 0.0
    envs.STEPS[i] = 0
    envs.SLIP[i, 0] = 0.0
    envs.SLIP[i, 1] = 0.0
    qm = envs.QM[i]
    for j in range(m):
        qm[j] = q[j] + envs.NOISE[i, j] if noisy else q[j]
    features(qm, 0.0, 0.0, E, envs.OBS[i], envs.ACH[i])
    success, jack = episode_outcome(q, envs.OFF[i], E, beta_max, envs.BETA[i])
    envs.FLAGS[i, 0] = success
    envs.FLAGS[i, 1] = jack


@jit
def begin_serial(E, beta_max, noisy, envs, starting, drawn):
    """:func:`begin_env` for every env with ``starting[i]`` (``drawn[i]``: from ``D[i]``)."""
    for i in range(envs.Q.shape[0]):
        if starting[i]:
            begin_env(i, drawn[i], E, beta_max, noisy, envs)


@jit
def step_env(
    i: int,
    E: FloatArray,
    G: FloatArray,
    beta_max: FloatArray,
    kind: int,
    p: FloatArray,
    A: FloatArray,
    noisy: bool,
    envs: EnvArrays,
) -> None:
    """One step of env ``i`` under the action ``A[i]`` (compiled; arrays indexed by env).

    The action, clipped to ``[-1, 1]``, is scaled to ``(a_0 ω_max, a_1 u_max)``, and the
    rate limits act against the input applied over the previous env step
    (:func:`ntrailer.model.limits.limit`, over the env step's ``period · dt``). The input is
    held over ``period`` engine samples of ``sub`` RK4 steps each, under the true slip
    ``(kind, p)`` at the episode's time. ``SLIP[i]`` gets the mean true slip over the
    step (each sample's at its midpoint), ``QM[i]`` the measured state (``Q[i] +
    NOISE[i]`` when ``noisy``), ``OBS[i]`` and ``ACH[i]`` its :func:`features`,
    ``FLAGS[i]`` ``(success, jackknife)`` of the true state, ``BETA[i]`` its joint angles
    (arrays of :class:`EnvArrays`).
    """
    dt = E[E_DT]
    period = int(E[E_PERIOD])
    sub = int(E[E_SUB])
    h = dt / sub
    a0 = max(-1.0, min(1.0, A[i, 0]))
    a1 = max(-1.0, min(1.0, A[i, 1]))
    w0, u0 = limit(
        a0 * E[E_WMAX],
        a1 * E[E_UMAX],
        envs.APP[i, 0],
        envs.APP[i, 1],
        E[E_WMAX],
        E[E_UMAX],
        E[E_DWMAX],
        E[E_DUMAX],
        E[E_SCALE] == 1.0,
        period * dt,
    )
    q = envs.Q[i]
    work = envs.WORK[i]
    t0 = envs.STEPS[i] * period * dt
    # the period's samples as one call of their period * sub RK4 steps: the same steps
    # as sample by sample, at the times t0 + j h (equal to the samples' within round-off)
    advance(
        q, 0, t0, w0, u0, G, kind, p, 0, _NO_TABLE, 0, period * sub, h, work, q, 0, False, work, 0
    )
    sw, su = 0.0, 0.0
    if kind != 0:
        for s in range(period):
            dw, du = slip_value(kind, p, 0, t0 + (s + 0.5) * dt)
            sw += dw
            su += du
    envs.SLIP[i, 0] = sw / period
    envs.SLIP[i, 1] = su / period
    envs.APP[i, 0] = w0
    envs.APP[i, 1] = u0
    envs.STEPS[i] += 1
    m = q.shape[0]
    qm = envs.QM[i]
    for j in range(m):
        qm[j] = q[j] + envs.NOISE[i, j] if noisy else q[j]
    features(qm, w0, u0, E, envs.OBS[i], envs.ACH[i])
    success, jack = episode_outcome(q, envs.OFF[i], E, beta_max, envs.BETA[i])
    envs.FLAGS[i, 0] = success
    envs.FLAGS[i, 1] = jack


@jit
def step_serial(E, G, beta_max, kind, p, A, noisy, envs, active):
    """Step every active env ``i`` (:func:`step_env`); ``prange``: see :data:`step_parallel`."""
    for i in nb.prange(envs.Q.shape[0]):
        if active[i]:
            step_env(i, E, G, beta_max, kind, p, A, noisy, envs)


step_parallel = parallel(step_serial)
""":func:`step_serial` over numba's threads (its ``prange`` in parallel)."""

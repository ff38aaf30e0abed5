r"""Wheel slip of the last trailer (eqs. (3), (26)) and slip estimators (eqs. (17)-(19)).

Slip ``δ = (δ_ω, δ_u)`` (rad/s, m/s) is added to the last trailer's velocities
(eq. 3). A *slip profile* is any callable ``t -> (δ_ω, δ_u)``; :func:`parse_slip`
builds the named ones from a short text spec (the CLI's ``--slip``):

=============================  ====================================================
spec                           slip ``(δ_ω, δ_u)`` at time ``t`` (s)
=============================  ====================================================
``none``                       ``(0, 0)``
``paper``                      ``(1, 1)`` for ``0.05 <= t <= 0.2``, else 0 (eq. 26)
``constant:DW,DU``             ``(DW, DU)`` always
``step:T0,DW,DU``              ``(DW, DU)`` for ``t >= T0``, else 0
``pulse:T0,T1,DW,DU``          ``(DW, DU)`` for ``T0 <= t <= T1``, else 0
``sine:AW,AU,FREQ[,PHASE]``    ``(AW, AU) sin(2π FREQ t + PHASE)`` (FREQ in Hz, PHASE in rad)
=============================  ====================================================

Estimators are pure functions of the sampled data: they take what the loop
measured and commanded at the previous sample and return ``δ̂``, holding no state
of their own. Their result feeds the compensation of eq. (21):
``v_n = law - δ̂``.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from .._jit import jit
from ..errors import InputError

__all__ = [
    "ESTIMATORS",
    "ESTIMATOR_CODES",
    "SLIP_CODES",
    "estimate_model_into",
    "paper_estimate",
    "slip_value",
    "SlipFunction",
    "SlipProfile",
    "estimate_model",
    "estimate_paper",
    "parse_slip",
]

SlipFunction = Callable[[float], tuple[float, float]]
"""A slip profile: time (s) -> ``(δ_ω, δ_u)`` (rad/s, m/s)."""

ESTIMATORS = ("none", "paper", "model")
"""Names of the slip estimators (``--estimator``)."""

ESTIMATOR_CODES = {name: i for i, name in enumerate(ESTIMATORS)}
"""The code of each estimator in the compiled step's parameters."""

SLIP_CODES = {"none": 0, "paper": 1, "constant": 2, "step": 3, "pulse": 4, "sine": 5}
"""The code of each named profile in the compiled plant step. Two more codes, 6 and 7,
mean a profile tabulated at the times the integrator needs (a Python callable):
piecewise constant (one value per RK4 step) and smooth (one per RK4 stage)."""

PAPER_PULSE = (0.05, 0.2)  # s: the slip of eq. (26) acts over this interval

# kind -> (parameter names, how many of them are required)
_KINDS: dict[str, tuple[tuple[str, ...], int]] = {
    "none": ((), 0),
    "paper": ((), 0),
    "constant": (("DW", "DU"), 2),
    "step": (("T0", "DW", "DU"), 3),
    "pulse": (("T0", "T1", "DW", "DU"), 4),
    "sine": (("AW", "AU", "FREQ", "PHASE"), 3),
}
_SYNTAX = "none, paper, constant:DW,DU, step:T0,DW,DU, pulse:T0,T1,DW,DU, sine:AW,AU,FREQ[,PHASE]"


@jit
def slip_value(kind: int, p: NDArray[np.float64], po: int, t: float) -> tuple[float, float]:
    """Slip ``(δ_ω, δ_u)`` (rad/s, m/s) of a named profile at time ``t`` (s).

    ``kind`` is the profile's code in :data:`SLIP_CODES`, ``p[po : po + 4]`` its four
    parameters in the order of the module table, padded with zeros (the ``sine``
    phase included).
    """
    if kind == 0:
        return 0.0, 0.0
    if kind == 1:
        if PAPER_PULSE[0] <= t <= PAPER_PULSE[1]:
            return 1.0, 1.0
        return 0.0, 0.0
    if kind == 2:
        return p[po + 0], p[po + 1]
    if kind == 3:
        if t >= p[po + 0]:
            return p[po + 1], p[po + 2]
        return 0.0, 0.0
    if kind == 4:
        if p[po + 0] <= t <= p[po + 1]:
            return p[po + 2], p[po + 3]
        return 0.0, 0.0
    s = math.sin(2.0 * math.pi * p[po + 2] * t + p[po + 3])
    return p[po + 0] * s, p[po + 1] * s


@dataclass(frozen=True)
class SlipProfile:
    """A named slip profile; call it with a time (s) to get ``(δ_ω, δ_u)``.

    Parameters
    ----------
    kind : str
        One of ``none, paper, constant, step, pulse, sine``.
    params : tuple of float
        The spec's numbers in the order of the table in the module docstring.
    """

    kind: str = "none"
    params: tuple[float, ...] = ()

    def __post_init__(self) -> None:
        if self.kind not in _KINDS:
            raise InputError(f"unknown slip profile {self.kind!r}; use one of: {_SYNTAX}")
        names, required = _KINDS[self.kind]
        if not required <= len(self.params) <= len(names):
            raise InputError(
                f"slip profile {self.kind!r} takes {','.join(names) or 'no values'}, "
                f"got {len(self.params)} value(s); syntax: {_SYNTAX}"
            )
        for name, value in zip(names, self.params):
            if not math.isfinite(value):
                raise InputError(f"slip {self.kind}: {name} = {value} is not a finite number")
        if self.kind == "pulse" and self.params[1] < self.params[0]:
            raise InputError(
                f"slip pulse: T1 = {self.params[1]:g} s is before T0 = {self.params[0]:g} s"
            )
        if self.kind == "sine" and self.params[2] < 0.0:
            raise InputError(f"slip sine: FREQ = {self.params[2]:g} Hz must be >= 0")

    @property
    def piecewise_constant(self) -> bool:
        """True for profiles that only jump (the simulator holds them per RK4 step)."""
        return self.kind != "sine"

    @property
    def spec(self) -> str:
        """The text spec that :func:`parse_slip` turns back into this profile."""
        if not self.params:
            return self.kind
        return self.kind + ":" + ",".join(repr(float(p)) for p in self.params)

    @property
    def code(self) -> int:
        """The profile's code in :data:`SLIP_CODES`."""
        return SLIP_CODES[self.kind]

    @property
    def array(self) -> NDArray[np.float64]:
        """The four parameters that :func:`slip_value` reads (zero-padded)."""
        out = np.zeros(4)
        out[: len(self.params)] = self.params
        return out

    def __call__(self, t: float) -> tuple[float, float]:
        """Slip ``(δ_ω, δ_u)`` (rad/s, m/s) at time ``t`` (s)."""
        return slip_value(self.code, self.array, 0, float(t))


def parse_slip(spec: str) -> SlipProfile:
    """Parse a slip spec such as ``paper`` or ``sine:0.5,0.2,1`` (see the module table).

    Raises
    ------
    ValueError
        Naming the bad spec, for an unknown kind, a wrong count or a non-number.
    """
    if not isinstance(spec, str):
        raise InputError(f"slip = {spec!r} must be a text spec ({_SYNTAX}) or a callable")
    kind, _, rest = spec.strip().partition(":")
    kind = kind.strip().lower()
    if kind not in _KINDS:
        raise InputError(f"unknown slip profile {spec!r}; use one of: {_SYNTAX}")
    values: list[float] = []
    if rest.strip():
        for item in rest.split(","):
            try:
                values.append(float(item))
            except ValueError:
                raise InputError(
                    f"slip spec {spec!r}: {item.strip()!r} is not a number; syntax: {_SYNTAX}"
                ) from None
    elif _ and _KINDS[kind][1]:
        raise InputError(f"slip spec {spec!r} has no values; syntax: {_SYNTAX}")
    return SlipProfile(kind, tuple(values))


@jit
def _project(
    theta_n: float, r_theta: float, r_x: float, r_y: float, dt: float
) -> tuple[float, float]:
    """``G#(q_n) r / dt`` with ``G = [[1, 0], [0, cos θ_n], [0, sin θ_n]]`` (``G# = Gᵀ``)."""
    return r_theta / dt, (math.cos(theta_n) * r_x + math.sin(theta_n) * r_y) / dt


@jit
def paper_estimate(
    Q: NDArray[np.float64],
    qo: int,
    R: NDArray[np.float64],
    ro: int,
    m: int,
    wn: float,
    un: float,
    dt: float,
) -> tuple[float, float]:
    """:func:`estimate_paper` of ``q = Q[qo : qo + m]`` and ``q_prev = R[ro : ro + m]``."""
    th0 = R[ro + m - 1]
    r_th = (Q[qo + m - 1] - th0) - wn * dt
    r_x = (Q[qo] - R[ro]) - un * math.cos(th0) * dt
    r_y = (Q[qo + 1] - R[ro + 1]) - un * math.sin(th0) * dt
    return _project(Q[qo + m - 1], r_th, r_x, r_y, dt)


@jit
def estimate_model_into(
    Q: NDArray[np.float64],
    qo: int,
    E: NDArray[np.float64],
    po: int,
    pwo: int,
    puo: int,
    m: int,
    dt: float,
    least_squares: bool,
) -> tuple[float, float]:
    """:func:`estimate_model` of ``q = Q[qo : qo + m]`` (the compiled step's form).

    ``E[po:]`` holds the slip-free prediction, ``E[pwo:]`` and ``E[puo:]`` the
    predictions under a unit slip in ``δ_ω`` and ``δ_u``, read only if ``least_squares``.
    """
    r0 = Q[qo + m - 1] - E[po + m - 1]
    r1 = Q[qo] - E[po]
    r2 = Q[qo + 1] - E[po + 1]
    if least_squares:
        s0 = E[pwo + m - 1] - E[po + m - 1]
        s1, s2 = E[pwo] - E[po], E[pwo + 1] - E[po + 1]
        v0 = E[puo + m - 1] - E[po + m - 1]
        v1, v2 = E[puo] - E[po], E[puo + 1] - E[po + 1]
        a11 = s0 * s0 + s1 * s1 + s2 * s2
        a12 = s0 * v0 + s1 * v1 + s2 * v2
        a22 = v0 * v0 + v1 * v1 + v2 * v2
        b1 = s0 * r0 + s1 * r1 + s2 * r2
        b2 = v0 * r0 + v1 * r1 + v2 * r2
        det = a11 * a22 - a12 * a12
        if det > 0.0:
            return (a22 * b1 - a12 * b2) / det, (a11 * b2 - a12 * b1) / det
    return _project(Q[qo + m - 1], r0, r1, r2, dt)


def estimate_paper(
    q: Sequence[float],
    q_prev: Sequence[float],
    vn_prev: tuple[float, float],
    dt: float,
) -> tuple[float, float]:
    r"""The paper's slip estimate, eqs. (17)-(19), read literally in a sampled loop.

    .. math::

        \hat\delta(k) = G^\#(q_n(k))\Big[\frac{q_n(k) - q_n(k-1)}{\Delta t}
                        - G(q_n(k-1))\, v_n(k-1)\Big]

    where ``q_n = (θ_n, x_n, y_n)``, the derivative is a backward difference of the
    sampled state, and ``v_n(k-1)`` is the last trailer's command at the previous
    sample (after compensation). Between samples the tractor input is held, so the
    last trailer's actual velocity drifts from ``v_n(k-1)`` as the joints move; this
    estimator reads that drift as slip.

    Parameters
    ----------
    q, q_prev : sequence of float, length n + 3
        Measured states at samples ``k`` and ``k-1``.
    vn_prev : (float, float)
        ``(ω_n, u_n)`` commanded at sample ``k-1`` (rad/s, m/s).
    dt : float
        Sample time (s).

    Returns
    -------
    (delta_w, delta_u) : tuple of float
        Estimated slip (rad/s, m/s).
    """
    q_arr = np.asarray(q, dtype=float)
    prev = np.asarray(q_prev, dtype=float)
    return paper_estimate(q_arr, 0, prev, 0, q_arr.size, vn_prev[0], vn_prev[1], dt)


def estimate_model(
    q: Sequence[float],
    q_predicted: Sequence[float],
    dt: float,
    sensitivity: tuple[Sequence[float], Sequence[float]] | None = None,
) -> tuple[float, float]:
    r"""Model-based slip estimate: the residual against a one-sample prediction.

    .. math::

        \hat\delta(k) = G^\#(q_n(k))\,\frac{q_n(k) - \hat q_n(k)}{\Delta t}

    where ``q̂(k)`` is the slip-free model integrated over one sample from the
    measured ``q(k-1)`` under the tractor input that was actually applied (held)
    over that sample. Unlike :func:`estimate_paper` it does not mistake the drift of
    the last trailer's velocity within a sample for slip: without slip it is zero
    up to round-off.

    A slip on ``θ_n`` also changes ``β_n`` and hence ``ω_n`` within the sample, by a
    relative ``O(u_n Δt / L_n)`` (5 % at the paper's 7.5 m/s, 5 cm and 1 ms). Given
    ``sensitivity``, the one-sample responses ``S = ∂q̂_n/∂δ`` of the model to a
    unit slip in ``δ_ω`` and in ``δ_u``, the estimate is instead the least-squares
    solution of ``S δ̂ = q_n(k) - q̂_n(k)``, which removes that first-order error.

    Parameters
    ----------
    q : sequence of float, length n + 3
        Measured state at sample ``k``.
    q_predicted : sequence of float, length n + 3
        Slip-free prediction of the state at sample ``k``.
    dt : float
        Sample time (s).
    sensitivity : (sequence, sequence), optional
        The predictions of the state at sample ``k`` under a constant slip of
        ``(1, 0)`` and of ``(0, 1)`` (rad/s, m/s), from the same ``q(k-1)`` and input.

    Returns
    -------
    (delta_w, delta_u) : tuple of float
        Estimated slip (rad/s, m/s), averaged over the previous sample.
    """
    q_arr = np.asarray(q, dtype=float)
    m = q_arr.size
    if sensitivity is None:
        E = np.asarray(q_predicted, dtype=float)
        return estimate_model_into(q_arr, 0, E, 0, 0, 0, m, dt, False)
    E = np.concatenate([np.asarray(v, dtype=float) for v in (q_predicted, *sensitivity)])
    return estimate_model_into(q_arr, 0, E, 0, m, 2 * m, m, dt, True)

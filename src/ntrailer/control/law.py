r"""The paper's discontinuous Lyapunov-based law for the last trailer (eqs. (12)-(16), (21)).

Everything is computed in the **goal frame**: the last trailer's pose relative to
a goal pose ``(x_d, y_d, θ_d)``, so that any goal works, not only the origin.
Two departures from a literal reading of the paper (``docs/paper-notes.md``):

* the sign function is ``s(x) = +1`` for ``x >= 0`` and ``-1`` for ``x < 0``
  (eq. (14) sets it to 0 for ``x < 0``, which stalls the trailer on that half-plane);
* the heading error is wrapped to ``(-π, π]`` (otherwise ``θ`` winds up).

The scalar functions here (:func:`wrap_angle`, :func:`sign`, :func:`law`) are
compiled with numba and are the very functions that the controller, the
simulator and the batch engine call (:mod:`ntrailer.control.controller`); the public
helpers :func:`goal_frame`, :func:`paper_law` and :func:`normalized_law` are thin
wrappers over them. :func:`lyapunov` is numpy and takes arrays of any shape.

Velocities are ordered ``(ω, u)``: angular first, then linear.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .._jit import jit
from .._trig import atan2, sincos
from ..errors import InputError

__all__ = [
    "Gains",
    "LAWS",
    "LAW_CODES",
    "goal_frame",
    "law",
    "lyapunov",
    "normalized_law",
    "paper_law",
    "sign",
    "wrap_angle",
]

TWO_PI = 2.0 * math.pi

LAWS = ("paper", "normalized")
"""The laws by name (``--law``): eq. (16), and eq. (16) with ``u_n / √r``."""

LAW_CODES = {name: i for i, name in enumerate(LAWS)}
"""The code of each law in the compiled step's parameters."""


@dataclass(frozen=True)
class Gains:
    """Gains of the law of eq. (16).

    Parameters
    ----------
    alpha_u : float
        ``α_u`` (1/(m·s)): gain of the linear velocity ``u_n``; the paper's ``k_u = 10``.
    alpha_w : float
        ``α_ω`` (1/s): gain of the angular velocity ``ω_n``; the paper's ``k_ω = 3``.
    """

    alpha_u: float = 10.0  # 1/(m s)
    alpha_w: float = 3.0  # 1/s

    def __post_init__(self) -> None:
        for name in ("alpha_u", "alpha_w"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise InputError(f"{name} = {value!r} must be a number")
            if not math.isfinite(value) or value <= 0.0:
                raise InputError(f"{name} = {value!r} must be a finite number > 0")
            object.__setattr__(self, name, float(value))


@jit
def wrap_angle(a: float) -> float:
    """Wrap an angle (rad) to ``(-π, π]``.

    ``a`` itself if it is in range, else ``π - ((π - a) mod 2π)``, written with
    ``floor`` so that every path computes the same bits; both are computed and one is
    selected, without a branch, so that a loop of it vectorises (:mod:`ntrailer.engine.lanes`).
    ``±inf`` and NaN give NaN.

    Examples
    --------
    >>> round(wrap_angle(3 * math.pi / 2), 12)
    -1.570796326795
    """
    b = math.pi - a
    out = math.pi - (b - TWO_PI * float(np.floor(b / TWO_PI)))
    return a if (-math.pi < a) & (a <= math.pi) else out


@jit
def sign(x: float) -> float:
    """The sign used by eqs. (15)-(16): ``+1`` for ``x >= 0``, ``-1`` for ``x < 0``."""
    return 1.0 if x >= 0.0 else -1.0


@jit
def to_goal_frame(
    x: float, y: float, theta: float, xd: float, yd: float, thd: float, cg: float, sg: float
) -> tuple[float, float, float]:
    """:func:`goal_frame` with ``cos θ_d``, ``sin θ_d`` given (``cg``, ``sg``)."""
    dx, dy = x - xd, y - yd
    return cg * dx + sg * dy, -sg * dx + cg * dy, wrap_angle(theta - thd)


def goal_frame(
    x: float, y: float, theta: float, goal: tuple[float, float, float]
) -> tuple[float, float, float]:
    """Pose ``(x, y, θ)`` (m, m, rad) of the last trailer in the frame of ``goal``.

    Returns ``(x', y', θ')`` with ``θ'`` wrapped to ``(-π, π]``.

    Examples
    --------
    >>> [round(v, 12) for v in goal_frame(1.0, 1.0, 0.0, (1.0, 0.0, math.pi / 2))]
    [1.0, 0.0, -1.570796326795]
    """
    xd, yd, thd = goal
    return to_goal_frame(x, y, theta, xd, yd, thd, math.cos(thd), math.sin(thd))


@jit
def law(
    code: int, x: float, y: float, theta: float, alpha_u: float, alpha_w: float
) -> tuple[float, float]:
    r"""The last trailer's command ``(ω_n, u_n)`` of law ``code`` (:data:`LAW_CODES`).

    Code 0 is eq. (16):

    .. math::

        u_n = \alpha_u\, s(x)\,\big[(y^2 - x^2)\cos\theta - 2xy\sin\theta\big], \qquad
        \omega_n = \alpha_\omega\, \mathrm{wrap}\big(\operatorname{atan2}(2xy, x^2 - y^2)
        - \theta\big)

    Code 1 divides that ``u_n`` by ``√(r / 1 m)`` (:func:`normalized_law`).

    ``sin``, ``cos`` and ``atan2`` are the project's own (:mod:`ntrailer._trig`), and
    both laws are computed and one selected, without branches: the lane engine runs
    this very function in a loop over a block of vehicles, which LLVM vectorises, so
    the scalar step and the lanes compute the same bits.
    """
    s, c = sincos(theta)
    u = alpha_u * sign(x) * ((y * y - x * x) * c - 2.0 * x * y * s)
    w = alpha_w * wrap_angle(atan2(2.0 * x * y, x * x - y * y) - theta)
    # not math.hypot: CPython's own differs from libm's (numba's) in the last bit
    # for about 0.6 % of arguments, and plain Python must compute the same bits
    r = math.sqrt(x * x + y * y)
    un = u / math.sqrt(r if r > 0.0 else 1.0)
    un = un if r > 0.0 else 0.0
    return w, (un if code == 1 else u)


def paper_law(x: float, y: float, theta: float, gains: Gains = Gains()) -> tuple[float, float]:
    r"""The last trailer's command of eq. (16), in the goal frame.

    .. math::

        u_n = \alpha_u\, s(x)\,\big[(y^2 - x^2)\cos\theta - 2xy\sin\theta\big], \qquad
        \omega_n = \alpha_\omega\, \mathrm{wrap}\big(\operatorname{atan2}(2xy, x^2 - y^2)
        - \theta\big)

    With the sign ``s`` of :func:`sign`, ``u_n = -α'(∂V/∂x cos θ + ∂V/∂y sin θ)``
    with ``α' = α_u r⁴ / V > 0`` for the ``V`` of :func:`lyapunov`, so ``V`` never
    increases along the slip-free motion (eq. (15)).

    Parameters
    ----------
    x, y : float
        Position (m) of the last trailer's axle midpoint in the goal frame.
    theta : float
        Heading (rad) in the goal frame.
    gains : Gains

    Returns
    -------
    (omega_n, u_n) : tuple of float
        Angular (rad/s) and linear (m/s) velocity of the last trailer.

    Examples
    --------
    >>> paper_law(1.0, 0.0, 0.0)  # on the +x axis, aligned: straight back
    (0.0, -10.0)
    """
    return law(0, x, y, theta, gains.alpha_u, gains.alpha_w)


def normalized_law(x: float, y: float, theta: float, gains: Gains = Gains()) -> tuple[float, float]:
    r"""A faster law: eq. (16) with ``u_n`` divided by ``√(r / 1 m)``.

    .. math::

        u_n = \frac{u_n^{(16)}}{\sqrt{r / r_0}}, \quad r_0 = 1\,\mathrm{m}, \qquad
        \omega_n = \omega_n^{(16)}

    The paper's ``u_n`` is quadratic in the distance ``r``, so ``r`` falls like
    ``1/(α_u t)``. Here ``u_n ∝ r^{3/2}``, so ``r`` falls like ``1/t²``. Since
    ``u_n`` is the paper's times a positive factor, ``dV/dt`` keeps its sign: ``V``
    still never increases (eq. 15). The law agrees with the paper's at 1 m.

    Dividing by ``r`` itself (``u_n ∝ r``, exponential in position) is too fast
    for the heading: the trailer's angular rate about the goal, ``u_n / r``, then
    stays finite, ``ω_n`` (gain ``α_ω``) cannot keep up, and the trailer arrives
    with a heading error of about 0.9 rad (measured in ``docs/practical.md``). With
    ``√r`` that rate, ``∝ √r``, goes to zero and the heading converges.

    Parameters and returns as :func:`paper_law`.
    """
    return law(1, x, y, theta, gains.alpha_u, gains.alpha_w)


def lyapunov(x: ArrayLike, y: ArrayLike) -> NDArray[np.float64]:
    r"""The Lyapunov function of eq. (15) with the sign fixed.

    .. math::

        V(x, y) = \exp\!\left(-\frac{|x|}{x^2 + y^2}\right), \qquad V(0, 0) := 0

    ``0 <= V <= 1``; ``V = 1`` on the goal's ``y`` axis and ``V -> 0`` at the goal.

    Parameters
    ----------
    x, y : array_like
        Position (m) of the last trailer in the goal frame.

    Returns
    -------
    V : ndarray
        Same shape as the broadcast of ``x`` and ``y``; dimensionless.
    """
    x, y = np.broadcast_arrays(np.asarray(x, dtype=float), np.asarray(y, dtype=float))
    r2 = x * x + y * y
    out = np.zeros(x.shape)
    nz = r2 > 0.0
    out[nz] = np.exp(-np.abs(x[nz]) / r2[nz])
    return out

r"""Actuator limits on the tractor input ``(ω_0, u_0)`` and on its rate of change.

The scalar functions here are compiled (:mod:`ntrailer._jit`) and are the ones the
controller step calls (:mod:`ntrailer.control.controller`). Velocities are ordered
``(ω, u)``: angular first, then linear.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from .._jit import jit

__all__ = ["Limits", "SATURATIONS", "car_like", "saturate", "limit", "limit_input"]

SATURATIONS = ("scale", "clip")
"""``scale``: one common factor for ``(ω_0, u_0)``; ``clip``: each component on its own."""


@dataclass(frozen=True)
class Limits:
    """Actuator limits on the tractor input ``(ω_0, u_0)``; ``inf`` means none.

    Parameters
    ----------
    w_max : float
        ``|ω_0|`` limit (rad/s).
    u_max : float
        ``|u_0|`` limit (m/s).
    dw_max : float
        ``|dω_0/dt|`` limit (rad/s²).
    du_max : float
        ``|du_0/dt|`` limit (m/s²).
    mode : {"scale", "clip"}
        ``scale``: one common factor for both components; ``clip``: each on its own.
    """

    w_max: float = math.inf  # rad/s
    u_max: float = math.inf  # m/s
    dw_max: float = math.inf  # rad/s^2
    du_max: float = math.inf  # m/s^2
    mode: str = "scale"

    @property
    def active(self) -> bool:
        """True when some limit is finite."""
        return any(math.isfinite(v) for v in (self.w_max, self.u_max, self.dw_max, self.du_max))


@jit
def saturate(a: float, b: float, a_max: float, b_max: float, scale: bool) -> tuple[float, float]:
    """Bring ``(a, b)`` inside ``|a| <= a_max, |b| <= b_max`` (by one factor if ``scale``).

    With ``scale``: ``c = a_max / |a|`` if ``|a| > a_max`` (else 1), then ``c = b_max / |b|``
    if ``|b| c > b_max``, and ``(a, b)`` itself if ``c = 1``, else ``(a c, b c)`` clipped
    (the clip only removes round-off: ``a (a_max / |a|)`` can exceed ``a_max`` by 1 ulp).
    Without: each clipped. Every case is computed and one selected, without branches
    (the lane engine runs this in a vectorised loop; the divisions are by 1 where unused).
    """
    aa, ab = abs(a), abs(b)
    over_a = aa > a_max
    c = a_max / (aa if over_a else 1.0) if over_a else 1.0
    over_b = ab * c > b_max
    c = b_max / (ab if over_b else 1.0) if over_b else c
    sa = max(-a_max, min(a_max, a * c))
    sb = max(-b_max, min(b_max, b * c))
    ka = max(-a_max, min(a_max, a))
    kb = max(-b_max, min(b_max, b))
    same = c == 1.0
    return ((a if same else sa) if scale else ka), ((b if same else sb) if scale else kb)


@jit
def limit(
    w: float,
    u: float,
    w_prev: float,
    u_prev: float,
    w_max: float,
    u_max: float,
    dw_max: float,
    du_max: float,
    scale: bool,
    dt: float,
) -> tuple[float, float]:
    """:func:`limit_input` on plain floats (the compiled step's form), without branches.

    The magnitudes' :func:`saturate` applies if ``w_max`` or ``u_max`` is finite, the rates'
    if ``dw_max`` or ``du_max`` is (each computed, and selected).
    """
    fw, fu = saturate(w, u, w_max, u_max, scale)
    mags = (w_max < math.inf) | (u_max < math.inf)
    w = fw if mags else w
    u = fu if mags else u
    dw, du = saturate(w - w_prev, u - u_prev, dw_max * dt, du_max * dt, scale)
    rw = max(-w_max, min(w_max, w_prev + dw))  # exact, despite round-off
    ru = max(-u_max, min(u_max, u_prev + du))
    rates = (dw_max < math.inf) | (du_max < math.inf)
    return (rw if rates else w), (ru if rates else u)


def limit_input(
    w: float, u: float, w_prev: float, u_prev: float, limits: Limits, dt: float
) -> tuple[float, float]:
    r"""The tractor input actually applied, given the commanded one and the limits.

    First the magnitudes: with ``mode="scale"``,

    .. math::

        (\omega_0, u_0) \leftarrow c\,(\omega_0, u_0), \qquad
        c = \min\big(1, \tfrac{\omega_{max}}{|\omega_0|}, \tfrac{u_{max}}{|u_0|}\big).

    Every ``J_i`` is linear in the velocities, so every unit's velocity, the last
    trailer's included, is scaled by the same ``c > 0``: the last trailer keeps
    its direction of motion and ``dV/dt = c · dV/dt|_{unlimited} <= 0`` (eq. 15).
    With ``mode="clip"`` each component is clipped, which turns the direction.

    Then the rates: the change from the previous applied input is brought within
    ``(dω_max dt, du_max dt)`` the same way. The result stays within the magnitude
    limits, being between two inputs that are. Rate limits can let ``V`` increase.

    Parameters
    ----------
    w, u : float
        Commanded ``(ω_0, u_0)`` (rad/s, m/s).
    w_prev, u_prev : float
        Input applied over the previous sample (the vehicle starts at rest: 0, 0).
    limits : Limits
    dt : float
        Sample time (s).

    Examples
    --------
    >>> limit_input(4.0, 2.0, 0.0, 0.0, Limits(w_max=2.0, u_max=5.0), 0.01)
    (2.0, 1.0)
    """
    return limit(
        w,
        u,
        w_prev,
        u_prev,
        limits.w_max,
        limits.u_max,
        limits.dw_max,
        limits.du_max,
        limits.mode == "scale",
        dt,
    )


@jit
def car_like(
    w: float,
    u: float,
    phi_prev: float,
    wheelbase: float,
    phi_max: float,
    phi_rate: float,
    dt: float,
) -> tuple[float, float, float]:
    r"""Bring ``(ω_0, u_0)`` within what a car-like tractor can do; return it with its steering.

    A tractor that steers its front wheels by ``φ`` turns at
    ``ω_0 = u_0 \tan φ / ℓ``: it cannot turn in place, ``|φ| <= φ_max`` and
    ``|dφ/dt| <= φ_rate``. The steering angle the command asks for,
    ``φ = \arctan(ℓ ω_0 / u_0)``, is clipped to ``±φ_max``, moved from ``phi_prev``
    by at most ``φ_rate dt``, and ``ω_0`` follows from it; ``u_0`` is kept. At
    ``u_0 = 0`` the tractor does not turn and the steering stays.

    Parameters
    ----------
    w, u : float
        Command ``(ω_0, u_0)`` (rad/s, m/s).
    phi_prev : float
        Steering angle over the previous sample (rad).
    wheelbase : float
        ``ℓ`` (m).
    phi_max, phi_rate : float
        Steering limit (rad, < π/2) and steering-rate limit (rad/s; ``inf``: none).
    dt : float
        Sample time (s).

    Returns
    -------
    (omega_0, u_0, phi) : tuple of float
    """
    if u == 0.0:
        return 0.0, 0.0, phi_prev
    phi = math.atan(wheelbase * w / u)
    phi = max(-phi_max, min(phi_max, phi))
    if phi_rate < math.inf:
        step = phi_rate * dt
        phi = phi_prev + max(-step, min(step, phi - phi_prev))
    return u * math.tan(phi) / wheelbase, u, phi

r"""What a real tractor takes: wheel speeds or a steering angle, from ``(ω_0, u_0)``.

Differential drive (track ``b``, wheel radius ``ρ``):

.. math::

    \omega_L = \frac{u_0 - \omega_0 b/2}{\rho}, \qquad
    \omega_R = \frac{u_0 + \omega_0 b/2}{\rho}

Car-like tractor (wheelbase ``ℓ``, rear axle at ``P_0``): ``ω_0 = u_0 tan φ / ℓ``, so

.. math::

    \varphi = \arctan\frac{\ell\,\omega_0}{u_0},

folded into ``(-π/2, π/2]`` so that reversing keeps the sign convention of ``tan``.
A car cannot turn on the spot: where ``|φ|`` would exceed the steering limit the
requested input is not realizable; such samples are counted, not hidden.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = [
    "car_like",
    "car_like_inverse",
    "differential_drive",
    "differential_drive_inverse",
]

FloatArray = NDArray[np.float64]


def differential_drive(v0: ArrayLike, track: float, wheel_radius: float) -> FloatArray:
    """Wheel speeds ``(ω_L, ω_R)`` (rad/s) of a differential-drive tractor.

    Parameters
    ----------
    v0 : array_like, shape (..., 2)
        ``(ω_0, u_0)`` (rad/s, m/s).
    track, wheel_radius : float
        Distance between the wheels and their radius (m).

    Returns
    -------
    ndarray, shape (..., 2)
        Left and right wheel angular speeds (rad/s).

    Examples
    --------
    A left turn at 1 m/s: the left wheel turns slower.

    >>> differential_drive([0.5, 1.0], track=0.4, wheel_radius=0.1)
    array([ 9., 11.])
    """
    v0 = np.asarray(v0, dtype=float)
    w, u = v0[..., 0], v0[..., 1]
    half = 0.5 * track * w
    return np.stack([(u - half) / wheel_radius, (u + half) / wheel_radius], axis=-1)


def differential_drive_inverse(wheels: ArrayLike, track: float, wheel_radius: float) -> FloatArray:
    """``(ω_0, u_0)`` from the wheel speeds ``(ω_L, ω_R)`` (rad/s).

    The inverse of :func:`differential_drive`.

    >>> differential_drive_inverse([9.0, 11.0], track=0.4, wheel_radius=0.1)
    array([0.5, 1. ])
    """
    wheels = np.asarray(wheels, dtype=float)
    left, right = wheels[..., 0] * wheel_radius, wheels[..., 1] * wheel_radius
    return np.stack([(right - left) / track, 0.5 * (left + right)], axis=-1)


def car_like(v0: ArrayLike, wheelbase: float) -> FloatArray:
    """Steering angle and speed ``(φ, u_0)`` (rad, m/s) of a car-like tractor.

    Parameters
    ----------
    v0 : array_like, shape (..., 2)
        ``(ω_0, u_0)`` (rad/s, m/s).
    wheelbase : float
        Rear axle to front axle (m).

    Returns
    -------
    ndarray, shape (..., 2)
        ``φ`` in ``(-π/2, π/2]`` (``π/2`` where ``u_0 = 0`` and ``ω_0 != 0``, either sign;
        ``0`` at rest) and ``u_0``.

    Examples
    --------
    Reversing with the same ``ω_0`` steers the other way; turning on the spot needs
    ``φ = π/2``, which no car reaches:

    >>> car_like([[0.5, 1.0], [0.5, -1.0], [1.0, 0.0]], wheelbase=0.3).round(4)
    array([[ 0.1489,  1.    ],
           [-0.1489, -1.    ],
           [ 1.5708,  0.    ]])
    """
    v0 = np.asarray(v0, dtype=float)
    w, u = v0[..., 0], v0[..., 1]
    phi = np.arctan2(wheelbase * w, u)
    phi = np.where(phi > np.pi / 2, phi - np.pi, phi)
    phi = np.where(phi <= -np.pi / 2, phi + np.pi, phi)
    return np.stack([phi, u], axis=-1)


def car_like_inverse(steer: ArrayLike, wheelbase: float) -> FloatArray:
    """``(ω_0, u_0)`` from ``(φ, u_0)``: ``ω_0 = u_0 tan φ / ℓ``.

    The inverse of :func:`car_like` where ``u_0 != 0``.

    >>> car_like_inverse(car_like([0.5, -1.0], wheelbase=0.3), wheelbase=0.3).round(12)
    array([ 0.5, -1. ])
    """
    steer = np.asarray(steer, dtype=float)
    phi, u = steer[..., 0], steer[..., 1]
    return np.stack([u * np.tan(phi) / wheelbase, u], axis=-1)

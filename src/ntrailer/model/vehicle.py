r"""Geometry and kinematics of a tractor towing n trailers with off-axle hitches.

Conventions (``docs/paper-notes.md``; the paper's eqs. (1)-(9)):

* Units ``0..n``: unit 0 is the tractor, unit ``n`` the last trailer. ``P_i`` is
  the midpoint of unit ``i``'s wheel axle, ``θ_i`` its heading.
* Joint ``i`` (``i = 1..n``) joins unit ``i-1`` to unit ``i``. Its hitch point is
  ``H_i = P_{i-1} - Lh_i e(θ_{i-1})`` and ``P_i = H_i - L_i e(θ_i)``, with
  ``e(θ) = (cos θ, sin θ)``.  ``L_i > 0``; ``Lh_i > 0`` puts the hitch behind the
  axle of unit ``i-1``, ``Lh_i < 0`` in front of it, ``Lh_i = 0`` on the axle.
* Joint angle ``β_i = θ_{i-1} - θ_i``.
* State ``q = (x_n, y_n, θ_0, θ_1, ..., θ_n)``: the last trailer's axle midpoint
  and every heading (:data:`state_labels`).
* Velocities ``v_i = (ω_i, u_i)``: **angular first, then linear**, everywhere.

Every function here is pure: it never modifies its inputs. Functions that take a
state accept any leading batch shape, ``q.shape == (..., n + 3)``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from functools import cached_property, lru_cache

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .._jit import jit
from .._trig import sincos
from ..errors import InputError

__all__ = [
    "COEFFICIENTS",
    "Vehicle",
    "axle_points",
    "forward_chain",
    "inverse_chain",
    "joint_angles",
    "joint_matrix",
    "last_velocity",
    "rate",
    "rate_known",
    "joint_matrix_inverse",
    "positions",
    "state_derivative",
    "state_labels",
    "state_rate",
    "tractor_input",
    "tractor_velocity",
]

FloatArray = NDArray[np.float64]


def _as_lengths(name: str, values: float | Sequence[float], n: int) -> tuple[float, ...]:
    """Broadcast one length, or check a list of ``n`` lengths, into a tuple."""
    if isinstance(values, (int, float)):
        items = [float(values)] * n
    else:
        items = [float(v) for v in values]
        if len(items) == 1:
            items = items * n
        elif len(items) != n:
            raise InputError(f"{name} has {len(items)} values; give 1 (for every joint) or n = {n}")
    for i, value in enumerate(items, start=1):
        if not math.isfinite(value):
            raise InputError(f"{name}_{i} = {value} is not a finite number")
    return tuple(items)


@lru_cache(maxsize=256)
def _coefficients(L_: tuple[float, ...], Lh_: tuple[float, ...]) -> FloatArray:
    """:attr:`Vehicle.coefficients` of the lengths ``L_``, ``Lh_``.

    Cached, so that equal vehicles share one read-only table (a batch's runs build
    their own, equal, vehicles). Not for a zero ``Lh_i``: ``0.0`` and ``-0.0`` are equal
    keys but give inverse constants of opposite sign (:attr:`Vehicle.coefficients`
    calls the function itself then).
    """
    L = np.array(L_, dtype=float)
    Lh = np.array(Lh_, dtype=float)
    with np.errstate(divide="ignore"):
        table = np.stack([L, Lh, Lh / L, 1.0 / L, Lh, L / Lh, 1.0 / Lh, L], axis=-1)
    table = table.reshape(len(L_), 8)
    table.setflags(write=False)
    return table


@dataclass(frozen=True)
class Vehicle:
    """Geometry of a tractor and ``n`` trailers, one pair of lengths per joint.

    Parameters
    ----------
    L : tuple of float, shape (n,)
        ``L_i`` (m), ``i = 1..n``: distance from the hitch of joint ``i`` back to
        the axle midpoint of unit ``i``. Must be > 0.
    Lh : tuple of float, shape (n,)
        ``Lh_i`` (m), ``i = 1..n``: distance from the axle midpoint of unit ``i-1``
        back to the hitch of joint ``i``. Positive: hitch behind the axle;
        negative: in front of it; zero: on the axle (then ``J_i`` is singular and
        the inverse chain, hence closed-loop control, is unavailable).

    Examples
    --------
    >>> Vehicle.uniform(3, L=0.05, Lh=0.17).n
    3
    """

    L: tuple[float, ...] = (0.05, 0.05, 0.05)  # m
    Lh: tuple[float, ...] = (0.17, 0.17, 0.17)  # m

    def __post_init__(self) -> None:
        if len(self.L) != len(self.Lh):
            raise InputError(
                f"L has {len(self.L)} values but Lh has {len(self.Lh)}; give one pair per joint"
            )
        object.__setattr__(self, "L", _as_lengths("L", self.L, len(self.L)))
        object.__setattr__(self, "Lh", _as_lengths("Lh", self.Lh, len(self.Lh)))
        for i, value in enumerate(self.L, start=1):
            if value <= 0.0:
                raise InputError(f"L_{i} = {value:g} m must be > 0")

    @classmethod
    def uniform(
        cls, n: int, L: float | Sequence[float] = 0.05, Lh: float | Sequence[float] = 0.17
    ) -> Vehicle:
        """Build a vehicle of ``n`` trailers from one length for all joints or one per joint.

        Parameters
        ----------
        n : int
            Number of trailers, ``n >= 0``.
        L, Lh : float or sequence of float
            One value (m) used for every joint, or exactly ``n`` values.
        """
        if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 0:
            raise InputError(f"trailers = {n!r} must be an integer >= 0")
        n = int(n)
        return cls(L=_as_lengths("L", L, n), Lh=_as_lengths("Lh", Lh, n))

    @property
    def n(self) -> int:
        """Number of trailers."""
        return len(self.L)

    @property
    def state_size(self) -> int:
        """Length of the state ``q``: ``n + 3``."""
        return self.n + 3

    @property
    def invertible(self) -> bool:
        """True when every hitch is off-axle (``Lh_i != 0``), so ``J_i⁻¹`` exists."""
        return all(lh != 0.0 for lh in self.Lh)

    @cached_property
    def coefficients(self) -> FloatArray:
        """Per joint the lengths and the constants of ``J_i`` and ``J_i⁻¹``, shape (n, 8).

        Columns :data:`COEFFICIENTS`: ``L_i, Lh_i, Lh_i/L_i, 1/L_i, Lh_i, L_i/Lh_i,
        1/Lh_i, L_i``; the inverse's constants are ``inf`` for an on-axle hitch.
        Read-only; the compiled kernels (:func:`rate`, :func:`tractor_input`) take it.
        """
        if 0.0 in self.Lh:  # an on-axle hitch: its sign matters (inf or -inf)
            return _coefficients.__wrapped__(self.L, self.Lh)
        return _coefficients(self.L, self.Lh)

    def require_invertible(self) -> None:
        """Raise ValueError naming the first on-axle hitch, if there is one."""
        for i, lh in enumerate(self.Lh, start=1):
            if lh == 0.0:
                raise InputError(
                    f"Lh_{i} = 0 (on-axle hitch): J_{i} is singular, so the last trailer's "
                    "command cannot be mapped back to the tractor; closed-loop control needs "
                    "every Lh_i != 0 (open loop works)"
                )


def default_initial(n: int) -> tuple[float, ...]:
    """The default start ``(1, 0.5, 0, ..., 0)``: 1 m ahead of and 0.5 m beside the goal.

    The paper gives no initial conditions (``docs/paper-notes.md``); this one is a
    start in the goal's first quadrant with the whole train straight.
    """
    return (1.0, 0.5) + (0.0,) * (n + 1)


def state_labels(n: int) -> tuple[str, ...]:
    """Names of the entries of ``q`` for ``n`` trailers: ``x_n, y_n, theta_0..theta_n``."""
    return ("x_n", "y_n", *(f"theta_{i}" for i in range(n + 1)))


def joint_angles(q: ArrayLike) -> FloatArray:
    """Joint angles ``β_i = θ_{i-1} - θ_i``, ``i = 1..n``.

    Parameters
    ----------
    q : array_like, shape (..., n + 3)
        States ``(x_n, y_n, θ_0..θ_n)`` (m, m, rad...).

    Returns
    -------
    beta : ndarray, shape (..., n)
        Joint angles (rad), not wrapped.
    """
    q = np.asarray(q, dtype=float)
    return q[..., 2:-1] - q[..., 3:]


def joint_matrix(beta: ArrayLike, L: float, Lh: float) -> FloatArray:
    r"""Joint matrix ``J_i`` of eq. (5), mapping ``v_{i-1}`` to ``v_i`` (eq. 4).

    .. math::

        J_i = \begin{bmatrix} -\frac{L_{h,i}}{L_i}\cos\beta_i & \frac{\sin\beta_i}{L_i} \\
              L_{h,i}\sin\beta_i & \cos\beta_i \end{bmatrix},
        \qquad \det J_i = -\frac{L_{h,i}}{L_i}

    Parameters
    ----------
    beta : array_like, shape (...)
        Joint angle ``β_i`` (rad).
    L, Lh : float
        ``L_i`` and ``Lh_i`` (m).

    Returns
    -------
    J : ndarray, shape (..., 2, 2)
        Acts on velocities ordered ``(ω, u)``.
    """
    beta = np.asarray(beta, dtype=float)
    c, s = np.cos(beta), np.sin(beta)
    return np.stack(
        [np.stack([-(Lh / L) * c, s / L], axis=-1), np.stack([Lh * s, c], axis=-1)], axis=-2
    )


def joint_matrix_inverse(beta: ArrayLike, L: float, Lh: float) -> FloatArray:
    r"""Inverse joint matrix ``J_i⁻¹`` of eq. (6), mapping ``v_i`` to ``v_{i-1}`` (eq. 7).

    .. math::

        J_i^{-1} = \begin{bmatrix} -\frac{L_i}{L_{h,i}}\cos\beta_i &
              \frac{\sin\beta_i}{L_{h,i}} \\ L_i\sin\beta_i & \cos\beta_i \end{bmatrix}

    Raises
    ------
    ValueError
        If ``Lh == 0`` (on-axle hitch: ``J_i`` is singular).
    """
    if Lh == 0.0:
        raise InputError("Lh = 0 (on-axle hitch): J_i is singular and has no inverse")
    return joint_matrix(beta, Lh, L)


def forward_chain(q: ArrayLike, v0: ArrayLike, vehicle: Vehicle) -> FloatArray:
    r"""Velocities of every unit from the tractor's, ``v_i = J_i ⋯ J_1 v_0`` (eqs. 4, 8).

    Parameters
    ----------
    q : array_like, shape (..., n + 3)
        State (only the headings are used).
    v0 : array_like, shape (..., 2)
        Tractor velocities ``(ω_0, u_0)`` (rad/s, m/s).
    vehicle : Vehicle

    Returns
    -------
    v : ndarray, shape (..., n + 1, 2)
        ``(ω_i, u_i)`` of units ``0..n``.
    """
    q = np.asarray(q, dtype=float)
    v0 = np.asarray(v0, dtype=float)
    beta = joint_angles(q)
    c, s = np.cos(beta), np.sin(beta)
    w, u = v0[..., 0], v0[..., 1]
    out = [np.stack(np.broadcast_arrays(w, u), axis=-1)]
    for i, (L, Lh) in enumerate(zip(vehicle.L, vehicle.Lh)):
        ci, si = c[..., i], s[..., i]
        w, u = -(Lh / L) * ci * w + (si / L) * u, Lh * si * w + ci * u
        out.append(np.stack([w, u], axis=-1))
    return np.stack(out, axis=-2)


def inverse_chain(q: ArrayLike, vn: ArrayLike, vehicle: Vehicle) -> FloatArray:
    r"""Velocities of every unit from the last trailer's, ``v_{i-1} = J_i⁻¹ v_i`` (eqs. 7, 9).

    ``v_0 = J_1⁻¹ J_2⁻¹ ⋯ J_n⁻¹ v_n`` (the paper's eq. (9) product, in its correct order).

    Parameters
    ----------
    q : array_like, shape (..., n + 3)
        State (only the headings are used).
    vn : array_like, shape (..., 2)
        Last trailer's velocities ``(ω_n, u_n)`` (rad/s, m/s).
    vehicle : Vehicle
        Must have every ``Lh_i != 0``.

    Returns
    -------
    v : ndarray, shape (..., n + 1, 2)
        ``(ω_i, u_i)`` of units ``0..n``; ``v[..., 0, :]`` is the tractor's input.
    """
    vehicle.require_invertible()
    q = np.asarray(q, dtype=float)
    vn = np.asarray(vn, dtype=float)
    beta = joint_angles(q)
    c, s = np.cos(beta), np.sin(beta)
    w, u = vn[..., 0], vn[..., 1]
    out = [np.stack(np.broadcast_arrays(w, u), axis=-1)]
    for i in range(vehicle.n - 1, -1, -1):
        L, Lh = vehicle.L[i], vehicle.Lh[i]
        ci, si = c[..., i], s[..., i]
        w, u = -(L / Lh) * ci * w + (si / Lh) * u, L * si * w + ci * u
        out.append(np.stack([w, u], axis=-1))
    return np.stack(out[::-1], axis=-2)


def state_derivative(
    q: ArrayLike, v0: ArrayLike, vehicle: Vehicle, slip: ArrayLike = (0.0, 0.0)
) -> FloatArray:
    r"""Time derivative of the state under a tractor input and last-trailer slip (eqs. 1-4).

    .. math::

        \dot\theta_i = \omega_i \;(i < n), \qquad
        \dot\theta_n = \omega_n + \delta_\omega, \qquad
        (\dot x_n, \dot y_n) = (u_n + \delta_u)\, e(\theta_n)

    with ``(ω_i, u_i)`` from :func:`forward_chain`. The slip ``δ`` enters the last
    trailer only (eq. 3); the headings of units ``0..n-1`` follow the tractor input.

    Parameters
    ----------
    q : array_like, shape (..., n + 3)
        State ``(x_n, y_n, θ_0..θ_n)``.
    v0 : array_like, shape (..., 2)
        Tractor input ``(ω_0, u_0)`` (rad/s, m/s).
    vehicle : Vehicle
    slip : array_like, shape (..., 2)
        ``(δ_ω, δ_u)`` (rad/s, m/s) added to the last trailer's velocities.

    Returns
    -------
    qdot : ndarray, shape (..., n + 3)
    """
    q = np.asarray(q, dtype=float)
    slip = np.asarray(slip, dtype=float)
    v = forward_chain(q, v0, vehicle)
    wn = v[..., -1, 0] + slip[..., 0]
    un = v[..., -1, 1] + slip[..., 1]
    thn = q[..., -1]
    return np.concatenate(
        [
            (un * np.cos(thn))[..., None],
            (un * np.sin(thn))[..., None],
            v[..., :-1, 0],
            wn[..., None],
        ],
        axis=-1,
    )


def positions(q: ArrayLike, vehicle: Vehicle) -> tuple[FloatArray, FloatArray]:
    r"""Axle midpoints of every unit and the hitch points, from the state.

    Walks forward from the last trailer: ``H_i = P_i + L_i e(θ_i)``,
    ``P_{i-1} = H_i + Lh_i e(θ_{i-1})``.

    Parameters
    ----------
    q : array_like, shape (..., n + 3)
    vehicle : Vehicle

    Returns
    -------
    axles : ndarray, shape (..., n + 1, 2)
        ``P_0..P_n`` (m), world frame.
    hitches : ndarray, shape (..., n, 2)
        ``H_1..H_n`` (m), world frame.
    """
    q = np.asarray(q, dtype=float)
    n = vehicle.n
    heading = q[..., 2:]
    e = np.stack([np.cos(heading), np.sin(heading)], axis=-1)  # (..., n+1, 2)
    axles = np.empty(q.shape[:-1] + (n + 1, 2))
    hitches = np.empty(q.shape[:-1] + (n, 2))
    axles[..., n, :] = q[..., :2]
    for i in range(n, 0, -1):
        hitches[..., i - 1, :] = axles[..., i, :] + vehicle.L[i - 1] * e[..., i, :]
        axles[..., i - 1, :] = hitches[..., i - 1, :] + vehicle.Lh[i - 1] * e[..., i - 1, :]
    return axles, hitches


# --- Compiled scalar kernels --------------------------------------------------------
# The functions above are the reference API: numpy, any batch shape. The sampled-data
# step advances one vehicle at a time, where numpy's per-call overhead dominates, so it
# uses these compiled scalar versions of the same formulas, which read the geometry
# from :attr:`Vehicle.coefficients`. ``tests/test_vehicle.py`` checks that both agree.

COEFFICIENTS = ("L", "Lh", "Lh/L", "1/L", "Lh", "L/Lh", "1/Lh", "L")
"""The columns of :attr:`Vehicle.coefficients`: lengths, then the constants of
``J_i`` (:func:`rate`) and of ``J_i⁻¹`` (:func:`tractor_input`)."""


@jit
def axle_points(q, L, Lh, out):
    """:func:`positions`' axle midpoints, compiled: ``P_0..P_n`` into ``out`` (shape (n + 1, 2)).

    The joint recurrence walked forward from the last trailer, ``P_{i-1} = P_i +
    L_i e(θ_i) + Lh_i e(θ_{i-1})`` (eq. 5), each heading's cosine and sine once;
    ``q`` of shape (n + 3,), ``L`` and ``Lh`` of shape (n,) (m). The footprints of
    :mod:`ntrailer.model.geometry` stand on it.
    """
    n = L.shape[0]
    x, y = q[0], q[1]
    out[n, 0] = x
    out[n, 1] = y
    c, s = math.cos(q[2 + n]), math.sin(q[2 + n])
    for i in range(n, 0, -1):
        cp, sp = math.cos(q[1 + i]), math.sin(q[1 + i])
        x += L[i - 1] * c + Lh[i - 1] * cp
        y += L[i - 1] * s + Lh[i - 1] * sp
        out[i - 1, 0] = x
        out[i - 1, 1] = y
        c, s = cp, sp


@jit
def joint_step(
    a: float, b: float, d: float, s: float, c: float, w: float, u: float
) -> tuple[float, float]:
    """One joint of the chain: ``(ω, u)`` through ``J_i`` of eq. (5), or ``J_i⁻¹`` (eq. 9).

    Both have the form ``(-a cos β_i ω + b sin β_i u, d sin β_i ω + cos β_i u)``:
    ``J_i`` (``ω_{i-1}, u_{i-1}`` to ``ω_i, u_i``) with ``a, b, d = Lh_i / L_i, 1 / L_i,
    Lh_i`` and ``J_i⁻¹`` (back) with ``L_i / Lh_i, 1 / Lh_i, L_i``: columns 2-4 and 5-7 of
    :attr:`Vehicle.coefficients`. Every compiled chain (the plant's rate, the
    controller's inverse chain, the lanes') steps through this one function; ``s, c``
    are ``sin β_i, cos β_i``.
    """
    return -a * c * w + b * s * u, d * s * w + c * u


# Every vector argument of a compiled kernel is an array and an offset into it, so that
# the hot loop never makes array views (each view costs a pair of atomic reference-count
# updates that numba cannot prune across calls: measured, they doubled the step's cost).


@jit
def rate(
    X: FloatArray,
    xo: int,
    w0: float,
    u0: float,
    G: FloatArray,
    dw: float,
    du: float,
    OUT: FloatArray,
    oo: int,
) -> None:
    """Compiled :func:`state_derivative` of one state (eqs. 1-4), written into ``OUT``.

    Its sines and cosines are :func:`ntrailer._trig.sincos`, as in the lane engine
    (:mod:`ntrailer.engine.lanes`) and :func:`tractor_input`, so that every path computes the
    same bits.

    Parameters
    ----------
    X, xo : ndarray, int
        State ``(x_n, y_n, θ_0..θ_n)`` at ``X[xo : xo + n + 3]``.
    w0, u0 : float
        Tractor input ``(ω_0, u_0)`` (rad/s, m/s).
    G : ndarray, shape (n, 8)
        :attr:`Vehicle.coefficients`.
    dw, du : float
        Slip ``(δ_ω, δ_u)`` of the last trailer (rad/s, m/s).
    OUT, oo : ndarray, int
        ``q̇`` goes to ``OUT[oo : oo + n + 3]``, which must not overlap the state.
    """
    n = G.shape[0]
    OUT[oo + 2] = w0
    w = w0
    u = u0
    th_prev = X[xo + 2]
    for i in range(n):
        th = X[xo + 3 + i]
        b = th_prev - th
        s, c = sincos(b)
        w, u = joint_step(G[i, 2], G[i, 3], G[i, 4], s, c, w, u)
        OUT[oo + 3 + i] = w
        th_prev = th
    w += dw
    u += du
    OUT[oo + n + 2] = w
    s, c = sincos(th_prev)
    OUT[oo] = u * c
    OUT[oo + 1] = u * s


@jit
def rate_known(
    X: FloatArray,
    xo: int,
    w0: float,
    u0: float,
    G: FloatArray,
    dw: float,
    du: float,
    OUT: FloatArray,
    oo: int,
    T: FloatArray,
    to: int,
) -> None:
    """:func:`rate` at a state whose ``cos β_i`` and ``sin β_i`` are already known.

    They are at ``T[to + i]`` and ``T[to + n + i]``: the inverse chain of the
    controller computes them for the measured state; when the measurement is exact,
    the plant's first RK4 stage reuses them.
    """
    n = G.shape[0]
    OUT[oo + 2] = w0
    w = w0
    u = u0
    for i in range(n):
        c = T[to + i]
        s = T[to + n + i]
        w, u = joint_step(G[i, 2], G[i, 3], G[i, 4], s, c, w, u)
        OUT[oo + 3 + i] = w
    w += dw
    u += du
    OUT[oo + n + 2] = w
    s, c = sincos(X[xo + n + 2])
    OUT[oo] = u * c
    OUT[oo + 1] = u * s


@jit
def last_velocity(
    X: FloatArray, xo: int, w0: float, u0: float, G: FloatArray, BUF: FloatArray, bo: int
) -> tuple[float, float]:
    """The last trailer's slip-free ``(ω_n, u_n)`` that the tractor input gives at a state.

    The state is ``X[xo : xo + n + 3]``; ``BUF[bo : bo + n + 3]`` is scratch.
    """
    m = G.shape[0] + 3
    rate(X, xo, w0, u0, G, 0.0, 0.0, BUF, bo)
    s, c = sincos(X[xo + m - 1])
    return BUF[bo + m - 1], BUF[bo] * c + BUF[bo + 1] * s


@jit
def tractor_input(
    X: FloatArray,
    xo: int,
    wn: float,
    un: float,
    G: FloatArray,
    T: FloatArray,
    to: int,
) -> tuple[float, float]:
    """Compiled tractor input of :func:`inverse_chain`: ``v_0 = J_1⁻¹ ⋯ J_n⁻¹ v_n`` (eq. 9).

    Parameters
    ----------
    X, xo : ndarray, int
        State at ``X[xo : xo + n + 3]``; only the headings are used.
    wn, un : float
        Last trailer's velocities ``(ω_n, u_n)`` (rad/s, m/s).
    G : ndarray, shape (n, 8)
        :attr:`Vehicle.coefficients` (every ``Lh_i != 0``).
    T, to : ndarray, int
        Receive ``cos β_i`` at ``T[to + i]`` and ``sin β_i`` at ``T[to + n + i]``
        (for :func:`rate_known`).

    Returns
    -------
    (omega_0, u_0) : tuple of float
    """
    n = G.shape[0]
    w, u = wn, un
    for i in range(n - 1, -1, -1):
        b = X[xo + 2 + i] - X[xo + 3 + i]
        s, c = sincos(b)
        T[to + i] = c
        T[to + n + i] = s
        w, u = joint_step(G[i, 5], G[i, 6], G[i, 7], s, c, w, u)
    return w, u


def state_rate(
    q: ArrayLike,
    w0: float,
    u0: float,
    vehicle: Vehicle,
    dw: float = 0.0,
    du: float = 0.0,
) -> FloatArray:
    """:func:`state_derivative` of one state through the compiled :func:`rate`.

    Parameters
    ----------
    q : array_like, shape (n + 3,)
    w0, u0 : float
        Tractor input ``(ω_0, u_0)`` (rad/s, m/s).
    vehicle : Vehicle
    dw, du : float
        Slip ``(δ_ω, δ_u)`` (rad/s, m/s).
    """
    q = np.asarray(q, dtype=float)
    out = np.empty_like(q)
    rate(q, 0, float(w0), float(u0), vehicle.coefficients, float(dw), float(du), out, 0)
    return out


def tractor_velocity(q: ArrayLike, wn: float, un: float, vehicle: Vehicle) -> tuple[float, float]:
    """The tractor input ``(ω_0, u_0)`` for a last-trailer command, by :func:`tractor_input`.

    Parameters
    ----------
    q : array_like, shape (n + 3,)
    wn, un : float
        Last trailer's ``(ω_n, u_n)`` (rad/s, m/s).
    vehicle : Vehicle
        Every ``Lh_i != 0``.
    """
    vehicle.require_invertible()
    q = np.asarray(q, dtype=float)
    trig = np.empty(2 * vehicle.n)
    return tractor_input(q, 0, float(wn), float(un), vehicle.coefficients, trig, 0)

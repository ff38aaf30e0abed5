r"""Plants: what the controller drives. The protocol, the kinematic RK4 plant, a replayed log.

A plant holds the true state of a vehicle and advances it one sample at a time
under a tractor input held over the sample (zero-order hold). Any object with
these methods is a plant (:class:`Plant`):

* ``reset(q0)``: put the vehicle at ``q0 = (x_n, y_n, θ_0..θ_n)`` (m, m, rad...);
* ``advance(t, v0, dt, slip) -> q``: hold ``v0 = (ω_0, u_0)`` (rad/s, m/s) over
  ``[t, t + dt)`` with the true slip profile ``slip`` (a callable ``t -> (δ_ω, δ_u)``,
  eq. 3, which a physics plant may ignore: its slip comes from the ground) and
  return the state at ``t + dt``;
* ``state() -> q``: the current true state.

Headings must be continuous along a run (``θ_i`` not wrapped to ``(-π, π]``): the
loop of :func:`ntrailer.simulate` measures the joint angles and the slip from their
differences. (A :class:`~ntrailer.control.controller.Controller` in a user's own loop
unwraps what it is given; the loop around a plant does not.)

A plant may also offer ``true_slip() -> (δ_ω, δ_u)``: the slip that acted over the
last sample, recorded in the result's ``slip``; and ``failure() -> (t, reason) | None``:
once it returns a time and a reason, the run ends there as failed (status
``unstable``, :class:`~ntrailer.engine.simulate.SimulationError` with the reason), as
:class:`~ntrailer.plants.mujoco.MujocoPlant` does when its physics blows up.

The built-in :class:`KinematicPlant` integrates eqs. (1)-(4) with ``substeps``
fixed RK4 steps per sample, through the compiled :func:`advance` that the engine
also uses. A smooth slip profile (``sine``, or a tabulated smooth callable) is
evaluated at every RK4 stage (fourth order). A piecewise-constant one (``none,
paper, constant, step, pulse``, or a callable with ``piecewise_constant = True``)
is held over each RK4 step at its value at the step's midpoint: a pulse whose edges
fall on step boundaries (the paper's, at 1 ms) then acts for exactly its length,
where sampling it at the RK4 stages would weigh each edge with a spurious ``h/6``.

:class:`ReplayPlant` is the smallest plant: it replays a recorded (or hand-made)
state sequence, whatever the input, to compute a log's summary or what the
controller would have commanded along it.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, Protocol, runtime_checkable

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .._jit import jit
from ..errors import InputError
from ..model.slip import SlipProfile, slip_value
from ..model.vehicle import Vehicle, rate, rate_known

__all__ = ["KinematicPlant", "Plant", "ReplayPlant", "advance", "slip_table"]

FloatArray = NDArray[np.float64]
SlipFunction = Callable[[float], tuple[float, float]]

TABLE_STEP = 6  # slip code: a piecewise-constant callable, one value per RK4 step
TABLE_STAGE = 7  # slip code: a smooth callable, one value per RK4 stage (3 per step)


@runtime_checkable
class Plant(Protocol):
    """What :func:`ntrailer.simulate` needs of a plant (see the module docstring)."""

    def reset(self, q0: ArrayLike) -> None:
        """Put the vehicle at ``q0``."""

    def advance(
        self, t: float, v0: tuple[float, float], dt: float, slip: SlipFunction
    ) -> FloatArray:
        """Hold ``v0`` over ``[t, t + dt)`` and return the state at ``t + dt``."""

    def state(self) -> FloatArray:
        """The current true state."""


@jit
def advance(
    X: FloatArray,
    xo: int,
    t: float,
    w0: float,
    u0: float,
    G: FloatArray,
    kind: int,
    p: FloatArray,
    po: int,
    table: FloatArray,
    row0: int,
    sub: int,
    h: float,
    work: FloatArray,
    OUT: FloatArray,
    oo: int,
    known: bool,
    T: FloatArray,
    to: int,
) -> None:
    r"""Advance a state over one sample of ``sub`` RK4 steps of ``h`` under a held input.

    .. math::

        q_{+} = q + \tfrac{h}{6}(k_1 + 2k_2 + 2k_3 + k_4)

    Every vector is an array and an offset into it (no array views in the hot loop).

    Parameters
    ----------
    X, xo : ndarray, int
        The state at ``t``: ``X[xo : xo + m]``, ``m = n + 3`` (not modified).
    t : float
        Time (s) at the start of the sample.
    w0, u0 : float
        Held tractor input (rad/s, m/s).
    G : ndarray, shape (n, 8)
        :attr:`Vehicle.coefficients`.
    kind, p, po : int, ndarray, int
        Slip profile (:data:`ntrailer.model.slip.SLIP_CODES`) with its four parameters at
        ``p[po : po + 4]``, or a table (codes 6, 7).
    table : ndarray, shape (rows, 3, 2)
        Tabulated slip; row ``row0 + j`` serves the sample's RK4 step ``j``.
    sub, h : int, float
        RK4 steps per sample and their length (s).
    work : ndarray, shape (>= 6 m,)
        Scratch.
    OUT, oo : ndarray, int
        The state at ``t + sub h`` goes to ``OUT[oo : oo + m]``.
    known, T, to
        If ``known``, ``cos β_i`` and ``sin β_i`` of the state at ``T[to:]``
        (:func:`~ntrailer.model.vehicle.rate_known`).
    """
    m = G.shape[0] + 3
    k1, k2, k3, k4, x, cur = 0, m, 2 * m, 3 * m, 4 * m, 5 * m
    for i in range(m):
        work[cur + i] = X[xo + i]
    h2 = 0.5 * h
    h6 = h / 6.0
    for j in range(sub):
        ts = t + j * h
        if kind == TABLE_STEP:
            dw, du = table[row0 + j, 0, 0], table[row0 + j, 0, 1]
            dw2, du2, dw4, du4 = dw, du, dw, du
        elif kind == TABLE_STAGE:
            dw, du = table[row0 + j, 0, 0], table[row0 + j, 0, 1]
            dw2, du2 = table[row0 + j, 1, 0], table[row0 + j, 1, 1]
            dw4, du4 = table[row0 + j, 2, 0], table[row0 + j, 2, 1]
        elif kind != 5:  # piecewise constant: held at the step's midpoint
            dw, du = slip_value(kind, p, po, ts + 0.5 * h)
            dw2, du2, dw4, du4 = dw, du, dw, du
        else:
            dw, du = slip_value(kind, p, po, ts)
            dw2, du2 = slip_value(kind, p, po, ts + h2)
            dw4, du4 = slip_value(kind, p, po, ts + h)
        if j == 0 and known:
            rate_known(work, cur, w0, u0, G, dw, du, work, k1, T, to)
        else:
            rate(work, cur, w0, u0, G, dw, du, work, k1)
        for i in range(m):
            work[x + i] = work[cur + i] + h2 * work[k1 + i]
        rate(work, x, w0, u0, G, dw2, du2, work, k2)
        for i in range(m):
            work[x + i] = work[cur + i] + h2 * work[k2 + i]
        rate(work, x, w0, u0, G, dw2, du2, work, k3)
        for i in range(m):
            work[x + i] = work[cur + i] + h * work[k3 + i]
        rate(work, x, w0, u0, G, dw4, du4, work, k4)
        for i in range(m):
            work[cur + i] = work[cur + i] + h6 * (
                work[k1 + i] + 2.0 * (work[k2 + i] + work[k3 + i]) + work[k4 + i]
            )
    for i in range(m):
        OUT[oo + i] = work[cur + i]


def slip_table(
    slip: SlipFunction, samples: int, dt: float, substeps: int
) -> tuple[int, FloatArray, FloatArray]:
    """Tabulate a slip callable at the times the integrator needs it.

    Returns ``(kind, table, recorded)``: ``kind`` is 6 for a piecewise-constant
    callable (attribute ``piecewise_constant = True``; one value per RK4 step, at
    its midpoint) and 7 for a smooth one (one value per RK4 stage, at the step's
    start, middle and end); ``table`` has shape ``(samples * substeps, 3, 2)``;
    ``recorded`` has shape ``(samples, 2)``, the profile at each sample's midpoint
    (the result's ``slip``). Times are computed as the integrator computes them.
    """
    h = dt / substeps
    piecewise = bool(getattr(slip, "piecewise_constant", False))
    table = np.zeros((samples * substeps, 3, 2))
    recorded = np.empty((samples, 2))

    def value(t: float) -> tuple[float, float]:
        d = slip(t)
        try:
            dw, du = float(d[0]), float(d[1])
        except (TypeError, IndexError, ValueError):
            raise InputError(
                f"the slip callable returned {d!r} at t = {t:g} s; it must return (dw, du)"
            ) from None
        return dw, du

    row = 0
    for k in range(samples):
        t = k * dt
        for j in range(substeps):
            ts = t + j * h
            if piecewise:
                table[row, 0] = value(ts + 0.5 * h)
            else:
                table[row, 0] = value(ts)
                table[row, 1] = value(ts + 0.5 * h)
                table[row, 2] = value(ts + h)
            row += 1
        recorded[k] = value(t + 0.5 * dt)
    return (TABLE_STEP if piecewise else TABLE_STAGE), table, recorded


class KinematicPlant:
    """The kinematic model of eqs. (1)-(4) under slip, integrated by RK4 (the default plant).

    Parameters
    ----------
    vehicle : Vehicle
    substeps : int
        RK4 steps per sample.

    Examples
    --------
    >>> plant = KinematicPlant(Vehicle.uniform(1, L=0.5, Lh=0.2))
    >>> plant.reset([0.0, 0.0, 0.0, 0.0])
    >>> plant.advance(0.0, (0.0, 1.0), 0.5, SlipProfile())[:2].round(12).tolist()
    [0.5, 0.0]
    """

    name = "kinematic"

    def __init__(self, vehicle: Vehicle, substeps: int = 1) -> None:
        if isinstance(substeps, bool) or not isinstance(substeps, int) or substeps < 1:
            raise InputError(f"substeps = {substeps!r} must be an integer >= 1")
        self.vehicle = vehicle
        self.substeps = substeps
        m = vehicle.n + 3
        self._q = np.zeros(m)
        self._work = np.empty(6 * m)
        self._trig = np.empty(2 * vehicle.n)
        self._last_slip = (0.0, 0.0)

    def reset(self, q0: ArrayLike) -> None:
        """Put the vehicle at ``q0`` (m, m, rad...)."""
        q0 = np.asarray(q0, dtype=float)
        if q0.shape != self._q.shape or not np.isfinite(q0).all():
            raise InputError(
                f"q0 must be {self._q.size} finite numbers (x_n, y_n, theta_0..theta_n), "
                f"got {q0.tolist()}"
            )
        self._q = q0.copy()

    def state(self) -> FloatArray:
        """A copy of the current state."""
        return self._q.copy()

    def true_slip(self) -> tuple[float, float]:
        """The slip profile at the middle of the last sample (rad/s, m/s)."""
        return self._last_slip

    def advance(self, t: float, v0: tuple[float, float], dt: float, slip: Any = None) -> FloatArray:
        """Hold ``v0 = (ω_0, u_0)`` over ``[t, t + dt)``; return the state at ``t + dt``."""
        slip = SlipProfile() if slip is None else slip
        sub = self.substeps
        h = dt / sub
        if isinstance(slip, SlipProfile):
            kind, p, table = slip.code, slip.array, np.zeros((1, 3, 2))
            self._last_slip = slip(t + 0.5 * dt)
        else:
            # tabulate this one sample at the integrator's times
            def shifted(s: float) -> tuple[float, float]:
                return slip(t + s)

            shifted.piecewise_constant = getattr(slip, "piecewise_constant", False)  # type: ignore[attr-defined]
            p = np.zeros(4)
            kind, table, rec = slip_table(shifted, 1, dt, sub)
            self._last_slip = (float(rec[0, 0]), float(rec[0, 1]))
        out = np.empty_like(self._q)
        advance(
            self._q,
            0,
            float(t),
            float(v0[0]),
            float(v0[1]),
            self.vehicle.coefficients,
            kind,
            p,
            0,
            table,
            0,
            sub,
            h,
            self._work,
            out,
            0,
            False,
            self._trig,
            0,
        )
        self._q = out
        return out.copy()


class ReplayPlant:
    """A plant that replays a recorded state sequence (a recorded log), whatever the input.

    An example of the plant protocol (:class:`Plant`) that is useful on its own: it
    runs a recorded log, or a hand-made trajectory, through :func:`ntrailer.simulate`,
    whose result then holds the log's summary (settling time, largest joint angles,
    jackknife; :mod:`ntrailer.engine.metrics`) and, as its tractor inputs, what the
    controller would have commanded along the log. :meth:`advance` ignores the input
    and the slip and returns the next recorded state.

    Parameters
    ----------
    states : array_like, shape (K + 1, n + 3)
        The true states at the sample times ``0, dt, …, K dt``, each
        ``(x_n, y_n, θ_0..θ_n)`` (m, m, rad...), finite, headings continuous (not
        wrapped: the joint angles are their differences). A run of the log has
        ``K`` samples at most: the configuration's ``initial`` must be ``states[0]``
        and its duration at most ``K dt``.
    dt : float, optional
        The log's sample time (s); if given, :meth:`advance` refuses another one.

    Examples
    --------
    A lone trailer (n = 1) that enters the 1 cm ball around the goal at sample 2:

    >>> import ntrailer as nt
    >>> log = [[x, 0.0, 0.0, 0.0] for x in (0.05, 0.03, 0.005, 0.004)]
    >>> cfg = nt.RunConfig(vehicle=nt.Vehicle.uniform(1, L=0.5, Lh=0.2),
    ...                    initial=log[0], dt=0.1, duration=0.3)
    >>> nt.simulate(cfg, plant=ReplayPlant(log, dt=0.1)).summary["settling_time"]
    0.2
    """

    name = "replay"

    def __init__(self, states: ArrayLike, dt: float | None = None) -> None:
        try:
            arr = np.array(states, dtype=float)
        except (TypeError, ValueError):
            raise InputError("a replayed log must be a (K + 1, n + 3) array of numbers") from None
        if arr.ndim != 2 or arr.shape[0] < 1 or arr.shape[1] < 3:
            raise InputError(
                f"a replayed log must have shape (K + 1, n + 3) with n + 3 >= 3, got {arr.shape}"
            )
        if not np.isfinite(arr).all():
            row = int(np.flatnonzero(~np.isfinite(arr).all(axis=1))[0])
            raise InputError(f"the replayed log's state {row} is not finite: {arr[row].tolist()}")
        if dt is not None and not (isinstance(dt, (int, float)) and 0.0 < dt < np.inf):
            raise InputError(f"dt = {dt!r} must be a positive number of seconds")
        arr.setflags(write=False)
        self.states = arr
        self.dt = None if dt is None else float(dt)
        self._k = 0

    @property
    def samples(self) -> int:
        """Number of samples ``K`` the log covers."""
        return self.states.shape[0] - 1

    def reset(self, q0: ArrayLike) -> None:
        """Rewind to the log's first state, which must be ``q0``."""
        q = np.asarray(q0, dtype=float)
        if q.shape != self.states[0].shape or not np.array_equal(q, self.states[0]):
            raise InputError(
                f"the replayed log starts at {self.states[0].tolist()}, not at q0 = "
                f"{q.tolist()}; set the run's initial state to the log's first"
            )
        self._k = 0

    def state(self) -> FloatArray:
        """A copy of the current recorded state."""
        return self.states[self._k].copy()

    def advance(self, t: float, v0: tuple[float, float], dt: float, slip: Any = None) -> FloatArray:
        """The next recorded state (``v0`` and ``slip`` are ignored)."""
        if self.dt is not None and not np.isclose(dt, self.dt, rtol=1e-12, atol=0.0):
            raise InputError(f"the replayed log was sampled every {self.dt:g} s, not {dt:g} s")
        if self._k >= self.samples:
            raise InputError(
                f"the replayed log has {self.samples} samples; the run asked for more "
                "(shorten its duration)"
            )
        self._k += 1
        return self.states[self._k].copy()

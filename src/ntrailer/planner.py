r"""Time-optimal docking manoeuvres: planned by direct transcription, tracked by TVLQR.

The staging dock (:class:`ntrailer.strategy.DockStrategy`) drives tractor-led onto the
goal's axis until the train is straight, then reverses along it. That needs no plan and
works from anywhere, but it is slow when the tractor is car-like and the axis far
(``docs/dock.md``). A driver who knows the yard does better: a short forward pull, a cusp,
and one reverse that ends straight at the goal. :func:`plan` computes such a manoeuvre,
and the dock tracks it (``--planner ocp``):

1. **The plan** is the solution of the time-optimal control problem

   .. math::

      \min_{T,\,v(\cdot)} T \quad\text{s.t.}\quad \dot z = f(z, v),\; z(0) = z_0,\;
      z(T) = z_\text{goal},\; |u_0| \le u_\text{max},\; |\dot u_0| \le a_\text{max},\;
      |\varphi| \le \varphi_\text{max},\; |\dot\varphi| \le \dot\varphi_\text{max},\;
      |\beta_i| \le \beta_\text{max},

   on the kinematics of eqs. (1)-(4) with the tractor's speed and steering angle as
   states, ``z = (q, u_0, φ)``, and their rates as inputs, ``v = (\dot u_0, \dot φ)``;
   the tractor is car-like, ``ω_0 = u_0 \tan φ / ℓ``. At ``T`` the last trailer is at
   the goal, every unit has the goal's heading (the train straight) and ``u_0 = 0``.
   It is transcribed by multiple shooting (``substeps`` RK4 steps per interval, the
   joint bounds on each) as in fatrop's truck-trailer example
   (meco-group/fatrop, ``spectool/ex_truck_trailer.cpp``), and solved by IPOPT through
   CasADi (the ``planner`` extra). The bounds are the run's limits times ``margin`` (< 1,
   ``beta_max`` too), leaving the tracker some authority.
2. **The reference** is the plan's input integrated by RK4 at a fine step over each
   interval from its node (so that it obeys the model between the nodes too; from the
   start alone it would drift off, the reverse being unstable).
3. **The tracker** is a time-varying LQ regulator on the linearisation of that RK4 step
   along the reference (the discrete Riccati recursion, backwards from the goal), with
   Bryson's scales: ``position_scale``, ``heading_scale`` and the bounds.

The controller (:func:`ntrailer.controller.step_into`, phase ``plan``) reads the
reference and the gains from :func:`reference_table` at the time since the plan began:
``v = v_ref - K (z - z_ref)``, then integrates ``v`` over the sample into its command.

Units: SI, angles in radians.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .errors import InputError

__all__ = ["EXTRA", "Plan", "PlanError", "bounds", "plan", "reference_table"]

FloatArray = NDArray[np.float64]

EXTRA = "the planner needs CasADi: pip install 'ntrailer[planner]'"
"""The one-line message when the ``planner`` extra is missing."""


class PlanError(InputError):
    """No manoeuvre was found (the solver failed, or the goal cannot be reached)."""


def _casadi() -> Any:
    try:
        import casadi
    except ImportError:
        raise InputError(EXTRA) from None
    return casadi


@dataclass(frozen=True, eq=False)
class Plan:
    """A planned manoeuvre: the transcription's nodes and what they cost.

    Attributes
    ----------
    times : ndarray, shape (N + 1,)
        Node times (s), from 0 to :attr:`duration`.
    states : ndarray, shape (N + 1, n + 3)
        ``q = (x_n, y_n, θ_0 … θ_n)`` at the nodes (m, m, rad...).
    speed : ndarray, shape (N + 1,)
        The tractor's ``u_0`` at the nodes (m/s).
    steering : ndarray, shape (N + 1,)
        The steering angle ``φ`` at the nodes (rad).
    accel, steering_rate : ndarray, shape (N,)
        The inputs, constant over each interval: ``du_0/dt`` (m/s²) and ``dφ/dt`` (rad/s).
    wheelbase : float
        The tractor's ``ℓ`` (m).
    solve_time : float
        Wall time of the solves (s).
    iterations : int
        IPOPT's iterations, over both initial guesses.
    """

    times: FloatArray
    states: FloatArray
    speed: FloatArray
    steering: FloatArray
    accel: FloatArray
    steering_rate: FloatArray
    wheelbase: float
    solve_time: float
    iterations: int

    @property
    def duration(self) -> float:
        """The manoeuvre's time ``T`` (s)."""
        return float(self.times[-1])

    @property
    def cusps(self) -> int:
        """How many times the tractor changes direction."""
        moving = self.speed[np.abs(self.speed) > 1e-6]
        return int(np.count_nonzero(np.diff(np.sign(moving))))

    @property
    def tractor_travel(self) -> float:
        """Distance the tractor drives (m), over its speed at the nodes (trapezoidal)."""
        return float(np.trapezoid(np.abs(self.speed), self.times))


def _model(ca: Any, L: tuple[float, ...], Lh: tuple[float, ...], wheelbase: float) -> Any:
    """``f(z, v)``: eqs. (1)-(4) with the speed and the steering as states (CasADi)."""
    n = len(L)
    m = n + 3
    z = ca.SX.sym("z", m + 2)
    v = ca.SX.sym("v", 2)
    u = z[m]
    w = u * ca.tan(z[m + 1]) / wheelbase
    rates = [w]
    for i in range(n):
        b = z[2 + i] - z[3 + i]
        c, sn = ca.cos(b), ca.sin(b)  # J_i of eq. (5)
        w, u = -Lh[i] / L[i] * c * w + sn / L[i] * u, Lh[i] * sn * w + c * u
        rates.append(w)
    th = z[m - 1]
    zdot = ca.vertcat(u * ca.cos(th), u * ca.sin(th), *rates, v[0], v[1])
    return ca.Function("f", [z, v], [zdot])


def _rk4(ca: Any, f: Any, m: int) -> Any:
    """One RK4 step ``(z, v, h) -> z⁺`` of ``f`` (CasADi)."""
    z = ca.SX.sym("z", m + 2)
    v = ca.SX.sym("v", 2)
    h = ca.SX.sym("h")
    k1 = f(z, v)
    k2 = f(z + h / 2 * k1, v)
    k3 = f(z + h / 2 * k2, v)
    k4 = f(z + h * k3, v)
    return ca.Function("rk4", [z, v, h], [z + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)])


def bounds(config: Any, margin: float) -> tuple[float, float, float, float, float]:
    """``(u_max, a_max, φ_max, φ_rate, ℓ)`` of the plan, checked (a car-like tractor)."""
    lim, drive = config.limits, config.drive
    if not math.isfinite(lim.u_max) or not math.isfinite(lim.du_max):
        raise InputError(
            f"planner 'ocp' needs finite u_max and du_max (here {lim.u_max:g} m/s and "
            f"{lim.du_max:g} m/s^2): without them the fastest manoeuvre has no bound"
        )
    if drive.steer_max is None:
        raise InputError(
            "planner 'ocp' plans for a car-like tractor: give wheelbase and steer_max (a "
            "tractor that turns in place lost its plan on every start measured, "
            "docs/dock.md; the staging dock serves it)"
        )
    assert drive.wheelbase is not None
    rate = math.inf if drive.steer_rate_max is None else drive.steer_rate_max
    s_max, s_rate, ell = drive.steer_max, rate, float(drive.wheelbase)
    return margin * lim.u_max, margin * lim.du_max, margin * s_max, margin * s_rate, ell


def _target_headings(q0: FloatArray, goal_heading: float, n: int) -> float:
    """The goal's heading on the branch nearest the last trailer's heading at the start."""
    return goal_heading + 2.0 * math.pi * round((q0[n + 2] - goal_heading) / (2.0 * math.pi))


def plan(
    config: Any,
    q0: ArrayLike | None = None,
    *,
    intervals: int = 50,
    substeps: int = 4,
    margin: float = 0.9,
    speed0: float = 0.0,
    steering0: float = 0.0,
) -> Plan:
    """Plan the time-optimal dock from ``q0`` to the configuration's goal (module docstring).

    Parameters
    ----------
    config : RunConfig
        Vehicle, goal, limits (``u_max``, ``du_max``), the car-like tractor
        (``wheelbase``, ``steer_max``, ``steer_rate_max``) and ``beta_max``.
    q0 : array_like, shape (n + 3,), optional
        The start (default: the configuration's ``initial``).
    intervals : int
        Transcription intervals ``N`` (fatrop's example: 50).
    substeps : int
        RK4 steps per interval (fatrop's example: 1). More make the plan obey the model
        between the nodes: with 50 intervals and 1 step the truck's plan ends 11 mm and
        17 mrad off the goal when its input is integrated finely; with 4, under 1 mm.
    margin : float
        The plan's bounds (speed, acceleration, steering, its rate, ``beta_max``) are the
        limits times this, in (0, 1].
    speed0, steering0 : float
        The tractor's speed (m/s) and steering angle (rad) at the start.

    Returns
    -------
    Plan

    Raises
    ------
    InputError
        Without the ``planner`` extra, or with unbounded limits.
    PlanError
        When IPOPT finds no feasible manoeuvre.
    """
    ca = _casadi()
    if not 0.0 < margin <= 1.0:
        raise InputError(f"margin = {margin:g} must be in (0, 1]")
    if isinstance(intervals, bool) or not isinstance(intervals, int) or intervals < 4:
        raise InputError(f"intervals = {intervals!r} must be an integer >= 4")
    veh = config.vehicle
    n, m = veh.n, veh.n + 3
    q0 = np.array(config.initial if q0 is None else q0, dtype=float)
    u_max, a_max, s_max, s_rate, ell = bounds(config, margin)
    beta_max = margin * np.broadcast_to(np.asarray(config.beta_max, dtype=float), (n,))
    xg, yg, thg = config.goal
    th_t = _target_headings(q0, thg, n)
    f = _model(ca, veh.L, veh.Lh, ell)
    step = _rk4(ca, f, m)
    N = intervals
    opti = ca.Opti()
    Z = opti.variable(m + 2, N + 1)
    V = opti.variable(2, N)
    T = opti.variable()
    h = T / N
    for k in range(N):
        z = Z[:, k]
        for j in range(substeps):
            z = step(z, V[:, k], h / substeps)
            for i in range(n if j < substeps - 1 else 0):  # the joints between the nodes too
                opti.subject_to(opti.bounded(-beta_max[i], z[2 + i] - z[3 + i], beta_max[i]))
        opti.subject_to(Z[:, k + 1] == z)
    opti.subject_to(Z[:, 0] == np.concatenate([q0, [speed0, steering0]]))
    opti.subject_to(Z[0, N] == xg)
    opti.subject_to(Z[1, N] == yg)
    for i in range(n + 1):
        opti.subject_to(Z[2 + i, N] == th_t)
    opti.subject_to(Z[m, N] == 0.0)
    opti.subject_to(opti.bounded(-u_max, Z[m, :], u_max))
    opti.subject_to(opti.bounded(-s_max, Z[m + 1, :], s_max))
    opti.subject_to(opti.bounded(-a_max, V[0, :], a_max))
    if math.isfinite(s_rate):
        opti.subject_to(opti.bounded(-s_rate, V[1, :], s_rate))
    for i in range(n):
        b = Z[2 + i, :] - Z[3 + i, :]
        opti.subject_to(opti.bounded(-beta_max[i], b, beta_max[i]))
    opti.subject_to(T >= 0.1)
    opti.minimize(T)
    opts = {"print_level": 0, "max_iter": 3000, "sb": "yes", "tol": 1e-9}
    opti.solver("ipopt", {"print_time": False}, opts)
    # the initial guesses: the last trailer's pose moving evenly from the start to the
    # goal, the train straight, at the speed that covers the distance in twice the time,
    # first in the direction the goal lies in (ahead: forward), then the other; the
    # solver finds the cusps, and the faster solution is taken. If neither converged, a
    # pull forward and a reverse in.
    dist = math.hypot(xg - q0[0], yg - q0[1]) + abs(th_t - q0[m - 1]) * float(sum(veh.L))
    T0 = max(1.0, 2.0 * dist / u_max)
    ahead = (xg - q0[0]) * math.cos(q0[m - 1]) + (yg - q0[1]) * math.sin(q0[m - 1])
    first = 1.0 if ahead >= 0.0 else -1.0
    s = np.linspace(0.0, 1.0, N + 1)
    best: tuple[float, Any, Any] | None = None
    status = []
    started = time.perf_counter()
    iterations = 0
    ramp = np.minimum(1.0, 4.0 * np.minimum(s, 1.0 - s))  # start and end standing
    reach = float(sum(veh.L)) + 2.0 * ell / math.tan(s_max)  # a pull-out for a cusp
    for kind in (first, -first, 0.0):
        if kind == 0.0 and best is not None:
            break
        pos = np.outer(1.0 - s, q0[:2]) + np.outer(s, (xg, yg))
        speed = kind * 0.5 * dist / T0 * ramp
        if kind == 0.0:  # pull forward first, then reverse in: a cusp half-way
            bump = reach * np.sin(np.pi * s)
            pos += np.outer(bump, (math.cos(q0[m - 1]), math.sin(q0[m - 1])))
            speed = (reach + dist) / T0 * np.where(s < 0.5, 1.0, -1.0) * ramp
        opti.set_initial(T, T0)
        opti.set_initial(Z[0, :], pos[:, 0])
        opti.set_initial(Z[1, :], pos[:, 1])
        for i in range(n + 1):
            opti.set_initial(Z[2 + i, :], q0[2 + i] + (th_t - q0[2 + i]) * s)
        opti.set_initial(Z[m, :], speed)
        opti.set_initial(Z[m + 1, :], 0.0)
        opti.set_initial(V, 0.0)
        try:
            sol = opti.solve()
        except RuntimeError:
            status.append(str(opti.stats().get("return_status", "failure")))
            continue
        finally:
            iterations += int(opti.stats().get("iter_count", 0))
        Ts = float(sol.value(T))
        if best is None or Ts < best[0]:
            best = (Ts, np.atleast_2d(sol.value(Z)), np.atleast_2d(sol.value(V)))
    if best is None:
        raise PlanError(
            f"no manoeuvre found from {tuple(round(float(v), 3) for v in q0)} to the goal "
            f"{config.goal}: IPOPT stopped with {' and '.join(repr(x) for x in status)}"
        )
    elapsed = time.perf_counter() - started
    Ts, Zs, Vs = best
    return Plan(
        times=np.linspace(0.0, Ts, N + 1),
        states=Zs[:m].T.copy(),
        speed=Zs[m].copy(),
        steering=Zs[m + 1].copy(),
        accel=Vs[0].copy(),
        steering_rate=Vs[1].copy(),
        wheelbase=ell,
        solve_time=elapsed,
        iterations=iterations,
    )


def reference_table(
    plan_: Plan,
    config: Any,
    *,
    step: float = 0.01,
    position_scale: float = 0.05,
    heading_scale: float = 0.1,
) -> tuple[FloatArray, float]:
    """The dense reference and the TVLQR gains along a plan, for the controller.

    Parameters
    ----------
    plan_ : Plan
    config : RunConfig
        The run it was planned for (vehicle and limits: the LQ's scales).
    step : float
        The reference's time step (s), at most; it divides each interval evenly.
    position_scale, heading_scale : float
        Bryson's scales of the position (m) and heading (rad) errors.

    Returns
    -------
    (table, h) : (ndarray, shape (K + 1, 3 (n + 3) + 8), float)
        Row ``k`` at time ``k h``: ``z_ref`` (``q``, ``u_0``, ``φ``), ``v_ref``, then the
        gain ``K_k`` (2 × (n + 5), row-major) of ``v = v_ref - K_k (z - z_ref)``; the last
        row holds the goal, zero input and the last gain. ``h`` is the step used.
    """
    ca = _casadi()
    veh = config.vehicle
    m = veh.n + 3
    N = plan_.accel.shape[0]
    dT = plan_.duration / N
    sub = max(1, math.ceil(dT / step - 1e-9))
    h = dT / sub
    f = _model(ca, veh.L, veh.Lh, plan_.wheelbase)
    rk = _rk4(ca, f, m)
    zs, vs = ca.SX.sym("z", m + 2), ca.SX.sym("v", 2)
    nxt = rk(zs, vs, h)
    lin = ca.Function("lin", [zs, vs], [nxt, ca.jacobian(nxt, zs), ca.jacobian(nxt, vs)])
    K = N * sub
    V = np.repeat(np.stack([plan_.accel, plan_.steering_rate], axis=1), sub, axis=0)  # (K, 2)
    Z = np.zeros((K + 1, m + 2))
    A = np.zeros((K, m + 2, m + 2))
    B = np.zeros((K, m + 2, 2))
    nodes = np.column_stack([plan_.states, plan_.speed, plan_.steering])
    for k in range(K):
        if k % sub == 0:  # each interval from its node: the reverse is unstable, so one
            Z[k] = nodes[k // sub]  # integration over the whole plan would drift off it
        zn, a, b = lin(Z[k], V[k])
        Z[k + 1] = np.asarray(zn).ravel()
        A[k], B[k] = np.asarray(a), np.asarray(b)
    Z[K] = nodes[N]
    # Bryson's rule: each error and input weighted by the inverse square of its scale
    u_max, a_max, s_max, s_rate, _ = bounds(config, 1.0)
    s_rate = s_rate if math.isfinite(s_rate) else 10.0 * s_max
    q = np.array([position_scale] * 2 + [heading_scale] * (m - 2) + [u_max, s_max]) ** -2.0
    Q = np.diag(q)
    R = np.diag(np.array([a_max, s_rate]) ** -2.0)
    P = 100.0 * Q
    gains = np.zeros((K + 1, 2, m + 2))
    for k in range(K - 1, -1, -1):
        Ak, Bk = A[k], B[k]
        BtP = Bk.T @ P
        Kk = np.linalg.solve(R + BtP @ Bk, BtP @ Ak)
        P = Q + Ak.T @ P @ (Ak - Bk @ Kk)
        P = 0.5 * (P + P.T)
        gains[k] = Kk
    gains[K] = gains[K - 1]
    table = np.zeros((K + 1, 3 * m + 8))
    table[:, : m + 2] = Z
    table[:K, m + 2 : m + 4] = V
    table[:, m + 4 :] = gains.reshape(K + 1, -1)
    return table, h

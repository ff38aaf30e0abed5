r"""Time-optimal docking manoeuvres: planned by direct transcription, tracked by TVLQR.

The staging dock (:class:`ntrailer.control.strategy.DockStrategy`) drives tractor-led onto the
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

The controller (:func:`ntrailer.control.controller.step_into`, phase ``plan``) reads the
reference and the gains from :func:`reference_table` at the time since the plan began:
``v = v_ref - K (z - z_ref)``, then integrates ``v`` over the sample into its command.

Units: SI, angles in radians.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from functools import lru_cache
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import InputError

__all__ = [
    "EXTRA",
    "Plan",
    "PlanBudgetError",
    "PlanError",
    "bounds",
    "check_reachable",
    "dock_plan_for",
    "plan",
    "reference_table",
]

FloatArray = NDArray[np.float64]

EXTRA = "the planner needs CasADi: pip install 'ntrailer[planner]'"
"""The one-line message when the ``planner`` extra is missing."""


OCP_TIME_MAX = 60.0
"""s: the OCP's planning budget when ``plan_time_max`` is unset (a cold solve compiles
CasADi's C code within it)."""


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
    """``f(z, v)``: eqs. (1)-(4) with the speed and the steering as states (CasADi).

    The receding horizon's model (:func:`ntrailer.planning.ocp._model`, the chain of
    eq. 5 written once) without slip.
    """
    from .ocp import _model as slip_model

    f = slip_model(ca, L, Lh, wheelbase)
    z = ca.SX.sym("z", len(L) + 5)
    v = ca.SX.sym("v", 2)
    return ca.Function("f", [z, v], [f(z, v, ca.SX.zeros(2))])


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
    name = "mpc" if getattr(config, "planner", None) == "mpc" else "ocp"
    if not math.isfinite(lim.u_max) or not math.isfinite(lim.du_max):
        raise InputError(
            f"planner {name!r} needs finite u_max and du_max (here {lim.u_max:g} m/s and "
            f"{lim.du_max:g} m/s^2): without them the fastest manoeuvre has no bound"
        )
    if drive.steer_max is None:
        raise InputError(
            f"planner {name!r} plans for a car-like tractor: give wheelbase and steer_max (a "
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


def plan_bounds(config: Any, margin: float) -> Any:
    """The plan's :class:`ntrailer.planning.ocp.Bounds`: the run's limits times ``margin``."""
    from .ocp import Bounds

    n = config.vehicle.n
    u_max, a_max, s_max, s_rate, ell = bounds(config, margin)
    beta = margin * np.broadcast_to(np.asarray(config.beta_max, dtype=float), (n,))
    return Bounds(u_max, a_max, s_max, s_rate, ell, tuple(float(b) for b in beta))


def shortest_time(config: Any, q0: ArrayLike, margin: float = 0.9) -> float:
    """A lower bound (s) on any manoeuvre from ``q0`` to the goal within the plan's limits.

    The last trailer covers at least the straight distance to the goal; the train turns
    by the heading change on arcs no tighter than the tractor's tightest turn
    ``R = ℓ / tan φ_eff`` (``φ_eff``: the steering reachable at its rate within half the
    run); a lateral offset ``y`` from the start's heading line needs an S of at least
    ``2 sqrt(R |y| - y²/4)`` for ``|y| < 2 R``. Each is covered at the plan's speed limit.
    """
    b = plan_bounds(config, margin)
    q0 = np.asarray(q0, dtype=float)
    n = config.vehicle.n
    xg, yg, thg = config.goal
    th0 = q0[n + 2]
    dx, dy = xg - q0[0], yg - q0[1]
    dist = math.hypot(dx, dy)
    turn = abs(_target_headings(q0, thg, n) - th0)
    phi = b.phi_max
    if math.isfinite(b.phi_rate):
        phi = min(phi, 0.5 * b.phi_rate * config.duration)
    radius = b.wheelbase / math.tan(phi) if phi > 0.0 else math.inf
    lateral = abs(-dx * math.sin(th0) + dy * math.cos(th0))
    s_curve = 2.0 * math.sqrt(max(radius * lateral - 0.25 * lateral**2, 0.0))
    if lateral >= 2.0 * radius:
        s_curve = 0.0
    return max(dist, radius * turn, s_curve) / b.u_max


def check_reachable(config: Any, q0: ArrayLike | None = None, margin: float = 0.9) -> None:
    """Refuse a goal the plan cannot reach within the run's duration (one line).

    Raises
    ------
    InputError
        When :func:`shortest_time` exceeds ``duration``: the limits (a steering range or
        rate too small) or the distance make every manoeuvre longer than the run.
    """
    q0 = np.asarray(config.initial if q0 is None else q0, dtype=float)
    need = shortest_time(config, q0, margin)
    if need <= config.duration:
        return
    drive = config.drive
    goal = tuple(round(float(v), 4) for v in config.goal)
    what = f"the goal {goal} is {need:.4g} s away at least"
    rate = "none" if drive.steer_rate_max is None else f"{drive.steer_rate_max:g} rad/s"
    why = (
        f" (u_max {config.limits.u_max:g} m/s, steer_max {drive.steer_max:g} rad, "
        f"steer_rate_max {rate}, margin {margin:g})"
    )
    raise InputError(
        f"planner {config.planner!r}: {what}{why}, longer than the run's duration "
        f"{config.duration:g} s: no manoeuvre fits; raise the limits or the duration"
    )


def initial_guesses(
    config: Any, q0: FloatArray, T0_speed: float, intervals: int, ell: float, s_max: float
) -> list[tuple[float, FloatArray]]:
    """The cold start's guesses ``(T, states (N + 1, m + 2))``, the likelier first.

    The last trailer's pose moving evenly from the start to the goal, the train
    straight, at the speed that covers the distance in twice the time, reversing first
    (the dock ends reversing), then forward; last a pull forward and a reverse in (a cusp
    half-way). The solver finds the cusps; the faster solution is taken.
    """
    veh = config.vehicle
    n, m, N = veh.n, veh.n + 3, intervals
    xg, yg, thg = config.goal
    th_t = _target_headings(q0, thg, n)
    dist = math.hypot(xg - q0[0], yg - q0[1]) + abs(th_t - q0[m - 1]) * float(sum(veh.L))
    T0 = max(1.0, 2.0 * dist / T0_speed)
    s = np.linspace(0.0, 1.0, N + 1)
    ramp = np.minimum(1.0, 4.0 * np.minimum(s, 1.0 - s))  # start and end standing
    reach = float(sum(veh.L)) + 2.0 * ell / math.tan(s_max)  # a pull-out for a cusp
    out = []
    for kind in (-1.0, 1.0, 0.0):
        z = np.zeros((N + 1, m + 2))
        z[:, :2] = np.outer(1.0 - s, q0[:2]) + np.outer(s, (xg, yg))
        z[:, m] = kind * 0.5 * dist / T0 * ramp
        if kind == 0.0:
            bump = reach * np.sin(np.pi * s)
            z[:, :2] += np.outer(bump, (math.cos(q0[m - 1]), math.sin(q0[m - 1])))
            z[:, m] = (reach + dist) / T0 * np.where(s < 0.5, 1.0, -1.0) * ramp
        for i in range(n + 1):
            z[:, 2 + i] = q0[2 + i] + (th_t - q0[2 + i]) * s
        out.append((T0, z))
    return out


class PlanBudgetError(RuntimeError):
    """No plan within the budget: none found within ``plan_time_max``, or longer than the run.

    Not bad input but a failed run: the command line says "run failed" (exit 1).
    """


def plan(
    config: Any,
    q0: ArrayLike | None = None,
    *,
    intervals: int = 50,
    substeps: int = 4,
    margin: float = 0.9,
    speed0: float = 0.0,
    steering0: float = 0.0,
    solver: str | None = None,
    time_max: float | None = None,
    codegen: bool = False,
) -> Plan:
    """Plan the time-optimal dock from ``q0`` to the configuration's goal (module docstring).

    Parameters
    ----------
    config : RunConfig
        Vehicle, goal, limits (``u_max``, ``du_max``), the car-like tractor
        (``wheelbase``, ``steer_max``, ``steer_rate_max``), ``beta_max``, ``duration``
        (the plan's ``T`` may not exceed it), ``solver`` and ``plan_time_max``.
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
    solver : {"fatrop", "ipopt"}, optional
        Default the configuration's ``solver``; when fatrop finds nothing, IPOPT tries.
    time_max : float, optional
        The wall-time budget (s), default the configuration's ``plan_time_max``.
    codegen : bool
        Compiled NLP functions (:class:`ntrailer.planning.ocp.Transcription`), built at first use.

    Returns
    -------
    Plan

    Raises
    ------
    InputError
        Without the ``planner`` extra, with unbounded limits, or a goal no manoeuvre
        reaches within ``duration`` (:func:`check_reachable`).
    PlanError
        When the solvers find no feasible manoeuvre.
    PlanBudgetError
        When none was found within ``time_max``.
    """
    _casadi()
    from .ocp import transcription

    if not 0.0 < margin <= 1.0:
        raise InputError(f"margin = {margin:g} must be in (0, 1]")
    if isinstance(intervals, bool) or not isinstance(intervals, int) or intervals < 4:
        raise InputError(f"intervals = {intervals!r} must be an integer >= 4")
    veh = config.vehicle
    n, m = veh.n, veh.n + 3
    q0 = np.array(config.initial if q0 is None else q0, dtype=float)
    check_reachable(config, q0, margin)
    b = plan_bounds(config, margin)
    if time_max is None:
        time_max = OCP_TIME_MAX if config.plan_time_max is None else config.plan_time_max
    budget = float(time_max)
    first = str(config.solver if solver is None else solver)
    names = [first] + [s for s in ("ipopt",) if s != first]
    xg, yg, thg = config.goal
    goal = (xg, yg, _target_headings(q0, thg, n))
    z0 = np.concatenate([q0, [speed0, steering0]])
    guesses = initial_guesses(config, q0, b.u_max, intervals, b.wheelbase, b.phi_max)
    started = time.perf_counter()
    iterations = 0
    status: list[str] = []
    best = None
    over = False
    for name in names:
        tr = transcription(veh.L, veh.Lh, b, intervals, substeps, name, codegen and name == first)
        for T0, z in guesses:
            left = budget - (time.perf_counter() - started)
            if left <= 0.0:
                over = True
                break
            guess = tr.pack(T0, z, np.zeros((intervals, 2)))
            sol = tr.solve(z0, goal, guess, wall=budget)
            iterations += sol.iterations
            if time.perf_counter() - started > budget:
                over = True
            if not sol.success:
                status.append(f"{name}: {sol.status}")
                continue
            if best is None or sol.duration < best.duration:
                best = sol
            if best.duration <= config.duration:
                break  # the first guess that converges within the run (the likelier first)
        if best is not None or over:
            break
    elapsed = time.perf_counter() - started
    if best is None:
        start = tuple(round(float(v), 3) for v in q0)
        if over:
            raise PlanBudgetError(
                f"no plan from {start} to the goal {config.goal} within plan_time_max = "
                f"{budget:g} s ({elapsed:.3g} s of {'/'.join(names)}, {iterations} iterations)"
            )
        raise PlanError(
            f"no manoeuvre found from {start} to the goal {config.goal}: "
            + " and ".join(repr(x) for x in status)
        )
    if best.duration > config.duration:
        raise PlanBudgetError(
            f"no plan within the run: the manoeuvre found takes {best.duration:.4g} s, "
            f"longer than duration = {config.duration:g} s"
        )
    Zs, Vs = best.states, best.inputs
    return Plan(
        times=np.linspace(0.0, best.duration, intervals + 1),
        states=Zs[:, :m].copy(),
        speed=Zs[:, m].copy(),
        steering=Zs[:, m + 1].copy(),
        accel=Vs[:, 0].copy(),
        steering_rate=Vs[:, 1].copy(),
        wheelbase=b.wheelbase,
        solve_time=elapsed,
        iterations=iterations,
    )


@lru_cache(maxsize=16)
def _linearised_step(L: tuple[float, ...], Lh: tuple[float, ...], ell: float) -> Any:
    """``(z, v, δ, h) -> (z⁺, ∂z⁺/∂z, ∂z⁺/∂v)``: one RK4 step of ``h`` s under slip ``δ``."""
    ca = _casadi()
    from .ocp import _model as slip_model

    f = slip_model(ca, L, Lh, ell)
    m = len(L) + 3
    z, v, d = ca.SX.sym("z", m + 2), ca.SX.sym("v", 2), ca.SX.sym("d", 2)
    h = ca.SX.sym("h")
    k1 = f(z, v, d)
    k2 = f(z + h / 2 * k1, v, d)
    k3 = f(z + h / 2 * k2, v, d)
    k4 = f(z + h * k3, v, d)
    nxt = z + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return ca.Function("lin", [z, v, d, h], [nxt, ca.jacobian(nxt, z), ca.jacobian(nxt, v)])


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
    return tracking_table(config, Z, V, A, B, position_scale, heading_scale), h


def tracking_table(
    config: Any,
    Z: FloatArray,
    V: FloatArray,
    A: FloatArray,
    B: FloatArray,
    position_scale: float,
    heading_scale: float,
    compiled: bool = False,
) -> FloatArray:
    """The TVLQR gains along a reference and the controller's table of both.

    Bryson's rule weights each error and input by the inverse square of its scale
    (positions ``position_scale`` m, headings ``heading_scale`` rad, ``u_0`` and ``φ``
    by their bounds, the inputs by theirs); the Riccati recursion runs backward from
    ``100 Q`` along the linearisation ``z_{k+1} ≈ A_k z_k + B_k v_k``.

    Parameters
    ----------
    config : RunConfig
        The run (its limits: the scales of ``u_0``, ``φ`` and the inputs).
    Z : ndarray, shape (K + 1, n + 5)
        The reference ``z = (q, u_0, φ)``.
    V : ndarray, shape (K, 2)
        The reference input ``v = (du_0/dt, dφ/dt)`` over each row's step (the last
        row's input is zero: the goal).
    A, B : ndarray, shapes (K, n + 5, n + 5) and (K, n + 5, 2)
        The linearisation at each row.
    position_scale, heading_scale : float
    compiled : bool
        Run the recursion by the compiled :func:`ntrailer.planning.tracker.riccati_gains`
        (the same arithmetic to round-off, far less overhead a step: the receding
        horizon's tables) instead of numpy.

    Returns
    -------
    ndarray, shape (K + 1, 3 (n + 3) + 8)
        :func:`reference_table`'s rows.
    """
    K, m = A.shape[0], Z.shape[1] - 2
    u_max, a_max, s_max, s_rate, _ = bounds(config, 1.0)
    s_rate = s_rate if math.isfinite(s_rate) else 10.0 * s_max
    q = np.array([position_scale] * 2 + [heading_scale] * (m - 2) + [u_max, s_max]) ** -2.0
    Q = np.diag(q)
    R = np.diag(np.array([a_max, s_rate]) ** -2.0)
    P = 100.0 * Q
    gains = np.zeros((K + 1, 2, m + 2))
    if compiled:
        from .tracker import riccati_gains

        riccati_gains(A, B, Q, R, P, gains)
    else:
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
    return table


def dock_plan_for(config: Any) -> tuple[Plan, FloatArray, float] | str:
    """The dock's planned manoeuvre of ``planner = 'ocp'`` or ``'search'``, or why none.

    The plan (:func:`plan`, or the yard's search, :func:`ntrailer.planning.searchplan.plan_for`)
    with its reference table (:func:`reference_table`, or the search's) as ``(plan,
    table, h)``, the table read-only; the :class:`PlanError`'s message when no manoeuvre
    was found. :attr:`ntrailer.RunConfig.dock_plan` keeps it, computed once.
    """
    try:
        if config.planner == "search":
            from .searchplan import plan_for

            found = plan_for(config).plan
        else:
            found = plan(config)
    except PlanError as e:
        return str(e)
    if config.planner == "search":
        from .searchplan import reference_table as search_table

        table, h = search_table(found, config)
    else:
        table, h = reference_table(found, config)
    table.setflags(write=False)
    return found, table, h

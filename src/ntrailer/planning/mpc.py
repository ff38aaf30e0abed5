r"""The receding-horizon dock (``planner = "mpc"``): replan the time-optimal dock as you go.

The planned dock (``planner = "ocp"``, :mod:`ntrailer.planning.planner`) plans once and tracks;
under slip the train leaves its plan. This one replans, as a driver does:

1. **At the start** the time-optimal problem of :mod:`ntrailer.planning.ocp` is solved cold
   (``intervals`` = 50 stages, one RK4 step each, the time to go ``T`` free) from the
   measured state.
2. **Every** ``replan_every`` s (default 0.1 s) it is solved again from the measured
   ``q``, the applied speed ``u_0`` and the steering ``φ``, warm-started from the
   previous solution shifted by the time elapsed (its nodes interpolated at the new
   node times, ``T`` reduced by the elapsed time), with the ``model`` estimator's slip
   ``δ̂`` in the prediction (eq. 3), fading over the horizon (:data:`SLIP_HOLD`). The
   horizon is the time to go: it shrinks to the goal, and once it is under
   :data:`FINAL` s the plan in hand is kept to its end (the controller's end check then
   stops the train, docked).
3. **Between solves** the newest plan is tracked by the time-varying LQ regulator of
   :func:`ntrailer.planning.planner.reference_table` (the compiled step, phase ``plan``), over a
   window of :data:`WINDOW` s (or to the plan's end).
4. **A solve that fails** (a warm one stops after :data:`WARM_ITERATIONS`), or takes
   longer than ``replan_every``, keeps the previous plan and is counted
   (``replan_failures``); after a failed solve the next samples try, one solve each, a
   fresh barrier from the shifted guess, then the planner's cold guesses; a late solution
   is not tracked but seeds the next solve (as a solver running on would). When no plan
   has been found for :data:`NO_PLAN` s the dock stages (``--planner none``'s
   manoeuvre), unless the plan in hand already reaches the goal (its last seconds: it is
   then tracked to its end).
5. **The start of each replan** is the plan in hand's reference at the sample plus the
   measured deviation from it, filtered over :data:`DEVIATION_FILTER` s: a replan from
   one noisy sample would re-optimise the time to go from the noise.

In simulation the solve runs synchronously at its sample; each solve's wall time is
recorded against the period it must fit (``solve_time`` in the summary).

Units: SI, angles in radians.
"""

from __future__ import annotations

import math
import time
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..control._offsets import (
    P_PLAN,
    P_PLANH,
    P_PLANK,
    S_DU,
    S_DW,
    S_OUTU,
    S_PHASE,
    S_PHI,
    S_PTIME,
)
from .ocp import T_MIN, Solution, transcription

__all__ = [
    "FINAL",
    "INTERVALS",
    "filter_deviation",
    "NO_PLAN",
    "WARM_ITERATIONS",
    "WINDOW",
    "RecedingHorizon",
]

FloatArray = NDArray[np.float64]

INTERVALS = 50
"""Stages of the receding horizon (one RK4 step each, as fatrop's truck example)."""
WINDOW = 1.5
"""Seconds of reference and gains computed after each solve (the plan's end if sooner)."""
FINAL = 5.0
"""Under this time to go (s) the plan in hand is kept to its end. Short horizons are
hard to solve: on fatrop's truck task the warm solves take 7-24 iterations while more
than 5 s are left, and 30-300 under 5 s (the steering rides its bound to the goal and
the barrier re-finds each active bound), which made the 99th percentile of the solve
times (docs/dock.md)."""
WARM_ITERATIONS = 40
"""A warm solve stops after this many iterations (then the plan in hand is kept, and the
failure counted): a solve cannot stall the loop (the 99th percentile of a run's warm
iterations on the truck task is 24)."""
WARM_TOL = 1e-4
"""The warm solves' tolerance (a replan is refined by the next one; 1e-6 took 20 % more
iterations on the truck task's replans)."""
NO_PLAN = 1.0
"""Without a plan found for this long (s), the dock stages."""
MARGIN = 0.9
"""The plan's bounds are the limits times this (as ``planner = "ocp"``)."""
DEVIATION_FILTER = 0.3
"""Time constant (s) of the first-order filter of the measured deviation from the plan in
hand, from which each replan starts (the plan's state plus the filtered deviation): a
replan from one noisy sample re-optimises the time to go from the noise (docs/dock.md)."""
SLIP_HOLD = 2.0
"""The slip estimate fades as ``exp(-τ / SLIP_HOLD)`` over the horizon's time ``τ`` (s)."""
POSITION_SCALE, HEADING_SCALE = 0.05, 0.1
"""Bryson's scales (m, rad) of the tracker between solves."""


class RecedingHorizon:
    """The replanning loop of one run around the compiled controller step.

    Parameters
    ----------
    config : RunConfig
        ``planner = "mpc"``: vehicle, goal, limits, ``solver``, ``replan_every``,
        ``plan_time_max`` (the cold solve's budget), ``estimator``.
    P : ndarray
        A writable copy of the controller's parameters: the plan's step and length
        are set on each new plan.
    """

    slip_memory = SLIP_HOLD
    """The prediction's slip fades as ``exp(-τ / slip_memory)`` over the horizon (s)."""

    budget_factor = 1.0
    """A solve is late past ``budget_factor × replan_every`` of wall time (tests raise it to
    check the replanning itself, whatever the machine's load)."""

    def __init__(self, config: Any, P: FloatArray) -> None:
        from . import planner

        self.config = config
        self.P = P
        veh = config.vehicle
        self.n, self.m = veh.n, veh.n + 3
        self.bounds = planner.plan_bounds(config, MARGIN)
        self.tr = transcription(
            veh.L, veh.Lh, self.bounds, INTERVALS, 1, config.solver, codegen=True
        )
        self.every = float(config.replan_every)
        self.use_slip = config.estimator == "model"
        self.solve_times: list[float] = []
        self.iterations: list[int] = []
        self.failed: list[tuple[float, str, float]] = []
        self.replans = 0
        self.failures = 0
        self.staged = False
        self.to_end = False  # the table in hand reaches the plan's end (kept on failures)
        self.table: FloatArray | None = None
        self.last_try = -math.inf
        self.last_found = 0.0
        self.fallback = 0  # failed solves in a row (the next fallback to try, _attempt)
        self.deviation: FloatArray | None = None  # filtered measured q - the plan's (_filter)
        self.history: list[tuple[float, FloatArray]] = []  # (t, predicted nodes)
        self.durations: list[float] = []  # the time to go T of each plan in history (s)
        q0 = np.asarray(config.initial, dtype=float)
        started = time.perf_counter()
        try:
            found = planner.plan(
                config, q0, intervals=INTERVALS, substeps=1, margin=MARGIN, codegen=True
            )
        except planner.PlanBudgetError:
            raise
        except planner.PlanError as e:
            self.cold_failure: str | None = str(e)
            self.sol = None
            self.cold_time = time.perf_counter() - started
            return
        self.cold_failure = None
        self.cold_time = time.perf_counter() - started
        z = np.column_stack([found.states, found.speed, found.steering])
        v = np.column_stack([found.accel, found.steering_rate])
        self.sol = (found.duration, z, v)
        self.t_plan = 0.0
        self.seed, self.t_seed = self.sol, 0.0  # what the next solve is shifted from
        self.history.append((0.0, z[:, : self.m].copy()))
        self.durations.append(found.duration)

    # --- the plan in hand ---------------------------------------------------------------

    def _install(self, t: float, S: FloatArray, slip: tuple[float, float]) -> None:
        """Compute the window's reference and gains of the plan in hand, from time ``t``."""
        assert self.sol is not None
        T, z, v = self.sol
        last = T < FINAL + WINDOW + NO_PLAN + 2.0 * self.every  # the last seconds: to the end
        window = T if last else WINDOW
        self.to_end = window == T
        table, h = window_table(self.config, self.bounds.wheelbase, T, z, v, slip, window=window)
        self.table = table
        if self.deviation is not None:  # the new plan starts at the filtered state
            self.deviation = self.deviation * 0.0
        self.P[P_PLAN] = 1.0
        self.P[P_PLANH] = h
        self.P[P_PLANK] = table.shape[0] - 1
        S[S_PTIME] = t

    def start(self, S: FloatArray, t0: float = 0.0) -> FloatArray | None:
        """The first plan's table, from time ``t0`` (None when none was found: it stages)."""
        if self.sol is None:
            self.P[P_PLAN] = 0.0
            self.staged = True
            return None
        self.t_plan = self.t_seed = self.last_found = self.last_try = t0
        self._install(t0, S, (0.0, 0.0))
        return self.table

    def _filter(self, t: float, qm: FloatArray, S: FloatArray) -> FloatArray:
        """The replan's start ``q``: the plan's reference at ``t`` plus the filtered deviation."""
        table = self.table
        assert table is not None
        h = float(self.P[P_PLANH])
        k = min(int(round((t - S[S_PTIME]) / h)), table.shape[0] - 1)
        ref = table[k, : self.m]
        self.deviation = filter_deviation(self.deviation, qm - ref, self.config.dt)
        return ref + self.deviation

    def update(self, t: float, qm: FloatArray, S: FloatArray) -> FloatArray | None:
        """Replan if it is time (before the controller's step at ``t``); the table to use."""
        if self.staged or self.sol is None:
            return self.table
        if self.table is not None and int(S[S_PHASE]) == 5:
            qm = self._filter(t, qm, S)
        if int(S[S_PHASE]) != 5 and t > self.t_plan:  # the step left the plan: staged, docked
            self.staged = int(S[S_PHASE]) != 3
            return self.table
        if t - self.last_try < self.every - 1e-9:
            return self.table
        T_prev, z_prev, v_prev = self.sol
        elapsed = t - self.t_plan
        if T_prev - elapsed < FINAL:  # near the goal: keep the plan in hand to its end
            return self.table
        self.last_try = t
        slip = (float(S[S_DW]), float(S[S_DU])) if self.use_slip else (0.0, 0.0)
        z0 = np.concatenate([qm, [S[S_OUTU], S[S_PHI]]])
        sol = self._attempt(z0, t - self.t_seed, slip)
        self.replans += 1
        self.solve_times.append(sol.wall_time)
        self.iterations.append(sol.iterations)
        if sol.success:  # late or not, it seeds the next solve (as if solved meanwhile)
            self.seed = (sol.duration, sol.states, sol.inputs)
            self.t_seed = t
        if sol.success and sol.wall_time <= self.budget_factor * self.every:
            self.sol = self.seed
            self.t_plan = t
            self.last_found = t
            self.history.append((t, sol.states[:, : self.m].copy()))
            self.durations.append(sol.duration)
            self._install(t, S, slip)
            return self.table
        self.failures += 1
        self.failed.append((t, sol.status, sol.wall_time))
        if not self.to_end and t - self.last_found >= NO_PLAN:  # no plan for 1 s: stage
            self.P[P_PLAN] = 0.0
            S[S_PHASE] = -1.0
            self.staged = True
        return self.table

    def _solve_guess(self, z0: FloatArray, elapsed: float) -> FloatArray:
        """The previous solution shifted by ``elapsed`` s, from ``z0`` (``self._guess``)."""
        T_prev, z_prev, v_prev = self.seed
        N = INTERVALS
        T = max(T_prev - elapsed, 2.0 * T_MIN)
        old = np.linspace(0.0, T_prev, N + 1)
        new = elapsed + np.linspace(0.0, T, N + 1)
        z = np.column_stack([np.interp(new, old, z_prev[:, j]) for j in range(z_prev.shape[1])])
        z[0] = z0
        idx = np.minimum((new[:N] / (T_prev / N)).astype(int), N - 1)
        v = v_prev[idx]
        self._guess = self.tr.pack(T, z, v)
        return self._guess

    def _solve(self, z0: FloatArray, elapsed: float, slip: tuple[float, float]) -> Solution:
        """The warm-started solve: the previous solution shifted by ``elapsed`` s."""
        from .planner import _target_headings

        guess = self._solve_guess(z0, elapsed)
        xg, yg, thg = self.config.goal
        goal = (xg, yg, _target_headings(z0[: self.m], thg, self.n))
        return self.tr.solve(
            z0,
            goal,
            guess,
            slip=slip,
            slip_memory=self.slip_memory,
            wall=self.every,
            max_iter=WARM_ITERATIONS,
            warm=True,
            tol=WARM_TOL,
        )

    def _attempt(self, z0: FloatArray, elapsed: float, slip: tuple[float, float]) -> Solution:
        """One solve at this sample: warm, or the next fallback after failed ones.

        After a failed warm solve the next samples try, one solve each, the shifted guess
        with a fresh barrier, then the planner's cold guesses from the state of that sample
        (``self.fallback`` counts them); a success returns to warm solves. So no sample
        runs more than one solve, and a failure costs at most one solve's time. Once the
        plan in hand reaches the goal (``to_end``) only warm solves are tried.
        """
        from .planner import _target_headings, initial_guesses

        # the plan in hand reaches the goal: no fallback, whose other local optima arrived
        # later near the goal (noise seed 1: +0.8 s, +1.9 s, and the plan then lost)
        stage = 0 if self.to_end else self.fallback
        if stage == 0:
            sol = self._solve(z0, elapsed, slip)
        else:
            self._solve_guess(z0, elapsed)
            xg, yg, thg = self.config.goal
            goal = (xg, yg, _target_headings(z0[: self.m], thg, self.n))
            if stage == 1:  # the shifted guess, the barrier anew
                sol = self.tr.solve(
                    z0, goal, self._guess, slip=slip, slip_memory=self.slip_memory, max_iter=200
                )
            else:
                b = self.bounds
                guesses = initial_guesses(
                    self.config, z0[: self.m], b.u_max, INTERVALS, b.wheelbase, b.phi_max
                )
                T0, z = guesses[(stage - 2) % len(guesses)]
                z[0] = z0
                guess = self.tr.pack(T0, z, np.zeros((INTERVALS, 2)))
                sol = self.tr.solve(
                    z0,
                    goal,
                    guess,
                    slip=slip,
                    slip_memory=self.slip_memory,
                    max_iter=200,
                    warm=True,
                )
        if sol.success:
            self.fallback = 0
        else:
            self.fallback = stage + 1 if stage < 4 else 0
        return sol

    # --- the record -----------------------------------------------------------------------

    def summary(self) -> dict[str, Any]:
        """``replans``, ``replan_failures`` and the solves' wall times (s) against the period."""
        times = np.asarray(self.solve_times, dtype=float)
        dist = None
        if times.size:
            dist = {
                "median": float(np.median(times)),
                "p99": float(np.percentile(times, 99)),
                "max": float(times.max()),
                "cold": self.cold_time,
                "budget": self.every,
            }
        return {"replans": self.replans, "replan_failures": self.failures, "solve_time": dist}


def filter_deviation(
    previous: FloatArray | None, measured: FloatArray, dt: float, tau: float = DEVIATION_FILTER
) -> FloatArray:
    """One sample of the first-order filter (time constant ``tau`` s) of the deviation.

    ``previous`` is the filtered deviation (None: start from ``measured``); ``dt`` (s) the
    sample time. White noise of standard deviation σ leaves about σ √(dt / (2 τ)).
    """
    if previous is None or tau <= 0.0:
        return np.array(measured, dtype=float)
    return previous + min(1.0, dt / tau) * (measured - previous)


def window_table(
    config: Any,
    ell: float,
    T: float,
    z: FloatArray,
    v: FloatArray,
    slip: tuple[float, float],
    *,
    window: float = WINDOW,
    step: float = 0.01,
    compiled: bool | None = None,
) -> tuple[FloatArray, float]:
    """The reference and TVLQR gains of a plan over its first ``window`` s (or all of it).

    The layout of :func:`ntrailer.planning.planner.reference_table`: row ``k`` at ``k h`` holds
    ``z_ref``, ``v_ref`` and the gain of ``v = v_ref - K (z - z_ref)``. The reference is
    the plan's input integrated at ``h`` (each interval from its node) on the model with
    the slip ``slip`` held; the gains are the Riccati recursion backwards from the
    window's end (terminal weight 100 Q). A window reaching the plan's end ends at the
    goal node, with zero input.

    ``compiled`` (default: whenever numba runs compiled code) computes both by the
    kernels of :mod:`ntrailer.planning.tracker`; otherwise (``False``, or a first use's
    uncompiled run, ``NUMBA_DISABLE_JIT=1``, where those kernels would be plain Python)
    by CasADi's step (:func:`ntrailer.planning.planner._linearised_step`, one call a row)
    and the recursion in numpy. The two agree to round-off; the compiled one took
    0.2-0.4 s of CPU over the 273 tables of the truck task's run where CasADi's took
    8.5-13 s, two thirds of the run (docs/performance.md, "The receding horizon's cost").
    """
    from . import tracker
    from .planner import _linearised_step, tracking_table

    if compiled is None:
        compiled = hasattr(tracker.linearised_window, "py_func")
    veh = config.vehicle
    m = veh.n + 3
    N = v.shape[0]
    dT = T / N
    sub = max(1, math.ceil(dT / step - 1e-9))
    h = dT / sub
    total = N * sub
    K = min(total, math.ceil(window / h))
    Z = np.zeros((K + 1, m + 2))
    A = np.zeros((K, m + 2, m + 2))
    B = np.zeros((K, m + 2, 2))
    V = np.ascontiguousarray(v[np.arange(K) // sub], dtype=float)
    if compiled:
        tracker.linearised_window(
            np.ascontiguousarray(z, dtype=float),
            V,
            float(slip[0]),
            float(slip[1]),
            h,
            sub,
            np.array(veh.L, dtype=float),
            np.array(veh.Lh, dtype=float),
            float(ell),
            Z,
            A,
            B,
        )
    else:
        lin = _linearised_step(veh.L, veh.Lh, ell)
        for k in range(K):
            if k % sub == 0:
                Z[k] = z[k // sub]
            zn, a, b = lin(Z[k], V[k], slip, h)
            Z[k + 1] = np.asarray(zn).ravel()
            A[k], B[k] = np.asarray(a), np.asarray(b)
    if K == total:
        Z[K] = z[N]
    table = tracking_table(
        config, Z, V, A, B, POSITION_SCALE, HEADING_SCALE, compiled=bool(compiled)
    )
    if K < total:  # a window short of the plan's end holds its last input
        table[K, m + 2 : m + 4] = V[-1]
    return table, h

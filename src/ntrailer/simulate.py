r"""The sampled-data loop: controller and estimator every ``dt``, the plant by RK4.

At each sample ``k`` (time ``t_k = k·dt``) the loop

1. measures the state ``q(t_k)``;
2. estimates the slip ``δ̂(k)`` from the previous sample (:mod:`ntrailer.slip`);
3. computes the last trailer's command ``v_n = law(q) - δ̂`` (eqs. 16, 21) and the
   tractor input ``v_0 = J_1⁻¹ ⋯ J_n⁻¹ v_n`` (eq. 9) — or, open loop, takes ``v_0``;
4. holds ``v_0`` over ``[t_k, t_{k+1})`` (zero-order hold) and integrates the
   plant (eqs. 1-4) with ``substeps`` fixed RK4 steps. A smooth slip profile
   (``sine``, any plain callable) is evaluated at every RK4 stage (fourth order).
   A piecewise-constant one (``none, paper, constant, step, pulse``, or a callable
   with the attribute ``piecewise_constant = True``) is held over each RK4 step at
   its value at the step's midpoint: a pulse whose edges fall on step boundaries
   (the paper's, at 1 ms) then acts for exactly its length, where sampling it at
   the RK4 stages would weigh each edge with a spurious ``h/6``.

Model (:mod:`ntrailer.vehicle`), integrator (:func:`rk4_step`) and loop
(:func:`simulate`) are separate; the loop holds no state beyond its own locals.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import Any, cast

import numpy as np

from .config import RunConfig
from .control import (
    LAWS,
    Limits,
    SafeStrategy,
    approach_input,
    goal_frame,
    limit_input,
    wrap_angle,
)
from .result import Result, summarize
from .slip import SlipFunction, estimate_model, estimate_paper
from .vehicle import state_rate, tractor_velocity

__all__ = ["SimulationError", "rk4_step", "simulate"]

RateFunction = Callable[[float, Sequence[float]], list[float]]


def _NO_SLIP(t: float) -> tuple[float, float]:
    return 0.0, 0.0


def _UNIT_W(t: float) -> tuple[float, float]:
    return 1.0, 0.0


def _UNIT_U(t: float) -> tuple[float, float]:
    return 0.0, 1.0


for _f in (_NO_SLIP, _UNIT_W, _UNIT_U):
    _f.piecewise_constant = True  # type: ignore[attr-defined]


class SimulationError(RuntimeError):
    """The run cannot go on (for instance, the state stopped being finite)."""


def rk4_step(f: RateFunction, t: float, q: Sequence[float], h: float) -> list[float]:
    r"""One classical fourth-order Runge-Kutta step of ``q' = f(t, q)``.

    .. math::

        q_{+} = q + \tfrac{h}{6}(k_1 + 2k_2 + 2k_3 + k_4)

    Parameters
    ----------
    f : callable
        ``f(t, q) -> q'`` on lists of floats; never modifies ``q``.
    t : float
        Time (s) at the start of the step.
    q : sequence of float
    h : float
        Step (s).

    Returns
    -------
    list of float
        The state at ``t + h``.
    """
    h2 = 0.5 * h
    k1 = f(t, q)
    k2 = f(t + h2, [a + h2 * b for a, b in zip(q, k1)])
    k3 = f(t + h2, [a + h2 * b for a, b in zip(q, k2)])
    k4 = f(t + h, [a + h * b for a, b in zip(q, k3)])
    h6 = h / 6.0
    return [a + h6 * (b + 2.0 * (c + d) + e) for a, b, c, d, e in zip(q, k1, k2, k3, k4)]


def simulate(config: RunConfig | None = None, /, **changes: Any) -> Result:
    """Simulate one run of the tractor and its trailers.

    Parameters
    ----------
    config : RunConfig, optional
        The run; default the paper's system from :func:`default_initial
        <ntrailer.config.default_initial>`.
    **changes
        Fields of :class:`~ntrailer.config.RunConfig` to set or override, e.g.
        ``simulate(slip="paper", estimator="model")``.

    Returns
    -------
    Result

    Raises
    ------
    ValueError
        For any bad parameter (the message names it).
    SimulationError
        If the state stops being finite.

    Examples
    --------
    >>> r = simulate(duration=1.0)
    >>> r.state.shape
    (1001, 6)
    """
    if config is None:
        config = RunConfig(**changes)
    elif changes:
        config = config.replace(**changes)
    veh = config.vehicle
    n = veh.n
    coef = veh.forward_coefficients
    dt, K, sub = config.dt, config.samples, config.substeps
    h = dt / sub
    slip = config.slip
    goal = config.goal
    gains = config.gains
    law = LAWS[config.law]
    estimator = config.estimator
    closed = config.open_loop is None
    inverse = veh.inverse_coefficients if closed else ()
    open_loop = config.open_loop
    constant_input: tuple[float, float] | None = None
    if not closed and not callable(open_loop):
        ol = cast(tuple[float, float], open_loop)
        constant_input = (float(ol[0]), float(ol[1]))
    limits = config.limits
    kz = math.inf if config.kz is None else config.kz
    gain_filter = 1.0 - math.exp(-kz * dt) if estimator == "model" else 1.0
    delay = config.delay
    noise_rows: list[list[float]] | None = None
    if config.noise != (0.0, 0.0):
        sp, sa = config.noise
        sigma = np.array([sp, sp] + [sa] * (n + 1))
        rng = np.random.default_rng(config.seed)
        noise_rows = (rng.standard_normal((K, n + 3)) * sigma).tolist()
    watch = config.stop_on_jackknife and n > 0
    safe = (
        SafeStrategy.for_vehicle(veh, limits.u_max, limits.w_max)
        if config.strategy == "safe"
        else None
    )
    park_limits = limits
    if safe is not None:
        park_limits = Limits(
            min(limits.w_max, safe.park_w_max),
            min(limits.u_max, safe.park_u_max),
            limits.dw_max,
            limits.du_max,
            limits.mode,
        )
    phases: list[tuple[float, str]] = [] if safe is not None else [(0.0, "park")]
    phase = "" if safe is not None else "park"
    beta_max = cast(tuple[float, ...], config.beta_max)

    def last_velocity(q: Sequence[float], v0: tuple[float, float]) -> tuple[float, float]:
        """The last trailer's slip-free ``(ω_n, u_n)`` that the tractor input gives at ``q``."""
        rate = state_rate(q, v0[0], v0[1], coef)
        return rate[-1], rate[0] * math.cos(q[-1]) + rate[1] * math.sin(q[-1])

    def advance(
        q: list[float], t: float, w0: float, u0: float, slip_at: SlipFunction
    ) -> list[float]:
        if getattr(slip_at, "piecewise_constant", False):
            for j in range(sub):
                ts = t + j * h
                dw, du = slip_at(ts + 0.5 * h)

                def f(s: float, x: Sequence[float], dw: float = dw, du: float = du) -> list[float]:
                    return state_rate(x, w0, u0, coef, dw, du)

                q = rk4_step(f, ts, q, h)
        else:

            def g(s: float, x: Sequence[float]) -> list[float]:
                dw, du = slip_at(s)
                return state_rate(x, w0, u0, coef, dw, du)

            for j in range(sub):
                q = rk4_step(g, t + j * h, q, h)
        return q

    assert config.initial is not None
    q = [float(v) for v in config.initial]
    states = [q]
    measured: list[list[float]] = []
    inputs: list[tuple[float, float]] = []
    wanted: list[tuple[float, float]] = []
    commands: list[tuple[float, float]] = []
    slips: list[tuple[float, float]] = []
    raw_estimates: list[tuple[float, float]] = []
    estimates: list[tuple[float, float]] = []
    offsets = [b - wrap_angle(b) for b in (q[2 + i] - q[3 + i] for i in range(n))]
    dhat = (0.0, 0.0)
    applied = (0.0, 0.0)
    stopped = False
    for k in range(K):
        t = k * dt
        # 1. measure: the state of `delay` samples ago, plus noise
        if delay or noise_rows is not None:
            qm = states[k - delay] if k >= delay else states[0]
            if noise_rows is not None:
                qm = [a + b for a, b in zip(qm, noise_rows[k])]
            measured.append(qm)
        else:
            qm = q
        # 2. estimate the slip from the previous measurement and what was applied then
        j = k - 1 - delay  # the sample whose input moved the plant into this measurement
        if k == 0 or estimator == "none" or j < 0:
            raw = (0.0, 0.0)
        else:
            qm_prev = measured[k - 1] if measured else states[k - 1]
            if estimator == "paper":
                raw = estimate_paper(qm, qm_prev, commands[j], dt)
            else:
                v_prev = inputs[j]
                t0 = j * dt
                raw = estimate_model(
                    qm,
                    advance(qm_prev, t0, *v_prev, _NO_SLIP),
                    dt,
                    (
                        advance(qm_prev, t0, *v_prev, _UNIT_W),
                        advance(qm_prev, t0, *v_prev, _UNIT_U),
                    ),
                )
        if gain_filter == 1.0:
            dhat = raw
        else:
            dhat = (
                dhat[0] + gain_filter * (raw[0] - dhat[0]),
                dhat[1] + gain_filter * (raw[1] - dhat[1]),
            )
        # 3. the strategy's phase, then the law, the compensation (eq. 21) and the
        #    inverse chain (eq. 9), or the tractor-led approach
        if safe is not None and phase != "park":  # once parked, the phase stays
            gx, gy, gth = goal_frame(qm[0], qm[1], qm[-1], goal)
            bmax = max((abs(qm[2 + i] - qm[3 + i] - offsets[i]) for i in range(n)), default=0.0)
            if not phase:
                phase = "park" if safe.direct(gx, gy, gth, bmax) else "approach"
                phases.append((t, phase))
            elif safe.staged(gx, gy, gth, bmax):
                phase = "park"
                phases.append((t, phase))
        active = park_limits if phase == "park" else limits
        if phase == "approach":
            assert safe is not None
            v0 = approach_input(qm, veh, goal, safe, applied, dt)
            vn = last_velocity(qm, v0)
        elif closed:
            x, y, th = goal_frame(qm[0], qm[1], qm[-1], goal)
            wl, ul = law(x, y, th, gains)
            vn = (wl - dhat[0], ul - dhat[1])
            v0 = tractor_velocity(qm, vn[0], vn[1], inverse)
        else:
            if constant_input is not None:
                v0 = constant_input
            else:
                w0, u0 = open_loop(t)  # type: ignore[misc, operator]
                v0 = (float(w0), float(u0))
            vn = last_velocity(qm, v0)
        # 4. the actuator limits
        wanted.append(v0)
        if active.active:
            v0 = limit_input(v0[0], v0[1], applied[0], applied[1], active, dt)
        applied = v0
        # 5. the plant over one sample, with the true slip
        d = slip(t + 0.5 * dt)
        q = advance(q, t, v0[0], v0[1], slip)
        if not math.isfinite(math.fsum(q)):
            raise SimulationError(
                f"the state stopped being finite at t = {t + dt:g} s (tractor input "
                f"omega_0 = {v0[0]:g} rad/s, u_0 = {v0[1]:g} m/s)"
            )
        states.append(q)
        inputs.append(v0)
        commands.append(vn)
        slips.append((float(d[0]), float(d[1])))
        raw_estimates.append(raw)
        estimates.append(dhat)
        if watch and any(abs(q[2 + i] - q[3 + i] - offsets[i]) > beta_max[i] for i in range(n)):
            stopped = True
            break

    steps = len(inputs)
    t_arr = np.arange(steps + 1) * dt
    state = np.array(states)
    tractor_input = np.array(inputs)
    summary = summarize(t_arr, state, tractor_input, goal, beta_max)
    summary["stopped_on_jackknife"] = stopped
    return Result(
        config=config.to_dict(),
        t=t_arr,
        state=state,
        tractor_input=tractor_input,
        trailer_command=np.array(commands),
        slip=np.array(slips),
        slip_estimate=np.array(estimates),
        slip_estimate_raw=np.array(raw_estimates),
        tractor_command=np.array(wanted),
        measured_state=np.array(measured) if measured else None,
        phases=tuple({"t": float(tp), "name": name} for tp, name in phases),
        summary=summary,
    )

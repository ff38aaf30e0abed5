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
from typing import Any

import numpy as np

from .config import RunConfig
from .control import goal_frame, paper_law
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
    coef = veh.forward_coefficients
    dt, K, sub = config.dt, config.samples, config.substeps
    h = dt / sub
    slip = config.slip
    goal = config.goal
    gains = config.gains
    estimator = config.estimator
    closed = config.open_loop is None
    inverse = veh.inverse_coefficients if closed else ()
    constant_input = None if closed or callable(config.open_loop) else tuple(config.open_loop)  # type: ignore[arg-type]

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

            def f(s: float, x: Sequence[float]) -> list[float]:
                dw, du = slip_at(s)
                return state_rate(x, w0, u0, coef, dw, du)

            for j in range(sub):
                q = rk4_step(f, t + j * h, q, h)
        return q

    assert config.initial is not None
    q = [float(v) for v in config.initial]
    states = [q]
    inputs: list[tuple[float, float]] = []
    commands: list[tuple[float, float]] = []
    slips: list[tuple[float, float]] = []
    estimates: list[tuple[float, float]] = []
    q_prev: list[float] = q
    v0_prev = vn_prev = (0.0, 0.0)
    for k in range(K):
        t = k * dt
        if k == 0 or estimator == "none":
            dhat = (0.0, 0.0)
        elif estimator == "paper":
            dhat = estimate_paper(q, q_prev, vn_prev, dt)
        else:
            t0 = t - dt
            dhat = estimate_model(
                q,
                advance(q_prev, t0, *v0_prev, _NO_SLIP),
                dt,
                (advance(q_prev, t0, *v0_prev, _UNIT_W), advance(q_prev, t0, *v0_prev, _UNIT_U)),
            )
        if closed:
            x, y, th = goal_frame(q[0], q[1], q[-1], goal)
            wl, ul = paper_law(x, y, th, gains)
            vn = (wl - dhat[0], ul - dhat[1])
            v0 = tractor_velocity(q, vn[0], vn[1], inverse)
        else:
            if constant_input is not None:
                v0 = constant_input
            else:
                w0, u0 = config.open_loop(t)  # type: ignore[misc, operator]
                v0 = (float(w0), float(u0))
            rate = state_rate(q, v0[0], v0[1], coef)
            vn = (rate[-1], rate[0] * math.cos(q[-1]) + rate[1] * math.sin(q[-1]))
        d = slip(t + 0.5 * dt)
        q_prev, v0_prev, vn_prev = q, v0, vn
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
        estimates.append(dhat)

    t_arr = np.arange(K + 1) * dt
    state = np.array(states)
    tractor_input = np.array(inputs)
    return Result(
        config=config.to_dict(),
        t=t_arr,
        state=state,
        tractor_input=tractor_input,
        trailer_command=np.array(commands),
        slip=np.array(slips),
        slip_estimate=np.array(estimates),
        summary=summarize(t_arr, state, tractor_input, goal, config.beta_max),
    )

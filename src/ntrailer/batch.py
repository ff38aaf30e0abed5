r"""The batch engine: many vehicles at once, compiled with numba, the same loop as :func:`simulate`.

Each vehicle runs the sampled-data loop of :mod:`ntrailer.simulate` — the same state
derivative (eqs. 1-4), RK4 sub-steps, laws (eq. 16 or the normalized one), slip
estimators (eqs. 17-19 and the model one) and their filter, and actuator limits —
written once more as a numba kernel over plain arrays. Vehicles are independent, so
they are spread over threads (``prange``); every vehicle of a batch has the same
number of trailers, sample time, duration and sub-steps, and may differ in
everything else (start, goal, geometry, gains, slip, estimator, limits).

Noise, delay and Python callables (slip or open-loop input) are refused: they stay
with the single-run simulator. ``tests/test_batch.py`` checks that batch runs equal
single runs to 1e-9.

Without ``record``, a vehicle keeps no trajectory: its summary (final errors,
settling time, largest joint angles, jackknife, largest inputs) is accumulated on
the fly, so a batch costs memory only in its number of vehicles.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, cast

import numpy as np
from numpy.typing import NDArray

from .config import RunConfig
from .control import SafeStrategy
from .errors import InputError
from .slip import SlipProfile

__all__ = ["BatchResult", "simulate_batch"]

FloatArray = NDArray[np.float64]

_SLIP_KINDS = {"none": 0, "paper": 1, "constant": 2, "step": 3, "pulse": 4, "sine": 5}
_ESTIMATORS = {"none": 0, "paper": 1, "model": 2}
_LAWS = {"paper": 0, "normalized": 1}
# columns of the metrics array
METRICS = (
    "final_position_error",
    "final_heading_error",
    "settling_time",
    "max_abs_w0",
    "max_abs_u0",
    "jackknife_time",
    "jackknife_joint",
    "jackknife_angle",
    "stopped_on_jackknife",
    "samples",
    "park_time",
)


def _kernels() -> Any:
    """The compiled batch kernel (numba is imported here, on first use)."""
    from ._batch_kernels import run

    return run


@dataclass(frozen=True, eq=False)
class BatchResult:
    """Summaries (and, if recorded, trajectories) of a batch of runs.

    Attributes
    ----------
    configs : tuple of RunConfig
    metrics : ndarray, shape (B, len(METRICS))
        Columns named by :data:`METRICS`; NaN where a value does not exist
        (no settling, no jackknife).
    max_joint_angles : ndarray, shape (B, n)
    final_state : ndarray, shape (B, n+3)
    states : ndarray, shape (B, K+1, n+3), or None
        Recorded trajectories (``record=True``); rows past a stop are zero.
    inputs : ndarray, shape (B, K, 2), or None
        Recorded tractor inputs ``(ω_0, u_0)``.
    """

    configs: tuple[RunConfig, ...]
    metrics: FloatArray
    max_joint_angles: FloatArray
    final_state: FloatArray
    states: FloatArray | None = None
    inputs: FloatArray | None = None

    def summary(self, i: int) -> dict[str, Any]:
        """Run ``i``'s summary, in the form of :attr:`Result.summary <ntrailer.Result>`."""
        m = dict(zip(METRICS, self.metrics[i].tolist()))
        jk = None
        if not math.isnan(m["jackknife_time"]):
            jk = {
                "time": m["jackknife_time"],
                "joint": int(m["jackknife_joint"]),
                "angle": m["jackknife_angle"],
            }
        beta = self.max_joint_angles[i].tolist()
        return {
            "final_position_error": m["final_position_error"],
            "final_heading_error": m["final_heading_error"],
            "max_joint_angle": max(beta) if beta else 0.0,
            "max_joint_angles": beta,
            "settling_time": None if math.isnan(m["settling_time"]) else m["settling_time"],
            "jackknife": jk,
            "max_abs_w0": m["max_abs_w0"],
            "max_abs_u0": m["max_abs_u0"],
            "stopped_on_jackknife": bool(m["stopped_on_jackknife"]),
        }


def _check(configs: Sequence[RunConfig]) -> tuple[int, float, int, int]:
    if not configs:
        raise InputError("a batch needs at least one run")
    first = configs[0]
    shape = (first.vehicle.n, first.dt, first.samples, first.substeps)
    for i, c in enumerate(configs):
        if (c.vehicle.n, c.dt, c.samples, c.substeps) != shape:
            raise InputError(
                f"run {i}: every run of a batch needs the same trailers, dt, duration and "
                f"substeps (n = {c.vehicle.n}, dt = {c.dt:g}, {c.samples} samples, "
                f"substeps = {c.substeps}; the first has n = {shape[0]}, dt = {shape[1]:g}, "
                f"{shape[2]} samples, substeps = {shape[3]})"
            )
        if c.noisy:
            raise InputError(f"run {i}: noise and delay need the single-run simulator")
        if not isinstance(c.slip, SlipProfile):
            raise InputError(f"run {i}: a callable slip profile needs the single-run simulator")
        if c.open_loop is not None and callable(c.open_loop):
            raise InputError(f"run {i}: a callable open-loop input needs the single-run simulator")
    return shape


def simulate_batch(
    configs: Sequence[RunConfig], record: bool = False, threads: int | None = None
) -> BatchResult:
    """Simulate many runs at once with the compiled batch engine.

    Parameters
    ----------
    configs : sequence of RunConfig
        Runs with the same ``n``, ``dt``, ``duration`` and ``substeps``; no noise, no
        delay, no callables.
    record : bool
        Keep every trajectory (memory ``B (K+1) (n+3)`` floats) as well as the summaries.
    threads : int, optional
        numba threads (default: all cores).

    Returns
    -------
    BatchResult
    """
    import numba as nb

    n, dt, K, sub = _check(configs)
    B = len(configs)
    run = _kernels()
    q0 = np.array([c.initial for c in configs], dtype=float)
    L = np.array([c.vehicle.L for c in configs], dtype=float).reshape(B, n)
    Lh = np.array([c.vehicle.Lh for c in configs], dtype=float).reshape(B, n)
    fc = np.stack([Lh / L, 1.0 / L, Lh], axis=-1) if n else np.zeros((B, 0, 3))
    open_loop = np.array([c.open_loop is not None for c in configs])
    with np.errstate(divide="ignore"):
        ic = np.stack([L / Lh, 1.0 / Lh, L], axis=-1)[:, ::-1] if n else np.zeros((B, 0, 3))
    ic = np.ascontiguousarray(ic)
    goal = np.array([c.goal for c in configs], dtype=float)
    gains = np.array([(c.gains.alpha_u, c.gains.alpha_w) for c in configs], dtype=float)
    law = np.array([_LAWS[c.law] for c in configs], dtype=np.int64)
    est = np.array([_ESTIMATORS[c.estimator] for c in configs], dtype=np.int64)
    kz_gain = np.array(
        [
            1.0 - math.exp(-(math.inf if c.kz is None else c.kz) * dt)
            if c.estimator == "model"
            else 1.0
            for c in configs
        ]
    )
    slips = [cast(SlipProfile, c.slip) for c in configs]
    kind = np.array([_SLIP_KINDS[s.kind] for s in slips], dtype=np.int64)
    p = np.zeros((B, 4))
    for i, s in enumerate(slips):
        p[i, : len(s.params)] = s.params
    v_open = np.array(
        [c.open_loop if c.open_loop is not None else (0.0, 0.0) for c in configs], dtype=float
    )
    limits = [c.limits for c in configs]
    lim = np.array([(x.w_max, x.u_max, x.dw_max, x.du_max) for x in limits], dtype=float)
    scale = np.array([c.saturation == "scale" for c in configs])
    beta_max = np.array([c.beta_max for c in configs], dtype=float).reshape(B, n)
    stop = np.array([c.stop_on_jackknife for c in configs])
    safe = np.array([c.strategy == "safe" for c in configs])
    sp = np.zeros((B, 12))
    for i, (c, x) in enumerate(zip(configs, limits)):
        if c.strategy == "safe":
            st = SafeStrategy.for_vehicle(c.vehicle, x.u_max, x.w_max)
            sp[i] = (
                st.speed,
                st.radius,
                st.lookahead,
                st.x_stage,
                st.park_u_max,
                st.park_w_max,
                st.train_radius,
                st.accel,
                st.steer_rate,
                st.stage_heading,
                st.stage_lateral,
                1.0 if st.loose_direct else 0.0,
            )
    states = np.zeros((B, K + 1, n + 3) if record else (1, 1, 1))
    inputs = np.zeros((B, K, 2) if record else (1, 1, 1))
    metrics = np.zeros((B, len(METRICS)))
    max_beta = np.zeros((B, n))
    final = np.zeros((B, n + 3))
    old = nb.get_num_threads()
    if threads is not None:
        nb.set_num_threads(max(1, min(threads, nb.config.NUMBA_NUM_THREADS)))  # type: ignore[attr-defined]
    try:
        run(
            q0,
            fc,
            ic,
            goal,
            gains,
            law,
            est,
            kz_gain,
            kind,
            p,
            open_loop,
            v_open,
            lim,
            scale,
            beta_max,
            stop,
            safe,
            sp,
            L,
            Lh,
            dt,
            K,
            sub,
            record,
            states,
            inputs,
            metrics,
            max_beta,
            final,
        )
    finally:
        nb.set_num_threads(old)
    return BatchResult(
        configs=tuple(configs),
        metrics=metrics,
        max_joint_angles=max_beta,
        final_state=final,
        states=states if record else None,
        inputs=inputs if record else None,
    )

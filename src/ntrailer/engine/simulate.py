r"""Simulate one run: the controller of :mod:`ntrailer.control.controller` driving a plant.

At each sample ``k`` (time ``t_k = k·dt``) the loop measures the state (``delay``
samples old, plus noise), steps the controller (estimate, phase, law, inverse
chain, limits), holds its command over ``[t_k, t_{k+1})`` (zero-order hold) and
advances the plant. With the default kinematic plant this loop is the compiled
engine (:mod:`ntrailer.engine.scalar`), a batch of one that records everything
:class:`~ntrailer.io.result.Result` holds; with a plant of the user's
(:class:`~ntrailer.plants.kinematic.Plant`) it is the same sequence of compiled calls, driven
from Python.

Model (:mod:`ntrailer.model.vehicle`), integrator (:mod:`ntrailer.plants.kinematic`), controller
(:mod:`ntrailer.control.controller`) and loop are separate; the loop holds no state beyond
its own locals.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from ..config.run import RunConfig, recorded_rows, recorded_samples
from ..control._offsets import (
    ACC_SIZE,
    M_SAMPLES,
    M_SIZE,
    P_OLU,
    P_OLW,
    REC_EST_U,
    REC_EST_W,
    REC_PHASE,
    REC_RAW_U,
    REC_RAW_W,
    REC_SIZE,
    REC_SLIP_U,
    REC_SLIP_W,
    REC_U0,
    REC_U0_WANTED,
    REC_UN,
    REC_W0,
    REC_W0_WANTED,
    REC_WN,
    S_PTIME,
)
from ..errors import InputError
from ..io.result import Result
from ..model.geometry import CLEARANCE, clearance_start, clearance_summary, yard_array, yard_views
from . import metrics as mt

__all__ = ["SimulationError", "plant_loop", "recorded_samples", "rk4_step", "simulate"]

RateFunction = Callable[[float, Sequence[float]], Sequence[float]]


class SimulationError(RuntimeError):
    """The run cannot go on (for instance, the state stopped being finite)."""


def rk4_step(f: RateFunction, t: float, q: Sequence[float], h: float) -> list[float]:
    r"""One classical fourth-order Runge-Kutta step of ``q' = f(t, q)`` (a reference).

    .. math::

        q_{+} = q + \tfrac{h}{6}(k_1 + 2k_2 + 2k_3 + k_4)

    The engine's plant step (:func:`ntrailer.plants.kinematic.advance`) is this scheme,
    compiled; this plain version serves examples and tests as an independent check.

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

    Examples
    --------
    >>> round(rk4_step(lambda t, q: [q[0]], 0.0, [1.0], 0.1)[0], 9)  # e^0.1
    1.105170833
    """
    h2 = 0.5 * h
    k1 = f(t, q)
    k2 = f(t + h2, [a + h2 * b for a, b in zip(q, k1)])
    k3 = f(t + h2, [a + h2 * b for a, b in zip(q, k2)])
    k4 = f(t + h, [a + h * b for a, b in zip(q, k3)])
    h6 = h / 6.0
    return [a + h6 * (b + 2.0 * (c + d) + e) for a, b, c, d, e in zip(q, k1, k2, k3, k4)]


def _failure(summary: dict[str, Any], inputs: np.ndarray, reason: str = "") -> str:
    t = summary["failure_time"]
    w0, u0 = inputs[-1] if len(inputs) else (0.0, 0.0)
    if summary["status"] == "unstable":
        why = reason or "the plant became unstable"
    elif summary["status"] == "non_finite":
        why = "the state stopped being finite"
    else:
        why = f"the state left |q_i| <= {mt.STATE_LIMIT:g} (m, rad): the run diverged"
    return (
        f"{why} at t = {t:g} s (tractor input omega_0 = {w0:g} rad/s, u_0 = {u0:g} m/s); "
        "smaller gains, limits (--u-max, --w-max) or a smaller dt keep it bounded"
    )


def _phases(codes: np.ndarray, t: np.ndarray) -> tuple[dict[str, Any], ...]:
    """Phase switches from the recorded phase codes (row ``j`` at time ``t[j]``)."""
    from ..control.strategy import PHASES

    if not len(codes):
        return ({"t": 0.0, "name": "park"},)
    change = np.flatnonzero(np.diff(codes)) + 1
    ks = np.r_[0, change]
    return tuple({"t": float(t[k]), "name": PHASES[int(codes[k])]} for k in ks)


def simulate(
    config: RunConfig | None = None,
    /,
    plant: Any = None,
    **changes: Any,
) -> Result:
    """Simulate one run of the tractor and its trailers.

    Parameters
    ----------
    config : RunConfig, optional
        The run; default the paper's system from :func:`default_initial
        <ntrailer.model.vehicle.default_initial>`.
    plant : Plant, optional
        What the controller drives (:class:`~ntrailer.plants.kinematic.Plant`): default the
        config's ``plant``, the kinematic RK4 plant of eqs. (1)-(4) on the compiled
        engine or, with ``plant = "mujoco"``, :class:`ntrailer.plants.mujoco.MujocoPlant`
        of the config. Any object with ``reset(q0)``, ``advance(t, v0, dt, slip) -> q``
        and ``state()`` works; the result's ``plant`` is its ``name``.
    **changes
        Fields of :class:`~ntrailer.config.run.RunConfig` to set or override, e.g.
        ``simulate(slip="paper", estimator="model")``. The key ``record_stride`` ``R``
        records every ``R``-th sample (``k = 0, R, 2R, ...``) and the final state
        instead of every sample, so a long run takes ``R`` times less memory and file;
        the summary is still computed from every sample. ``t`` then steps by ``R·dt``
        (the last step may be shorter), and the interval rows (``slip``,
        ``tractor_input``, ...) are the values at the recorded samples
        (:func:`~ntrailer.config.run.recorded_samples`).

    Returns
    -------
    Result

    Raises
    ------
    InputError
        For any bad parameter (the message names it).
    SimulationError
        If the state stops being finite, or diverges (``|q_i| > 1e9``).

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
    from .batch import run_engine

    R = config.record_stride
    if config.planner == "search" and config.dock_plan is None:  # in a yard: no staging
        raise SimulationError(f"no plan: {config.plan_failure}")
    if plant is None:
        plant = plant_for(config)
    if plant is not None:
        if config.faults:
            raise InputError(
                "faults are injected on the kinematic engine; with a plant of your own, "
                "feed the controller None or NaN entries yourself (docs/faults.md)"
            )
        return _simulate_plant(config, plant)
    out = run_engine([config], record=True)
    row, beta = out["rows"][0], out["max_beta"][0]
    final = mt.final_joint_angles(np.asarray(config.initial), out["final"][0])
    summary = mt.summary(row, beta, final)
    if config.yard is not None:
        summary.update(clearance_summary(out["clearance"][0]))
    steps = int(row[M_SAMPLES])
    rows = recorded_rows(steps, R)
    rec = out["record"][0, :rows]
    if summary["status"] in ("non_finite", "diverged"):
        raise SimulationError(_failure(summary, rec[:, REC_W0 : REC_U0 + 1]))
    fo = out["faults"][0] if out["faults"] is not None else None
    if fo is not None:  # issue 24: what the injected faults did
        from ..control.faults import report

        t = recorded_samples(steps, R)[:-1] * config.dt
        summary["faults"] = report(fo["schedule"], fo["fout"], fo["stops"], fo["frec"], t)
    return _result(
        config,
        recorded_samples(steps, R),
        out["states"][0, : rows + 1],
        rec,
        None if out["measured"] is None else out["measured"][0, :rows],
        summary,
    )


def _result(
    config: RunConfig,
    ks: np.ndarray,
    states: np.ndarray,
    rec: np.ndarray,
    measured: np.ndarray | None,
    summary: dict[str, Any],
    plant: str = "kinematic",
    record_stride: int | None = None,
) -> Result:
    """The result of a run's recorded samples ``ks`` (at the config's stride unless given)."""
    t = ks * config.dt
    stride = config.record_stride if record_stride is None else record_stride
    return Result(
        config={**config.to_dict(), "record_stride": stride},
        t=t,
        state=states,
        tractor_input=rec[:, REC_W0 : REC_U0 + 1],
        tractor_command=rec[:, REC_W0_WANTED : REC_U0_WANTED + 1],
        trailer_command=rec[:, REC_WN : REC_UN + 1],
        slip=rec[:, REC_SLIP_W : REC_SLIP_U + 1],
        slip_estimate_raw=rec[:, REC_RAW_W : REC_RAW_U + 1],
        slip_estimate=rec[:, REC_EST_W : REC_EST_U + 1],
        measured_state=measured if config.noisy else None,
        phases=_phases(rec[:, REC_PHASE], t),
        summary=summary,
        record_stride=stride,
        reference_path=_reference_path(config),
        plant=plant,
    )


def _reference_path(config: RunConfig) -> np.ndarray | None:
    """Strategy ``follow``'s path as the result keeps it: ``x, y, direction`` per point."""
    path = config.follow_path
    if path is None:
        return None
    return np.column_stack([path.points, path.table[:, 3]])


def _simulate_plant(config: RunConfig, plant: Any) -> Result:
    """The loop of :func:`simulate` around a plant of the user's, driven from Python.

    It records every sample (the delayed measurement needs the past states), then keeps
    the samples of ``record_stride`` as the engine does.
    """
    run = plant_loop(config, plant)
    summary, rec, steps = run["summary"], run["record"], run["steps"]
    if summary["status"] == "no_plan":  # a searched dock that found no (new) plan
        raise SimulationError(run["failure"])
    if summary["status"] in ("non_finite", "diverged", "unstable"):
        raise SimulationError(_failure(summary, rec[:steps, :2], run["failure"]))
    every = run["states"]
    ks = recorded_samples(steps, config.record_stride)
    return _result(
        config,
        ks,
        every[ks],
        rec[ks[:-1]],
        run["measured"][ks[:-1]] if config.noisy else None,
        summary,
        _plant_name(plant),
    )


def plant_for(config: RunConfig) -> Any:
    """The plant whose loop a run needs (:func:`plant_loop`), or None: the engine's loop.

    MuJoCo's for the physics plant; the kinematic one for a dock that plans as it goes
    (``planner`` ``mpc`` or ``search``: the replanning runs in Python;
    :func:`ntrailer.engine.batch.in_plant_loop`).
    """
    from .batch import in_plant_loop

    if not in_plant_loop(config):
        return None
    if config.plant == "mujoco":
        from ..plants.mujoco import MujocoPlant

        return MujocoPlant.from_config(config)
    from ..plants.kinematic import KinematicPlant

    return KinematicPlant(config.vehicle, config.substeps)


def plant_loop(config: RunConfig, plant: Any) -> dict[str, Any]:
    """The sampled-data loop around a plant, every sample recorded; it never raises on a failure.

    Returns a dict: ``row`` (the metrics row, :data:`ntrailer.engine.metrics.METRICS`),
    ``max_beta`` (largest ``|β_i|``), ``final`` (the last state), ``summary``,
    ``states`` (``steps + 1`` rows), ``record`` (the interval rows), ``measured``,
    ``steps`` and ``failure`` (the reason a plant gave through its optional
    ``failure() -> (t, reason) | None``, status ``unstable``; else empty).
    :func:`simulate` and the physics sweep build on it.
    """
    from ..control.controller import init_into, params, step_into, work_size
    from .scalar import account, goal_row, measurement_noise, record_row

    for name in ("reset", "advance", "state"):
        if not callable(getattr(plant, name, None)):
            raise InputError(
                f"plant {type(plant).__name__} has no method {name}(); a plant needs "
                "reset(q0), advance(t, v0, dt, slip) and state() (ntrailer.plants.kinematic.Plant)"
            )
    cp = params(config)
    P, G = cp.P, cp.G
    table = cp.T
    horizon = None
    if config.planner == "mpc":  # the receding horizon replans before the steps it serves
        from ..planning.mpc import RecedingHorizon

        P = P.copy()
        horizon = RecedingHorizon(config, P)
    keeper = None
    if config.planner == "search" and config.dock_plan is not None:  # replans in the yard
        from ..planning.replan import PlanKeeper

        keeper = PlanKeeper(config, P, table)
    n = config.vehicle.n
    m = n + 3
    K, dt, D = config.samples, config.dt, config.delay
    q0 = cp.q0
    S = np.empty(cp.state_size)
    W = np.empty(work_size(n))
    init_into(P, q0, S)
    if horizon is not None:
        first = horizon.start(S)
        table = table if first is None else first
    acc = np.empty(ACC_SIZE)
    offsets = np.empty(n)
    max_beta = np.empty(n)
    mt.start(acc, max_beta, offsets, q0)
    goal = goal_row(config.target)
    beta_max = np.array(config.beta_max, dtype=float).reshape(n)
    noise = measurement_noise(config)
    open_loop = config.open_loop if callable(config.open_loop) else None
    slip = config.slip
    plant_failure = getattr(plant, "failure", None)
    plant_failure = plant_failure if callable(plant_failure) else None
    failure = ""
    plant.reset(q0.copy())
    q = np.asarray(plant.state(), dtype=float)
    states = [q]
    rec = np.zeros((K, REC_SIZE))
    measured = np.zeros((K, m))
    stop = config.stop_on_jackknife and n > 0
    aw = au = 0.0
    steps = 0
    npts = mt.path_points(cp.T) if config.follow_path is not None else 0
    # the yard's clearance at every sample, as the engine accounts it
    in_yard = config.yard is not None
    views = yard_views(yard_array(config.yard, config.footprint) if in_yard else np.zeros(1))
    lengths = (np.array(config.vehicle.L, dtype=float), np.array(config.vehicle.Lh, dtype=float))
    clr = np.empty(len(CLEARANCE))
    clearance_start(clr)
    last = K
    if config.planner == "search" and keeper is None:  # no plan: the run fails at its start
        mt.fail_no_plan(acc, 0.0)
        failure = f"no plan: {config.plan_failure}"
        last = 0
    for k in range(K + 1):  # the engine's loop (_engine.run_one), the plant's step in Python
        t = k * dt
        jackknifed = account(
            acc,
            max_beta,
            offsets,
            q,
            k,
            t,
            goal,
            beta_max,
            cp.T,
            npts,
            clr,
            *lengths,
            views,
            in_yard,
        )
        if k == last:
            break
        if stop and jackknifed:
            mt.stop(acc)
            break
        qm = states[k - D] if k >= D else states[0]
        if noise is not None:
            qm = qm + noise[k]
        olw, olu = P[P_OLW], P[P_OLU]
        if open_loop is not None:
            olw, olu = (float(v) for v in open_loop(t))
        qm = np.array(qm, dtype=float)
        if horizon is not None:
            new = horizon.update(t, qm, S)
            table = table if new is None else new
        if keeper is not None:
            w0, u0 = keeper.step(step_into, G, S, W, t, qm, aw, au, olw, olu)
            if keeper.standing_failed:  # no new plan: the tractor stands, the run ends
                mt.fail_no_plan(acc, t)
                failure = f"no plan at t = {t:g} s: {keeper.replans[-1][1]}"
                break
        else:
            w0, u0, _ = step_into(P, G, S, W, t, qm, aw, au, olw, olu, table)
        aw, au = w0, u0
        mt.applied(acc, w0, u0)
        qn = np.array(plant.advance(t, (w0, u0), dt, slip), dtype=float)
        true_slip = getattr(plant, "true_slip", None)
        d = true_slip() if callable(true_slip) else slip(t + 0.5 * dt)
        record_row(rec, k, w0, u0, float(d[0]), float(d[1]), S)
        measured[k] = qm
        steps = k + 1
        broke = plant_failure() if plant_failure is not None else None
        if broke is not None:
            mt.fail_unstable(acc, broke[0])
            failure = broke[1]
        failed = broke is not None or mt.check_state(acc, qn, t + dt)
        states.append(qn)
        if failed:
            break
        q = qn
    row = np.empty(M_SIZE)
    mt.finish(acc, q, goal, dt, S[S_PTIME], row)
    summary = mt.summary(row, max_beta, mt.final_joint_angles(q0, q))
    if config.yard is not None:
        summary.update(clearance_summary(clr))
    if horizon is not None:
        summary.update(horizon.summary())
    if keeper is not None:
        summary.update(keeper.summary())
    return {
        "row": row,
        "max_beta": max_beta,
        "final": np.array(states[steps], dtype=float),
        "summary": summary,
        "states": np.array(states[: steps + 1]),
        "record": rec,
        "measured": measured,
        "steps": steps,
        "clearance": clr,
        "failure": failure,
        "horizon": horizon,
        "keeper": keeper,
    }


def _plant_name(plant: Any) -> str:
    """A plant's ``name`` attribute, else its class name."""
    name = getattr(plant, "name", None)
    return name if isinstance(name, str) and name else type(plant).__name__

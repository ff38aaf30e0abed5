r"""The batch engine: many vehicles at once, the same compiled loop as :func:`simulate`.

Each vehicle runs the sampled-data loop of :mod:`ntrailer.engine.scalar`: the controller
step of :mod:`ntrailer.control.controller` (law, estimator and filter, strategy, limits),
the kinematic RK4 plant of :mod:`ntrailer.plants.kinematic`, and the summary of
:mod:`ntrailer.engine.metrics`. :func:`ntrailer.simulate` is a batch of one. Vehicles are
independent, so they are spread over threads (Python threads, each running the
compiled loop of its vehicles, which releases the GIL); every vehicle of a batch
has the same number of trailers, sample time, duration and sub-steps, and may
differ in everything else (start, goal, geometry, gains, slip, estimator, limits,
noise, delay, strategy).

Noise is drawn from each run's seed before the loop (``B·K·(n+3)`` floats for a
noisy batch); Python callables (slip or open-loop input) are tabulated at the
times the integrator needs them. Without ``record``, a vehicle keeps no
trajectory: its summary is accumulated on the fly, so a batch costs memory only in
its number of vehicles.

Batches without noise, delay, callables or a record run on the lane engine
(:mod:`ntrailer.engine.lanes`: blocks of vehicles with their plant in SIMD lanes), which gives
the same rows bit for bit; ``engine="scalar"`` keeps the one-loop-per-vehicle engine.

A run whose state stops being finite (or leaves ``|q_i| <= 1e9``) ends there with
the status ``non_finite`` (``diverged``) and its failure time in its summary.
"""

from __future__ import annotations

import math
import os
import sys
from collections.abc import Callable, Sequence
from concurrent.futures import FIRST_EXCEPTION, ThreadPoolExecutor, wait
from dataclasses import dataclass
from functools import partial
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..config.run import RunConfig, recorded_rows
from ..control._offsets import (
    P_GATE_ANGLE,
    P_GATE_POSITION,
    REC_SIZE,
    REC_U0,
    REC_W0,
)
from ..control.controller import params as controller_params
from ..control.controller import state_size
from ..errors import InputError
from ..model.geometry import CLEARANCE, clearance_summary, yard_array
from ..model.slip import SlipProfile
from ..plants.kinematic import slip_table
from . import metrics as mt
from .arrays import BatchArrays
from .metrics import METRICS

__all__ = [
    "BatchResult",
    "ENGINES",
    "METRICS",
    "check_engine",
    "check_threads",
    "choose_lanes",
    "lanes_support",
    "recorded_rows",
    "simulate_batch",
]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True, eq=False)
class BatchResult:
    """Summaries (and, if recorded, trajectories) of a batch of runs.

    Attributes
    ----------
    configs : tuple of RunConfig
    metrics : ndarray, shape (B, len(METRICS))
        Columns named by :data:`~ntrailer.engine.metrics.METRICS`; NaN where a value does not
        exist (no settling, no jackknife, no failure).
    max_joint_angles : ndarray, shape (B, n)
    final_state : ndarray, shape (B, n+3)
    states : ndarray, shape (B, K+1, n+3), or None
        Recorded trajectories (``record=True``); rows past a stop are zero. With the
        runs' ``record_stride`` ``R``: ``ceil(K / R) + 1`` rows, the samples ``0, R, 2R, ...``
        and the final state (and ``ceil(K / R)`` rows in ``inputs``, ``record`` and
        ``measured``).
    inputs : ndarray, shape (B, K, 2), or None
        Recorded tractor inputs ``(ω_0, u_0)``.
    record : ndarray, shape (B, K, 13), or None
        Every recorded column (:data:`ntrailer.engine.scalar.RECORD`).
    measured : ndarray, shape (B, K, n+3), or None
        What the controllers saw, for noisy or delayed runs.
    clearance : ndarray, shape (B, len(CLEARANCE)), or None
        Each run's least clearance, its unit, obstacle, time and collision
        (:data:`ntrailer.model.geometry.CLEARANCE`); NaN for a run without a yard.
    faults : ndarray, shape (B, len(ntrailer.control.faults.COLUMNS)), or None
        What each run's injected sensor faults did (:func:`ntrailer.control.faults.columns`:
        dropouts, predicted time, rejected and refused samples, controlled stops, ...);
        NaN for a run without faults, None if no run has any.
    """

    configs: tuple[RunConfig, ...]
    metrics: FloatArray
    max_joint_angles: FloatArray
    final_state: FloatArray
    states: FloatArray | None = None
    inputs: FloatArray | None = None
    record: FloatArray | None = None
    measured: FloatArray | None = None
    clearance: FloatArray | None = None
    faults: FloatArray | None = None

    def summary(self, i: int) -> dict[str, Any]:
        """Run ``i``'s summary, in the form of :attr:`Result.summary <ntrailer.Result>`."""
        beta = mt.final_joint_angles(np.asarray(self.configs[i].initial), self.final_state[i])
        out = mt.summary(self.metrics[i], self.max_joint_angles[i], beta)
        if self.clearance is not None and self.configs[i].yard is not None:
            out.update(clearance_summary(self.clearance[i]))
        return out

    @property
    def failed(self) -> NDArray[np.bool_]:
        """Which runs failed (their state stopped being finite or diverged)."""
        return self.metrics[:, METRICS.index("status")] >= 2.0


def _check(configs: Sequence[RunConfig]) -> tuple[int, float, int, int, int]:
    if not configs:
        raise InputError("a batch needs at least one run")
    first = configs[0]
    shape = (first.vehicle.n, first.dt, first.samples, first.substeps, first.record_stride)
    for i, c in enumerate(configs):
        if (c.vehicle.n, c.dt, c.samples, c.substeps, c.record_stride) != shape:
            raise InputError(
                f"run {i}: every run of a batch needs the same trailers, dt, duration, "
                f"substeps and record_stride (n = {c.vehicle.n}, dt = {c.dt:g}, "
                f"{c.samples} samples, substeps = {c.substeps}, record_stride = "
                f"{c.record_stride}; the first has n = {shape[0]}, dt = {shape[1]:g}, "
                f"{shape[2]} samples, substeps = {shape[3]}, record_stride = {shape[4]})"
            )
    return shape


def block_kernels(P: FloatArray, spans: Sequence[tuple[int, int]]) -> list[Any]:
    """The lane engine's kernel for each block ``lo:hi`` of a batch with parameters ``P``.

    :data:`ntrailer.engine.lanes.run_law_block` if every lane is the paper's law alone,
    :data:`ntrailer.engine.lanes.run_lane_stepped_block` if the lanes' own step runs every lane (the
    strategies ``safe`` and ``dock`` among them), else :func:`ntrailer.engine.lanes.run_block`:
    each compiles only what its blocks need.
    """
    from . import lanes as _lanes

    alone = [bool(_lanes.law_alone(row)) for row in P]
    own = [bool(_lanes.steps_in_lanes(row)) for row in P]
    out: list[Any] = []
    for lo, hi in spans:
        if all(alone[lo:hi]):
            out.append(_lanes.run_law_block)
        elif all(own[lo:hi]):
            out.append(_lanes.run_lane_stepped_block)
        else:
            out.append(_lanes.run_block)
    return out


def _announce(*kernels: Any) -> None:
    """Say on stderr that the engine compiles (one of ``kernels`` is not compiled nor cached)."""
    for kernel in kernels:
        if hasattr(kernel, "signatures") and not kernel.signatures and not _cached(kernel):
            print(
                "ntrailer: compiling the engine (first use only, 10-30 s; cached afterwards)...",
                file=sys.stderr,
                flush=True,
            )
            return


def _spread(calls: Sequence[Callable[[], None]], threads: int) -> None:
    """Run ``calls`` (compiled kernels that release the GIL) on ``threads`` Python threads.

    One call, or one thread, runs on the calling thread: no thread is started, so a
    process that forks afterwards (a process pool) stays safe. The calls are handed
    out in order as threads come free; if one raises, the others not yet begun are
    cancelled and its exception is raised.
    """
    if threads <= 1 or len(calls) <= 1:
        for call in calls:
            call()
        return
    with ThreadPoolExecutor(max_workers=min(threads, len(calls))) as pool:
        futures = [pool.submit(call) for call in calls]
        try:
            wait(futures, return_when=FIRST_EXCEPTION)
            for future in futures:
                future.result()
        finally:  # an error, or an interrupt of the wait: no call begins after it
            for future in futures:
                future.cancel()


def _cached(dispatcher: Any) -> bool:
    """Whether numba's on-disk cache holds compiled code for ``dispatcher``."""
    try:
        cache = dispatcher._cache
        index = cache._cache_file._index_path
        return bool(os.path.exists(index))
    except AttributeError:  # numba's internals moved: assume cached, say nothing
        return True


def check_threads(threads: Any) -> int | None:
    """Refuse a thread count that is not None or an integer >= 1.

    Parameters
    ----------
    threads : int or None

    Returns
    -------
    int or None

    Raises
    ------
    InputError
    """
    if threads is None:
        return None
    if isinstance(threads, bool) or not isinstance(threads, int | np.integer) or threads < 1:
        raise InputError(f"threads = {threads!r} must be an integer >= 1 (or None: every core)")
    return int(threads)


ENGINES = ("auto", "lanes", "scalar")
"""The batch engines by name: ``lanes`` (:mod:`ntrailer.engine.lanes`, vehicles in SIMD lanes),
``scalar`` (:mod:`ntrailer.engine.scalar`, one loop per vehicle), and ``auto``: the lanes when
they support every run of the batch (:func:`lanes_support`), else the scalar engine."""


def lanes_support(config: RunConfig) -> str | None:
    """Why the lane engine cannot run ``config`` (None if it can).

    It runs every strategy, law, estimator, limit and named slip profile, summaries
    only; not noise or delay, nor a slip or open-loop input given as a callable.
    """
    if config.faults:
        return "injected faults"
    if config.noise != (0.0, 0.0):
        return "noise"
    if config.delay > 0:
        return "a measurement delay"
    if not isinstance(config.slip, SlipProfile):
        return "a slip callable"
    if callable(config.open_loop):
        return "an open-loop callable"
    if config.yard is not None:
        return "a yard (its clearance is accounted by the scalar engine)"
    return None


def check_engine(engine: Any) -> str:
    """Refuse an engine name that is not one of :data:`ENGINES`.

    Parameters
    ----------
    engine : str

    Returns
    -------
    str

    Raises
    ------
    InputError
    """
    if not isinstance(engine, str) or engine not in ENGINES:
        raise InputError(f"engine = {engine!r} must be one of {', '.join(ENGINES)}")
    return engine


def choose_lanes(configs: Sequence[RunConfig], record: bool, engine: str) -> bool:
    """Whether ``engine`` runs ``configs`` on the lanes (``auto``: whenever they can).

    Raises
    ------
    InputError
        ``engine = "lanes"`` for a batch that the lane engine cannot run.
    """
    if engine == "scalar":
        return False
    why = "a record (it keeps summaries only)" if record else None
    for i, c in enumerate(configs):
        if why is not None:
            break
        reason = lanes_support(c)
        if reason is not None:
            why = f"{reason} (run {i})"
    if why is not None and engine == "lanes":
        raise InputError(f"engine = 'lanes' does not support {why}; use engine 'scalar' or 'auto'")
    return why is None


def run_engine(
    configs: Sequence[RunConfig],
    record: bool,
    threads: int | None = None,
    engine: str = "auto",
) -> dict[str, Any]:
    """Run configs on the engine; the raw arrays (for :func:`simulate_batch` and simulate).

    With ``record``, the samples ``0, R, 2R, ...`` (``R``: the runs' ``record_stride``)
    and the final state are recorded: ``ceil(K / R)`` record rows and one state row
    more per run (:func:`ntrailer.config.run.recorded_samples`).
    ``engine`` is one of :data:`ENGINES`; both engines give the same rows, bit for bit.
    """
    import numba as nb

    threads = check_threads(threads)
    lanes = choose_lanes(configs, record, check_engine(engine))
    n, dt, K, sub, R = _check(configs)
    rows_rec = recorded_rows(K, R)
    B = len(configs)
    m = n + 3
    ps = [controller_params(c) for c in configs]
    P = np.stack([x.P for x in ps])
    # a run without noise or faults measures the plant's exact state (D samples old): its
    # gate has nothing to reject, a rejection there could only be of the truth, so it runs
    # open and predicts nothing (the rows of before the gate, bit for bit; issue 24)
    exact = np.array([c.noise == (0.0, 0.0) and not c.faults for c in configs])
    P[exact, P_GATE_POSITION] = math.inf
    P[exact, P_GATE_ANGLE] = math.inf
    G = np.stack([x.G for x in ps]) if n else np.zeros((B, 0, 8))
    q0 = np.array([c.initial for c in configs], dtype=float).reshape(B, m)
    from .scalar import goal_row, measurement_noise

    goal = np.array([goal_row(c.target) for c in configs])
    beta_max = np.array([c.beta_max for c in configs], dtype=float).reshape(B, n)
    noisy = np.array([c.noisy for c in configs])
    noises = [measurement_noise(c) for c in configs]
    noise = np.zeros((B, K, m) if any(z is not None for z in noises) else (1, 1, m))
    for i, z in enumerate(noises):
        if z is not None:
            noise[i] = z
    kind = np.zeros(B, dtype=np.int64)
    p = np.zeros((B, 4))
    tabled = [not isinstance(c.slip, SlipProfile) for c in configs]
    table = np.zeros((B, K * sub, 3, 2) if any(tabled) else (1, 1, 3, 2))
    rec_slip = np.zeros((B, K, 2) if any(tabled) else (1, 1, 2))
    for i, c in enumerate(configs):
        if tabled[i]:
            kind[i], table[i], rec_slip[i] = slip_table(c.slip, K, dt, sub)
        else:
            assert isinstance(c.slip, SlipProfile)
            kind[i], p[i] = c.slip.code, c.slip.array
    ol_tabled = np.array([callable(c.open_loop) for c in configs])
    ol_table = np.zeros((B, K, 2) if ol_tabled.any() else (1, 1, 2))
    for i, c in enumerate(configs):
        if ol_tabled[i]:
            ol_table[i] = _tabulate_input(c.open_loop, K, dt)
    stop = np.array([c.stop_on_jackknife and n > 0 for c in configs])
    rows_path = max(x.T.shape[0] for x in ps)  # follow's paths, or a planned dock's tables
    paths = np.zeros((B, rows_path, max(x.T.shape[1] for x in ps)))
    for i, x in enumerate(ps):
        paths[i, : x.T.shape[0], : x.T.shape[1]] = x.T
    states = np.zeros((B, rows_rec + 1, m) if record else (1, 1, m))
    rec = np.zeros((B, rows_rec, REC_SIZE) if record else (1, 1, REC_SIZE))
    meas = np.zeros((B, rows_rec, m) if record and noisy.any() else (1, 1, m))
    rows = np.zeros((B, len(METRICS)))
    yards = _yard_rows(configs)
    clrs = np.full((B, len(CLEARANCE)), np.nan)
    max_beta = np.zeros((B, n))
    final = np.zeros((B, m))
    config: Any = nb.config
    most = int(config.NUMBA_NUM_THREADS)
    workers = nb.get_num_threads() if threads is None else min(threads, most)
    fault_out = None
    GT = np.ascontiguousarray(G.transpose(1, 2, 0)) if lanes else np.zeros((n, 8, 0))
    batch = BatchArrays(
        P=P,
        G=G,
        GT=GT,
        beta_max=beta_max,
        goal=goal,
        q0=q0,
        noise=noise,
        noisy=noisy,
        kind=kind,
        p=p,
        table=table,
        rec_slip=rec_slip,
        ol_table=ol_table,
        ol_tabled=ol_tabled,
        stop_on_jackknife=stop,
        paths=paths,
        yards=yards,
        states=states,
        rec=rec,
        meas=meas,
        rows=rows,
        max_beta=max_beta,
        final=final,
        clrs=clrs,
    )
    if lanes:
        from . import lanes as _lanes

        ssize = state_size(n, 0)
        width = _lanes.lane_width(B, workers)
        spans = [(lo, min(lo + width, B)) for lo in range(0, B, width)]
        kernels = block_kernels(P, spans)
        _announce(*dict.fromkeys(kernels))
        calls = [
            partial(kernel, lo, hi, batch, K, ssize)
            for (lo, hi), kernel in zip(spans, kernels, strict=True)
        ]
    elif B == 1 or any(c.faults for c in configs):  # one loop a run, on its own
        calls, fault_out = _one_calls(configs, batch, K, R, rows_rec, record)
        _announce(calls[0].func)
    else:
        ranges = range_kernel(configs)
        _announce(ranges)
        size = max(1, -(-B // (4 * workers)))  # a few ranges a thread, for the balance
        calls = [
            partial(ranges, lo, min(lo + size, B), batch, K, R, record) for lo in range(0, B, size)
        ]
    _spread(calls, workers)
    return {
        "faults": fault_out,
        "rows": rows,
        "max_beta": max_beta,
        "final": final,
        "states": states if record else None,
        "record": rec if record else None,
        "measured": meas if record and noisy.any() else None,
        "noisy": noisy,
        "clearance": None if lanes else clrs,
    }


def _yard_rows(configs: Sequence[RunConfig]) -> FloatArray:
    """Each run's yard and footprint as a row (:func:`~.geometry.yard_array`); 0: none."""
    rows = [None if c.yard is None else yard_array(c.yard, c.footprint) for c in configs]
    width = max([1] + [len(r) for r in rows if r is not None])
    out = np.zeros((len(configs), width))
    for i, r in enumerate(rows):
        if r is not None:
            out[i, : len(r)] = r
    return out


def _one_calls(
    configs: Sequence[RunConfig],
    batch: BatchArrays,
    K: int,
    R: int,
    rows_rec: int,
    record: bool,
) -> tuple[list[Any], list[dict[str, Any] | None] | None]:
    """The engine's calls of a batch, each run's loop on its own (a single run, or faults).

    A run with faults (issue 24) goes to :data:`ntrailer.engine.scalar.run_faulted`, one
    without to :func:`ntrailer.engine.scalar.run_one` (bit for bit as ever), each with
    its row of the batch's arrays. Returns the calls and, per run, the fault schedule
    and the loop's fault outputs (None without faults; None for the batch if no run has
    faults).
    """
    from ..control import faults as fl
    from . import scalar as _engine

    out: list[dict[str, Any] | None] = []  # a run with faults has no yard (RunConfig)
    calls = []
    for v, c in enumerate(configs):
        faults: tuple[Any, ...]
        if c.faults:
            sched = fl.schedule(c)
            fo = {
                "schedule": sched,
                "fout": np.zeros(fl.FOUT),
                "stops": np.zeros((fl.MAX_STOPS, fl.STOP_COLUMNS)),
                "frec": np.zeros((rows_rec if record else 1, fl.FREC)),
            }
            faults = (sched["tau"], sched["add"], fo["frec"], fo["fout"], fo["stops"])
        else:
            fo, faults = None, _engine.no_faults(batch.q0.shape[1])
        out.append(fo)
        calls.append(partial(one_kernel(c), v, batch, K, R, record, *faults))
    return calls, out if any(o is not None for o in out) else None


def one_kernel(config: RunConfig) -> Any:
    """The scalar engine's loop of one run: with faults, in a yard, or on an empty plane.

    :data:`ntrailer.engine.scalar.run_faulted`, :func:`ntrailer.engine.scalar.run_one`, or
    :data:`ntrailer.engine.scalar.run_open` (the same loop, its yard's clearance left out
    of the compile): the same numbers, bit for bit.
    """
    from . import scalar as _engine

    if config.faults:
        return _engine.run_faulted
    return _engine.run_one if config.yard is not None else _engine.run_open


def range_kernel(configs: Sequence[RunConfig]) -> Any:
    """The scalar engine's loop over a range of a batch's runs (no faults)."""
    from . import scalar as _engine

    if any(c.yard is not None for c in configs):
        return _engine.run_range
    return _engine.run_range_open


def _tabulate_input(f: Any, K: int, dt: float) -> FloatArray:
    """An open-loop callable's ``(ω_0, u_0)`` at every sample time ``k dt``."""
    out = np.empty((K, 2))
    for k in range(K):
        t = k * dt
        v = f(t)
        try:
            out[k] = float(v[0]), float(v[1])
        except (TypeError, IndexError, ValueError):
            raise InputError(
                f"the open-loop callable returned {v!r} at t = {t:g} s; it must return (w0, u0)"
            ) from None
    return out  # a value that is not finite fails the run at its sample, as a state would


def simulate_batch(
    configs: Sequence[RunConfig],
    record: bool = False,
    threads: int | None = None,
    engine: str = "auto",
) -> BatchResult:
    """Simulate many runs at once with the compiled engine.

    Parameters
    ----------
    configs : sequence of RunConfig
        Runs with the same ``n``, ``dt``, ``duration``, ``substeps`` and
        ``record_stride`` (with ``record``, every ``record_stride``-th sample
        ``0, R, 2R, ...`` and the final state are kept; the summaries still see every
        sample).
    record : bool
        Keep every trajectory (memory ``B (K+1) (n+3)`` floats and ``13 B K`` more)
        as well as the summaries.
    threads : int, optional
        Threads, an integer >= 1 (default: numba's thread count, all cores unless
        ``NUMBA_NUM_THREADS`` says fewer; at most that many); anything else raises
        :class:`~ntrailer.errors.InputError`.
    engine : {"auto", "lanes", "scalar"}
        The lane engine (:mod:`ntrailer.engine.lanes`), the scalar one, or the lanes when
        they support the batch (:data:`ENGINES`): the same summaries, bit for bit.

    Returns
    -------
    BatchResult

    Notes
    -----
    A run on the physics plant, or a dock that plans as it goes (``planner = "mpc"``,
    or ``"search"``, which plans again when the train leaves its plan), runs in the
    sampled-data loop around its plant (:func:`ntrailer.engine.simulate.plant_loop`), as
    :func:`ntrailer.simulate` runs it, one after the other; the others run on the engine.
    """
    looped = [i for i, c in enumerate(configs) if in_plant_loop(c)]
    if looped:
        out = _run_mixed(configs, looped, record, threads, engine)
    else:
        out = run_engine(configs, record, threads, engine)
    rec = out["record"]
    return BatchResult(
        configs=tuple(configs),
        metrics=out["rows"],
        max_joint_angles=out["max_beta"],
        final_state=out["final"],
        states=out["states"],
        inputs=None if rec is None else np.ascontiguousarray(rec[:, :, REC_W0 : REC_U0 + 1]),
        record=rec,
        measured=out["measured"],
        clearance=out["clearance"],
        faults=_fault_columns(out["faults"]),
    )


def in_plant_loop(config: RunConfig) -> bool:
    """Whether a run needs the loop around its plant, not the compiled engine's loop.

    The physics plant, and a dock that plans as it goes (``planner`` ``mpc`` or ``search``).
    """
    return config.plant != "kinematic" or config.planner in ("mpc", "search")


def _run_mixed(
    configs: Sequence[RunConfig],
    looped: Sequence[int],
    record: bool,
    threads: int | None,
    engine: str,
) -> dict[str, Any]:
    """:func:`run_engine`'s arrays, the runs of ``looped`` in their plants' loops.

    The others run on the engine; each looped run's rows are laid out as the engine's
    (its recorded samples :func:`ntrailer.config.run.recorded_samples`, zeros after a
    run that stopped early).
    """
    from ..config.run import recorded_samples
    from .simulate import plant_for, plant_loop

    B = len(configs)
    n, _, K, _, R = _check(configs)
    m, rows_rec = n + 3, recorded_rows(K, R)
    engine_runs = sorted(set(range(B)) - set(looped))
    out: dict[str, Any] = {
        "faults": None,
        "rows": np.zeros((B, len(METRICS))),
        "max_beta": np.zeros((B, n)),
        "final": np.zeros((B, m)),
        "states": np.zeros((B, rows_rec + 1, m)) if record else None,
        "record": np.zeros((B, rows_rec, REC_SIZE)) if record else None,
        "measured": None,
        "clearance": np.full((B, len(CLEARANCE)), np.nan),
    }
    noisy = record and any(c.noisy for c in configs)
    if noisy:
        out["measured"] = np.zeros((B, rows_rec, m))
    if engine_runs:
        part = run_engine([configs[i] for i in engine_runs], record, threads, engine)
        for j, i in enumerate(engine_runs):
            for key in ("rows", "max_beta", "final"):
                out[key][i] = part[key][j]
            if part["clearance"] is not None:
                out["clearance"][i] = part["clearance"][j]
            for key in ("states", "record", "measured"):
                if out[key] is not None and part[key] is not None:
                    out[key][i] = part[key][j]
    for i in looped:
        c = configs[i]
        o = plant_loop(c, plant_for(c))
        out["rows"][i], out["max_beta"][i], out["final"][i] = o["row"], o["max_beta"], o["final"]
        if c.yard is not None:
            out["clearance"][i] = o["clearance"]
        if record:
            at = recorded_samples(o["steps"], R)
            out["states"][i, : len(at)] = o["states"][at]
            out["record"][i, : len(at) - 1] = o["record"][at[:-1]]
            if noisy:
                out["measured"][i, : len(at) - 1] = o["measured"][at[:-1]]
    if not any(c.yard is not None for c in configs):
        out["clearance"] = None
    return out


def _fault_columns(outs: Sequence[dict[str, Any] | None] | None) -> FloatArray | None:
    """Each run's :data:`ntrailer.control.faults.COLUMNS` (NaN: no faults), or None."""
    if outs is None:
        return None
    from ..control import faults as fl

    table = np.full((len(outs), len(fl.COLUMNS)), np.nan)
    for i, fo in enumerate(outs):
        if fo is not None:
            table[i] = fl.columns(fo["fout"], fo["stops"])
    return table

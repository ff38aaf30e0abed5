"""`ntrailer sweep`: many starts and parameters, on the batch engine, locally or on Dask.

Starts come from a grid (``--grid "x=-2:2:41,y=-2:2:41,theta=0"``) or a seeded random
sample (``--samples N --box "x=-2:2,y=-2:2"``), over the start variables

* ``x``, ``y``: the last trailer's position (m);
* ``theta``: the last trailer's heading θ_n (rad);
* ``beta_1`` ... ``beta_n``: the joint angles (rad); the headings follow as
  ``θ_{i-1} = θ_i + β_i`` (unset joint angles keep the base start's).

and, with ``--param`` (repeatable), over parameters: ``alpha_u``, ``alpha_w``, ``L`` and
``Lh`` (every joint), ``u_max``, ``w_max``, ``kz`` and ``slip_scale`` (multiplies the
base slip profile's amplitudes). Values: ``A:B:N`` (N points from A to B), ``A|B|C``
(a list) or one number. Every combination of a start and a parameter set is one run.

Outputs in ``DIR``: ``runs.csv`` (one row per run), ``summary.json`` (counts, shares and
distributions) and ``roa.png`` (the region of attraction: start positions coloured by
outcome and settling time, or with ``color_by="docked"`` by dock time). They appear
together, or not at all (``docs/result-schema.md``, "Sweep outputs").

A run is

* **converged** when it settled within ``--duration``: at its last sample the last
  trailer is within 1 cm and 1 degree of the goal, and it stayed there from its
  settling time on (``docs/result-schema.md``, ``settling_time``);
* **clean** when it converged and no joint went past ``beta_max`` (no jackknife);
* **docked** when, at its last sample, the last trailer is within 1 cm and 1 degree of
  the goal, every joint within 1 degree of straight and the tractor's input ``(0, 0)``
  has been held since its ``dock_time`` (``docs/result-schema.md``, ``docked``);
* **failed** (``status``) when its state stopped being finite (or diverged, or its
  physics became unstable): its row then has the reason in ``failure``, empty numbers,
  and counts as neither converged, clean nor docked.

Why one module, over 800 lines: a sweep's grid, its runners (local, Dask), its chunks
and its tables are one pipeline, whose interruption and resumption must see all of it.
"""

from __future__ import annotations

import csv
import importlib
import io
import itertools
import json
import math
import os
import signal
import threading
import time
from collections.abc import Callable, Iterator, Mapping, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any, NoReturn

import numpy as np

from ..config.run import RunConfig
from ..control import faults as _faults
from ..errors import InputError
from ..io.files import atomic_write
from ..io.outputs import Outputs

__all__ = [
    "COLOR_BY",
    "Sweep",
    "SweepFailed",
    "SweepInterrupted",
    "check_color_by",
    "check_scheduler",
    "count_runs",
    "parse_box",
    "parse_grid",
    "parse_params",
    "plan_sweep",
    "run_sweep",
]

PARAMS = ("alpha_u", "alpha_w", "L", "Lh", "u_max", "w_max", "kz", "slip_scale")
COLOR_BY = ("settling", "docked")
"""What ``roa.png`` colours the starts by (``--color-by``): the settling time of the clean
runs, or the dock time of the docked ones."""


def _start_names(n: int) -> tuple[str, ...]:
    return ("x", "y", "theta", *(f"beta_{i}" for i in range(1, n + 1)))


def _values(name: str, text: str, spec: str) -> list[float]:
    text = text.strip()
    try:
        if ":" in text:
            parts = text.split(":")
            if len(parts) != 3:
                raise ValueError
            a, b, count = float(parts[0]), float(parts[1]), int(parts[2])
            if count < 1:
                raise ValueError
            if not (math.isfinite(a) and math.isfinite(b)):
                raise ValueError
            return np.linspace(a, b, count).tolist() if count > 1 else [a]
        values = [float(v) for v in text.split("|")]
    except ValueError:
        raise InputError(
            f"{spec!r}: {name} = {text!r}; give A:B:N (N >= 1 points), A|B|C or a number"
        ) from None
    if not all(math.isfinite(v) for v in values):
        raise InputError(f"{spec!r}: {name} = {text!r} is not finite")
    return values


def _split(spec: str, what: str) -> list[tuple[str, str]]:
    items = []
    for part in spec.split(","):
        if not part.strip():
            continue
        name, eq, value = part.partition("=")
        if not eq or not value.strip():
            raise InputError(f"{what} {spec!r}: {part.strip()!r} is not NAME=VALUES")
        items.append((name.strip(), value))
    if not items:
        raise InputError(f"{what} {spec!r} is empty")
    return items


def _named(
    spec: str, flag: str, known: Sequence[str], what: str, seen: Mapping[str, Any]
) -> list[tuple[str, str]]:
    """The ``NAME=VALUES`` items of a spec, each name known and not given before."""
    items = _split(spec, flag)
    for k, (name, _) in enumerate(items):
        if name not in known:
            raise InputError(f"{flag} {spec!r}: unknown {what} {name!r}; use {', '.join(known)}")
        if name in seen or any(name == other for other, _ in items[:k]):
            raise InputError(f"{flag} {spec!r}: {name} is given twice")
    return items


def parse_grid(spec: str, n: int) -> dict[str, list[float]]:
    """Parse a grid of start variables, e.g. ``"x=-2:2:41,y=-2:2:41,theta=0"``."""
    items = _named(spec, "--grid", _start_names(n), "start variable", {})
    return {name: _values(name, value, spec) for name, value in items}


def parse_box(spec: str, n: int) -> dict[str, tuple[float, float]]:
    """Parse a box for random starts, e.g. ``"x=-2:2,y=-2:2,theta=-3.1416:3.1416"``."""
    out: dict[str, tuple[float, float]] = {}
    for name, value in _named(spec, "--box", _start_names(n), "start variable", {}):
        parts = value.split(":")
        try:
            lo, hi = (float(parts[0]), float(parts[1])) if len(parts) == 2 else (None, None)
        except ValueError:
            lo = hi = None
        if lo is None or hi is None or not (math.isfinite(lo) and math.isfinite(hi)) or hi < lo:
            raise InputError(f"--box {spec!r}: {name} = {value!r}; give LO:HI with LO <= HI")
        out[name] = (lo, hi)
    return out


def parse_params(specs: Sequence[str]) -> dict[str, list[float]]:
    """Parse ``--param`` specs, e.g. ``["alpha_u=5|10|20", "slip_scale=0:2:3"]``."""
    out: dict[str, list[float]] = {}
    for spec in specs:
        for name, value in _named(spec, "--param", PARAMS, "parameter", out):
            out[name] = _values(name, value, spec)
    return out


@dataclass(frozen=True)
class Sweep:
    """A planned sweep: the base run, the columns that vary, and one row per run."""

    base: RunConfig
    columns: tuple[str, ...]
    rows: np.ndarray  # (runs, len(columns))

    def config(self, i: int) -> RunConfig:
        """The configuration of run ``i``."""
        return _apply(self.base, dict(zip(self.columns, self.rows[i].tolist())))


def _apply(base: RunConfig, values: Mapping[str, float]) -> RunConfig:
    n = base.vehicle.n
    assert base.initial is not None
    x, y = base.initial[0], base.initial[1]
    heads = list(base.initial[2:])
    beta = [heads[i] - heads[i + 1] for i in range(n)]
    theta = heads[-1]
    changes: dict[str, Any] = {}
    for key, v in values.items():
        if key == "x":
            x = v
        elif key == "y":
            y = v
        elif key == "theta":
            theta = v
        elif key.startswith("beta_"):
            beta[int(key[5:]) - 1] = v
        elif key == "alpha_u":
            changes["gains"] = (v, changes.get("gains", (0, base.gains.alpha_w))[1])
        elif key == "alpha_w":
            changes["gains"] = (changes.get("gains", (base.gains.alpha_u, 0))[0], v)
        elif key in ("L", "Lh"):
            from ..model.vehicle import Vehicle

            veh = changes.get("vehicle", base.vehicle)
            L = (v,) * n if key == "L" else veh.L
            Lh = (v,) * n if key == "Lh" else veh.Lh
            changes["vehicle"] = Vehicle(L, Lh)
        elif key in ("u_max", "w_max", "kz"):
            changes[key] = v
        elif key == "slip_scale":
            changes["slip"] = _scaled_slip(base.slip, v)
    heads = [0.0] * (n + 1)
    heads[n] = theta
    for i in range(n, 0, -1):
        heads[i - 1] = heads[i] + beta[i - 1]
    changes["initial"] = (x, y, *heads)
    return base.replace(**changes)


def _scaled_slip(profile: Any, s: float) -> Any:
    from ..model.slip import SlipProfile

    if not isinstance(profile, SlipProfile):
        raise InputError("slip_scale needs a named slip profile (--slip), not a callable")
    p = list(profile.params)
    if profile.kind == "none":
        raise InputError("slip_scale needs a slip profile other than none (--slip)")
    if profile.kind == "paper":
        return SlipProfile("pulse", (0.05, 0.2, s, s))
    if profile.kind == "constant":
        return SlipProfile("constant", (p[0] * s, p[1] * s))
    if profile.kind == "step":
        return SlipProfile("step", (p[0], p[1] * s, p[2] * s))
    if profile.kind == "pulse":
        return SlipProfile("pulse", (p[0], p[1], p[2] * s, p[3] * s))
    return SlipProfile("sine", (p[0] * s, p[1] * s, *p[2:]))


def count_runs(
    grid: Mapping[str, Sequence[float]] | None = None,
    samples: int | None = None,
    box: Mapping[str, tuple[float, float]] | None = None,
    params: Mapping[str, Sequence[float]] | None = None,
) -> int:
    """The number of runs of a sweep, with its rules checked, before anything is built.

    Parameters
    ----------
    grid, samples, box, params
        As for :func:`plan_sweep`.

    Returns
    -------
    int

    Raises
    ------
    InputError
        ``--grid`` with ``--samples``, ``--box`` without ``--samples`` or the reverse.
    """
    if grid and samples:
        raise InputError("give --grid or --samples, not both")
    if samples is not None and samples < 1:
        raise InputError(f"--samples {samples} must be >= 1")
    if box and not samples:
        raise InputError("--box needs --samples")
    if samples and not box:
        raise InputError("--samples needs --box (e.g. 'x=-2:2,y=-2:2')")
    starts = math.prod(len(v) for v in grid.values()) if grid else (samples or 1)
    return starts * math.prod(len(v) for v in (params or {}).values())


def plan_sweep(
    base: RunConfig,
    grid: Mapping[str, Sequence[float]] | None = None,
    samples: int | None = None,
    box: Mapping[str, tuple[float, float]] | None = None,
    seed: int = 0,
    params: Mapping[str, Sequence[float]] | None = None,
) -> Sweep:
    """Every run of a sweep: starts (grid or random sample) times parameter sets.

    Every run's config is validated here, before any simulation.
    """
    count_runs(grid, samples, box, params)
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise InputError(f"--seed {seed!r} must be an integer >= 0")
    start_cols: list[str] = []
    start_rows: np.ndarray
    if grid:
        start_cols = list(grid)
        start_rows = np.array(list(itertools.product(*grid.values())), dtype=float)
    elif samples and box:
        rng = np.random.default_rng(seed)
        start_cols = list(box)
        lo = np.array([b[0] for b in box.values()])
        hi = np.array([b[1] for b in box.values()])
        start_rows = lo + (hi - lo) * rng.random((samples, len(lo)))
    else:
        start_rows = np.zeros((1, 0))
    params = dict(params or {})
    param_rows = np.array(list(itertools.product(*params.values())), dtype=float)
    if not params:
        param_rows = np.zeros((1, 0))
    rows = np.array(
        [np.concatenate([a, b]) for a in start_rows for b in param_rows], dtype=float
    ).reshape(len(start_rows) * len(param_rows), len(start_cols) + len(params))
    sweep = Sweep(base, tuple(start_cols + list(params)), rows)
    if base.open_loop is not None and callable(base.open_loop):
        raise InputError("a sweep needs a constant open-loop input, not a callable")
    for i in range(len(rows)):  # validate every run before any work
        try:
            sweep.config(i)
        except ValueError as exc:
            values = ", ".join(f"{c} = {v:g}" for c, v in zip(sweep.columns, rows[i]))
            raise InputError(f"run {i} ({values}): {exc}") from None
    from ..engine.batch import _check

    _check([sweep.config(0)])
    return sweep


Chunk = tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]
"""What a chunk of runs gives back: metrics rows, largest ``|β_i|``, final and initial states."""


def _run_chunk(
    base: dict[str, Any],
    columns: Sequence[str],
    rows: list[list[float]],
    threads: int | None,
    index: int = -1,
    engine: str = "auto",
) -> Chunk:
    """Simulate one chunk of a sweep, number ``index`` (a Dask task, or a local step)."""
    from ..engine.batch import simulate_batch

    sweep = Sweep(RunConfig.from_mapping(base), tuple(columns), np.array(rows, dtype=float))
    configs = [sweep.config(i) for i in range(len(rows))]
    out = simulate_batch(configs, threads=threads, engine=engine)
    initial = np.array([c.initial for c in configs], dtype=float).reshape(out.final_state.shape)
    if hook := _hook("chunk_computed"):
        hook(index)
    metrics = out.metrics
    if sweep.base.yard is not None and out.clearance is not None:  # its clearance columns
        metrics = np.hstack([metrics, out.clearance])
    if sweep.base.faults and out.faults is not None:  # what the injected faults did
        metrics = np.hstack([metrics, out.faults])
    return metrics, out.max_joint_angles, out.final_state, initial


def check_scheduler(address: str) -> None:
    """Refuse a Dask scheduler address that cannot name one (before any work).

    Parameters
    ----------
    address : str
        e.g. ``tcp://host:8786``; without ``scheme://`` Dask assumes ``tcp``.

    Raises
    ------
    InputError
        Dask distributed is not installed, the address is malformed or has an
        unknown scheme, or no Dask scheduler answers there within
        :data:`SCHEDULER_TIMEOUT` (a server that accepts and never answers included).
    """
    try:
        from distributed.comm.addressing import parse_address
        from distributed.comm.registry import get_backend
    except ImportError:
        raise InputError(_NEEDS_DASK) from None
    if not address.strip():
        raise InputError("--scheduler '' is not an address; give e.g. tcp://host:8786")
    try:
        scheme, location = parse_address(address)
        get_backend(scheme)
    except (ValueError, TypeError) as exc:
        raise InputError(f"--scheduler {address!r}: {exc}") from None
    if not location:
        raise InputError(f"--scheduler {address!r} names no host; give e.g. tcp://host:8786")
    if scheme in ("tcp", "tls"):  # refused or unknown hosts answer at once, not after 10 s
        import socket

        from distributed.comm.addressing import parse_host_port

        try:
            host, port = parse_host_port(location, 8786)
            socket.create_connection((host, port), timeout=5.0).close()
        except (ValueError, TypeError) as exc:
            raise InputError(f"--scheduler {address!r}: {exc}") from None
        except OSError as exc:
            reason = exc.strerror or str(exc) or type(exc).__name__
            raise InputError(f"--scheduler {address!r}: cannot connect ({reason})") from None
    _identify(address)


SCHEDULER_TIMEOUT = 10.0
"""Seconds that any exchange with a Dask scheduler may take (connecting with its
handshake, a query, a result): past it, the sweep says so instead of waiting."""
STOP_GRACE = 10.0
"""Seconds that a Dask sweep stopped by a signal waits for its chunks in flight."""


def _in_thread(
    work: Callable[[], Any], seconds: float, stop: _Stop | None = None, what: str = ""
) -> tuple[bool, Any, BaseException | None]:
    """Run ``work()`` in a daemon thread for at most ``seconds``: ``(done, value, error)``.

    The deadline is kept whatever ``work`` does (Dask's own connection timeout is not kept
    against a server that accepts and never answers). The calling thread waits in short
    steps, so a signal acts at once: SIGINT raises ``KeyboardInterrupt`` where no handler
    is set, and a set ``stop`` raises :class:`~ntrailer.errors.Interrupted` ("interrupted
    (SIGTERM) while ``what``").
    """
    from ..errors import Interrupted

    box: dict[str, Any] = {}

    def run() -> None:
        try:
            box["value"] = work()
        except BaseException as exc:  # handed to the caller
            box["error"] = exc

    thread = threading.Thread(target=run, daemon=True, name="ntrailer-scheduler")
    thread.start()
    deadline = time.monotonic() + seconds
    while thread.is_alive():
        left = deadline - time.monotonic()
        if left <= 0.0:
            break
        thread.join(min(0.05, left))
        if stop is not None and stop.signal is not None:
            name = signal.Signals(stop.signal).name
            raise Interrupted(f"interrupted ({name}) while {what}; nothing was run", stop.signal)
    return not thread.is_alive(), box.get("value"), box.get("error")


def _no_answer(address: str) -> InputError:
    return InputError(
        f"--scheduler {address!r}: no answer within {SCHEDULER_TIMEOUT:g} s (it accepts "
        "connections but does not answer as a Dask scheduler)"
    )


def _identify(address: str) -> None:
    """Refuse ``address`` unless a Dask scheduler answers there within the deadline.

    It is asked who it is (Dask's ``identity``), within :data:`SCHEDULER_TIMEOUT`.
    """
    import asyncio

    from distributed.comm import connect

    seconds = SCHEDULER_TIMEOUT

    async def ask() -> Any:
        comm = await connect(address, timeout=seconds)
        try:
            await comm.write({"op": "identity", "reply": True})
            return await comm.read()
        finally:
            comm.abort()

    done, answer, error = _in_thread(
        lambda: asyncio.run(asyncio.wait_for(ask(), seconds)), seconds + 1.0
    )
    if not done or isinstance(error, (TimeoutError, asyncio.TimeoutError)):
        raise _no_answer(address)
    if error is not None:
        reason = " ".join(str(error).split()) or type(error).__name__
        raise InputError(f"--scheduler {address!r}: cannot connect ({reason})"[:400])
    if not isinstance(answer, dict) or answer.get("type") != "Scheduler":
        raise InputError(f"--scheduler {address!r}: it answers, but not as a Dask scheduler")


class SweepInterrupted(KeyboardInterrupt):
    """A sweep stopped by SIGINT or SIGTERM after its chunks in flight (exit status 130).

    Its finished chunks are kept in ``DIR/.chunks`` and a partial ``summary.json``
    (``"complete": false``) is written; ``--resume`` continues it.

    Attributes
    ----------
    summary : dict
        The partial summary written to ``summary.json``.
    """

    def __init__(self, message: str, summary: dict[str, Any]) -> None:
        super().__init__(message)
        self.summary = summary


class SweepFailed(RuntimeError):
    """Chunks of a sweep that kept failing (their tries used up), named by run indices.

    The other chunks are kept in ``DIR/.chunks`` and a partial ``summary.json`` lists the
    failed ones (``failed_chunks``); ``--resume`` tries them again.

    Attributes
    ----------
    summary : dict
        The partial summary written to ``summary.json``.
    """

    def __init__(self, message: str, summary: dict[str, Any]) -> None:
        super().__init__(message)
        self.summary = summary


DEFAULT_CHUNK = 256
RETRIES = 2
"""Tries of a chunk after its first on Dask (each after Dask's own ``allowed-failures``)."""


class _Stop:
    """Set by SIGINT or SIGTERM: finish the chunks in flight, then stop (a second: now)."""

    def __init__(self) -> None:
        self.signal: int | None = None

    def __call__(self, signum: int, frame: Any) -> None:
        if self.signal is not None:
            raise KeyboardInterrupt
        self.signal = signum


@contextmanager
def _stop_on_signals(stop: _Stop) -> Iterator[None]:
    """SIGINT and SIGTERM set ``stop`` during the block (in the main thread only)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    old = {s: signal.signal(s, stop) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield
    finally:
        for s, handler in old.items():
            signal.signal(s, handler)


HOOKS_ENV = "NTRAILER_SWEEP_HOOKS"
"""Observers of a sweep's progress (for tests of recovery): a module's name, or unset.

The module must be importable in every process of the sweep. Of its functions, those
present are called: ``chunk_computed(index)`` in the process that has just computed
chunk ``index``, before its result is returned; ``chunks_finished(count)`` in the
sweep's own process, each time a finished chunk has been kept (``count`` in this
session). ``tests/sweep_faults.py`` injects faults through them (a signal, a worker
that dies, a chunk that raises), so that the tests of recovery are deterministic.
"""


def _hook(name: str) -> Callable[[int], None] | None:
    """The observer ``name`` of the module named by :data:`HOOKS_ENV`, if any."""
    module = os.environ.get(HOOKS_ENV)
    if not module:
        return None
    return getattr(importlib.import_module(module), name, None)


def _spans(runs: int, chunk: int) -> list[range]:
    return [range(s, min(s + chunk, runs)) for s in range(0, runs, chunk)]


def _runs_text(span: range) -> str:
    return f"run {span.start}" if len(span) == 1 else f"runs {span.start}-{span.stop - 1}"


def run_sweep(
    sweep: Sweep,
    out: str | Path,
    workers: int | None = None,
    chunk: int | None = None,
    scheduler: str | None = None,
    progress: bool = True,
    color_by: str | None = None,
    resume: bool = False,
    retries: int = RETRIES,
    resume_command: str | None = None,
    engine: str = "auto",
) -> dict[str, Any]:
    """Run a planned sweep and write ``runs.csv``, ``summary.json`` and ``roa.png`` in ``out``.

    Every finished chunk is kept in ``out/.chunks`` (:mod:`ntrailer.study.checkpoint`) until
    the outputs are assembled from them, so an interrupted sweep loses only its chunks
    in flight and ``resume=True`` continues it.

    Parameters
    ----------
    sweep : Sweep
    out : path
        Output folder (created).
    workers : int, optional
        Threads of the local batch engine, or processes of a physics sweep (``plant =
        "mujoco"``; default: all cores).
    chunk : int, optional
        Runs per batch (and per Dask task), and per checkpoint; default 256 (a physics
        sweep: 1), or with ``resume`` the stored sweep's.
    scheduler : str, optional
        Address of a Dask distributed scheduler; the chunks run there.
    progress : bool
        Show a progress bar: runs and chunks done, runs per second, an ETA.
    color_by : {"settling", "docked"}, optional
        What ``roa.png`` colours the starts by (:data:`COLOR_BY`); default ``"docked"``
        for ``strategy = "dock"``, else ``"settling"``.
    resume : bool
        Continue the sweep whose chunks are in ``out`` (same plan: grid, config,
        versions), running only its missing chunks; a sweep already complete there is
        not run again (its summary is returned, with ``"already_complete": True``).
        Without it, a folder holding chunks is refused.
    retries : int
        On Dask, tries of a failed chunk after its first (a chunk whose worker died is
        first retried by Dask itself, ``distributed.scheduler.allowed-failures`` times).
    resume_command : str, optional
        The command that resumes this sweep, for the messages and the partial summary.
    engine : {"auto", "lanes", "scalar"}
        The batch engine (:data:`ntrailer.engine.batch.ENGINES`): the lanes where they can run
        the sweep, or either one by name (the same rows, bit for bit).

    Returns
    -------
    dict
        The summary written to ``summary.json``.

    Raises
    ------
    InputError
        A bad ``chunk``, ``workers``, ``color_by`` or scheduler, a base run with a
        Python callable, an output folder that cannot be written, one holding chunks
        without ``resume``, or one whose chunks belong to another plan (before any work).
    SweepInterrupted
        SIGINT or SIGTERM: the finished chunks are kept, ``summary.json`` is partial.
    SweepFailed
        Chunks failed on every try (Dask): the others are kept, ``summary.json`` is
        partial and names the failed chunks' runs.
    """
    from tqdm import tqdm

    from .checkpoint import Checkpoints, read_plan, sweep_plan

    color_by = check_color_by(color_by, sweep.base)
    if chunk is not None and chunk < 1:
        raise InputError(f"--chunk {chunk} must be >= 1")
    if workers is not None and workers < 1:
        raise InputError(f"--workers {workers} must be >= 1")
    if isinstance(retries, bool) or not isinstance(retries, int) or retries < 0:
        raise InputError(f"retries = {retries!r} must be an integer >= 0")
    base = sweep.base.to_dict()
    if any(isinstance(v, str) and v.startswith("callable:") for v in base.values()):
        raise InputError("a sweep cannot use Python callables")
    physics = sweep.base.plant == "mujoco"
    per_run = physics or sweep.base.planner != "none"  # runs that cost seconds in Python
    if physics:
        if scheduler is not None:
            raise InputError("--scheduler runs the kinematic engine only; drop --plant mujoco")
        from ..plants.mujoco import require_mujoco

        require_mujoco()
    if scheduler is not None:
        check_scheduler(scheduler)
    from ..engine.batch import check_engine, choose_lanes

    check_engine(engine)
    if not physics:
        choose_lanes([sweep.config(0)], False, engine)  # refused before any work
    with Outputs() as outputs:
        folder = outputs.folder("--out", out)  # checked before any work
        stored = read_plan(folder)
        if chunk is None:  # resumed: the stored sweep's (unfinished, or complete)
            previous = stored or (_read_summary(folder) if resume else None) or {}
            default = PER_RUN_CHUNK if per_run else DEFAULT_CHUNK
            chunk = int(previous.get("chunk", default)) if resume else default
        t_plan = time.perf_counter()
        store = Checkpoints(folder, sweep_plan(base, sweep.columns, sweep.rows, chunk))
        store.check(stored, resume)
        if resume and stored is None and (complete := _complete_summary(folder, store.hash)):
            return {**complete, "already_complete": True}
        runs = len(sweep.rows)
        spans = _spans(runs, chunk)
        kept = store.finished(spans)
        parts: dict[int, Chunk] = {i: p.arrays for i, p in kept.items()}
        before: dict[str, float] = {}  # earlier sessions: the time to their last chunk
        for p in kept.values():
            before[p.session] = max(before.get(p.session, 0.0), p.at)
        checkpoint_s = time.perf_counter() - t_plan
        todo = [i for i in range(len(spans)) if i not in parts]
        if todo and scheduler is None and not per_run:
            from ..engine.batch import simulate_batch

            simulate_batch([sweep.config(0).replace(duration=sweep.base.dt)], threads=1)  # compile
        stop = _Stop()
        failed: dict[int, str] = {}
        t0 = time.perf_counter()
        bar = tqdm(
            total=runs,
            initial=sum(len(spans[i]) for i in parts),
            desc="sweep",
            unit="run",
            disable=not progress,
            smoothing=0.1,
        )
        bar.set_postfix_str(f"chunks {len(parts)}/{len(spans)}", refresh=False)
        if parts and todo and progress:
            bar.write(
                f"sweep: resuming, {len(parts)} of {len(spans)} chunks done, {len(todo)} to run"
            )
        finished = 0

        def done(i: int, part: Chunk) -> None:
            nonlocal finished, checkpoint_s
            t = time.perf_counter()
            store.write(i, spans[i], part, t - t0)
            checkpoint_s += time.perf_counter() - t
            parts[i] = part
            finished += 1
            bar.set_postfix_str(f"chunks {len(parts)}/{len(spans)}", refresh=False)
            bar.update(len(spans[i]))
            if hook := _hook("chunks_finished"):
                hook(finished)

        try:
            if todo:
                store.start()
            with _stop_on_signals(stop):
                if per_run and scheduler is None:
                    pieces = {i: sweep.rows[spans[i].start : spans[i].stop].tolist() for i in todo}
                    _run_in_processes(base, sweep.columns, pieces, done, stop, workers)
                elif scheduler is None:
                    for i in todo:
                        if stop.signal is not None:
                            break
                        rows = sweep.rows[spans[i].start : spans[i].stop].tolist()
                        done(i, _run_chunk(base, sweep.columns, rows, workers, i, engine))
                else:
                    pieces = {i: sweep.rows[spans[i].start : spans[i].stop].tolist() for i in todo}
                    failed = _run_on_dask(
                        scheduler, base, sweep.columns, pieces, done, stop, retries, engine
                    )
        except BaseException:
            bar.close()
            store.discard_if_empty()
            raise
        bar.close()
        elapsed = sum(before.values()) + time.perf_counter() - t0
        sessions = len(before) + bool(finished)
        if len(parts) < len(spans):
            if not parts:  # nothing finished: nothing kept, no output at all
                store.discard_if_empty()
            summary = _partial_summary(
                sweep, spans, parts, failed, elapsed, scheduler, store.hash, resume_command
            )
            summary["sessions"] = sessions
            summary["stopped_by"] = signal.Signals(stop.signal).name if stop.signal else None
            _stopped(folder, summary, spans, failed, retries, resume_command)
        ordered = [parts[i] for i in range(len(spans))]
        M, Bm, final, initial = (np.concatenate([p[k] for p in ordered]) for k in range(4))
        table = _table(sweep, M, Bm, final, initial)
        summary = _summary(sweep, table, elapsed, scheduler)
        summary.update(
            plan_hash=store.hash, chunk=chunk, chunks=len(spans), sessions=max(1, sessions)
        )
        staging = outputs.stage_folder(folder)
        atomic_write(staging / "runs.csv", lambda f: f.write(_csv(table)))
        from ..viz.figures.roa import roa_figure
        from ..viz.plot import save_figure

        save_figure(roa_figure(sweep, table, color_by=color_by), staging / "roa.png")
        summary["checkpoint_s"] = checkpoint_s
        atomic_write(
            staging / "summary.json", lambda f: json.dump(summary, f, indent=1, allow_nan=False)
        )
        outputs.commit()
        store.remove()
    return summary


PER_RUN_CHUNK = 1
"""Runs per chunk of a physics or planned sweep: a run takes seconds, so each is a task."""


def _per_run_chunk(base: dict[str, Any], columns: Sequence[str], rows: list[list[float]]) -> Chunk:
    """Simulate runs of a sweep one after the other (a process's task).

    On the physics plant; or, for a planned dock (``planner``), on the engine in one
    thread, each run planned first.
    """
    physics = base.get("plant", "kinematic") == "mujoco"
    if not physics and base.get("planner") not in ("mpc", "search"):
        return _run_chunk(base, columns, rows, 1)
    from ..engine.simulate import plant_for, plant_loop

    sweep = Sweep(RunConfig.from_mapping(base), tuple(columns), np.array(rows, dtype=float))
    configs = [sweep.config(i) for i in range(len(rows))]
    # MuJoCo's plant, or the kinematic one whose loop the receding horizon or the searched
    # plan's keeper replans in
    out = [plant_loop(c, plant_for(c)) for c in configs]
    yard = sweep.base.yard is not None  # its clearance columns after the metrics
    searched = sweep.base.planner == "search"  # then how often each run planned again

    def columns_of(o: dict[str, Any]) -> np.ndarray:
        parts = [o["row"], o["clearance"] if yard else np.empty(0)]
        if searched:
            keeper = o["keeper"]
            parts.append(np.array([np.nan if keeper is None else len(keeper.replans)]))
        return np.concatenate(parts)

    return (
        np.array([columns_of(o) for o in out]),
        np.array([o["max_beta"] for o in out]).reshape(len(rows), -1),
        np.array([o["final"] for o in out]),
        np.array([c.initial for c in configs], dtype=float),
    )


def _ignore_interrupts() -> None:
    """A physics worker leaves SIGINT to the sweep, which stops after the runs in flight."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def _run_in_processes(
    base: dict[str, Any],
    columns: Sequence[str],
    pieces: Mapping[int, list[list[float]]],
    done: Callable[[int, Chunk], None],
    stop: _Stop,
    workers: int | None,
) -> None:
    """Run physics (or planned) chunks in ``workers`` processes (default: every core).

    MuJoCo steps one model on one core, and IPOPT plans on one, so such a sweep spreads
    its chunks over processes (spawned: no fork of a threaded parent). ``done`` gets each finished
    chunk in this process (its checkpoint); a stop signal cancels the chunks not started.
    """
    import multiprocessing
    from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait

    n = min(workers or os.cpu_count() or 1, max(len(pieces), 1))
    if n == 1:
        for i, rows in pieces.items():
            if stop.signal is not None:
                break
            done(i, _per_run_chunk(base, columns, rows))
        return
    ctx = multiprocessing.get_context("spawn")
    with ProcessPoolExecutor(max_workers=n, mp_context=ctx, initializer=_ignore_interrupts) as pool:
        running = {
            pool.submit(_per_run_chunk, base, columns, rows): i for i, rows in pieces.items()
        }
        while running:
            finished, _ = wait(running, timeout=0.5, return_when=FIRST_COMPLETED)
            for fut in finished:
                done(running.pop(fut), fut.result())
            if stop.signal is not None:
                for fut in list(running):
                    if fut.cancel():
                        running.pop(fut)


def _stopped(
    folder: Path,
    summary: dict[str, Any],
    spans: Sequence[range],
    failed: Mapping[int, str],
    retries: int,
    command: str | None,
) -> NoReturn:
    """Write a stopped sweep's partial summary, then raise what stopped it."""
    how = f"resume with: {command}" if command else "resume it with resume=True"
    if summary["chunks_done"]:
        atomic_write(
            folder / "summary.json", lambda f: json.dump(summary, f, indent=1, allow_nan=False)
        )
        for name in ("runs.csv", "roa.png"):  # an earlier sweep's: they would disagree
            (folder / name).unlink(missing_ok=True)
        where = (
            f"{summary['chunks_done']} of {len(spans)} chunks ({summary['runs_done']} of "
            f"{summary['runs']} runs) kept in {str(folder / '.chunks')!r}; {how}"
        )
    else:
        where = "no chunk finished, nothing kept"
    if failed:
        first = min(failed)
        more = f" (and {len(failed) - 1} more)" if len(failed) > 1 else ""
        raise SweepFailed(
            f"{len(failed)} chunk{'s' * (len(failed) > 1)} failed after {retries + 1} tries: "
            f"chunk {first} ({_runs_text(spans[first])}): {failed[first]}{more}; {where}",
            summary,
        )
    if not summary["chunks_done"]:
        raise KeyboardInterrupt
    raise SweepInterrupted(f"interrupted ({summary['stopped_by']}): {where}", summary)


def check_color_by(color_by: str | None, base: RunConfig) -> str:
    """The colouring of ``roa.png``: ``color_by`` checked, or the default for ``base``.

    Parameters
    ----------
    color_by : str or None
        One of :data:`COLOR_BY`, or None for the default: ``"docked"`` when the base
        run's strategy is ``"dock"``, else ``"settling"``.
    base : RunConfig
        The sweep's base run.

    Returns
    -------
    str

    Raises
    ------
    InputError
        ``color_by`` is not one of :data:`COLOR_BY`.
    """
    if color_by is None:
        return "docked" if base.strategy == "dock" else "settling"
    if color_by not in COLOR_BY:
        raise InputError(f"--color-by {color_by!r}: use {' or '.join(COLOR_BY)}")
    return color_by


def _run_on_dask(
    scheduler: str,
    base: dict[str, Any],
    columns: Sequence[str],
    pieces: Mapping[int, list[list[float]]],
    done: Callable[[int, Chunk], None],
    stop: _Stop,
    retries: int,
    engine: str = "auto",
) -> dict[int, str]:
    """Run the chunks ``pieces`` (by number) on a Dask cluster; ``done(i, part)`` for each.

    At most two chunks per worker thread are submitted at a time. A chunk whose task
    fails (its worker died ``allowed-failures`` times, or it raised) is submitted
    again, ``retries`` times at most. Once ``stop`` is set, the chunks not yet running
    are cancelled and those running are waited for.

    Returns
    -------
    dict of int to str
        The chunks that failed on every try, with the last error.
    """
    try:
        import distributed
    except ImportError:
        raise InputError(_NEEDS_DASK) from None
    client = _connect(distributed, scheduler, stop)
    T = SCHEDULER_TIMEOUT
    failed: dict[int, str] = {}
    queue = list(pieces)[::-1]  # popped from the end: chunk order
    tries = dict.fromkeys(pieces, 0)
    running: dict[Any, int] = {}
    stopping_at: float | None = None

    def submit() -> None:
        if stop.signal is not None or not queue:
            return
        window = 2 * max(1, sum(client.nthreads(callback_timeout=T).values()))
        while queue and len(running) < window:
            i = queue.pop()
            running[
                client.submit(_run_chunk, base, columns, pieces[i], 1, i, engine, pure=False)
            ] = i

    try:
        submit()
        while running:
            try:
                with client.as_current():  # not the process's default client (a user's own)
                    finished = distributed.wait(
                        list(running), timeout=0.25, return_when="FIRST_COMPLETED"
                    ).done
            except TimeoutError:
                finished = set()
            for fut in finished:
                i = running.pop(fut)
                if fut.cancelled():
                    continue
                try:
                    part = fut.result(timeout=T)
                except TimeoutError:
                    raise
                except Exception as exc:  # the worker died too often, or the chunk raised
                    tries[i] += 1
                    if tries[i] <= retries:
                        queue.append(i)
                    else:
                        failed[i] = f"{type(exc).__name__}: {' '.join(str(exc).split())}"[:300]
                else:
                    done(i, part)
            if stop.signal is not None:
                now = time.monotonic()
                if stopping_at is None:  # the chunks not started are cancelled at once
                    stopping_at = now + STOP_GRACE
                    processing = client.sync(
                        client.scheduler.processing, workers=None, callback_timeout=T
                    )
                    busy = {k for keys in processing.values() for k in keys}
                    for other in list(running):
                        if other.key not in busy:
                            other.cancel()
                            running.pop(other)
                elif now > stopping_at:  # the others had their time
                    for other in running:
                        other.cancel()
                    break
            submit()
    except TimeoutError:  # the scheduler stopped answering: the chunks done are kept
        why = f"the scheduler stopped answering (no answer within {T:g} s)"
        for i in [*running.values(), *queue]:
            failed[i] = why
    finally:
        try:
            client.close(timeout=T)
        except Exception:  # a silent scheduler: nothing more to say to it
            pass
    return failed


def _connect(distributed: Any, scheduler: str, stop: _Stop) -> Any:
    """A Dask client of ``scheduler`` within :data:`SCHEDULER_TIMEOUT`; a signal stops at once."""
    seconds = SCHEDULER_TIMEOUT
    done, client, error = _in_thread(
        lambda: distributed.Client(scheduler, timeout=f"{seconds}s", set_as_default=False),
        seconds + 1.0,
        stop,
        f"connecting to the scheduler {scheduler!r}",
    )
    if not done:
        raise _no_answer(scheduler)
    if isinstance(error, (OSError, TimeoutError, ValueError, TypeError)):
        reason = " ".join(str(error).split()) or type(error).__name__
        raise InputError(f"--scheduler {scheduler!r}: cannot connect ({reason})"[:400])
    if error is not None:
        raise error
    return client


FAILED_STATE = "the state stopped being finite"
FAILED_DIVERGED = "the state diverged (|q_i| > 1e9)"
FAILED_UNSTABLE = "the physics became unstable"
FAILED_NO_PLAN = "no plan"
SEARCH_COLUMNS = ("replans",)
"""What a sweep of ``planner = "search"`` adds to ``runs.csv``: how often each run planned
again (:mod:`ntrailer.planning.replan`; empty for a run with no first plan)."""
FAULT_COLUMNS = _faults.COLUMNS
"""What a sweep with ``faults`` adds to ``runs.csv`` (:data:`ntrailer.control.faults.COLUMNS`):
per run, the dropouts, the time driven on the prediction (s), the rejected and the
refused samples, the controlled stops and the longest of their distances (m), the worst
command step as a share of its rate limit, and the steps with a command outside the
limits."""
TRACKING = ("tracking_error_rms", "tracking_error_max", "end_error")
YARD_COLUMNS = (
    "min_clearance",
    "min_clearance_unit",
    "min_clearance_obstacle",
    "min_clearance_time",
    "collision",
)
"""What a sweep in a yard adds to ``runs.csv`` (:data:`ntrailer.model.geometry.CLEARANCE`):
the least clearance (m), its unit, its obstacle code (>= 0 the obstacle's index, -1
the wall, -2 - j unit j of the train), its time (s), and whether a run collided."""
"""What a sweep of strategy ``follow`` adds to ``runs.csv`` (m; :func:`~.metrics.track`)."""
_NEEDS_DASK = "--scheduler needs Dask distributed: pip install 'ntrailer[dask]'"


def _final_max_beta(final: np.ndarray, initial: np.ndarray) -> np.ndarray:
    """Largest final ``|β_i|`` of every run (rad), tracked from its start as the summary's.

    Row by row :func:`ntrailer.engine.metrics.final_joint_angles`: ``β_i = θ_{i-1} - θ_i`` minus
    the multiple of 2π that puts ``β_i(0)`` in ``(-π, π]``; 0 for n = 0, NaN for a
    state that is not finite.
    """
    from ..engine.metrics import final_joint_angles

    out = np.zeros(len(final))
    for k in range(len(final)):
        if not np.isfinite(final[k]).all() or not np.isfinite(initial[k]).all():
            out[k] = np.nan
            continue
        beta = final_joint_angles(initial[k], final[k])
        out[k] = max((abs(b) for b in beta), default=0.0)
    return out


def _table(
    sweep: Sweep,
    M: np.ndarray,
    Bm: np.ndarray,
    final: np.ndarray | None = None,
    initial: np.ndarray | None = None,
) -> dict[str, np.ndarray]:
    """The columns of ``runs.csv``, in order (``docs/result-schema.md``, "Sweep outputs").

    ``initial`` (the runs' start states) defaults to the plan's; without ``final`` the
    final joint angles are unknown (NaN).
    """
    from ..engine.batch import METRICS

    cols = {c: sweep.rows[:, j] for j, c in enumerate(sweep.columns)}
    m = {name: M[:, j].copy() for j, name in enumerate(METRICS)}
    Bm = Bm.copy()
    code = m.get("status", np.zeros(len(M)))
    failed = (code >= 2) | ~np.isfinite(m["final_position_error"])
    if final is not None:
        failed |= ~np.isfinite(final).all(axis=1)
    failure = np.full(len(M), "", dtype=object)
    at = m.get("failure_time", np.full(len(M), np.nan))
    for k in np.flatnonzero(failed):
        why = {3: FAILED_DIVERGED, 4: FAILED_UNSTABLE, 5: FAILED_NO_PLAN}.get(
            int(code[k]), FAILED_STATE
        )
        failure[k] = why if np.isnan(at[k]) else f"{why} at t = {at[k]:g} s"
    for name in m:  # a failed run's numbers mean nothing: empty, never calm-looking
        if name not in ("samples", "status", "failure_time"):
            m[name][failed] = np.nan
    Bm[failed] = np.nan
    converged = ~np.isnan(m["settling_time"]) & ~failed
    jack = ~np.isnan(m["jackknife_time"]) & ~failed
    table: dict[str, np.ndarray] = {
        "run": np.arange(len(M)),
        **cols,
        "status": np.where(failed, "failed", "ok"),
        "failure": failure.astype(str),
        "converged": converged,
        "clean": converged & ~jack,
        "settling_time": m["settling_time"],
        "final_position_error": m["final_position_error"],
        "final_heading_error": m["final_heading_error"],
        "max_joint_angle": Bm.max(axis=1) if Bm.shape[1] else np.where(failed, np.nan, 0.0),
    }
    for i in range(Bm.shape[1]):
        table[f"max_beta_{i + 1}"] = Bm[:, i]
    table.update(
        {
            "jackknife": jack,
            "jackknife_time": m["jackknife_time"],
            "jackknife_joint": m["jackknife_joint"],
            "max_abs_u0": m["max_abs_u0"],
            "max_abs_w0": m["max_abs_w0"],
            "park_time": m["park_time"],
        }
    )
    runs = len(M)
    docked = np.zeros(runs, bool)
    dock_time = np.full(runs, np.nan)
    if "docked" in m:
        docked = (m["docked"] == 1.0) & ~failed
        dock_time = np.where(docked, m["dock_time"], np.nan)
    final_beta = np.full(runs, np.nan)
    if final is not None:
        if initial is None:
            initial = np.array([sweep.config(i).initial for i in range(runs)], dtype=float)
        final_beta = _final_max_beta(final, initial.reshape(final.shape))
        final_beta[failed] = np.nan
    table.update({"docked": docked, "dock_time": dock_time, "final_max_joint_angle": final_beta})
    if sweep.base.follow_path is not None:  # strategy follow: how well each run tracked
        table.update({name: m[name] for name in TRACKING})
    searched = sweep.base.planner == "search" and M.shape[1] > len(METRICS) + (
        len(YARD_COLUMNS) if sweep.base.yard is not None else 0
    )
    if sweep.base.yard is not None and M.shape[1] >= len(METRICS) + len(YARD_COLUMNS):
        # a yard: each run's clearance
        clr = {name: M[:, len(METRICS) + j].copy() for j, name in enumerate(YARD_COLUMNS)}
        least = np.where(np.isfinite(clr["min_clearance"]), clr["min_clearance"], np.nan)
        for name in ("min_clearance_unit", "min_clearance_obstacle", "min_clearance_time"):
            clr[name][np.isnan(least)] = np.nan
        least[failed] = np.nan
        table.update(
            {
                "min_clearance": least,
                "min_clearance_unit": clr["min_clearance_unit"],
                "min_clearance_obstacle": clr["min_clearance_obstacle"],
                "min_clearance_time": clr["min_clearance_time"],
                "collision": clr["collision"] == 1.0,
            }
        )
    if searched:  # a searched dock: how often each run planned again
        table["replans"] = M[:, -1].copy()
    if sweep.base.faults and M.shape[1] >= len(METRICS) + len(FAULT_COLUMNS):
        # injected faults (never with a yard): what they did in each run
        for j, name in enumerate(FAULT_COLUMNS):
            table[name] = M[:, len(METRICS) + j].copy()
    return table


def _csv(table: Mapping[str, np.ndarray]) -> str:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(list(table))
    cols = list(table.values())
    for i in range(len(cols[0])):
        row = []
        for c in cols:
            v = c[i]
            if c.dtype == bool:
                row.append("true" if v else "false")
            elif c.dtype.kind == "U":
                row.append(str(v))
            elif isinstance(v, (np.integer, int)):
                row.append(str(int(v)))
            elif np.isnan(v):
                row.append("")
            else:
                row.append(repr(float(v)))
        w.writerow(row)
    return buf.getvalue()


def _dist(x: np.ndarray) -> dict[str, float] | None:
    x = x[~np.isnan(x)]
    if not x.size:
        return None
    q = np.quantile(x, [0.0, 0.1, 0.5, 0.9, 1.0])
    return {
        "min": q[0],
        "p10": q[1],
        "median": q[2],
        "p90": q[3],
        "max": q[4],
        "mean": float(x.mean()),
    }


def _counts(t: Mapping[str, np.ndarray]) -> dict[str, Any]:
    """The counts and failures of a table's runs (``summary.json``'s ``counts``)."""
    conv, jack, docked = t["converged"], t["jackknife"], t["docked"]
    failed = t["status"] == "failed"
    return {
        "counts": {
            "converged": int(conv.sum()),
            "not_converged": int((~conv & ~failed).sum()),
            "jackknifed": int(jack.sum()),
            "clean": int(t["clean"].sum()),
            "converged_but_folded": int((conv & jack).sum()),
            "failed": int(failed.sum()),
            "docked": int(docked.sum()),
            "docked_but_folded": int((docked & jack).sum()),
        },
        "failures": {
            str(reason): int(sum(str(f).startswith(reason) for f in t["failure"][failed]))
            for reason in (FAILED_STATE, FAILED_DIVERGED, FAILED_UNSTABLE, FAILED_NO_PLAN)
            if any(str(f).startswith(reason) for f in t["failure"][failed])
        },
    }


def _fault_summary(t: Mapping[str, np.ndarray]) -> dict[str, Any]:
    """``summary.json``'s ``faults``: totals and distributions of the fault columns."""
    stops = t["controlled_stops"]
    return {
        "dropouts": int(np.nansum(t["dropouts"])),
        "rejected_samples": int(np.nansum(t["rejected_samples"])),
        "refused_samples": int(np.nansum(t["refused_samples"])),
        "controlled_stops": int(np.nansum(stops)),
        "runs_with_a_stop": int(np.sum(stops > 0)),
        "docked_after_a_stop": int(np.sum((stops > 0) & t["docked"])),
        "commands_outside_limits": int(np.nansum(t["commands_outside_limits"])),
        "predicted_time": _dist(t["predicted_time"]),
        "stop_distance_max": _dist(t["stop_distance_max"]),
        "worst_rate_ratio": _dist(t["worst_rate_ratio"]),
    }


def _varied(sweep: Sweep) -> dict[str, list[float]]:
    return {c: sorted(set(sweep.rows[:, j].tolist()))[:1000] for j, c in enumerate(sweep.columns)}


def _summary(
    sweep: Sweep, t: Mapping[str, np.ndarray], elapsed: float, scheduler: str | None
) -> dict[str, Any]:
    runs = len(t["run"])
    conv, clean, docked = t["converged"], t["clean"], t["docked"]
    K = sweep.base.samples
    return {
        "schema": "ntrailer.study.sweep/1",
        "complete": True,
        "base": sweep.base.to_dict(),
        "varied": _varied(sweep),
        "runs": runs,
        **_counts(t),
        "converged_share": float(conv.mean()),
        "clean_share": float(clean.mean()),
        "docked_share": float(docked.mean()),
        "settling_time": _dist(t["settling_time"]),
        "dock_time": _dist(t["dock_time"]),
        "final_position_error": _dist(t["final_position_error"]),
        "max_joint_angle": _dist(t["max_joint_angle"]),
        "final_max_joint_angle": _dist(t["final_max_joint_angle"]),
        "max_abs_u0": _dist(t["max_abs_u0"]),
        "max_abs_w0": _dist(t["max_abs_w0"]),
        **{name: _dist(t[name]) for name in TRACKING if name in t},
        **(
            {"min_clearance": _dist(t["min_clearance"]), "collisions": int(t["collision"].sum())}
            if "collision" in t
            else {}
        ),
        **({"replans": _dist(t["replans"])} if "replans" in t else {}),
        **({"faults": _fault_summary(t)} if "controlled_stops" in t else {}),
        "elapsed_s": elapsed,
        "vehicle_steps_per_s": runs * K / elapsed if elapsed > 0 else None,
        "scheduler": scheduler,
    }


def _partial_summary(
    sweep: Sweep,
    spans: Sequence[range],
    parts: Mapping[int, Chunk],
    failed: Mapping[int, str],
    elapsed: float,
    scheduler: str | None,
    plan_hash: str,
    resume_command: str | None,
) -> dict[str, Any]:
    """``summary.json`` of a sweep that stopped early: what its finished chunks hold."""
    order = sorted(parts)
    so_far: dict[str, Any] = {}
    done = 0
    if order:
        idx = np.concatenate([np.arange(spans[i].start, spans[i].stop) for i in order])
        sub = Sweep(sweep.base, sweep.columns, sweep.rows[idx])
        M, Bm, final, initial = (np.concatenate([parts[i][k] for i in order]) for k in range(4))
        t = _table(sub, M, Bm, final, initial)
        done = len(idx)
        so_far = {
            **_counts(t),
            "converged_share_so_far": float(t["converged"].mean()),
            "clean_share_so_far": float(t["clean"].mean()),
            "docked_share_so_far": float(t["docked"].mean()),
        }
    return {
        "schema": "ntrailer.study.sweep/1",
        "complete": False,
        "base": sweep.base.to_dict(),
        "varied": _varied(sweep),
        "runs": len(sweep.rows),
        "runs_done": done,
        "chunks": len(spans),
        "chunks_done": len(parts),
        **so_far,
        "failed_chunks": [
            {"chunk": i, "runs": [spans[i].start, spans[i].stop - 1], "error": failed[i]}
            for i in sorted(failed)
        ],
        "elapsed_s": elapsed,
        "vehicle_steps_per_s": done * sweep.base.samples / elapsed if elapsed > 0 else None,
        "scheduler": scheduler,
        "plan_hash": plan_hash,
        "chunk": len(spans[0]),
        "resume": resume_command,
    }


def _read_summary(folder: Path) -> dict[str, Any] | None:
    """``folder/summary.json`` as a dict, or None if there is none readable."""
    try:
        with open(folder / "summary.json", encoding="utf-8") as f:
            summary = json.load(f)
    except (OSError, ValueError):
        return None
    return summary if isinstance(summary, dict) else None


def _complete_summary(folder: Path, plan_hash: str) -> dict[str, Any] | None:
    """The summary of a sweep of this plan already complete in ``folder``, if there is one."""
    summary = _read_summary(folder)
    if (
        summary is not None
        and summary.get("complete") is True
        and summary.get("plan_hash") == plan_hash
        and (folder / "runs.csv").is_file()
    ):
        return summary
    return None

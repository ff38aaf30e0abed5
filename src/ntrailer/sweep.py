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
* **failed** (``status``) when its state stopped being finite: its row then has the
  reason in ``failure``, empty numbers, and counts as neither converged, clean nor
  docked.
"""

from __future__ import annotations

import csv
import io
import itertools
import json
import math
import os
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .config import RunConfig
from .errors import InputError
from .files import atomic_write
from .outputs import Outputs

__all__ = [
    "COLOR_BY",
    "Sweep",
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
            from .vehicle import Vehicle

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
    from .slip import SlipProfile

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
    from .batch import _check

    _check([sweep.config(0)])
    return sweep


Chunk = tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]
"""What a chunk of runs gives back: metrics rows, largest ``|β_i|``, final and initial states."""


def _run_chunk(
    base: dict[str, Any], columns: Sequence[str], rows: list[list[float]], threads: int | None
) -> Chunk:
    """Simulate one chunk of a sweep (a Dask task, or a local step)."""
    from .batch import simulate_batch

    sweep = Sweep(RunConfig.from_mapping(base), tuple(columns), np.array(rows, dtype=float))
    configs = [sweep.config(i) for i in range(len(rows))]
    out = simulate_batch(configs, threads=threads)
    initial = np.array([c.initial for c in configs], dtype=float).reshape(out.final_state.shape)
    return out.metrics, out.max_joint_angles, out.final_state, initial


def check_scheduler(address: str) -> None:
    """Refuse a Dask scheduler address that cannot name one (before any work).

    Parameters
    ----------
    address : str
        e.g. ``tcp://host:8786``; without ``scheme://`` Dask assumes ``tcp``.

    Raises
    ------
    InputError
        Dask distributed is not installed, or the address is malformed or has an
        unknown scheme.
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


def run_sweep(
    sweep: Sweep,
    out: str | Path,
    workers: int | None = None,
    chunk: int = 256,
    scheduler: str | None = None,
    progress: bool = True,
    color_by: str | None = None,
) -> dict[str, Any]:
    """Run a planned sweep and write ``runs.csv``, ``summary.json`` and ``roa.png`` in ``out``.

    Parameters
    ----------
    sweep : Sweep
    out : path
        Output folder (created).
    workers : int, optional
        Threads of the local batch engine, or processes of a physics sweep (``plant =
        "mujoco"``; default: all cores).
    chunk : int
        Runs per batch (and per Dask task).
    scheduler : str, optional
        Address of a Dask distributed scheduler; the chunks run there.
    progress : bool
        Show a progress bar with an ETA.
    color_by : {"settling", "docked"}, optional
        What ``roa.png`` colours the starts by (:data:`COLOR_BY`); default ``"docked"``
        for ``strategy = "dock"``, else ``"settling"``.

    Returns
    -------
    dict
        The summary written to ``summary.json``.

    Raises
    ------
    InputError
        A bad ``chunk``, ``workers``, ``color_by`` or scheduler, a base run with a
        Python callable, or an output folder that cannot be written (before any work).
    """
    from tqdm import tqdm

    color_by = check_color_by(color_by, sweep.base)
    if chunk < 1:
        raise InputError(f"--chunk {chunk} must be >= 1")
    if workers is not None and workers < 1:
        raise InputError(f"--workers {workers} must be >= 1")
    base = sweep.base.to_dict()
    if any(isinstance(v, str) and v.startswith("callable:") for v in base.values()):
        raise InputError("a sweep cannot use Python callables")
    if scheduler is not None:
        check_scheduler(scheduler)
    with Outputs() as outputs:
        folder = outputs.folder("--out", out)  # checked before any work
        runs = len(sweep.rows)
        starts = list(range(0, runs, chunk))
        pieces = [sweep.rows[s : s + chunk].tolist() for s in starts]
        parts: list[Chunk | None] = [None] * len(pieces)
        physics = sweep.base.plant == "mujoco"
        if physics:
            if scheduler is not None:
                raise InputError("--scheduler runs the kinematic engine only; drop --plant mujoco")
            from .physics import require_mujoco

            require_mujoco()
            pieces = [[r] for r in sweep.rows.tolist()]  # one physics run per task
            parts = [None] * len(pieces)
        elif scheduler is None:
            from .batch import simulate_batch

            simulate_batch([sweep.config(0).replace(duration=sweep.base.dt)], threads=1)  # compile
        t0 = time.perf_counter()
        bar = tqdm(total=runs, desc="sweep", unit="run", disable=not progress, smoothing=0.1)
        try:
            if physics:
                _run_physics(base, sweep.columns, pieces, parts, bar, workers)
            elif scheduler is None:
                for i, rows in enumerate(pieces):
                    parts[i] = _run_chunk(base, sweep.columns, rows, workers)
                    bar.update(len(rows))
            else:
                _run_on_dask(scheduler, base, sweep.columns, pieces, parts, bar)
        finally:
            bar.close()
        elapsed = time.perf_counter() - t0
        done = [p for p in parts if p is not None]
        M = np.concatenate([p[0] for p in done])
        Bm = np.concatenate([p[1] for p in done])
        final = np.concatenate([p[2] for p in done])
        initial = np.concatenate([p[3] for p in done])
        table = _table(sweep, M, Bm, final, initial)
        summary = _summary(sweep, table, elapsed, scheduler)
        staging = outputs.stage_folder(folder)
        atomic_write(staging / "runs.csv", lambda f: f.write(_csv(table)))
        atomic_write(
            staging / "summary.json", lambda f: json.dump(summary, f, indent=1, allow_nan=False)
        )
        from .figures.roa import roa_figure
        from .plot import save_figure

        save_figure(roa_figure(sweep, table, color_by=color_by), staging / "roa.png")
        outputs.commit()
    return summary


def _physics_chunk(base: dict[str, Any], columns: Sequence[str], rows: list[list[float]]) -> Chunk:
    """Simulate runs of a sweep on the physics plant, one after the other (a process's task)."""
    from .physics import MujocoPlant
    from .simulate import plant_loop

    sweep = Sweep(RunConfig.from_mapping(base), tuple(columns), np.array(rows, dtype=float))
    out = []
    for i in range(len(rows)):
        config = sweep.config(i)
        out.append(plant_loop(config, MujocoPlant.from_config(config)))
    initial = np.array([sweep.config(i).initial for i in range(len(rows))], dtype=float)
    return (
        np.array([o["row"] for o in out]),
        np.array([o["max_beta"] for o in out]).reshape(len(rows), -1),
        np.array([o["final"] for o in out]),
        initial,
    )


def _run_physics(
    base: dict[str, Any],
    columns: Sequence[str],
    pieces: list[list[list[float]]],
    parts: list[Chunk | None],
    bar: Any,
    workers: int | None,
) -> None:
    """Run physics chunks in ``workers`` processes (default: every core), in order of the plan.

    MuJoCo steps one model on one core, so a physics sweep spreads its runs over
    processes (spawned: no fork of a threaded parent), each task one run.
    """
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor

    n = workers or os.cpu_count() or 1
    if n == 1 or len(pieces) == 1:
        for i, rows in enumerate(pieces):
            parts[i] = _physics_chunk(base, columns, rows)
            bar.update(len(rows))
        return
    ctx = multiprocessing.get_context("spawn")
    with ProcessPoolExecutor(max_workers=n, mp_context=ctx) as pool:
        futures = {
            pool.submit(_physics_chunk, base, columns, rows): i for i, rows in enumerate(pieces)
        }
        from concurrent.futures import as_completed

        for fut in as_completed(futures):
            i = futures[fut]
            parts[i] = fut.result()
            bar.update(len(pieces[i]))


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
    pieces: Sequence[list[list[float]]],
    parts: list[Any],
    bar: Any,
) -> None:
    """Run the chunks on a Dask cluster, filling ``parts`` in place."""
    try:
        from distributed import Client, as_completed
    except ImportError:
        raise InputError(_NEEDS_DASK) from None
    try:
        client = Client(scheduler, timeout="10s")
    except (OSError, TimeoutError, ValueError, TypeError) as exc:
        raise InputError(f"--scheduler {scheduler!r}: cannot connect ({exc})") from None
    try:
        futures = {
            client.submit(_run_chunk, base, columns, rows, 1, pure=False): i
            for i, rows in enumerate(pieces)
        }
        for fut in as_completed(futures):
            i = futures[fut]
            parts[i] = fut.result()
            bar.update(len(pieces[i]))
    finally:
        client.close()


FAILED_STATE = "the state stopped being finite"
FAILED_DIVERGED = "the state diverged (|q_i| > 1e9)"
_NEEDS_DASK = "--scheduler needs Dask distributed: pip install 'ntrailer[dask]'"


def _final_max_beta(final: np.ndarray, initial: np.ndarray) -> np.ndarray:
    """Largest final ``|β_i|`` of every run (rad), tracked from its start as the summary's.

    Row by row :func:`ntrailer.metrics.final_joint_angles`: ``β_i = θ_{i-1} - θ_i`` minus
    the multiple of 2π that puts ``β_i(0)`` in ``(-π, π]``; 0 for n = 0, NaN for a
    state that is not finite.
    """
    from .metrics import final_joint_angles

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
    from .batch import METRICS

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
        why = FAILED_DIVERGED if code[k] == 3 else FAILED_STATE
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


def _summary(
    sweep: Sweep, t: Mapping[str, np.ndarray], elapsed: float, scheduler: str | None
) -> dict[str, Any]:
    runs = len(t["run"])
    conv, clean, jack, docked = t["converged"], t["clean"], t["jackknife"], t["docked"]
    failed = t["status"] == "failed"
    K = sweep.base.samples
    return {
        "schema": "ntrailer.sweep/1",
        "base": sweep.base.to_dict(),
        "varied": {
            c: sorted(set(sweep.rows[:, j].tolist()))[:1000] for j, c in enumerate(sweep.columns)
        },
        "runs": runs,
        "counts": {
            "converged": int(conv.sum()),
            "not_converged": int((~conv & ~failed).sum()),
            "jackknifed": int(jack.sum()),
            "clean": int(clean.sum()),
            "converged_but_folded": int((conv & jack).sum()),
            "failed": int(failed.sum()),
            "docked": int(docked.sum()),
            "docked_but_folded": int((docked & jack).sum()),
        },
        "failures": {
            str(reason): int(sum(str(f).startswith(reason) for f in t["failure"][failed]))
            for reason in (FAILED_STATE, FAILED_DIVERGED)
            if any(str(f).startswith(reason) for f in t["failure"][failed])
        },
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
        "elapsed_s": elapsed,
        "vehicle_steps_per_s": runs * K / elapsed if elapsed > 0 else None,
        "scheduler": scheduler,
    }

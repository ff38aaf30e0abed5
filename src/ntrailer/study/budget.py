"""The resource budget of a command: memory, disk and work, estimated and checked first.

Every command that simulates builds a :class:`Budget` from its validated configs and
its outputs, and calls :meth:`Budget.check` before it allocates anything large or
starts any work. A budget refuses, with one line that names the figure, the limit and
the way out (a :class:`BudgetError`, so exit status 2 on the command line):

* **memory** beyond :data:`MEMORY_SHARE` of the memory available now
  (:func:`available_memory`): never lifted, since running out of memory can take the
  machine down with it;
* **disk** beyond the free space of an output's folder: never lifted;
* **work** beyond :data:`MAX_WORK` unit-steps, **frames** of an animation beyond
  :data:`MAX_FRAMES` and **runs** of a sweep beyond :data:`MAX_RUNS`: lifted by
  ``--force``.

A *unit-step* is one RK4 step of one unit (the tractor or a trailer): a run costs
``samples x substeps x (n + 1)`` of them, a sweep that times its runs.

The estimates are deliberately simple upper bounds, per sample or per run, measured on
the code as it is (``docs/limits.md`` gives the measurements); they do not need to be
exact, only to refuse, in well under a second, what could never finish or fit.

Why one module, over 800 lines: every command's estimates (memory, disk, work) are upper
bounds measured on the same code and checked in the same way, so they are read and kept
up to date together; over a third of it is documentation of the measurements.
"""

from __future__ import annotations

import os
import re
import shutil
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..errors import InputError

__all__ = [
    "MAX_FRAMES",
    "MAX_RUNS",
    "MAX_WORK",
    "MEMORY_ENV",
    "MEMORY_SHARE",
    "WORK_RATE",
    "Budget",
    "BudgetError",
    "available_memory",
    "format_bytes",
]

MEMORY_SHARE = 0.5
"""The share of the available memory that one command may plan to use."""

MAX_WORK = 10**10
"""Unit-steps (samples x substeps x units x runs) one command may do without ``--force``.

About 8 minutes at :data:`WORK_RATE`, longer on a busy machine.
"""

WORK_RATE = 2 * 10**7
"""Unit-steps per second of the compiled engine on two cores, for the messages: 5 million
vehicle-steps per second at n = 3 (``docs/performance.md``)."""

MAX_FRAMES = 5000
"""Frames one animation may have without ``--force`` (200 s of film at 25 fps)."""

MAX_RUNS = 1_000_000
"""Runs one sweep may have without ``--force`` (planning alone costs about 0.2 ms a run)."""

MEMORY_ENV = "NTRAILER_MEMORY"
"""Environment variable that lowers the memory the budget sees (e.g. ``4G``); never raises it."""

# Bytes per number, measured with tracemalloc on n = 3 runs (docs/limits.md).
RECORD_BYTES = 24  # the engine's record (float64), then the Result's copies: 16 measured
JSON_MEMORY_BYTES = 64  # Result.to_dict: nested lists of Python floats
SWEEP_METRICS = 15  # the batch engine's metrics per run (ntrailer.engine.metrics.METRICS)
CHUNK_FILE_BYTES = 4096  # a checkpoint file's own overhead (its npz headers, measured ~2.5k)
JSON_DISK_BYTES = 20  # JSON text (about 17 measured)
NPZ_BYTES = 8  # float64, written array by array
PLOT_BYTES = 40  # per plotted point: the data, matplotlib's paths, the rendering
PLOT_FIXED = 10_000_000  # a figure, its fonts and the PNG buffer
FROM_FILE_FACTOR = 5  # json.load then arrays: about 4.6 times the file's size (measured)
SWEEP_RUN_BYTES = 400  # planning one run (about 210) and drawing it on roa.png (about 125)
SWEEP_NUMBER_BYTES = 48  # one number of runs.csv: the table, the CSV text, the summary
SWEEP_CONFIG_BYTES = 8000  # one RunConfig of the chunk being simulated
RESULT_BYTES = 16  # a finished Result kept in memory: its arrays and one copy in transit
GIF_FRAME_EXTRA = 10_000  # a GIF frame beyond its width x height palette bytes
PROCESS_BYTES = 150_000_000  # one worker process of `reproduce` (Python, numpy, ntrailer)

_UNITS = (("TB", 1e12), ("GB", 1e9), ("MB", 1e6), ("kB", 1e3))


class BudgetError(InputError):
    """A command would not fit the machine or would run past a cap (exit status 2)."""


def format_bytes(n: float) -> str:
    """A byte count in decimal units, e.g. ``"1.5 GB"``.

    Parameters
    ----------
    n : float
        Bytes.

    Returns
    -------
    str
    """
    for unit, size in _UNITS:
        if n >= size:
            return f"{n / size:.3g} {unit}"
    return f"{int(n)} B"


def _count(n: float) -> str:
    return f"{n:,.0f}" if n < 1e15 else f"{n:.3g}"


def _work_text(config: Any) -> str:
    if _physics(config):
        steps = physics_steps(config)
        return (
            f"{_count(config.samples)} samples x {_count(steps)} physics "
            f"step{'s' if steps != 1 else ''} x {_count(config.vehicle.n + 1)} units on MuJoCo"
        )
    sub = config.substeps
    return (
        f"{_count(config.samples)} samples x {_count(sub)} substep{'s' if sub != 1 else ''}"
        f" x {_count(config.vehicle.n + 1)} units"
    )


def _duration(work: float) -> str:
    seconds = work / WORK_RATE
    for unit, size in (("days", 86400.0), ("h", 3600.0), ("min", 60.0)):
        if seconds >= 2 * size:
            return f"about {seconds / size:.3g} {unit}"
    return f"about {seconds:.2g} s"


def _ways(ways: Sequence[str]) -> str:
    ways = list(dict.fromkeys(ways))
    if not ways:
        return ""
    if len(ways) == 1:
        return ways[0]
    return ", ".join(ways[:-1]) + " or " + ways[-1]


def _parse_size(text: str) -> int | None:
    m = re.fullmatch(r"\s*([0-9.]+(?:[eE][+-]?[0-9]+)?)\s*([kKmMgGtT]?)i?[bB]?\s*", text)
    if not m:
        return None
    try:
        value = float(m.group(1))
    except ValueError:
        return None
    scale = {"": 1, "k": 2**10, "m": 2**20, "g": 2**30, "t": 2**40}[m.group(2).lower()]
    return int(value * scale)


def _read_int(path: str) -> int | None:
    try:
        text = Path(path).read_text().strip()
    except (OSError, ValueError):
        return None
    return int(text) if text.isdigit() else None


def _meminfo() -> int | None:
    try:
        with open("/proc/meminfo", encoding="ascii") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        return None
    return None


def _cgroup() -> int | None:
    """What the memory cgroup of this process still allows, if it sets a limit."""
    for limit_file, usage_file, stat_file in (
        ("/sys/fs/cgroup/memory.max", "/sys/fs/cgroup/memory.current", "memory.stat"),
        (
            "/sys/fs/cgroup/memory/memory.limit_in_bytes",
            "/sys/fs/cgroup/memory/memory.usage_in_bytes",
            "memory.stat",
        ),
    ):
        limit, usage = _read_int(limit_file), _read_int(usage_file)
        if limit is None or usage is None or limit >= 2**60:
            continue
        reclaimable = 0
        try:
            stat = Path(limit_file).with_name(stat_file).read_text()
            for line in stat.splitlines():
                key, _, value = line.partition(" ")
                if key in ("inactive_file", "total_inactive_file") and value.isdigit():
                    reclaimable = int(value)
        except OSError:
            pass
        return max(0, limit - usage + reclaimable)
    return None


def _sysconf() -> int | None:
    try:
        pages, size = os.sysconf("SC_AVPHYS_PAGES"), os.sysconf("SC_PAGE_SIZE")
    except (AttributeError, ValueError, OSError):
        return None
    return pages * size if pages > 0 and size > 0 else None


def available_memory() -> int | None:
    """The memory (bytes) available to this process now, or None if it cannot be told.

    The smallest of: ``MemAvailable`` of ``/proc/meminfo`` (else the free pages of
    ``os.sysconf``), what a memory cgroup's limit still allows, and the environment
    variable :data:`MEMORY_ENV` (e.g. ``NTRAILER_MEMORY=4G``), which can only lower it.

    Returns
    -------
    int or None
    """
    found = [v for v in (_meminfo(), _cgroup()) if v is not None]
    if not found:
        found = [v for v in (_sysconf(),) if v is not None]
    env = os.environ.get(MEMORY_ENV)
    if env:
        size = _parse_size(env)
        if size is None:
            raise InputError(f"{MEMORY_ENV} = {env!r}: give a size such as 4G or 512M")
        found.append(size)
    return min(found) if found else None


def _free_disk(path: Path) -> tuple[Path, int] | None:
    """The nearest existing folder at or above ``path`` and its free bytes."""
    p = path.absolute()
    while not p.exists() and p != p.parent:
        p = p.parent
    try:
        return p, shutil.disk_usage(p).free
    except OSError:
        return None


@dataclass(frozen=True)
class _Item:
    name: str
    amount: float
    ways: tuple[str, ...]


def run_ways(config: Any) -> list[str]:
    """The usual ways to make a run smaller: shorter, coarser, fewer trailers.

    Parameters
    ----------
    config : RunConfig

    Returns
    -------
    list of str
    """
    # on the physics plant a larger dt takes as many MuJoCo steps (physics_steps)
    ways = ["a shorter --duration"]
    if not _physics(config):
        ways.append("a larger --dt")
    if config.vehicle.n > 30:
        ways.append("fewer --trailers")
    return ways


RECORD_WAY = "a larger --record-stride"
"""The way out of a recording too large: record every K-th sample (``--record-stride K``)."""


def recorded_samples(config: Any) -> int:
    """The record rows of a run: :func:`~ntrailer.config.run.recorded_rows` (samples, stride)."""
    from ..config.run import recorded_rows

    return recorded_rows(config.samples, config.record_stride)


@dataclass
class Budget:
    """What one command will need; :meth:`check` refuses it before any work.

    Parameters
    ----------
    what : str
        What is budgeted, for the messages (``"this run"``).

    Attributes
    ----------
    memory : list
        Parts of the peak memory (bytes), each with its ways out.
    disk : dict
        Output folder -> parts of what will be written there (bytes).
    work : list
        Parts of the work (unit-steps).
    counts : list
        ``(name, value, cap, ways)`` of the capped counts (frames, runs).
    """

    what: str
    memory: list[_Item] = field(default_factory=list)
    disk: dict[Path, list[_Item]] = field(default_factory=dict)
    work: list[_Item] = field(default_factory=list)
    counts: list[tuple[str, int, int, tuple[str, ...]]] = field(default_factory=list)

    # -- adding parts -------------------------------------------------------------

    def add_memory(self, name: str, amount: float, ways: Iterable[str] = ()) -> None:
        """Add a part of the peak memory, in bytes."""
        self.memory.append(_Item(name, float(amount), tuple(ways)))

    def add_disk(self, folder: Path, name: str, amount: float, ways: Iterable[str] = ()) -> None:
        """Add bytes that will be written in ``folder``."""
        self.disk.setdefault(Path(folder), []).append(_Item(name, float(amount), tuple(ways)))

    def add_work(self, name: str, amount: float, ways: Iterable[str] = ()) -> None:
        """Add unit-steps of work."""
        self.work.append(_Item(name, float(amount), tuple(ways)))

    def add_count(self, name: str, value: int, cap: int, ways: Iterable[str] = ()) -> None:
        """Add a count (frames, runs) that ``--force`` may take past its cap."""
        self.counts.append((name, int(value), int(cap), tuple(ways)))

    def add_run(
        self,
        config: Any,
        *,
        runs: int = 1,
        kept: int | None = None,
        ways: Sequence[str] | None = None,
    ) -> None:
        """Add the work of ``runs`` single runs of ``config`` and the memory of ``kept``.

        Parameters
        ----------
        config : RunConfig
        runs : int
            How many times it runs.
        kept : int, optional
            How many of the recorded runs are in memory at once (default ``runs``).
        ways : sequence of str, optional
            Ways out (default :func:`run_ways`); the recording's also name a larger
            ``--record-stride`` (the run records every ``record_stride``-th sample).
        """
        ways = list(run_ways(config) if ways is None else ways)
        K = recorded_samples(config)
        kept = runs if kept is None else kept
        numbers = recorded_numbers(config)
        self.add_memory(
            f"recording {_count(K)} samples of {_count(numbers)} numbers"
            + (f" for {kept} runs" if kept > 1 else ""),
            kept * K * numbers * RECORD_BYTES,
            [*ways, RECORD_WAY],
        )
        self.add_work(
            _work_text(config) + (f" x {runs} runs" if runs > 1 else ""),
            runs * work(config),
            [*ways, "fewer --substeps"] if config.substeps > 1 else ways,
        )

    # -- checking -----------------------------------------------------------------

    def check(self, force: bool = False, available: int | None = None) -> None:
        """Refuse what would not fit, or would run past a cap without ``force``.

        Parameters
        ----------
        force : bool
            Lift the caps on work, frames and runs (never the memory or disk check).
        available : int, optional
            Available memory in bytes (default :func:`available_memory`).

        Raises
        ------
        BudgetError
            One line naming the figure, the limit and the ways out.
        """
        self._check_memory(available_memory() if available is None else available)
        self._check_disk()
        if force:
            return
        for name, value, cap, ways in self.counts:
            if value > cap:
                raise BudgetError(
                    f"{name} = {_count(value)} is more than the cap of {_count(cap)}; "
                    f"use {_ways([*ways, '--force to go past the cap'])}"
                )
        total = sum(i.amount for i in self.work)
        if total > MAX_WORK:
            big = max(self.work, key=lambda i: i.amount)
            raise BudgetError(
                f"the work is {total:.3g} unit-steps ({big.name}; {_duration(total)} at "
                f"{WORK_RATE / 1e6:g} M unit-steps/s), past the cap of {MAX_WORK:.0e}; "
                f"use {_ways([*big.ways, '--force to run it anyway'])}"
            )

    def _check_memory(self, available: int | None) -> None:
        total = sum(i.amount for i in self.memory)
        if available is None or not self.memory:
            return
        allowed = MEMORY_SHARE * available
        if total <= allowed:
            return
        big = max(self.memory, key=lambda i: i.amount)
        share = "half" if MEMORY_SHARE == 0.5 else f"{MEMORY_SHARE:.0%}"
        way = f"; use {_ways(big.ways)}" if big.ways else ""
        raise BudgetError(
            f"{self.what} needs about {format_bytes(total)} of memory ({big.name}: "
            f"{format_bytes(big.amount)}), more than the {format_bytes(allowed)} it may use "
            f"({share} of the {format_bytes(available)} available){way}"
        )

    def _check_disk(self) -> None:
        for folder, items in self.disk.items():
            total = sum(i.amount for i in items)
            free = _free_disk(folder)
            if free is None or total <= free[1]:
                continue
            big = max(items, key=lambda i: i.amount)
            way = f"; use {_ways(big.ways)}" if big.ways else ""
            raise BudgetError(
                f"the outputs need about {format_bytes(total)} of disk in {str(free[0])!r} "
                f"({big.name}: {format_bytes(big.amount)}), more than the "
                f"{format_bytes(free[1])} free there{way}"
            )


# -- per-sample and per-run figures -----------------------------------------------


def recorded_numbers(config: Any) -> int:
    """Numbers a single run records per sample.

    The state (``n + 3``), the measured state and the noise (each ``n + 3``, when on)
    and seven velocity pairs (input, command, slip, estimates, ...).

    Parameters
    ----------
    config : RunConfig

    Returns
    -------
    int
    """
    n = config.vehicle.n
    copies = 1 + (1 if config.noisy else 0) + (1 if tuple(config.noise) != (0.0, 0.0) else 0)
    return (n + 3) * copies + 2 * 7


def json_numbers(config: Any) -> int:
    """Numbers per sample in the JSON result (``docs/result-schema.md``).

    Parameters
    ----------
    config : RunConfig

    Returns
    -------
    int
    """
    n = config.vehicle.n
    drives = (config.track is not None) + (config.wheelbase is not None)
    numbers = 1 + (n + 3) + 2 * (n + 1) + 7 * 2 + 1 + 2 * drives
    if config.noisy:
        numbers += n + 3
    return numbers


def npz_numbers(config: Any) -> int:
    """Numbers per sample in the NPZ result: the recorded arrays and the times.

    Parameters
    ----------
    config : RunConfig

    Returns
    -------
    int
    """
    n = config.vehicle.n
    return 1 + (n + 3) * (2 if config.noisy else 1) + 7 * 2


def plot_points(config: Any) -> int:
    """Points per sample drawn by ``simulate --plot``: axle paths, errors, V, joints.

    Parameters
    ----------
    config : RunConfig

    Returns
    -------
    int
    """
    return 3 * config.vehicle.n + 5


PHYSICS_UNIT_STEP = 100
"""Unit-steps of the engine that one unit's share of a MuJoCo step costs (``plant =
"mujoco"``): measured at 94-131 per unit for n = 3..10, interleaved with the engine on the
same loaded machine (``docs/limits.md``)."""
PHYSICS_FIXED_UNITS = 3
"""A MuJoCo step's fixed cost (the Python loop, the slip measurement), in units."""
PHYSICS_TIMESTEP = 0.001
"""The physics step (s) of a run's plant (:attr:`ntrailer.plants.mujoco.PhysicsParams.timestep`)."""


def _physics(config: Any) -> bool:
    return getattr(config, "plant", "kinematic") == "mujoco"


def physics_steps(config: Any) -> int:
    """MuJoCo steps per sample of a physics run: ``dt / timestep`` (at least 1)."""
    return max(1, round(float(config.dt) / PHYSICS_TIMESTEP))


def work(config: Any) -> int:
    """Unit-steps of one run: ``samples x substeps x (n + 1)``.

    On the physics plant, ``samples x (dt / timestep) x (n + 1 + PHYSICS_FIXED_UNITS) x
    PHYSICS_UNIT_STEP``: MuJoCo's steps, in the engine's unit-steps of the same wall time.

    Parameters
    ----------
    config : RunConfig

    Returns
    -------
    int
    """
    if _physics(config):
        units = config.vehicle.n + 1 + PHYSICS_FIXED_UNITS
        return int(config.samples) * physics_steps(config) * units * PHYSICS_UNIT_STEP
    return int(config.samples) * int(config.substeps) * (config.vehicle.n + 1)


def frame_count(samples: int, dt: float, fps: float, stride: int | None) -> int:
    """Frames of an animation of ``samples`` samples (:func:`~.animate.frame_indices`).

    Parameters
    ----------
    samples : int
        ``K``: the run has ``K + 1`` sample times.
    dt : float
        Sample time (s).
    fps : float
        Frames per second.
    stride : int, optional
        Samples per frame; default real time.

    Returns
    -------
    int
    """
    if stride is None:
        stride = max(1, round(1.0 / (fps * dt)))
    return samples // stride + 1 + (1 if samples % stride else 0)


def frame_size(dpi: int) -> tuple[int, int]:
    """Pixels ``(width, height)`` of an animation frame (8 x 6.5 in).

    Parameters
    ----------
    dpi : int

    Returns
    -------
    tuple of int
    """
    return round(8.0 * dpi), round(6.5 * dpi)


# -- the budgets of the commands --------------------------------------------------


def _folder(path: Path) -> Path:
    return path.parent if str(path.parent) else Path(".")


def for_run(
    config: Any,
    *,
    json: Path | None = None,
    plot: Path | None = None,
    npz: Path | None = None,
    what: str = "this run",
) -> Budget:
    """The budget of one single run and the outputs written from its result.

    Parameters
    ----------
    config : RunConfig
    json, plot, npz : Path, optional
        The outputs of ``simulate`` (``--json``, ``--plot``, ``--npz``).
    what : str
        For the messages. The run records every ``record_stride``-th sample: the
        recording and the outputs are that many times smaller (the work is not).

    Returns
    -------
    Budget
    """
    b = Budget(what)
    b.add_run(config)
    K = recorded_samples(config)
    ways = [*run_ways(config), RECORD_WAY]
    if json is not None:
        numbers = K * json_numbers(config)
        json_ways = ["--npz instead of --json", *ways]
        b.add_memory("the JSON result", numbers * JSON_MEMORY_BYTES, json_ways)
        b.add_disk(_folder(json), "the JSON result", numbers * JSON_DISK_BYTES, json_ways)
    if plot is not None:
        points = K * plot_points(config)
        b.add_memory("the plot", points * PLOT_BYTES + PLOT_FIXED, [*ways, "no --plot"])
    if npz is not None:
        b.add_disk(_folder(npz), "the NPZ result", K * npz_numbers(config) * NPZ_BYTES, ways)
    return b


def add_animation(
    b: Budget, samples: int, dt: float, fps: float, stride: int | None, dpi: int, gif: bool
) -> int:
    """Add the frames of an animation to ``b``; return their number.

    Parameters
    ----------
    b : Budget
    samples : int
        ``K`` of the run animated.
    dt, fps : float
    stride : int, optional
    dpi : int
    gif : bool
        A GIF keeps every frame in memory until written; an MP4 streams them.

    Returns
    -------
    int
    """
    frames = frame_count(samples, dt, fps, stride)
    ways = ["a larger --stride", "a lower --fps", "a shorter run"]
    b.add_count("the animation's frames", frames, MAX_FRAMES, ways)
    if gif:
        w, h = frame_size(dpi)
        b.add_memory(
            f"{_count(frames)} GIF frames of {w} x {h}",
            frames * (w * h + GIF_FRAME_EXTRA),
            [*ways, "a lower --dpi", "an .mp4"],
        )
    return frames


def for_from_file(path: Path, what: str = "reading the result") -> Budget:
    """The budget of reading a saved result (before it is read).

    Parameters
    ----------
    path : Path
        A ``.json`` or ``.npz`` result (a missing file adds nothing).
    what : str
        For the messages.

    Returns
    -------
    Budget
    """
    b = Budget(what)
    try:
        size = path.stat().st_size
    except OSError:
        return b
    factor = FROM_FILE_FACTOR if path.suffix.lower() != ".npz" else 2
    b.add_memory(f"reading {str(path)!r} ({format_bytes(size)})", factor * size, ["a shorter run"])
    return b


def sweep_columns(n: int, varied: int) -> int:
    """Numbers per row of ``runs.csv``: the varied columns, the outcome, ``n`` joints.

    Parameters
    ----------
    n : int
        Trailers.
    varied : int
        Columns that vary (start variables and parameters).

    Returns
    -------
    int
    """
    return varied + n + 18


def for_sweep(
    base: Any, runs: int, varied: int, chunk: int, folder: Path, what: str = "this sweep"
) -> Budget:
    """The budget of a sweep, from its size alone (before planning its runs).

    Parameters
    ----------
    base : RunConfig
        The base run (every run has its samples, substeps and trailers).
    runs : int
    varied : int
        Columns that vary.
    chunk : int
        Runs simulated at once.
    folder : Path
        The output folder.
    what : str
        For the messages.

    Returns
    -------
    Budget
    """
    b = Budget(what)
    ways = ["a coarser --grid", "fewer --samples", "fewer --param values"]
    b.add_count("the sweep's runs", runs, MAX_RUNS, ways)
    row = sweep_columns(base.vehicle.n, varied)
    b.add_memory(
        f"planning and tabulating {_count(runs)} runs",
        runs * (SWEEP_RUN_BYTES + row * SWEEP_NUMBER_BYTES),
        ways,
    )
    b.add_memory(
        f"a chunk of {_count(min(chunk, runs))} runs",
        min(chunk, runs) * (SWEEP_CONFIG_BYTES + 8 * (3 * base.vehicle.n + 20)),
        ["a smaller --chunk"],
    )
    b.add_disk(folder, "runs.csv", runs * row * JSON_DISK_BYTES, ways)
    n = base.vehicle.n
    b.add_disk(  # the checkpoints (ntrailer.study.checkpoint): binary, until runs.csv is written
        folder,
        "the sweep's checkpoints (.chunks)",
        runs * (SWEEP_METRICS + 3 * n + 6) * 8 + -(-runs // max(1, chunk)) * CHUNK_FILE_BYTES,
        ways,
    )
    b.add_work(
        f"{_count(runs)} runs x {_work_text(base)}",
        runs * work(base),
        [*ways, *run_ways(base)],
    )
    return b


def for_runs(configs: Sequence[Any], workers: int, what: str = "these runs") -> Budget:
    """The budget of many single runs in ``workers`` processes, their results all kept.

    Parameters
    ----------
    configs : sequence of RunConfig
    workers : int
    what : str
        For the messages.

    Returns
    -------
    Budget
    """
    b = Budget(what)
    if not configs:
        return b
    ways = ["scenarios with a shorter duration or a larger dt"]
    procs = max(1, min(workers, len(configs)))
    per_run = [c.samples * recorded_numbers(c) for c in configs]
    b.add_memory(
        f"the {len(configs)} results", sum(per_run) * RESULT_BYTES + PROCESS_BYTES * procs, ways
    )
    b.add_memory(
        f"recording in {procs} processes",
        procs * max(per_run) * RECORD_BYTES,
        [*ways, "fewer --workers"],
    )
    b.add_memory(
        "the figures",
        sum(c.samples * plot_points(c) for c in configs) * PLOT_BYTES + PLOT_FIXED,
        ways,
    )
    b.add_work(
        f"{len(configs)} runs of up to {_count(max(c.samples for c in configs))} samples",
        sum(work(c) for c in configs),
        ways,
    )
    return b

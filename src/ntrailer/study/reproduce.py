"""`ntrailer reproduce`: the runs behind the paper's Figs 3-10, their figures and summary.

The scenarios (the paper gives no initial conditions) are kept in a TOML file shipped
with the package, ``ntrailer/data/scenarios.toml``; a user's file of the same form
replaces it (``--scenarios FILE``). Its form:

``[common]``
    Run keys (those of :mod:`ntrailer.config.run`) shared by every run.
``[slip]``
    ``profile`` (a slip spec, default ``"paper"``) and ``estimators`` (a list of
    estimator names, default ``["none", "paper", "model"]``) for the ``slip`` set.
``[[run]]``
    One start each: ``name`` (unique), ``set`` (``positions`` for Figs 3-7,
    ``orientations`` for Fig 8, ``slip`` for Figs 9-10) and any run keys, usually
    ``initial``, overriding ``[common]``. A ``slip`` start is simulated without slip
    and then with the slip profile once per estimator.

Runs are independent and run in parallel on all cores, with a progress bar.
"""

from __future__ import annotations

import json
import os
from collections.abc import Mapping, Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, replace
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from ..config.run import KEYS, RunConfig
from ..engine.simulate import simulate
from ..errors import InputError
from ..io.files import atomic_write
from ..io.outputs import Outputs
from ..io.result import Result
from ..model.slip import ESTIMATORS
from ..viz.figures.paper import FIGURES

__all__ = ["Job", "Scenarios", "default_scenarios_path", "load_scenarios", "reproduce", "run_jobs"]

SETS = ("positions", "orientations", "slip")


def default_scenarios_path() -> Path:
    """The scenario file shipped with the package."""
    return Path(str(resources.files("ntrailer") / "data" / "scenarios.toml"))


@dataclass(frozen=True)
class Job:
    """One simulation of ``reproduce``.

    Attributes
    ----------
    label : str
        Unique, e.g. ``"P1"`` or ``"S1 slip+model"``.
    scenario : str
        The ``name`` of the start in the scenario file.
    set : str
        ``positions``, ``orientations`` or ``slip``.
    variant : str
        ``"nominal"`` (no slip) or the estimator of a slip run.
    mapping : dict
        The run keys (``[common]`` with the run's own over it).
    """

    label: str
    scenario: str
    set: str
    variant: str
    mapping: Mapping[str, Any]


@dataclass(frozen=True)
class Scenarios:
    """A parsed and validated scenario file: the jobs to run, in order."""

    path: str
    jobs: tuple[Job, ...]


def _fail(path: Path, message: str) -> InputError:
    return InputError(f"scenarios file {str(path)!r}: {message}")


def load_scenarios(path: str | Path | None = None) -> Scenarios:
    """Read and check a scenario file (default: the shipped one).

    Every run is validated as a :class:`~ntrailer.config.run.RunConfig` here, before any
    simulation starts.

    Raises
    ------
    ValueError
        One line naming the file and the bad entry: a missing file, a parse error, an
        unknown key, an unknown set, a duplicate name, or a bad run value.
    """
    p = Path(path) if path is not None else default_scenarios_path()
    if not p.is_file():
        raise InputError(f"scenarios file {str(p)!r} does not exist")
    import tomllib

    try:
        data = tomllib.loads(p.read_text(encoding="utf-8-sig"))
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise _fail(p, f"does not parse: {exc}") from None
    except OSError as exc:
        raise _fail(p, f"cannot be read: {exc.strerror or exc}") from None
    for key in data:
        if key not in ("common", "slip", "run"):
            raise _fail(p, f"unknown key {key!r}; use [common], [slip] and [[run]]")
    common = data.get("common", {})
    if not isinstance(common, dict):
        raise _fail(p, "[common] must be a table of run keys")
    for key in common:
        if key not in KEYS:
            raise _fail(p, f"[common]: unknown key {key!r}; known keys: {', '.join(KEYS)}")
    slip = data.get("slip", {})
    if not isinstance(slip, dict):
        raise _fail(p, "[slip] must be a table")
    for key in slip:
        if key not in ("profile", "estimators"):
            raise _fail(p, f"[slip]: unknown key {key!r}; use profile and estimators")
    profile = slip.get("profile", "paper")
    estimators = slip.get("estimators", list(ESTIMATORS))
    if not isinstance(profile, str):
        raise _fail(p, f"[slip]: profile = {profile!r} must be a slip spec string")
    if not isinstance(estimators, list) or not estimators:
        raise _fail(p, f"[slip]: estimators = {estimators!r} must be a non-empty list")
    for est in estimators:
        if est not in ESTIMATORS:
            raise _fail(p, f"[slip]: unknown estimator {est!r}; use {', '.join(ESTIMATORS)}")
    runs = data.get("run", [])
    if not isinstance(runs, list) or not runs:
        raise _fail(p, "needs at least one [[run]]")
    jobs: list[Job] = []
    names: set[str] = set()
    for i, run in enumerate(runs, start=1):
        if not isinstance(run, dict):
            raise _fail(p, f"run {i} = {run!r} must be a table ([[run]] with keys)")
        name = run.get("name", f"run{i}")
        where = f"run {name!r}"
        if not isinstance(name, str) or not name:
            raise _fail(p, f"run {i}: name = {name!r} must be a non-empty string")
        if name in names:
            raise _fail(p, f"{where}: the name is used twice")
        names.add(name)
        set_ = run.get("set")
        if set_ not in SETS:
            raise _fail(p, f"{where}: set = {set_!r}; use one of {', '.join(SETS)}")
        own = {k: v for k, v in run.items() if k not in ("name", "set")}
        for key in own:
            if key not in KEYS:
                raise _fail(
                    p, f"{where}: unknown key {key!r}; known keys: name, set, {', '.join(KEYS)}"
                )
        mapping = {**common, **own}
        variants: list[tuple[str, str, dict[str, Any]]] = [(name, "nominal", mapping)]
        if set_ == "slip":
            base = {**mapping, "slip": "none", "estimator": "none"}
            variants = [(f"{name} no slip", "nominal", base)] + [
                (f"{name} slip+{est}", est, {**mapping, "slip": profile, "estimator": est})
                for est in estimators
            ]
        for label, variant, m in variants:
            try:
                RunConfig.from_mapping(m)
            except ValueError as exc:
                raise _fail(p, f"{where}: {exc}") from None
            jobs.append(Job(label, name, set_, variant, m))
    shown = "ntrailer/data/scenarios.toml (shipped)" if path is None else str(p)
    return Scenarios(shown, tuple(jobs))


def _simulate_mapping(mapping: Mapping[str, Any]) -> Result:
    return simulate(RunConfig.from_mapping(mapping))


def run_jobs(
    jobs: Sequence[Job], workers: int | None = None, progress: bool = True
) -> list[Result]:
    """Simulate every job, in parallel over ``workers`` processes (default: all cores).

    Returns the results in the order of ``jobs``.
    """
    from tqdm import tqdm

    if workers is None:
        workers = os.cpu_count() or 1
    if workers < 1:
        raise InputError(f"workers = {workers} must be >= 1")
    bar = tqdm(total=len(jobs), desc="simulating", unit="run", disable=not progress)
    results: list[Result]
    try:
        if workers == 1 or len(jobs) == 1:
            results = []
            for job in jobs:
                results.append(_simulate_mapping(job.mapping))
                bar.update()
        else:
            with ProcessPoolExecutor(max_workers=min(workers, len(jobs))) as pool:
                futures = [pool.submit(_simulate_mapping, job.mapping) for job in jobs]
                for f in futures:
                    f.add_done_callback(lambda _: bar.update())
                # unpickled arrays come back writable: rebuild to freeze them again
                results = [replace(f.result()) for f in futures]
    finally:
        bar.close()
    return results


def _row(job: Job, r: Result, nominal: Result | None) -> dict[str, Any]:
    s = r.summary
    row: dict[str, Any] = {
        "label": job.label,
        "scenario": job.scenario,
        "set": job.set,
        "slip": r.config["slip"],
        "estimator": r.config["estimator"],
        "strategy": r.config.get("strategy", "paper"),
        "phases": [dict(p) for p in r.phases],
        "initial": r.config["initial"],
        "final_position_error": s["final_position_error"],
        "final_heading_error": s["final_heading_error"],
        "settling_time": s["settling_time"],
        "max_abs_u0": s["max_abs_u0"],
        "max_abs_w0": s["max_abs_w0"],
        "max_joint_angle": s["max_joint_angle"],
        "max_joint_angles": s["max_joint_angles"],
        "jackknife": s["jackknife"],
        "max_deviation_from_slip_free": None,
        "docked": s.get("docked", False),
        "dock_time": s.get("dock_time"),
        "final_joint_angles": s.get("final_joint_angles"),
    }
    if nominal is not None and r.config["slip"] != "none":
        d = np.linalg.norm(r.state[:, :2] - nominal.state[:, :2], axis=-1)
        row["max_deviation_from_slip_free"] = float(d.max())
    return row


def summary_rows(jobs: Sequence[Job], results: Sequence[Result]) -> list[dict[str, Any]]:
    """One summary row per run; slip runs carry their largest deviation from the slip-free run."""
    nominal = {
        j.scenario: r for j, r in zip(jobs, results) if j.set == "slip" and j.variant == "nominal"
    }
    return [
        _row(j, r, nominal.get(j.scenario) if j.set == "slip" else None)
        for j, r in zip(jobs, results)
    ]


def _fmt(x: Any, spec: str) -> str:
    return "–" if x is None else format(x, spec)


def summary_markdown(rows: Sequence[Mapping[str, Any]], source: str) -> str:
    """The ``summary.md`` table; with a ``dock`` run, a column with its dock time too."""
    dock = any(r.get("strategy") == "dock" for r in rows)
    lines = [
        "# ntrailer reproduce: summary",
        "",
        f"Scenarios: `{Path(source).name}`. Errors at the end of each run; settling: first time "
        "after which the last trailer stays within 1 cm and 1° of the goal; deviation: the "
        "largest distance of the last trailer from the matching slip-free run."
        + (
            " Docked: first time after which the last trailer stays within 1 cm and 1° of "
            "the goal, every |β_i| within 1° and the tractor's input (0, 0) (– if not docked "
            "at the end)."
            if dock
            else ""
        ),
        "",
        "| run | set | slip | estimator | initial (x, y, θ_n) | final pos. err. (m) | "
        "final head. err. (rad) | settling (s) | max abs u_0 (m/s) | max abs ω_0 (rad/s) | "
        "max abs β_i (rad) | jackknife (> β_max) | max deviation (m) |"
        + (" docked (s) |" if dock else ""),
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|" + ("---|" if dock else ""),
    ]
    for r in rows:
        ini = r["initial"]
        jk = r["jackknife"]
        jk_text = "no" if jk is None else f"joint {jk['joint']} at {jk['time']:.2f} s"
        lines.append(
            f"| {r['label']} | {r['set']} | {r['slip']} | {r['estimator']} | "
            f"({ini[0]:.2f}, {ini[1]:.2f}, {ini[-1]:.2f}) | {r['final_position_error']:.2e} | "
            f"{r['final_heading_error']:.2e} | {_fmt(r['settling_time'], '.2f')} | "
            f"{r['max_abs_u0']:.3g} | {r['max_abs_w0']:.3g} | {r['max_joint_angle']:.2f} | "
            f"{jk_text} | {_fmt(r['max_deviation_from_slip_free'], '.2e')} |"
            + (f" {_fmt(r.get('dock_time'), '.2f')} |" if dock else "")
        )
    return "\n".join(lines) + "\n"


def reproduce(
    out: str | Path,
    scenarios: str | Path | None = None,
    workers: int | None = None,
    progress: bool = True,
    strategy: str | None = None,
) -> list[Path]:
    """Run every scenario, then write Figs 3-10, ``summary.md`` and ``summary.json`` in ``out``.

    ``strategy`` (``paper``, ``safe`` or ``dock``), if given, overrides the scenario file's.
    Returns the paths written.
    """
    from tqdm import tqdm

    from ..viz.figures.paper import gallery
    from ..viz.plot import save_figure

    sc = load_scenarios(scenarios)
    if strategy is not None:
        jobs = tuple(replace(j, mapping={**j.mapping, "strategy": strategy}) for j in sc.jobs)
        for j in jobs:
            RunConfig.from_mapping(j.mapping)
        sc = Scenarios(sc.path, jobs)
    with Outputs() as outputs:
        folder = outputs.folder("--out", out)  # checked before any work
        results = run_jobs(sc.jobs, workers, progress)
        rows = summary_rows(sc.jobs, results)
        staging = outputs.stage_folder(folder)
        names = []
        figures = gallery(sc.jobs, results)
        for name, fig in tqdm(
            figures, total=len(FIGURES), desc="drawing", unit="fig", disable=not progress
        ):
            save_figure(fig, staging / name)
            names.append(name)
        data = {"schema": "ntrailer.study.reproduce/1", "scenarios": sc.path, "runs": rows}
        atomic_write(
            staging / "summary.json", lambda f: json.dump(data, f, indent=1, allow_nan=False)
        )
        atomic_write(staging / "summary.md", lambda f: f.write(summary_markdown(rows, sc.path)))
        outputs.commit()
    return [Path(out) / name for name in (*names, "summary.md", "summary.json")]

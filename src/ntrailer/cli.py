"""ntrailer: simulate a tractor towing n off-axle trailers and park the last trailer.

The paper's Lyapunov-based law (eq. 16) drives the last trailer to a goal pose;
the command is mapped back to the tractor through the inverse joint matrices
(eq. 9). Wheel slip on the last trailer (eq. 3) and slip estimators (eqs. 17-21)
are included. Velocities are ordered (omega, u): angular first, then linear.
Angles are in radians, lengths in metres, times in seconds.

Why one module, over 800 lines: every command's parser, its refusals and its outputs are
one interface, generated from the key table; each command is a short function over the
library.
"""

from __future__ import annotations

import argparse
import logging
import os
import shlex
import signal
import sys
import warnings
from collections.abc import Sequence
from pathlib import Path
from typing import Any, NoReturn

from . import __version__
from ._startup import freeze_objects, skip_blas_probe
from .config.run import (
    GROUPS,
    SOURCES,
    TABLE,
    Option,
    RunConfig,
    Switch,
    list_presets,
    load_preset,
    load_toml,
    markdown_table,
)
from .engine.simulate import SimulationError, simulate
from .errors import InputError, Interrupted
from .planning.planner import PlanBudgetError

__all__ = ["add_run_arguments", "build_parser", "flag_table", "main", "resolve_run"]


class _Parser(argparse.ArgumentParser):
    """An ArgumentParser whose errors are one line on stderr and exit status 2."""

    argv: Sequence[str] = ()
    """The command line being parsed (set by :func:`main`), for "did you mean"."""

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"{self.prog}: error: {message}{self._did_you_mean(message)}\n")

    def _did_you_mean(self, message: str) -> str:
        """`` (did you mean --duration?)`` for a mistyped flag of the command given."""
        from .errors import nearest_name

        if not message.startswith("unrecognized arguments:"):
            return ""
        flags = self._flags()
        for token in message.split(":", 1)[1].split():
            name = token.split("=", 1)[0]
            if name.startswith("--") and name not in flags:
                close = nearest_name(name, flags, cutoff=0.75)
                if close:
                    return f" (did you mean {close}?)"
        return ""

    def _flags(self) -> list[str]:
        """The long flags of the command in :attr:`argv` (of every command if none)."""
        commands = [a for a in self._actions if isinstance(a, argparse._SubParsersAction)]
        parsers = [p for a in commands for p in a.choices.values()]
        for a in commands:
            chosen = next((t for t in self.argv if t in a.choices), None)
            if chosen is not None:
                parsers = [a.choices[chosen]]
        out = [o for a in self._actions for o in a.option_strings if o.startswith("--")]
        for p in parsers:
            out += [o for a in p._actions for o in a.option_strings if o.startswith("--")]
        return sorted(set(out))


class _UsageError(Exception):
    """A bad value found after parsing; reported like a parser error (exit 2)."""


def _float(flag: str, text: str) -> float:
    try:
        return float(text)
    except ValueError:
        raise _UsageError(f"{flag} {text!r} is not a number") from None


def _int(flag: str, text: str) -> int:
    try:
        return int(text)
    except ValueError:
        raise _UsageError(f"{flag} {text!r} is not an integer") from None


def _add_option(group: Any, opt: Option) -> None:
    if opt.metavar:
        group.add_argument(*opt.flags, metavar=opt.metavar, help=_help(opt.help_text()))
    else:
        group.add_argument(*opt.flags, action="store_true", help=_help(opt.help_text()))


def _help(text: str) -> str:
    return text.replace("%", "%%")


def add_run_arguments(p: argparse.ArgumentParser) -> None:
    """The flags that describe a run (shared by every command that simulates).

    One flag per key of :data:`ntrailer.config.run.TABLE`, in the key's argument group,
    after ``--preset`` and ``--config``.
    """
    groups = {gid: p.add_argument_group(title) for gid, title in GROUPS.items()}
    for opt in SOURCES:
        _add_option(groups["run"], opt)
    for key in TABLE:
        g = groups[key.group]
        if isinstance(key.kind, Switch):
            g.add_argument(
                key.flag, dest=key.name, action="store_const", const=True, help=_help(key.help())
            )
        elif getattr(key.kind, "repeat", False):
            g.add_argument(
                key.flag,
                dest=key.name,
                metavar=key.placeholder,
                action="append",
                help=_help(key.help()),
            )
        else:
            g.add_argument(key.flag, dest=key.name, metavar=key.placeholder, help=_help(key.help()))


def resolve_run(args: argparse.Namespace) -> RunConfig:
    """The validated config of a run: the preset, then the TOML file, then the flags."""
    mapping: dict[str, Any] = {}
    if getattr(args, "preset", None):
        mapping.update(load_preset(args.preset))
    if args.config:
        mapping.update(load_toml(args.config))
    for key in TABLE:
        value = getattr(args, key.name, None)
        if value is not None:
            mapping[key.name] = key.parse(value)
    return RunConfig.from_mapping(mapping, source=args.config or "config")


ROS_OUTPUTS = (
    Option(
        ("--rosbag",),
        "DIR",
        "write the run as a ROS 2 bag in MCAP storage: /tf, /joint_states, /cmd_vel, "
        "/slip, /slip_estimate, /markers, and /path, /plan when there is one (docs/ros.md; "
        "extra ros)",
    ),
    Option(
        ("--mcap",),
        "FILE.mcap",
        "write the run for Foxglove in its own schemas: the frames, a cube per unit, the "
        "goal, the paths (docs/ros.md; extra ros)",
    ),
)
"""The ROS 2 and Foxglove outputs of ``simulate`` and ``animate`` (docs/ros.md)."""

OUTPUTS = (
    Option(("--json",), "PATH", "write the result (schema ntrailer.io.result/1)"),
    Option(("--plot",), "PATH.png", "draw the paths and the vehicle"),
    Option(("--npz",), "PATH.npz", "write the result's arrays in binary (long runs)"),
    Option(
        ("--write-mjcf",),
        "FILE.xml",
        "write the physics plant's MuJoCo model of this run's vehicle and ground (opens in "
        "MuJoCo's viewer; needs no MuJoCo to write)",
    ),
    *ROS_OUTPUTS,
    Option(("-q", "--quiet"), "", "print no summary"),
)
"""The output flags of ``ntrailer simulate``."""


def _declare_ros(out: Any, args: argparse.Namespace) -> tuple[Path | None, Path | None]:
    """``--rosbag`` and ``--mcap`` checked and declared before any work (None: not asked)."""
    bag = mcap = None
    if getattr(args, "rosbag", None) is not None:
        from .io.rosbag import check_bag_folder

        bag = out.folder("--rosbag", check_bag_folder("--rosbag", args.rosbag))
    if getattr(args, "mcap", None) is not None:
        from .io.rosbag import check_mcap_library

        mcap = out.file("--mcap", args.mcap, (".mcap",))
        check_mcap_library("--mcap")
    return bag, mcap


def _budget_ros(budget: Any, n: int, rows: int, bag: Path | None, mcap: Path | None) -> None:
    """Add a bag's and an MCAP file's disk and memory to a command's budget."""
    from .io.rosbag import output_bytes

    ways = ["--record-stride K (K times fewer messages)", "a shorter --duration"]
    for path, kind, what in ((bag, "bag", "the ROS 2 bag"), (mcap, "mcap", "the MCAP file")):
        if path is not None:
            size = output_bytes(n, rows, kind)
            budget.add_disk(path.absolute().parent, what, size, ways)
            budget.add_memory(what, 3.0 * size, ways)


def _write_ros(out: Any, bag: Path | None, mcap: Path | None, result: Any, config: Any) -> None:
    """Stage the bag and the MCAP file of a result (a planned dock's plan included)."""
    from .io.scene import planned_poses

    plan = planned_poses(config) if config is not None else None
    if bag is not None:
        from .io.rosbag import stage_bag

        stage_bag(out.stage_folder(bag), bag.name, result, plan)
    if mcap is not None:
        from .io.foxglove import write_mcap

        write_mcap(result, out.stage(mcap), plan)


def flag_table() -> str:
    """The README's table of ``ntrailer simulate``'s flags, from the config's table.

    See :func:`~ntrailer.config.run.markdown_table`; the tests keep README.md equal to it.
    """
    return markdown_table(OUTPUTS)


def _summary_text(result: Any) -> str:
    s = result.summary
    settle = "not within the run" if s["settling_time"] is None else f"{s['settling_time']:.3f} s"
    lines = [
        f"ntrailer: n = {result.vehicle.n}, {_samples(result)} samples of "
        f"{result.config['dt']:g} s"
        + (f" (every {result.record_stride}th recorded)" if result.record_stride > 1 else "")
        + ", "
        f"slip {result.config['slip']}, estimator {result.config['estimator']}"
        + ("" if result.plant == "kinematic" else f", plant {result.plant}"),
        f"  final position error  {s['final_position_error']:.4g} m",
        f"  final heading error   {s['final_heading_error']:.4g} rad",
        f"  settling (1 cm, 1 deg) {settle}",
        f"  max |beta_i|          {s['max_joint_angle']:.4g} rad",
        f"  max |u_0|, |omega_0|  {s['max_abs_u0']:.4g} m/s, {s['max_abs_w0']:.4g} rad/s",
    ]
    if result.config.get("strategy") in ("dock", "follow"):
        t = s.get("dock_time")
        lines.append("  docked                " + ("no" if t is None else f"{t:.3f} s"))
    if "tracking_error_rms" in s:
        lines.append(
            f"  tracking error (m)    rms {s['tracking_error_rms']:.4g}, "
            f"max {s['tracking_error_max']:.4g}, end {s['end_error']:.4g}"
        )
    if "collision" in s:  # a run in a yard
        lines.append(_clearance_text(s))
    if "faults" in s:  # issue 24: what the injected sensor faults did
        f = s["faults"]
        stops = ", ".join(f"{x['t']:.2f} s ({x['distance']:.3g} m)" for x in f["stops"])
        lines.append(
            f"  sensor faults         {f['dropouts']} dropouts, {f['predicted_time']:.3g} s "
            f"predicted, {f['rejected_samples']} rejected, {f['refused_samples']} refused; "
            f"{f['controlled_stops']} controlled stops" + (f": {stops}" if stops else "")
        )
        w = f["worst_command_step"]
        lines.append(
            f"  worst command step    {w['u0']:.3g} m/s, {w['w0']:.3g} rad/s "
            f"({w['rate_ratio']:.3g} of the rate limits); "
            f"{f['commands_outside_limits']} commands outside the limits"
        )
    if s["jackknife"]:
        j = s["jackknife"]
        lines.append(
            f"  JACKKNIFE: joint {j['joint']} reached {j['angle']:.3f} rad at t = {j['time']:.3f} s"
        )
    return "\n".join(lines)


def _clearance_text(s: dict[str, Any]) -> str:
    """The summary's line on a yard's clearance: the least, where and when, a collision."""
    if s["min_clearance"] is None:
        return "  min clearance         none measured (an empty yard, the train never folded)"
    o = s["min_clearance_obstacle"]
    where = f"obstacle {o}" if isinstance(o, int) else o
    text = (
        f"  min clearance         {s['min_clearance']:.4g} m, unit {s['min_clearance_unit']} to "
        f"{where} at t = {s['min_clearance_time']:.3f} s"
    )
    return text + ("; COLLISION" if s["collision"] else "")


def _plan_first(config: RunConfig, args: argparse.Namespace) -> None:
    """A planned dock plans before its run, saying so (IPOPT takes seconds).

    A searched dock with no plan fails the run (exit 1, the reason in one line): in a
    yard, staging instead would drive into the walls.
    """
    if config.planner == "none":
        return
    if not args.quiet and sys.stderr.isatty():  # a file or a pipe gets nothing (docs/limits.md)
        how = "hybrid A*" if config.planner == "search" else config.solver
        print(f"ntrailer: planning the dock ({how})...", file=sys.stderr, flush=True)
    config.dock_plan  # noqa: B018  (computed once, kept by the config)
    if config.planner == "search" and config.dock_plan is None:
        raise SimulationError(f"no plan: {config.plan_failure}")


def _cmd_plan(args: argparse.Namespace) -> int:
    from .io.outputs import Outputs
    from .planning.planout import plan_dict, plan_figure, plan_text
    from .planning.searchplan import NoPlan, plan_for

    config = resolve_run(args)
    if config.strategy != "dock" or config.planner != "search":
        config = config.replace(strategy="dock", planner="search")
    with Outputs() as out:  # every output checked before the work, written all or none
        js = out.file("--json", args.json, (".json",))
        png = out.file("--plot", args.plot, (".png",))
        try:
            searched = plan_for(config)
        except NoPlan as exc:
            raise SimulationError(f"no plan: {exc}") from None
        data = plan_dict(searched, config)
        if js is not None:
            import json

            out.stage(js).write_text(json.dumps(data, indent=1) + "\n", encoding="utf-8")
        if png is not None:
            from .viz.plot import save_figure

            save_figure(plan_figure(searched, config), out.stage(png))
        out.commit()
    if not args.quiet:
        print(plan_text(data))
    return 0


def _plan_text(config: Any, summary: Any = None) -> str:
    """The summary's line on a planned dock's plan (empty without a planner)."""
    if config.planner == "none":
        return ""
    if config.planner == "mpc":
        s = summary or {}
        st = s.get("solve_time")
        times = ""
        if st:
            ms = {k: f"{st[k] * 1e3:.0f}" for k in ("median", "p99", "max", "budget")}
            times = (
                f", solve median {ms['median']} ms / p99 {ms['p99']} ms / max {ms['max']} ms "
                f"against {ms['budget']} ms, cold {st['cold']:.2g} s"
            )
        return (
            f"\n  replans               {s.get('replans', 0)}, "
            f"{s.get('replan_failures', 0)} failed or late ({config.solver}){times}"
        )
    if config.dock_plan is None:
        return f"\n  plan                  none: {config.plan_failure}; the dock staged instead"
    plan = config.dock_plan[0]
    cusps = f"{plan.cusps} cusp" + ("" if plan.cusps == 1 else "s")
    how = "search" if config.planner == "search" else config.solver
    again = ""
    if config.planner == "search" and summary is not None and "replans" in summary:
        rt = summary.get("replan_time")
        again = f"\n  replans               {summary['replans']}" + (
            f" (search median {rt['median']:.2g} s, max {rt['max']:.2g} s)" if rt else ""
        )
    return (
        f"\n  plan                  {plan.duration:.3f} s, {cusps}, tractor "
        f"{plan.tractor_travel:.3g} m ({how} {plan.solve_time:.2g} s){again}"
    )


def _samples(result: Any) -> int:
    """The samples a result's run took (its last recorded sample, whatever its stride)."""
    return round(float(result.t[-1]) / float(result.config["dt"]))


JSON_ROWS = 2000
"""The most sample rows ``simulate --json`` writes without ``--record-stride``."""


def json_stride(samples: int) -> int:
    """The record stride of ``simulate --json`` without ``--record-stride``.

    Every sample up to :data:`JSON_ROWS` samples, else every R-th with
    ``R = ceil(samples / JSON_ROWS)``: the default 20 s run at 1 kHz is written every
    10th sample (2 001 rows, about 1 MB instead of 10 MB). The summary, the figure
    and ``--npz`` still have every sample.

    >>> json_stride(20_000), json_stride(2_000), json_stride(30_001)
    (10, 1, 16)
    """
    return max(1, -(-int(samples) // JSON_ROWS))


def _progress(args: argparse.Namespace) -> bool:
    """Progress bars only on a terminal, or when asked for with ``--progress``."""
    if args.quiet:
        return False
    return bool(args.progress) or sys.stderr.isatty()


def _check_seed(config: RunConfig) -> None:
    """Refuse a negative seed (numpy seeds only with integers >= 0) as bad input, not a bug."""
    if config.seed < 0:
        raise _UsageError(f"seed = {config.seed} must be an integer >= 0")


def _cmd_simulate(args: argparse.Namespace) -> int:
    from .config.run import recorded_rows
    from .io.outputs import Outputs
    from .study.budget import for_run

    config = resolve_run(args)
    _check_seed(config)
    stride = config.record_stride
    with Outputs() as out:  # every output checked before the work, written all or none
        js = out.file("--json", args.json, (".json",))
        png = out.file("--plot", args.plot, (".png",))
        npz = out.file("--npz", args.npz, (".npz",))
        xml = out.file("--write-mjcf", args.write_mjcf, (".xml",))
        bag, mcap = _declare_ros(out, args)
        budget = for_run(config, json=js, plot=png, npz=npz)
        _budget_ros(budget, config.vehicle.n, recorded_rows(config.samples, stride), bag, mcap)
        budget.check(force=args.force)
        if xml is not None:
            from .plants.mujoco import config_mjcf

            out.stage(xml).write_text(config_mjcf(config), encoding="utf-8")
        _plan_first(config, args)
        if getattr(args, "own_process", False):  # never compiled here: run uncompiled
            from ._startup import first_run

            first_run(config)
        result = simulate(config)
        thin = 1 if stride > 1 or args.record_stride is not None else json_stride(config.samples)
        json_rows = 0
        if js is not None:
            written = result.thinned(thin)
            json_rows = len(written.t)
            written.to_json(out.stage(js))
        if png is not None:
            from .viz.plot import run_figure, save_figure

            save_figure(run_figure(result), out.stage(png))
        if npz is not None:
            from .io.npz import write_npz

            write_npz(result, out.stage(npz))
        _write_ros(out, bag, mcap, result, config)
        out.commit()
    if not args.quiet:
        print(_summary_text(result) + _plan_text(config, result.summary))
        if js is not None and thin > 1:
            print(
                f"  {args.json}: every {thin}th sample ({json_rows} rows); "
                "--record-stride 1 writes every sample, --npz every sample in binary"
            )
    return 0


def _positive_int(flag: str, value: str | None) -> int | None:
    if value is None:
        return None
    n = _int(flag, value)
    if n < 1:
        raise _UsageError(f"{flag} {value!r} must be >= 1")
    return n


def _cmd_reproduce(args: argparse.Namespace) -> int:
    from .io.outputs import check_folder
    from .study.budget import for_runs
    from .study.reproduce import load_scenarios, reproduce

    sc = load_scenarios(args.scenarios)  # every check before any work
    workers = _positive_int("--workers", args.workers)
    check_folder("--out", args.out)
    override = {"strategy": args.strategy} if args.strategy is not None else {}
    configs = [RunConfig.from_mapping({**j.mapping, **override}) for j in sc.jobs]
    for_runs(configs, workers or os.cpu_count() or 1).check(force=args.force)
    written = reproduce(
        args.out,
        args.scenarios,
        workers=workers,
        progress=_progress(args),
        strategy=args.strategy,
    )
    if not args.quiet:
        print(f"ntrailer reproduce: wrote {len(written)} files in {args.out}")
        print((Path(args.out) / "summary.md").read_text(encoding="utf-8"))
    return 0


def _cmd_sweep(args: argparse.Namespace) -> int:
    from .io.outputs import check_folder
    from .study.budget import for_sweep
    from .study.checkpoint import CHUNKS
    from .study.sweep import (
        DEFAULT_CHUNK,
        SweepFailed,
        SweepInterrupted,
        check_color_by,
        check_scheduler,
        count_runs,
        parse_box,
        parse_grid,
        parse_params,
        plan_sweep,
        run_sweep,
    )

    base = resolve_run(args)
    _check_seed(base)
    n = base.vehicle.n
    grid = parse_grid(args.grid, n) if args.grid is not None else None
    box = parse_box(args.box, n) if args.box is not None else None
    params = parse_params(args.param or [])
    samples = _positive_int("--samples", args.samples)
    seed = _int("--seed", args.seed) if args.seed is not None else 0
    workers = _positive_int("--workers", args.workers)
    chunk = _positive_int("--chunk", args.chunk)  # None: 256, or the resumed sweep's
    color_by = check_color_by(args.color_by, base)
    if args.scheduler is not None:
        check_scheduler(args.scheduler)
    out = check_folder("--out", args.out)
    runs = count_runs(grid, samples, box, params)
    bag_runs = _bag_runs(args.rosbag_runs, runs)
    varied = len(grid or box or {}) + len(params)
    for_sweep(base, runs, varied, chunk or DEFAULT_CHUNK, out).check(force=args.force)
    sweep = plan_sweep(base, grid=grid, samples=samples, box=box, seed=seed, params=params)
    if getattr(args, "own_process", False) and args.scheduler is None and runs <= 64:
        from ._startup import first_sweep  # never compiled here: a small sweep uncompiled

        first_sweep([sweep.config(i) for i in range(runs)], args.engine)
    argv = list(getattr(args, "argv", None) or sys.argv[1:])
    command = shlex.join(["ntrailer", *argv, *([] if "--resume" in argv else ["--resume"])])
    try:
        summary = run_sweep(
            sweep,
            out,
            workers=workers,
            chunk=chunk,
            scheduler=args.scheduler,
            progress=_progress(args),
            color_by=color_by,
            resume=args.resume,
            resume_command=command,
            engine=args.engine,
        )
    except SweepInterrupted as exc:
        print(f"ntrailer sweep: {exc}", file=sys.stderr)
        return 143 if exc.summary.get("stopped_by") == "SIGTERM" else 130
    except KeyboardInterrupt as exc:  # a second Ctrl-C, or one while the outputs are assembled
        if not (out / CHUNKS).is_dir():
            raise
        print(
            f"ntrailer sweep: interrupted; the finished chunks are kept, resume with: {command}",
            file=sys.stderr,
        )
        return 128 + getattr(exc, "signum", 2)
    except SweepFailed as exc:
        print(f"ntrailer sweep: failed: {exc}", file=sys.stderr)
        return 1
    except OSError as exc:
        if (out / CHUNKS).is_dir():  # e.g. a full disk at the end: the chunks are kept
            raise OSError(f"{exc}; the finished chunks are kept, resume with: {command}") from None
        raise
    if bag_runs:
        _write_sweep_bags(sweep, bag_runs, out, quiet=args.quiet)
    if summary.get("already_complete"):
        if not args.quiet:
            print(f"ntrailer sweep: {out} already holds this sweep, complete; nothing to resume")
        return 0
    if not args.quiet:
        rate = summary["vehicle_steps_per_s"]
        failed = summary["counts"]["failed"]
        docked = summary["docked_share"]
        print(
            f"ntrailer sweep: {summary['runs']} runs in {summary['elapsed_s']:.1f} s "
            f"({rate / 1e6:.2f} M vehicle-steps/s); converged {summary['converged_share']:.1%}, "
            f"clean {summary['clean_share']:.1%}"
            + (f", docked {docked:.1%}" if base.strategy == "dock" or docked else "")
            + (f", failed {failed}" if failed else "")
            + f"; wrote {out}/runs.csv, summary.json, roa.png"
        )
    return 0


def _bag_runs(text: str | None, runs: int) -> list[int]:
    """``--rosbag-runs I,J,...``: run numbers of the sweep (0 ... runs - 1), checked."""
    if text is None:
        return []
    from .io.rosbag import typestore

    typestore("--rosbag-runs")
    chosen = []
    for part in text.split(","):
        i = _int("--rosbag-runs", part.strip())
        if not 0 <= i < runs:
            raise _UsageError(f"--rosbag-runs {i} is not a run of this sweep (0 ... {runs - 1})")
        chosen.append(i)
    return sorted(set(chosen))


def _write_sweep_bags(sweep: Any, chosen: list[int], out: Path, quiet: bool) -> None:
    """Simulate the chosen runs of a sweep again, alone, and write each as a bag."""
    from .io.outputs import Outputs
    from .io.rosbag import stage_bag
    from .io.scene import planned_poses

    with Outputs() as outputs:
        for i in chosen:
            config = sweep.config(i)
            target = outputs.folder("--rosbag-runs", out / "bags" / f"run_{i}")
            result = simulate(config)
            stage_bag(outputs.stage_folder(target), target.name, result, planned_poses(config))
        outputs.commit()
    if not quiet:
        print(f"ntrailer sweep: wrote {len(chosen)} bags in {out / 'bags'}")


def _cmd_compile(args: argparse.Namespace) -> int:
    import time

    from . import _jit
    from ._startup import compile_common

    print(f"ntrailer compile: compiling the engine into {_jit.CACHE_DIR} ...", file=sys.stderr)
    start = time.perf_counter()
    for name, seconds in compile_common():
        print(f"{name:10s} {seconds:6.1f} s")
    print(f"{'all':10s} {time.perf_counter() - start:6.1f} s: compiled and cached")
    return 0


def _cmd_presets(args: argparse.Namespace) -> int:
    for name, text in list_presets().items():
        print(f"{name:10s} {text}")
    return 0


def _cmd_yards(args: argparse.Namespace) -> int:
    from .config.yards import list_yards, load_yard, yard_figure, yard_path

    names = list_yards()
    if args.plot:
        from .viz.plot import save_figure

        folder = Path(args.plot)
        if not folder.is_dir():
            raise InputError(f"--plot {args.plot!r}: no such folder")
        for name in names:
            load_yard(name)  # its start and goal keep the yard's clearance
        for name in names:
            save_figure(yard_figure(name), folder / f"{name}.png")
    for name, text in names.items():
        print(f"{name:16s} {text}")
        print(f"{'':16s} --config {yard_path(name)}")
    return 0


def _run_flags_given(args: argparse.Namespace) -> list[str]:
    given = [f for f, v in (("--config", args.config), ("--preset", args.preset)) if v]
    return given + [k.flag for k in TABLE if getattr(args, k.name) is not None]


def _read_result(path: str) -> Any:
    """A saved result (``.json`` or ``.npz``), its size budgeted before it is read."""
    from .io.npz import read_npz
    from .io.result import Result
    from .study.budget import for_from_file

    p = Path(path)
    for_from_file(p).check()
    return read_npz(p) if p.suffix.lower() == ".npz" else Result.from_json(p)


def _cmd_animate(args: argparse.Namespace) -> int:
    from .config.run import recorded_rows
    from .io.outputs import Outputs, check_file
    from .study.budget import Budget, add_animation, for_run
    from .viz.animate import _writer, animate, check_dpi, check_fps

    try:
        fps = check_fps(_float("--fps", args.fps))
    except InputError as exc:
        raise _UsageError(f"--fps {args.fps!r}: {exc}") from None
    stride = _positive_int("--stride", args.stride)
    dpi = check_dpi(_positive_int("--dpi", args.dpi) or 80)
    _writer(Path(args.out), fps)  # a bad suffix or a missing ffmpeg: before any work
    out = check_file("--out", args.out, (".gif", ".mp4"))
    gif = out.suffix.lower() == ".gif"
    if args.from_json:
        flags = _run_flags_given(args)
        if flags:
            raise _UsageError(f"--from cannot be combined with run flags ({', '.join(flags)})")
        result = _read_result(args.from_json)
        # frames come from the recorded samples, each record_stride samples apart
        samples, record_stride = len(result.t) - 1, result.record_stride
        dt = float(result.config["dt"]) * record_stride
        budget = Budget("this animation")
    else:
        config = resolve_run(args)
        _check_seed(config)
        record_stride = config.record_stride
        samples = recorded_rows(config.samples, record_stride)
        dt = config.dt * record_stride
        budget = for_run(config, what="this animation")
    if stride is not None and stride > samples:
        what = "recorded samples" if record_stride > 1 else "samples"
        raise _UsageError(f"--stride {stride} is more than the run's {samples} {what}")
    add_animation(budget, samples, dt, fps, stride, dpi, gif)
    with Outputs() as outputs:  # the animation, the bag and the MCAP file: all or none
        bag, mcap = _declare_ros(outputs, args)
        n = result.vehicle.n if args.from_json else config.vehicle.n
        _budget_ros(budget, n, samples + 1, bag, mcap)
        budget.check(force=args.force)
        if not args.from_json:
            _plan_first(config, args)
            result = simulate(config)
        _write_ros(outputs, bag, mcap, result, None if args.from_json else config)
        count = animate(result, out, fps=fps, stride=stride, dpi=dpi, progress=_progress(args))
        outputs.commit()
    if not args.quiet:
        print(f"ntrailer animate: wrote {count} frames to {out}")
    return 0


def _cmd_replay(args: argparse.Namespace) -> int:
    from .io.outputs import Outputs
    from .io.replay import LogTopics, read_log, replay
    from .io.result import atomic_write

    config = resolve_run(args)
    if args.applied not in ("logged", "commanded"):
        raise _UsageError(f"--applied {args.applied!r} must be logged or commanded")
    topics = LogTopics(
        pose=args.pose_topic,
        pose_frame=args.pose_frame,
        joints=args.joint_topic,
        cmd=args.cmd_topic,
        slip=args.slip_topic,
    )
    duration = config.duration if args.duration is not None else None
    with Outputs() as out:
        js = out.file("--json", args.json, (".json",))
        png = out.file("--plot", args.plot, (".png",))
        log = read_log(args.bag, config, topics, duration=duration)
        run = replay(config, log, applied=args.applied, topics=topics)
        if js is not None:
            import json

            data = run.to_dict()
            atomic_write(out.stage(js), lambda f: json.dump(data, f, allow_nan=False))
        if png is not None:
            from .viz.plot import run_figure, save_figure

            save_figure(run_figure(run.result), out.stage(png))
        out.commit()
    if not args.quiet:
        print(_replay_text(run))
    return 0


def _replay_text(run: Any) -> str:
    """The summary ``ntrailer replay`` prints: samples, issues, commands, slip estimate."""
    rep, res = run.report, run.result
    lines = [
        f"ntrailer replay: {rep['samples']} samples of {res.config['dt']:g} s, "
        f"{rep['skipped']} without a measurement; applied input: {rep['applied']}",
    ]
    for kind, count in rep["issue_counts"].items():
        times = [d["t"] for d in rep["issues"] if d["kind"] == kind and d["t"] is not None]
        first = ", ".join(f"{t:.6g}" for t in times[:5]) + (", ..." if len(times) > 5 else "")
        lines.append(f"  {kind:14s} {count} (t = {first} s)" if times else f"  {kind} {count}")
    diff = rep.get("command_difference")
    if diff is not None:
        lines.append(
            f"  commands vs log       max |d omega_0| {diff['max_abs_w0']:.3g} rad/s, "
            f"max |d u_0| {diff['max_abs_u0']:.3g} m/s over {diff['compared']} samples"
        )
    est = res.slip_estimate[-1]
    lines.append(f"  last slip estimate    ({est[0]:.4g} rad/s, {est[1]:.4g} m/s)")
    lines.append(f"  final position error  {res.summary['final_position_error']:.4g} m")
    lines.append(
        "  phases                " + ", ".join(f"{p['name']} at {p['t']:g} s" for p in res.phases)
    )
    return "\n".join(lines)


def _add_progress(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--progress",
        action="store_true",
        help="show progress bars even when stderr is not a terminal",
    )


def _add_force(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--force",
        action="store_true",
        help="go past the caps on work, frames and runs (never the memory or disk check)",
    )


def build_parser() -> argparse.ArgumentParser:
    """The ``ntrailer`` argument parser."""
    parser = _Parser(
        prog="ntrailer", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--version", action="version", version=f"ntrailer {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    sim = sub.add_parser(
        "simulate", help="simulate one run", description="Simulate one run and print a summary."
    )
    add_run_arguments(sim)
    out = sim.add_argument_group("output")
    for opt in OUTPUTS:
        _add_option(out, opt)
    _add_force(sim)
    sim.set_defaults(handler=_cmd_simulate)

    pln = sub.add_parser(
        "plan",
        help="plan a dock through a yard without simulating",
        description="Plan the dock (planner 'search') and print its time, length, cusps, "
        "least clearance and the planning wall time.",
    )
    add_run_arguments(pln)
    po = pln.add_argument_group("output")
    po.add_argument("--json", metavar="FILE", help="the plan as JSON (docs/plan-schema.md)")
    po.add_argument("--plot", metavar="FILE", help="the yard, footprints and swept path (PNG)")
    po.add_argument("--force", action="store_true", help="overwrite existing outputs")
    po.add_argument("-q", "--quiet", action="store_true", help="print no summary")
    pln.set_defaults(handler=_cmd_plan)

    rep = sub.add_parser(
        "reproduce",
        help="rerun the paper's Figs 3-10",
        description="Run the scenarios behind the paper's Figs 3-10 in parallel and write "
        "fig3.png ... fig10.png, summary.md and summary.json.",
    )
    rep.add_argument("--out", required=True, metavar="DIR", help="folder for the figures")
    rep.add_argument("--scenarios", metavar="FILE", help="TOML scenario file (default: shipped)")
    rep.add_argument("--workers", metavar="N", help="processes (default: all cores)")
    rep.add_argument(
        "--strategy",
        metavar="{paper,safe,dock,follow}",
        help="override the scenarios' strategy",
    )
    rep.add_argument("-q", "--quiet", action="store_true", help="no progress bars or summary")
    _add_progress(rep)
    _add_force(rep)
    rep.set_defaults(handler=_cmd_reproduce)

    ani = sub.add_parser(
        "animate",
        help="animate a run to GIF or MP4",
        description="Animate a run (simulated from the run flags, or read with --from).",
    )
    add_run_arguments(ani)
    a = ani.add_argument_group("animation")
    a.add_argument(
        "--from",
        dest="from_json",
        metavar="RESULT",
        help="animate a saved result (.json, or .npz of simulate --npz)",
    )
    a.add_argument("--out", required=True, metavar="PATH", help="run.gif, or run.mp4 (ffmpeg)")
    a.add_argument("--fps", default="25", metavar="FPS", help="frames per second, 0.1 to 60 (25)")
    a.add_argument(
        "--stride",
        metavar="K",
        help="recorded samples per frame (default: real time)",
    )
    a.add_argument("--dpi", metavar="DPI", help="resolution of the 8 x 6.5 in frames (80)")
    for opt in ROS_OUTPUTS:
        _add_option(a, opt)
    a.add_argument("-q", "--quiet", action="store_true", help="no progress bar")
    _add_progress(ani)
    _add_force(ani)
    ani.set_defaults(handler=_cmd_animate)

    swp = sub.add_parser(
        "sweep",
        help="many starts and parameters on the batch engine",
        description="Sweep starts (a grid or a random sample) and parameters; write runs.csv, "
        "summary.json and roa.png. Start variables: x, y (m), theta (the last trailer's "
        "heading), beta_1..beta_n (rad). Parameters: alpha_u, alpha_w, L, Lh, u_max, w_max, "
        "kz, slip_scale. Values: A:B:N (N points), A|B|C, or one number.",
    )
    add_run_arguments(swp)
    sw = swp.add_argument_group("sweep")
    sw.add_argument("--out", required=True, metavar="DIR", help="folder for the outputs")
    sw.add_argument("--grid", metavar="SPEC", help='e.g. "x=-2:2:41,y=-2:2:41,theta=0|1.5708"')
    sw.add_argument("--samples", metavar="N", help="random starts, uniform in --box (seed --seed)")
    sw.add_argument("--box", metavar="SPEC", help='e.g. "x=-2:2,y=-2:2,theta=-3.1416:3.1416"')
    sw.add_argument("--param", action="append", metavar="SPEC", help='e.g. "alpha_u=5|10|20"')
    sw.add_argument("--workers", metavar="N", help="threads of the batch engine (all cores)")
    sw.add_argument(
        "--engine",
        metavar="{auto,lanes,scalar}",
        default="auto",
        help="batch engine: vehicles in SIMD lanes, one loop per vehicle, or the lanes "
        "where they can run the sweep (auto; the same results, bit for bit)",
    )
    sw.add_argument("--chunk", metavar="N", help="runs per batch, Dask task and checkpoint (256)")
    sw.add_argument(
        "--resume",
        action="store_true",
        help="continue the interrupted sweep in --out (same flags), running only its "
        "missing chunks",
    )
    sw.add_argument("--scheduler", metavar="ADDRESS", help="run on a Dask distributed cluster")
    sw.add_argument(
        "--color-by",
        metavar="{settling,docked}",
        help="roa.png: colour clean starts by settling time, or docked ones by dock time "
        "(default: docked for --strategy dock, else settling)",
    )
    sw.add_argument(
        "--rosbag-runs",
        metavar="I[,J...]",
        help="after the sweep, simulate these runs (the run column of runs.csv) again and "
        "write each as a ROS 2 bag, DIR/bags/run_I (docs/ros.md; extra ros)",
    )
    sw.add_argument("-q", "--quiet", action="store_true", help="no progress bar or summary")
    _add_progress(swp)
    _add_force(swp)
    swp.set_defaults(handler=_cmd_sweep)

    rpl = sub.add_parser(
        "replay",
        help="run the controller on a recorded bag's measurements",
        description="Read the measured pose and hitch angles of a ROS 2 bag and run the "
        "controller and the slip estimator on them sample by sample, as if deployed: what "
        "it would have commanded, its slip estimate and phase, and the difference from the "
        "logged commands (docs/ros.md; extra ros). The run flags give the controller's "
        "configuration; the log gives the start and, without --duration, the length.",
    )
    add_run_arguments(rpl)
    g = rpl.add_argument_group("log")
    g.add_argument("--bag", required=True, metavar="DIR", help="the bag (a ROS 2 bag folder)")
    g.add_argument(
        "--pose-topic",
        default="/tf",
        metavar="TOPIC",
        help="measured pose: TFMessage, PoseStamped, PoseWithCovarianceStamped or Odometry (/tf)",
    )
    g.add_argument(
        "--pose-frame",
        metavar="FRAME",
        help="the unit whose pose it is, unit_0 ... unit_N (unit_N: the last trailer)",
    )
    g.add_argument(
        "--joint-topic",
        default="/joint_states",
        metavar="TOPIC",
        help="hitch angles, sensor_msgs/JointState hitch_1 ... hitch_N (/joint_states)",
    )
    g.add_argument(
        "--cmd-topic",
        default="/cmd_vel",
        metavar="TOPIC",
        help="the applied tractor command, TwistStamped or Twist; '' for none (/cmd_vel)",
    )
    g.add_argument(
        "--slip-topic", default="/slip", metavar="TOPIC", help="the true slip, if logged (/slip)"
    )
    g.add_argument(
        "--applied",
        default="logged",
        metavar="{logged,commanded}",
        help="what the tractor held over the previous sample, for the rate limits and the "
        "model estimator: the logged command (default) or the controller's own",
    )
    o = rpl.add_argument_group("output")
    o.add_argument(
        "--json",
        metavar="PATH",
        help="the replay's result (schema ntrailer.io.result/1 and a replay entry)",
    )
    o.add_argument("--plot", metavar="PATH.png", help="draw the replayed run")
    o.add_argument("-q", "--quiet", action="store_true", help="print no summary")
    rpl.set_defaults(handler=_cmd_replay)

    cmp = sub.add_parser(
        "compile",
        help="compile the engine now (first use only; otherwise a first run compiles it)",
        description=(
            "Compile the engine into numba's cache now: a single run (simulate), the "
            "Controller's step and the paper's law on the lanes (a first sweep), about a "
            "minute of CPU once per install and version; later commands load it in 0.3 s. "
            "Without it, a first simulate or Controller runs uncompiled while a background "
            "process compiles (docs/performance.md, 'The first five minutes'). Run it where "
            "a controller is deployed, or after installing on a machine that sweeps."
        ),
    )
    cmp.set_defaults(handler=_cmd_compile)

    pre = sub.add_parser("presets", help="list the shipped presets", description="List presets.")
    pre.set_defaults(handler=_cmd_presets)

    yrd = sub.add_parser(
        "yards",
        help="list the shipped yards (obstacles, walls, a start and a goal: --config FILE)",
        description="List the shipped yards (docs/yards.md) and their files.",
    )
    yrd.add_argument("--plot", metavar="DIR", help="draw each yard into DIR/<name>.png")
    yrd.set_defaults(handler=_cmd_yards)
    return parser


def _value_options(parser: argparse.ArgumentParser) -> set[str]:
    """Every option string (of every subcommand) that takes a value."""
    found: set[str] = set()
    stack = [parser]
    while stack:
        p = stack.pop()
        for action in p._actions:
            if isinstance(action, argparse._SubParsersAction):
                stack.extend(action.choices.values())
            elif action.option_strings and action.nargs is None:
                found.update(action.option_strings)
    return found


def _join_negative_values(argv: list[str], options: set[str]) -> list[str]:
    """Turn ``--initial -1,1,0`` into ``--initial=-1,1,0`` so argparse takes the value."""
    out: list[str] = []
    i = 0
    while i < len(argv):
        token = argv[i]
        nxt = argv[i + 1] if i + 1 < len(argv) else ""
        if (
            token in options
            and nxt.startswith("-")
            and not nxt.startswith("--")
            and nxt not in options
        ):
            out.append(f"{token}={argv[i + 1]}")
            i += 2
            continue
        out.append(token)
        i += 1
    return out


def main(argv: Sequence[str] | None = None) -> int:
    """Run the ``ntrailer`` command line; return the exit status.

    0: success; 1: the run failed (the state diverged, a file could not be
    written, or an internal error); 2: bad input (:class:`~ntrailer.errors.InputError`),
    a budget refusal included (:mod:`ntrailer.study.budget`).
    """
    own_process = argv is None  # this process's command line: the process ends after
    parser = build_parser()
    argv = list(sys.argv[1:] if argv is None else argv)
    setattr(parser, "argv", argv)  # noqa: B010  (a _Parser: "did you mean")
    args = parser.parse_args(_join_negative_values(argv, _value_options(parser)))
    args.argv = argv  # the command as given (a sweep's resume command)
    args.own_process = own_process
    if getattr(args, "handler", None) is None:
        parser.print_help()
        return 2
    if own_process:  # a quicker start and end (ntrailer._startup)
        freeze_objects()
        if args.command not in ("presets", "yards"):
            skip_blas_probe()
    debug = bool(os.environ.get("NTRAILER_DEBUG"))
    mpl_log = logging.getLogger("matplotlib")
    mpl_level = mpl_log.level
    terminate = _on_sigterm()
    try:
        with warnings.catch_warnings():
            if not debug:  # Python's and matplotlib's warnings are for developers
                warnings.simplefilter("ignore")
                mpl_log.setLevel(logging.ERROR)
            return int(args.handler(args))
    except (InputError, _UsageError) as exc:
        print(f"ntrailer {args.command}: error: {_one_line(exc)}", file=sys.stderr)
        return 2
    except (SimulationError, PlanBudgetError) as exc:
        print(f"ntrailer {args.command}: run failed: {_one_line(exc)}", file=sys.stderr)
        return 1
    except MemoryError:
        if debug:
            raise
        print(
            f"ntrailer {args.command}: out of memory, beyond the budget's estimate; "
            "use a shorter --duration or a larger --dt",
            file=sys.stderr,
        )
        return 1
    except OSError as exc:
        print(
            f"ntrailer {args.command}: cannot read or write a file: {_one_line(exc)}",
            file=sys.stderr,
        )
        return 1
    except KeyboardInterrupt as exc:  # Ctrl-C, or SIGTERM (ntrailer.errors.Interrupted)
        if isinstance(exc, Interrupted):
            print(f"ntrailer {args.command}: {_one_line(exc)}", file=sys.stderr)
            return 128 + exc.signum
        print(f"ntrailer {args.command}: interrupted", file=sys.stderr)
        return 130
    except Exception as exc:  # a bug: say so in one line, with a way to see more
        if debug:
            raise
        print(
            f"ntrailer {args.command}: internal error ({type(exc).__name__}: {_one_line(exc)}); "
            "please report it; NTRAILER_DEBUG=1 shows the traceback",
            file=sys.stderr,
        )
        return 1
    finally:
        if terminate is not None:
            signal.signal(signal.SIGTERM, terminate)
        mpl_log.setLevel(mpl_level)
        if own_process:
            freeze_objects()


def _terminated(signum: int, frame: Any) -> None:
    raise Interrupted("interrupted (SIGTERM)", signum)


def _on_sigterm() -> Any:
    """SIGTERM stops a command as Ctrl-C does (its outputs all or none), exit 143.

    Returns the handler it replaced (put back after the command), or None where a
    handler cannot be set (not the main thread).
    """
    try:
        previous = signal.signal(signal.SIGTERM, _terminated)
    except ValueError:  # not the main thread
        return None
    return signal.SIG_DFL if previous is None else previous


def _one_line(exc: BaseException) -> str:
    """An exception's message on one line (a message may quote a file's newlines)."""
    return " ".join(str(exc).split()) or type(exc).__name__


if __name__ == "__main__":
    sys.exit(main())

"""ntrailer: simulate a tractor towing n off-axle trailers and park the last trailer.

The paper's Lyapunov-based law (eq. 16) drives the last trailer to a goal pose;
the command is mapped back to the tractor through the inverse joint matrices
(eq. 9). Wheel slip on the last trailer (eq. 3) and slip estimators (eqs. 17-21)
are included. Velocities are ordered (omega, u): angular first, then linear.
Angles are in radians, lengths in metres, times in seconds.
"""

from __future__ import annotations

import argparse
import logging
import os
import shlex
import sys
import warnings
from collections.abc import Sequence
from pathlib import Path
from typing import Any, NoReturn

from . import __version__
from ._startup import freeze_objects, skip_blas_probe
from .config import (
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
from .errors import InputError
from .planner import PlanBudgetError
from .simulate import SimulationError, simulate

__all__ = ["add_run_arguments", "build_parser", "flag_table", "main", "resolve_run"]


class _Parser(argparse.ArgumentParser):
    """An ArgumentParser whose errors are one line on stderr and exit status 2."""

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"{self.prog}: error: {message}\n")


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

    One flag per key of :data:`ntrailer.config.TABLE`, in the key's argument group,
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


OUTPUTS = (
    Option(("--json",), "PATH", "write the result (schema ntrailer.result/1)"),
    Option(("--plot",), "PATH.png", "draw the paths and the vehicle"),
    Option(("--npz",), "PATH.npz", "write the result's arrays in binary (long runs)"),
    Option(
        ("--record-stride",),
        "K",
        "record every K-th sample (integer >= 1; 1): K times less memory and file, "
        "the summary still from every sample",
    ),
    Option(
        ("--write-mjcf",),
        "FILE.xml",
        "write the physics plant's MuJoCo model of this run's vehicle and ground (opens in "
        "MuJoCo's viewer; needs no MuJoCo to write)",
    ),
    Option(("-q", "--quiet"), "", "print no summary"),
)
"""The output flags of ``ntrailer simulate``."""


def flag_table() -> str:
    """The README's table of ``ntrailer simulate``'s flags, from the config's table.

    See :func:`~ntrailer.config.markdown_table`; the tests keep README.md equal to it.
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
    if s["jackknife"]:
        j = s["jackknife"]
        lines.append(
            f"  JACKKNIFE: joint {j['joint']} reached {j['angle']:.3f} rad at t = {j['time']:.3f} s"
        )
    return "\n".join(lines)


def _plan_first(config: RunConfig, args: argparse.Namespace) -> None:
    """A planned dock plans before its run, saying so (IPOPT takes seconds)."""
    if config.planner == "none":
        return
    if not args.quiet and sys.stderr.isatty():  # a file or a pipe gets nothing (docs/limits.md)
        print(f"ntrailer: planning the dock ({config.solver})...", file=sys.stderr, flush=True)
    config.dock_plan  # noqa: B018  (computed once, kept by the config)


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
    return (
        f"\n  plan                  {plan.duration:.3f} s, {cusps}, tractor "
        f"{plan.tractor_travel:.3g} m ({config.solver} {plan.solve_time:.2g} s)"
    )


def _samples(result: Any) -> int:
    """The samples a result's run took (its last recorded sample, whatever its stride)."""
    return round(float(result.t[-1]) / float(result.config["dt"]))


def _record_stride(args: argparse.Namespace) -> int:
    """``--record-stride`` as an integer >= 1 (default 1)."""
    return _positive_int("--record-stride", args.record_stride) or 1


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
    from .budget import for_run
    from .outputs import Outputs

    config = resolve_run(args)
    _check_seed(config)
    stride = _record_stride(args)
    with Outputs() as out:  # every output checked before the work, written all or none
        js = out.file("--json", args.json, (".json",))
        png = out.file("--plot", args.plot, (".png",))
        npz = out.file("--npz", args.npz, (".npz",))
        xml = out.file("--write-mjcf", args.write_mjcf, (".xml",))
        for_run(config, json=js, plot=png, npz=npz, record_stride=stride).check(force=args.force)
        if xml is not None:
            from .physics import config_mjcf

            out.stage(xml).write_text(config_mjcf(config), encoding="utf-8")
        _plan_first(config, args)
        result = simulate(config, record_stride=stride)
        if js is not None:
            result.to_json(out.stage(js))
        if png is not None:
            from .plot import run_figure, save_figure

            save_figure(run_figure(result), out.stage(png))
        if npz is not None:
            from .npz import write_npz

            write_npz(result, out.stage(npz))
        out.commit()
    if not args.quiet:
        print(_summary_text(result) + _plan_text(config, result.summary))
    return 0


def _positive_int(flag: str, value: str | None) -> int | None:
    if value is None:
        return None
    n = _int(flag, value)
    if n < 1:
        raise _UsageError(f"{flag} {value!r} must be >= 1")
    return n


def _cmd_reproduce(args: argparse.Namespace) -> int:
    from .budget import for_runs
    from .outputs import check_folder
    from .reproduce import load_scenarios, reproduce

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
    from .budget import for_sweep
    from .checkpoint import CHUNKS
    from .outputs import check_folder
    from .sweep import (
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
    varied = len(grid or box or {}) + len(params)
    for_sweep(base, runs, varied, chunk or DEFAULT_CHUNK, out).check(force=args.force)
    sweep = plan_sweep(base, grid=grid, samples=samples, box=box, seed=seed, params=params)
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
        return 130
    except KeyboardInterrupt:  # a second Ctrl-C, or one while the outputs are assembled
        if not (out / CHUNKS).is_dir():
            raise
        print(
            f"ntrailer sweep: interrupted; the finished chunks are kept, resume with: {command}",
            file=sys.stderr,
        )
        return 130
    except SweepFailed as exc:
        print(f"ntrailer sweep: failed: {exc}", file=sys.stderr)
        return 1
    except OSError as exc:
        if (out / CHUNKS).is_dir():  # e.g. a full disk at the end: the chunks are kept
            raise OSError(f"{exc}; the finished chunks are kept, resume with: {command}") from None
        raise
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


def _cmd_presets(args: argparse.Namespace) -> int:
    for name, text in list_presets().items():
        print(f"{name:10s} {text}")
    return 0


def _run_flags_given(args: argparse.Namespace) -> list[str]:
    given = [f for f, v in (("--config", args.config), ("--preset", args.preset)) if v]
    return given + [k.flag for k in TABLE if getattr(args, k.name) is not None]


def _read_result(path: str) -> Any:
    """A saved result (``.json`` or ``.npz``), its size budgeted before it is read."""
    from .budget import for_from_file
    from .npz import read_npz
    from .result import Result

    p = Path(path)
    for_from_file(p).check()
    return read_npz(p) if p.suffix.lower() == ".npz" else Result.from_json(p)


def _cmd_animate(args: argparse.Namespace) -> int:
    from .animate import _writer, animate, check_dpi, check_fps
    from .batch import recorded_rows
    from .budget import Budget, add_animation, for_run
    from .outputs import check_file

    try:
        fps = check_fps(_float("--fps", args.fps))
    except InputError as exc:
        raise _UsageError(f"--fps {args.fps!r}: {exc}") from None
    stride = _positive_int("--stride", args.stride)
    dpi = check_dpi(_positive_int("--dpi", args.dpi) or 80)
    _writer(Path(args.out), fps)  # a bad suffix or a missing ffmpeg: before any work
    out = check_file("--out", args.out, (".gif", ".mp4"))
    gif = out.suffix.lower() == ".gif"
    record_stride = _record_stride(args)
    if args.from_json:
        flags = _run_flags_given(args)
        if args.record_stride is not None:
            flags.append("--record-stride")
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
        samples = recorded_rows(config.samples, record_stride)
        dt = config.dt * record_stride
        budget = for_run(config, what="this animation", record_stride=record_stride)
    if stride is not None and stride > samples:
        what = "recorded samples" if record_stride > 1 else "samples"
        raise _UsageError(f"--stride {stride} is more than the run's {samples} {what}")
    add_animation(budget, samples, dt, fps, stride, dpi, gif)
    budget.check(force=args.force)
    if not args.from_json:
        _plan_first(config, args)
        result = simulate(config, record_stride=record_stride)
    count = animate(result, out, fps=fps, stride=stride, dpi=dpi, progress=_progress(args))
    if not args.quiet:
        print(f"ntrailer animate: wrote {count} frames to {out}")
    return 0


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
    a.add_argument(
        "--record-stride",
        metavar="K",
        help="record every K-th sample of the run (integer >= 1; 1); --stride then counts "
        "recorded samples",
    )
    a.add_argument("--dpi", metavar="DPI", help="resolution of the 8 x 6.5 in frames (80)")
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
    sw.add_argument("-q", "--quiet", action="store_true", help="no progress bar or summary")
    _add_progress(swp)
    _add_force(swp)
    swp.set_defaults(handler=_cmd_sweep)

    pre = sub.add_parser("presets", help="list the shipped presets", description="List presets.")
    pre.set_defaults(handler=_cmd_presets)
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
    a budget refusal included (:mod:`ntrailer.budget`).
    """
    own_process = argv is None  # this process's command line: the process ends after
    parser = build_parser()
    argv = list(sys.argv[1:] if argv is None else argv)
    args = parser.parse_args(_join_negative_values(argv, _value_options(parser)))
    args.argv = argv  # the command as given (a sweep's resume command)
    if getattr(args, "handler", None) is None:
        parser.print_help()
        return 2
    if own_process:  # a quicker start and end (ntrailer._startup)
        freeze_objects()
        if args.command != "presets":
            skip_blas_probe()
    debug = bool(os.environ.get("NTRAILER_DEBUG"))
    mpl_log = logging.getLogger("matplotlib")
    mpl_level = mpl_log.level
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
    except KeyboardInterrupt:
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
        mpl_log.setLevel(mpl_level)
        if own_process:
            freeze_objects()


def _one_line(exc: BaseException) -> str:
    """An exception's message on one line (a message may quote a file's newlines)."""
    return " ".join(str(exc).split()) or type(exc).__name__


if __name__ == "__main__":
    sys.exit(main())

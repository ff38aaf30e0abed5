"""Helpers shared by the benchmarks: best-of-N timing, the machine line, child processes.

These machines are shared and noisy, so every figure is the best of several
repeats, and comparisons are ratios taken within one run. Runs of the previous
release (``--old PATH`` or ``NTRAILER_OLD_SRC``: the ``src`` folder of a checkout of
it) happen in child processes, alternating with the same measurement of this tree.
"""

from __future__ import annotations

import json
import os
import platform
import subprocess
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

SRC = Path(__file__).resolve().parents[1] / "src"
"""This tree's package folder (``src``)."""


def best_of(f: Callable[[], object], repeats: int) -> float:
    """The shortest of ``repeats`` wall times of ``f()`` (s)."""
    best = float("inf")
    for _ in range(repeats):
        t0 = time.perf_counter()
        f()
        best = min(best, time.perf_counter() - t0)
    return best


def machine() -> str:
    """One line: processor, cores, Python, numpy, numba, load average, date."""
    import numba
    import numpy as np

    try:
        with open("/proc/cpuinfo") as f:
            cpu = next(
                (line.split(":", 1)[1].strip() for line in f if line.startswith("model name")),
                platform.machine(),
            )
    except OSError:
        cpu = platform.processor() or platform.machine()
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    return (
        f"machine: {cpu}, {os.cpu_count()} cores, Python {platform.python_version()}, "
        f"numpy {np.__version__}, numba {numba.__version__}; load average {load:.2f}; "
        f"{time.strftime('%Y-%m-%d %H:%M')}"
    )


_SPIN = "s = 0\nfor i in range(15_000_000):\n    s += i"


def effective_cores(rounds: int = 2) -> float:
    """How many cores this machine gives right now: one busy process, then two at once.

    ``2 t_1 / t_2``: 2.0 on two free cores, about 1.0 when other tenants of the host
    take the second one (the best of ``rounds``).
    """
    best = 0.0
    for _ in range(rounds):
        t0 = time.perf_counter()
        subprocess.run([sys.executable, "-c", _SPIN], check=True)
        one = time.perf_counter() - t0
        t0 = time.perf_counter()
        procs = [subprocess.Popen([sys.executable, "-c", _SPIN]) for _ in range(2)]
        for p in procs:
            p.wait()
        two = time.perf_counter() - t0
        best = max(best, 2.0 * one / two)
    return best


def add_old_argument(ap: Any) -> None:
    """``--old PATH``: the previous release's ``src`` folder (default ``$NTRAILER_OLD_SRC``)."""
    ap.add_argument(
        "--old",
        metavar="SRC",
        default=os.environ.get("NTRAILER_OLD_SRC"),
        help="the src folder of a checkout of the previous release, measured alternately "
        "in child processes (default: $NTRAILER_OLD_SRC; none: no comparison)",
    )


def old_src(value: str | None) -> Path | None:
    """The previous release's ``src`` folder, checked, or None."""
    if not value:
        return None
    path = Path(value).expanduser().resolve()
    if not (path / "ntrailer" / "__init__.py").is_file():
        raise SystemExit(f"--old {value}: no ntrailer package there (give its src folder)")
    return path


def child_env(src: Path, **extra: str) -> dict[str, str]:
    """The environment of a child process that imports ntrailer from ``src``."""
    env = dict(os.environ)
    env["PYTHONPATH"] = str(src)
    env.update(extra)
    return env


def run_child(code: str, src: Path, **extra: str) -> Any:
    """Run ``code`` in a fresh interpreter on ``src``; the JSON of its last stdout line."""
    out = subprocess.run(
        [sys.executable, "-c", code],
        env=child_env(src, **extra),
        capture_output=True,
        text=True,
        check=False,
    )
    if out.returncode != 0:
        raise RuntimeError(f"child failed ({out.returncode}):\n{out.stderr[-2000:]}")
    return json.loads(out.stdout.strip().splitlines()[-1])


def wall(argv: Sequence[str], src: Path, cwd: str | None = None, **extra: str) -> float:
    """Wall time (s) of one command run with ntrailer imported from ``src``."""
    return wall_and_cpu(argv, src, cwd, **extra)[0]


def wall_and_cpu(
    argv: Sequence[str], src: Path, cwd: str | None = None, **extra: str
) -> tuple[float, float]:
    """Wall time and CPU time (user + system, the child's and its children's) of a command.

    The CPU time does not count the waits for a core that other tenants cause, so it
    varies less on a busy machine; it does count a second core's work.
    """
    import resource

    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    out = subprocess.run(
        list(argv), env=child_env(src, **extra), cwd=cwd, capture_output=True, check=False
    )
    elapsed = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if out.returncode != 0:
        raise RuntimeError(f"{' '.join(argv)} failed:\n{out.stderr.decode()[-2000:]}")
    cpu = after.ru_utime - before.ru_utime + after.ru_stime - before.ru_stime
    return elapsed, cpu


def ntrailer_command(*args: str, no_scipy: bool = False, without: Sequence[str] = ()) -> list[str]:
    """``ntrailer ARGS`` as this interpreter runs the console script (``main()``, no argv).

    With ``no_scipy``, scipy is hidden from the child (as in an install of ntrailer's
    own dependencies, which do not include it; python-control, in the dev extra,
    brings it in). ``without`` names steps of the command's start and end
    (:mod:`ntrailer._startup`) to leave out, to measure what each saves: ``"probe"``
    (numba's BLAS probe is then made, importing ``scipy.linalg`` if installed),
    ``"freeze"`` (no ``gc.freeze()``).
    """
    code = "import sys; "
    if no_scipy:
        code += "sys.modules['scipy'] = None; "
    code += "import ntrailer.cli as cli; "
    if "probe" in without:
        code += "cli.skip_blas_probe = lambda: None; "
    if "freeze" in without:
        code += "cli.freeze_objects = lambda: None; "
    code += "sys.argv[0] = 'ntrailer'; sys.exit(cli.main())"
    return [sys.executable, "-c", code, *args]


def compile_bytecode(src: Path) -> None:
    """Write the bytecode of ``src``'s ntrailer package (``__pycache__``), as an install does.

    pip compiles a package's bytecode when it installs it, and Python writes it on
    first import otherwise; with ``PYTHONDONTWRITEBYTECODE=1`` and no ``__pycache__``
    (as in some sandboxes), every start compiles ntrailer's sources again (about 0.09 s).
    """
    import compileall

    compileall.compile_dir(str(src / "ntrailer"), quiet=1)


def drop_bytecode(src: Path) -> None:
    """Remove the bytecode :func:`compile_bytecode` wrote (to measure a start without it)."""
    for pyc in (src / "ntrailer" / "__pycache__").glob("*.pyc"):
        pyc.unlink()


def table(header: Sequence[str], rows: Sequence[Sequence[object]]) -> str:
    """A Markdown table."""
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(str(c) for c in row) + " |" for row in rows]
    return "\n".join(lines)

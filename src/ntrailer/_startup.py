"""What the ``ntrailer`` command does in its own process to start and end sooner.

Only :func:`ntrailer.cli.main` called as the process's command line (``argv`` not
given: the console script, ``python -m ntrailer.cli``) uses these; a program that
imports ntrailer, or calls ``main(argv)``, is left as it is. The measurements are in
``docs/performance.md`` ("``ntrailer simulate --json out.json`` as a whole command").
"""

from __future__ import annotations

import gc
import os
import subprocess
import sys
from pathlib import Path
from typing import Any

__all__ = [
    "compile_common",
    "compile_in_background",
    "first_run",
    "freeze_objects",
    "skip_blas_probe",
]

PLAIN_UNIT_STEPS = 400_000
"""The most unit-steps (samples × substeps × (n + 1)) a first run takes as plain Python.

Plain Python steps a unit in about 30 µs here (the default run: 80 000 unit-steps, 2.5 s
of the command's CPU time); beyond this a run would take longer uncompiled than the
compile itself (15-25 s of CPU time), so it compiles in the foreground instead."""

LOCK = "compiling.pid"
"""The file, in the cache folder, that names the process compiling in the background."""

_BLAS_PROBE = "scipy.linalg.cython_blas"


def skip_blas_probe() -> None:
    """Load numba's numpy implementations without their probe for a BLAS.

    The first time numba loads compiled code from its cache (or compiles), it imports
    its implementations of numpy's functions; one of those modules,
    ``numba.np.arraymath``, asks at import whether a BLAS is available by importing
    ``scipy.linalg.cython_blas``, that is the whole of ``scipy.linalg``: 0.15-0.3 s
    when scipy is installed (the dev extra brings it in). The answer only chooses how
    numba compiles the inner product of ``np.correlate`` and ``np.convolve`` (a BLAS
    dot or a loop); ``np.dot``, ``@`` and ``np.linalg`` look for BLAS themselves when
    code using them is compiled. ntrailer's compiled code uses none of them: it runs
    without scipy, which is not one of its dependencies. So the command imports that
    module once with the probe answered "no BLAS", as it is on an install without
    scipy, and then makes ``scipy.linalg`` importable again, for anything the command
    may import later. The engine's machine code, loaded or compiled, is the same.

    Nothing is done when numba's JIT is disabled (``NUMBA_DISABLE_JIT=1``: no
    compiled code to load), when that module is already imported, or when scipy's
    BLAS module already is (then the probe costs nothing).
    """
    import numba

    config: object = numba.config
    if getattr(config, "DISABLE_JIT", False):
        return
    if "numba.np.arraymath" in sys.modules or _BLAS_PROBE in sys.modules:
        return
    sys.modules[_BLAS_PROBE] = None  # type: ignore[assignment]  # import fails at once
    try:
        import numba.np.arraymath  # noqa: F401
    except ImportError:  # another numba layout: leave the probe to numba
        pass
    finally:
        if _BLAS_PROBE in sys.modules and sys.modules[_BLAS_PROBE] is None:
            del sys.modules[_BLAS_PROBE]


def freeze_objects() -> None:
    """Move every object alive now out of reach of Python's cyclic garbage collector.

    Called when the command starts (after its imports) and when it ends. numba and
    numpy leave several hundred thousand objects behind their imports and numba's
    cache load; every full collection walks all of them, and so does the one the
    interpreter makes as it exits (0.1-0.15 s here), although the memory goes back to
    the system with the process anyway. Frozen objects (:func:`gc.freeze`) are still
    freed by their reference counts; only cycles among them are never collected.
    """
    gc.freeze()


def _compiling(folder: Path) -> bool:
    """Whether a background compile (:func:`compile_in_background`) is under way."""
    try:
        pid = int((folder / LOCK).read_text().strip() or "0")
    except (OSError, ValueError):
        return False
    if pid <= 0:
        return False
    try:
        os.kill(pid, 0)  # signal 0: only whether the process exists
    except ProcessLookupError:
        return False
    except PermissionError:  # another user's: it exists
        return True
    return True


def first_run(config: Any) -> str | None:
    """Run this command's simulation uncompiled if the engine was never compiled here.

    Called by ``ntrailer simulate`` in its own process, before the run. The engine
    compiles in 15-30 s of CPU time on first use (then it loads from numba's cache in
    0.3 s); the same source runs as plain Python (:func:`ntrailer._jit.use_python`)
    at about 30 µs a unit-step, so a first run of up to :data:`PLAIN_UNIT_STEPS`
    (the default 20 s run: 80 000) is quicker uncompiled. Then this process runs
    uncompiled and a detached process (:func:`compile_in_background`) fills the
    cache for the runs after it. Nothing is done when the engine is cached (the
    usual case), compiled code is disabled (``NUMBA_DISABLE_JIT=1``), the run is
    longer, its plant is not the kinematic one, or ``NTRAILER_COMPILE=foreground``.

    Returns
    -------
    str or None
        The one-line notice printed on stderr, or None if the run is compiled.
    """
    import numba

    from . import _engine, _jit
    from .batch import _cached

    numba_config: Any = numba.config
    if getattr(numba_config, "DISABLE_JIT", False) or os.environ.get("NTRAILER_COMPILE") == (
        "foreground"
    ):
        return None
    if getattr(config, "plant", "kinematic") != "kinematic" or _cached(_engine.run_one):
        return None
    unit_steps = config.samples * config.substeps * (config.vehicle.n + 1)
    if unit_steps > PLAIN_UNIT_STEPS:
        return None
    _jit.use_python()
    folder = Path(_jit.CACHE_DIR)
    if _compiling(folder):
        how = "the engine is compiling in the background for the runs after it"
    else:
        pid = compile_in_background()
        how = (
            f"the engine compiles in the background (pid {pid}, about a minute of CPU, once) "
            "for the runs after it"
            if pid
            else "the engine compiles on the next run"
        )
    notice = f"ntrailer: first use: this run runs uncompiled (a few seconds); {how}"
    print(notice, file=sys.stderr, flush=True)
    return notice


def compile_in_background() -> int | None:
    """Start a detached process that compiles the engine into numba's cache.

    It compiles what a newcomer's first commands need, in this order: a single run
    (``simulate``), :class:`~ntrailer.controller.Controller`'s step, and a batch of
    the paper's law (a first ``sweep``), then ends. Its output goes nowhere; it
    writes its pid to the cache folder's :data:`LOCK` while it runs, so that a second
    first run does not start another one.

    Returns
    -------
    int or None
        Its pid, or None if it could not be started.
    """
    from . import _jit

    folder = Path(_jit.CACHE_DIR)
    try:
        folder.mkdir(parents=True, exist_ok=True)
        proc = subprocess.Popen(
            [sys.executable, "-m", "ntrailer._startup"],
            stdin=subprocess.DEVNULL,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
            start_new_session=True,  # not the terminal's: an interrupt of the command spares it
            env={**os.environ, "PYTHONPATH": _package_path()},
        )
        (folder / LOCK).write_text(f"{proc.pid}\n")
    except OSError:
        return None
    return proc.pid


def _package_path() -> str:
    """PYTHONPATH for the child: this ntrailer's folder first (the same source)."""
    here = str(Path(__file__).resolve().parent.parent)
    rest = os.environ.get("PYTHONPATH", "")
    return here + (os.pathsep + rest if rest else "")


def compile_common() -> None:
    """Compile (or load from the cache) what a newcomer's first commands need.

    A single run (``simulate``), :class:`~ntrailer.controller.Controller`'s step, and a
    batch of the paper's law on the lanes (a first ``sweep``): the background
    compile's work, and the test suite's before its workers start (``tests/conftest.py``).
    """
    import ntrailer as nt
    from ntrailer.batch import simulate_batch

    nt.simulate(duration=0.01)
    nt.Controller().step(0.0, list(nt.default_initial(3)))
    simulate_batch([nt.RunConfig(initial=(x, 0.5, 0, 0, 0, 0)) for x in (1.0, 2.0)])


def _compile_everything() -> None:
    """The background process's work (see :func:`compile_in_background`)."""
    from . import _jit

    folder = Path(_jit.CACHE_DIR)
    try:
        compile_common()
    finally:
        try:
            if (folder / LOCK).read_text().strip() == str(os.getpid()):
                (folder / LOCK).unlink()
        except OSError:
            pass


if __name__ == "__main__":
    _compile_everything()

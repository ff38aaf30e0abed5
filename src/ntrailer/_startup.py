"""What ntrailer does to start and end sooner, and to wait for no compile on first use.

:func:`ntrailer.cli.main` called as the process's command line (``argv`` not given:
the console script, ``python -m ntrailer.cli``) uses most of these: a quick start and
end, and a first ``simulate`` or small ``sweep`` uncompiled (:func:`first_run`,
:func:`first_sweep`); a program that imports ntrailer, or calls ``main(argv)``, is
left as it is, but for a first :class:`~ntrailer.control.controller.Controller`, which steps
uncompiled until its compiled step is loaded (:func:`controller_functions`). The
measurements are in ``docs/performance.md`` ("The first five minutes").
"""

from __future__ import annotations

import gc
import os
import subprocess
import sys
import threading
import time
from pathlib import Path
from typing import Any

__all__ = [
    "compile_common",
    "compile_in_background",
    "controller_functions",
    "first_run",
    "poll_compiled",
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

    from .engine.batch import _cached, one_kernel

    numba_config: Any = numba.config
    if getattr(numba_config, "DISABLE_JIT", False) or os.environ.get("NTRAILER_COMPILE") == (
        "foreground"
    ):
        return None
    if getattr(config, "plant", "kinematic") != "kinematic" or _cached(one_kernel(config)):
        return None
    unit_steps = config.samples * config.substeps * (config.vehicle.n + 1)
    if unit_steps > PLAIN_UNIT_STEPS:
        return None
    return _go_uncompiled("simulate", "this run")


def first_sweep(configs: Any, engine: str = "auto") -> str | None:
    """Run this command's small sweep uncompiled if its kernels were never compiled here.

    :func:`first_run` for ``ntrailer sweep``: a batch's kernel (the lanes' loop of
    the paper's law, for a default sweep) compiles in 10-20 s of CPU time on first
    use, and the same source runs as plain Python at about 25-45 µs a unit-step
    (the lanes in Python; ``bench/first_run.sh``), so a sweep of up to
    :data:`PLAIN_UNIT_STEPS` unit-steps in all (five 20 s runs of the default train)
    is quicker uncompiled; a larger one (a 21 × 21 grid: 35 million unit-steps,
    15-25 minutes uncompiled) compiles in the foreground as before. Only a sweep on
    this process's threads (no scheduler) of the kinematic plant. Returns the
    notice printed on stderr, or None.
    """
    import numba

    from .engine.batch import (
        _cached,
        block_kernels,
        check_engine,
        choose_lanes,
        controller_params,
        one_kernel,
        range_kernel,
    )

    numba_config: Any = numba.config
    if getattr(numba_config, "DISABLE_JIT", False) or os.environ.get("NTRAILER_COMPILE") == (
        "foreground"
    ):
        return None
    if not configs or any(getattr(c, "plant", "kinematic") != "kinematic" for c in configs):
        return None
    unit_steps = sum(c.samples * c.substeps * (c.vehicle.n + 1) for c in configs)
    if unit_steps > PLAIN_UNIT_STEPS:
        return None
    if choose_lanes(configs, False, check_engine(engine)):
        import numpy as np

        P = np.stack([controller_params(c).P for c in configs])
        kernels = block_kernels(P, [(i, i + 1) for i in range(len(configs))])
    else:
        kernels = [range_kernel(configs), *{one_kernel(c) for c in configs}]
    if all(_cached(k) for k in kernels):
        return None
    return _go_uncompiled("sweep", "this sweep")


def _go_uncompiled(first: str, what: str) -> str:
    """Rebind this process to plain Python, start the background compile, say so once."""
    from . import _jit

    _jit.use_python()
    folder = Path(_jit.CACHE_DIR)
    if _compiling(folder):
        how = "the engine is compiling in the background for the runs after it"
    else:
        pid = compile_in_background(first)
        how = (
            f"the engine compiles in the background (pid {pid}, about a minute of CPU, once) "
            "for the runs after it"
            if pid
            else "the engine compiles on the next run"
        )
    notice = f"ntrailer: first use: {what} runs uncompiled (a few seconds); {how}"
    print(notice, file=sys.stderr, flush=True)
    return notice


def compile_in_background(first: str = "simulate") -> int | None:
    """Start a detached process that compiles the engine into numba's cache.

    It compiles what a newcomer's first commands need (:data:`FIRST_USES`), ``first``
    first and then the others in their order: a single run (``simulate``),
    :class:`~ntrailer.control.controller.Controller`'s step (``controller``), and a batch of
    the paper's law (``sweep``), then ends. Its output goes nowhere; it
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
            [sys.executable, "-m", "ntrailer._startup", first],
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


def _compile_simulate() -> None:
    import ntrailer as nt

    nt.simulate(duration=0.01)


def _compile_controller() -> None:
    import ntrailer as nt
    from ntrailer.control.controller import init

    ctrl = nt.Controller()
    ctrl.step(0.0, list(nt.default_initial(3)))
    init(ctrl.params, nt.default_initial(3))  # a reset's measurement check


def _compile_sweep() -> None:
    import ntrailer as nt
    from ntrailer.engine.batch import simulate_batch

    simulate_batch([nt.RunConfig(initial=(x, 0.5, 0, 0, 0, 0)) for x in (1.0, 2.0)])


FIRST_USES = {
    "simulate": _compile_simulate,
    "controller": _compile_controller,
    "sweep": _compile_sweep,
}
"""What a newcomer's first commands compile, in the background compile's usual order."""


def compile_common(first: str = "simulate") -> list[tuple[str, float]]:
    """Compile (or load from the cache) what a newcomer's first commands need.

    A single run (``simulate``), :class:`~ntrailer.control.controller.Controller`'s step
    (``controller``), and a batch of the paper's law on the lanes (a first ``sweep``),
    ``first`` first: the background compile's work, ``ntrailer compile``'s, and the
    test suite's before its workers start (``tests/conftest.py``).

    Returns
    -------
    list of (str, float)
        Each part's name and its wall time (s), in the order done.
    """
    previous = os.environ.get("NTRAILER_COMPILE")
    os.environ["NTRAILER_COMPILE"] = "foreground"  # compile, never a first-use twin
    done = []
    try:
        for name in [first, *(k for k in FIRST_USES if k != first)]:
            start = time.perf_counter()
            FIRST_USES[name]()
            done.append((name, time.perf_counter() - start))
    finally:
        if previous is None:
            del os.environ["NTRAILER_COMPILE"]
        else:
            os.environ["NTRAILER_COMPILE"] = previous
    return done


# ---- a first Controller: its step uncompiled while the compiled one is built ----------

_SWITCH: dict[str, Any] = {"notice": None, "loader": None, "ready": False, "next": 0.0}
"""The process's first-use state: the notice printed, the loader thread, whether the
compiled step is loaded, and when to look at the cache again (monotonic s)."""

POLL_SECONDS = 1.0
"""How often (s) an uncompiled Controller looks whether its compiled step can be loaded."""


def controller_functions() -> tuple[Any, Any, Any, str | None]:
    """The functions a :class:`~ntrailer.control.controller.Controller` calls, and a notice.

    ``(init, measurement, step_into, notice)``: the controller module's own (compiled)
    functions, and None, when the compiled step is in numba's cache (the usual
    case), was loaded in this process, compiled code is disabled
    (``NUMBA_DISABLE_JIT=1``) or ``NTRAILER_COMPILE=foreground``. Else (numba's cache
    has never held the step here: a first Controller compiles for 15-30 s of CPU)
    their plain-Python twins (:func:`ntrailer._jit.python_twin`: the same source,
    about 0.5 ms a step instead of 5 µs), a detached process compiling the step
    into the cache (:func:`compile_in_background`, the controller first), and the
    one-line notice, printed once a process on stderr. The Controller then calls
    :func:`poll_compiled` after its steps and switches to the compiled step when it
    is loaded.
    """
    import numba

    from . import _jit
    from .control import controller
    from .engine.batch import _cached

    compiled = (controller.init, controller._measurement, controller.step_into, None)
    numba_config: Any = numba.config
    if getattr(numba_config, "DISABLE_JIT", False) or _SWITCH["ready"]:
        return compiled
    if os.environ.get("NTRAILER_COMPILE") == "foreground":
        return compiled
    step: Any = controller.step_into
    if not hasattr(step, "signatures"):  # this process runs uncompiled (_jit.use_python)
        return compiled
    if step.signatures or _cached(step):
        return compiled
    notice = _SWITCH["notice"]
    if notice is None:
        if _compiling(Path(_jit.CACHE_DIR)):
            how = "it is compiling in the background"
        else:
            pid = compile_in_background("controller")
            how = (
                f"it compiles in the background (pid {pid}, 15-30 s of CPU, once)"
                if pid
                else "it compiles in a thread of this process"
            )
        notice = (
            "ntrailer: first use: this Controller steps uncompiled (about 0.5 ms a step, "
            f"not 5 us) until its compiled step is ready; {how}, then it switches by itself "
            "(Controller.compiled). `ntrailer compile` compiles ahead, e.g. at deployment"
        )
        _SWITCH["notice"] = notice
        print(notice, file=sys.stderr, flush=True)
    return (
        _jit.python_twin(controller.init),
        _jit.python_twin(controller._measurement),
        _jit.python_twin(controller.step_into),
        notice,
    )


def poll_compiled(params: Any, step_args: tuple[Any, ...]) -> tuple[Any, Any, Any] | None:
    """The compiled ``(init, measurement, step_into)`` once they are loaded, else None.

    Called by an uncompiled Controller after a step with that step's arguments. At
    most every :data:`POLL_SECONDS` it looks at the cache; once the background
    compile has written the step (or has ended, or never started), a daemon thread
    loads it (or compiles it) by calling the compiled functions on copies of the
    arguments, so the controller's loop never waits for the load; when the thread
    is done, every Controller of the process switches at its next step.
    """
    from . import _jit
    from .control import controller
    from .engine.batch import _cached

    if _SWITCH["ready"]:
        return controller.init, controller._measurement, controller.step_into
    now = time.monotonic()
    if now < _SWITCH["next"]:
        return None
    _SWITCH["next"] = now + POLL_SECONDS
    loader = _SWITCH["loader"]
    if loader is None:
        if not _cached(controller.step_into) and _compiling(Path(_jit.CACHE_DIR)):
            return None
        copies = tuple(_copy_like(a) for a in step_args)
        loader = threading.Thread(
            target=_load_controller, args=(params, copies), name="ntrailer-load", daemon=True
        )
        _SWITCH["loader"] = loader
        loader.start()
        return None
    if loader.is_alive():
        return None
    return (
        (controller.init, controller._measurement, controller.step_into)
        if _SWITCH["ready"]
        else None
    )


def _copy_like(value: Any) -> Any:
    """A copy of an argument that numba types alike (a read-only array stays read-only)."""
    import numpy as np

    if not isinstance(value, np.ndarray):
        return value
    copy = value.copy()
    copy.flags.writeable = value.flags.writeable
    return copy


def _load_controller(params: Any, args: tuple[Any, ...]) -> None:
    """The loader thread: the compiled step and its checks called once on copies."""
    import numpy as np

    from .control import controller

    try:
        P, G, _, W, t, q, aw, au, olw, olu, T = args
        q = np.array(params.q0, dtype=float)  # the start: finite (a step's may be missing)
        S = controller.init(params, q.copy())  # init_into and check_and_unwrap, as in reset
        controller._measurement(params, q.copy(), S)  # as in a step
        controller.step_into(P, G, S, W, 0.0 * t, q, aw, au, olw, olu, T)  # a first step
    except Exception as exc:  # not expected: stay uncompiled, and say so once
        print(
            f"ntrailer: the Controller's compiled step could not be loaded ({exc}); "
            "it stays uncompiled in this process",
            file=sys.stderr,
            flush=True,
        )
        return
    _SWITCH["ready"] = True


def _compile_everything(first: str = "simulate") -> None:
    """The background process's work (see :func:`compile_in_background`)."""
    from . import _jit

    folder = Path(_jit.CACHE_DIR)
    try:
        compile_common(first if first in FIRST_USES else "simulate")
    finally:
        try:
            if (folder / LOCK).read_text().strip() == str(os.getpid()):
                (folder / LOCK).unlink()
        except OSError:
            pass


if __name__ == "__main__":
    _compile_everything(*sys.argv[1:2])

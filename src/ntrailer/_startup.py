"""What the ``ntrailer`` command does in its own process to start and end sooner.

Only :func:`ntrailer.cli.main` called as the process's command line (``argv`` not
given: the console script, ``python -m ntrailer.cli``) uses these; a program that
imports ntrailer, or calls ``main(argv)``, is left as it is. The measurements are in
``docs/performance.md`` ("``ntrailer simulate --json out.json`` as a whole command").
"""

from __future__ import annotations

import gc
import sys

__all__ = ["freeze_objects", "skip_blas_probe"]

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

"""The one decorator that compiles the scalar step functions (numba, cached on disk).

Every function of the sampled-data step (law, chains, RK4 plant step, estimators,
filter, limits, strategy) is written once as a small scalar function and decorated
with :func:`jit`. numba compiles it on first use and caches the machine code on
disk. With the environment variable ``NUMBA_DISABLE_JIT=1`` the same functions run
as plain Python, so a debugger can step through them.

The cache lives in a folder named by a hash of the sources of every compiled module
(:data:`COMPILED`) and numba's version: numba's own cache key is the timestamp of
the file that defines a function, so an engine compiled with an older version of a
callee in another module would otherwise be loaded as it was. The folder is under
``$NUMBA_CACHE_DIR`` if it is set, else the user's cache folder
(``$XDG_CACHE_HOME`` or ``~/.cache``), ``ntrailer/``.
"""

from __future__ import annotations

import hashlib
import os
from collections.abc import Callable
from pathlib import Path
from typing import Any, TypeVar

import numba

__all__ = ["COMPILED", "CACHE_DIR", "jit", "jit_inline", "jit_parallel"]

F = TypeVar("F", bound=Callable[..., Any])

COMPILED = (
    "_jit",
    "_engine",
    "_gym",
    "_lanes",
    "_trig",
    "control",
    "controller",
    "limits",
    "metrics",
    "plant",
    "slip",
    "strategy",
    "vehicle",
)
"""The modules whose functions are compiled (a test keeps this list complete)."""


def _cache_dir() -> str:
    here = Path(__file__).resolve().parent
    digest = hashlib.sha256(numba.__version__.encode())
    for name in COMPILED:
        digest.update((here / f"{name}.py").read_bytes())
    base = os.environ.get("NUMBA_CACHE_DIR")
    if base:
        root = Path(base) / "ntrailer"
    else:
        root = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "ntrailer"
    return str(root / digest.hexdigest()[:16])


CACHE_DIR = _cache_dir()
"""Where the compiled step is cached (see the module docstring)."""


def _compile(options: dict[str, Any]) -> Callable[[F], F]:
    decorate = numba.njit(**options)

    def wrap(f: F) -> F:
        config: Any = numba.config
        previous = config.CACHE_DIR
        config.CACHE_DIR = CACHE_DIR  # read once, when the dispatcher is made
        try:
            return decorate(f)
        finally:
            config.CACHE_DIR = previous

    return wrap


jit = _compile(dict(cache=True, nogil=True, fastmath=False))
"""Compile a scalar function: no Python objects, no exceptions, no allocation in loops."""

jit_inline = _compile(dict(cache=True, nogil=True, fastmath=False, inline="always"))
"""Compile a small function that numba inlines into its callers (no call boundary: a
call with several array arguments costs more than a short body)."""

jit_parallel = _compile(dict(cache=True, nogil=True, fastmath=False, parallel=True))
"""Compile a loop over vehicles that runs on every numba thread (``prange``)."""

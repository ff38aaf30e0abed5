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
import types
from collections.abc import Callable
from pathlib import Path
from typing import Any, TypeVar

import numba

__all__ = [
    "COMPILED",
    "CACHE_DIR",
    "inlined",
    "jit",
    "jit_parallel",
    "parallel",
    "python_twin",
    "use_python",
    "variant",
]

F = TypeVar("F", bound=Callable[..., Any])

COMPILED = (
    "_jit",
    "_trig",
    "control.controller",
    "control.law",
    "control.strategy",
    "engine.lanes",
    "engine.metrics",
    "engine.scalar",
    "envs._gym",
    "io._replay",
    "model.geometry",
    "model.limits",
    "model.slip",
    "model.vehicle",
    "planning.search",
    "planning.tracker",
    "plants.kinematic",
)
"""The modules whose functions are compiled (a test keeps this list complete)."""


def _cache_dir() -> str:
    here = Path(__file__).resolve().parent
    digest = hashlib.sha256(numba.__version__.encode())
    for name in COMPILED:
        digest.update((here / f"{name.replace('.', '/')}.py").read_bytes())
    base = os.environ.get("NUMBA_CACHE_DIR")
    if base:
        root = Path(base) / "ntrailer"
    else:
        root = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "ntrailer"
    return str(root / digest.hexdigest()[:16])


CACHE_DIR = _cache_dir()
"""Where the compiled step is cached (see the module docstring)."""


_DISPATCHERS: dict[int, Any] = {}
"""Every function compiled by this module's decorators, by id (for :func:`use_python`)."""

_TWIN_GLOBALS: list[dict[str, Any]] = []
"""The globals of the twins made by :func:`inlined` and :func:`variant` (their own dicts)."""


def _compile(options: dict[str, Any]) -> Callable[[F], F]:
    decorate = numba.njit(**options)

    def wrap(f: F) -> F:
        config: Any = numba.config
        previous = config.CACHE_DIR
        config.CACHE_DIR = CACHE_DIR  # read once, when the dispatcher is made
        try:
            d = decorate(f)
        finally:
            config.CACHE_DIR = previous
        if hasattr(d, "py_func"):
            _DISPATCHERS[id(d)] = d
        return d

    return wrap


jit = _compile(dict(cache=True, nogil=True, fastmath=False))
"""Compile a scalar function: no Python objects, no exceptions, no allocation in loops."""

_jit_inline = _compile(dict(cache=True, nogil=True, fastmath=False, inline="always"))

_INLINED: dict[int, Any] = {}


def _copy(f: Any, names: dict[str, Any], suffix: str) -> Any:
    """``f``'s code object as a new function over the globals ``names``, named apart."""
    twin = types.FunctionType(f.__code__, names, f.__name__, f.__defaults__, f.__closure__)
    _TWIN_GLOBALS.append(names)
    twin.__qualname__ = f"{f.__qualname__}__{suffix}"  # numba names its cache entries by it
    twin.__module__ = f.__module__
    twin.__doc__ = f.__doc__
    return twin


def inlined(dispatcher: F) -> F:
    """A twin of a compiled function that numba inlines into its callers, callees and all.

    The lane engine's loops (:mod:`ntrailer.engine.lanes`) call the scalar functions of the
    step (the law, the goal frame, the limits, ``sincos``) on every lane; LLVM
    vectorises such a loop only when no call is left in it, so the lanes call these
    twins, which numba inlines (``inline="always"``), and whose own calls of compiled
    functions go to twins in turn. The twin is the same code object with those names
    rebound, so it computes the same bits; only its ``__qualname__`` differs (numba
    names its cache entries by it). Every other caller calls the function itself and
    compiles it once, which keeps the first compile short: numba's inlining copies and
    types the callee again at every call site.
    """
    d: Any = dispatcher
    if not hasattr(d, "py_func"):  # NUMBA_DISABLE_JIT=1: plain Python, nothing to inline
        return dispatcher
    key = id(dispatcher)
    if key not in _INLINED:
        f = d.py_func
        names = dict(f.__globals__)
        for name in f.__code__.co_names:
            callee = names.get(name)
            if callee is not None and getattr(callee, "py_func", None) is not None:
                names[name] = inlined(callee)
        _INLINED[key] = _jit_inline(_copy(f, names, "inlined"))
    return _INLINED[key]


def variant(dispatcher: F, suffix: str, **constants: Any) -> F:
    """A copy of a compiled function with some of its module's constants set otherwise.

    numba reads a global as a compile-time constant and drops a branch on a constant
    that is false before it types the function, so a copy with, say, a flag false
    never compiles the calls under it. Call it after the module has defined every
    name the function uses (the copy's globals are a snapshot). With
    ``NUMBA_DISABLE_JIT=1``, the plain Python copy.
    """
    d: Any = dispatcher
    f = d.py_func if hasattr(d, "py_func") else d
    for name in constants:
        if name not in f.__code__.co_names:
            raise ValueError(f"{f.__qualname__} does not read a global {name!r}")
    twin = _copy(f, {**f.__globals__, **constants}, suffix)
    return twin if f is d else jit(twin)


jit_parallel = _compile(dict(cache=True, nogil=True, fastmath=False, parallel=True))


def parallel(dispatcher: F) -> F:
    """The same compiled loop over numba's threads: a twin compiled with ``parallel=True``.

    Write the loop once with ``numba.prange`` (which a serial compile reads as
    ``range``) and compile it with :data:`jit`; this gives the twin whose ``prange``
    runs on every thread, named apart for numba's cache (Gymnasium's vector env as a
    transform of the single step, not a second copy of it). With
    ``NUMBA_DISABLE_JIT=1``, the function itself.
    """
    d: Any = dispatcher
    if not hasattr(d, "py_func"):
        return dispatcher
    f = d.py_func
    return jit_parallel(_copy(f, f.__globals__, "parallel"))


"""Compile a loop that runs on every numba thread (``prange``): the vector env's step
(:mod:`ntrailer.envs._gym`), a short call every sample. The batch engines are not: their
calls are long, and :func:`ntrailer.engine.batch.run_engine` spreads them over Python threads."""


def use_python() -> int:
    """Run every compiled function of this process as the plain Python it is written in.

    The first run of the command line on a machine with no compiled cache
    (:func:`ntrailer._startup.first_run`): the same source, as under
    ``NUMBA_DISABLE_JIT=1``, but decided after the import. Every module of ntrailer
    and every twin (:func:`inlined`, :func:`variant`) that names a compiled function
    is made to name its Python function instead, so that nothing is compiled; the
    numbers are those of ``NUMBA_DISABLE_JIT=1`` (the golden runs to the bit, CPython's
    ``math.hypot`` included, see ``tests/test_golden.py``). For the rest of the process:
    there is no way back.

    Returns
    -------
    int
        How many names were rebound.
    """
    import importlib
    import sys

    from .errors import MissingExtra

    for name in COMPILED:  # every compiled function made before any is rebound
        try:
            importlib.import_module(f"{__package__}.{name}")
        except MissingExtra:  # an extra not installed (envs: gymnasium): nothing to rebind
            continue
    spaces = [vars(m) for name, m in list(sys.modules.items()) if _ours(name) and m is not None]
    rebound = 0
    for names in spaces + _TWIN_GLOBALS:
        for key, value in list(names.items()):
            d = _DISPATCHERS.get(id(value))
            if d is not None and d is value:
                names[key] = d.py_func
                rebound += 1
    return rebound


_PY_TWINS: dict[int, Any] = {}
"""The Python twins made by :func:`python_twin`, by the id of what they copy."""

_PY_SPACES: dict[int, dict[str, Any]] = {}
"""The twins' globals: one copy of each module's (or twin's) globals, by its id."""


def python_twin(f: Any) -> Any:
    """A plain-Python copy of ``f`` (compiled or not) that calls no compiled code.

    :func:`use_python` for one call tree instead of the whole process: ``f``'s code
    object over a copy of its module's globals in which every compiled function
    (and every plain function of that module) names its own twin in turn, so that
    calling the twin compiles nothing and gives the numbers of ``NUMBA_DISABLE_JIT=1``,
    while the modules, and every other caller, keep the compiled functions. A first
    :class:`~ntrailer.control.controller.Controller` steps through these while its compiled
    step is built (:mod:`ntrailer._startup`). With ``NUMBA_DISABLE_JIT=1``, ``f``'s
    Python function itself.
    """
    source = getattr(f, "py_func", f)
    if not hasattr(f, "py_func") and getattr(numba.config, "DISABLE_JIT", False):
        return f
    key = id(f)
    twin = _PY_TWINS.get(key)
    if twin is not None:
        return twin
    space = _py_space(source.__globals__)
    twin = types.FunctionType(
        source.__code__, space, source.__name__, source.__defaults__, source.__closure__
    )
    twin.__qualname__ = source.__qualname__
    twin.__module__ = source.__module__
    twin.__doc__ = source.__doc__
    twin.__kwdefaults__ = source.__kwdefaults__
    _PY_TWINS[key] = twin
    return twin


def _py_space(names: dict[str, Any]) -> dict[str, Any]:
    """The twins' copy of the globals ``names`` (see :func:`python_twin`)."""
    key = id(names)
    space = _PY_SPACES.get(key)
    if space is not None:
        return space
    space = dict(names)
    _PY_SPACES[key] = space  # before the recursion: functions that call each other
    module = names.get("__name__")
    for name, value in names.items():
        if _DISPATCHERS.get(id(value)) is value:
            space[name] = python_twin(value)
        elif (
            isinstance(value, types.FunctionType)
            and value.__globals__ is names
            and value.__module__ == module
        ):
            space[name] = python_twin(value)
    return space


def _ours(module: str) -> bool:
    return module == "ntrailer" or module.startswith("ntrailer.")

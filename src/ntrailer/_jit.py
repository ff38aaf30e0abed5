"""The one decorator that compiles the scalar step functions (numba, cached on disk).

Every function of the sampled-data step (law, chains, RK4 plant step, estimators,
filter, limits, strategy) is written once as a small scalar function and decorated
with :data:`jit`. numba compiles it on first use and caches the machine code next
to the module. With the environment variable ``NUMBA_DISABLE_JIT=1`` the same
functions run as plain Python, so a debugger can step through them.
"""

from __future__ import annotations

import numba

__all__ = ["jit", "jit_parallel"]

jit = numba.njit(cache=True, nogil=True, fastmath=False)
"""Compile a scalar function: no Python objects, no exceptions, no allocation in loops."""

jit_parallel = numba.njit(cache=True, nogil=True, fastmath=False, parallel=True)
"""Compile a loop over vehicles that runs on every numba thread (``prange``)."""

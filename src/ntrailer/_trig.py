r"""The project's own ``sin`` and ``cos``: branch-free, so that LLVM vectorises a loop of them.

:func:`sincos` is used by every compiled path that evaluates the chains of the
kinematics (:func:`ntrailer.vehicle.rate`, :func:`ntrailer.vehicle.tractor_input`
and their callers) and by the lane engine (:mod:`ntrailer._lanes`), so that one run
of :func:`ntrailer.simulate` and the same run in a batch of either engine compute
the same bits. libm's ``sin``/``cos`` are calls that LLVM cannot vectorise (the
llvmlite that pip installs has no SVML); this function is straight-line arithmetic
and selects, so a loop over an array of angles becomes SIMD code.

Method:

* reduction by ``π/2`` (Cody and Waite) in three parts, fdlibm's ``pio2_1``
  (33 bits), ``pio2_2`` (33 bits) and ``pio2_3``: ``k = floor(x·2/π + 1/2)``,
  ``r = ((x - k·pio2_1) - k·pio2_2) - k·pio2_3``, ``|r| <= π/4`` (plus an ulp);
  ``k·pio2_1`` and ``k·pio2_2`` are exact while ``|k| < 2^20`` (``|x| < 1.6e6``);
* Taylor polynomials in ``z = r²`` (Horner): ``sin r`` to degree 15, ``cos r`` to
  degree 16 (their truncation errors at ``π/4``, ``1.2e-17`` and ``2.3e-19``, are
  below half an ulp of the result);
* the quadrant ``k mod 4``, computed in floating point (exact for ``|k| < 2^52``), picks
  and signs the two polynomials by selects.

Accuracy (tested against numpy in ``tests/test_trig.py``): within 2 ulp of numpy's
``sin``/``cos`` for ``|x| <= 1e6`` (``2.3e-16`` absolute; near a zero of the result, at
a multiple of ``π/2``, within ``3e-16`` relative), which covers any heading or joint
angle of a live run. Beyond ``|x| ≈ 1.6e6`` the reduction loses bits: at ``1e9``
(where :data:`ntrailer.metrics.STATE_LIMIT` declares a run diverged) the error is
``6e-8``; from ``|x| ≈ 1e16`` on the results are meaningless, and from ``≈ 1e300`` they
overflow (``±inf``). ``±inf`` and NaN give NaN; ``±0.0`` and a tiny ``x`` give
``(x, 1.0)`` exactly, the sign of a zero kept.
"""

# ruff: noqa: E501

from __future__ import annotations

import math  # noqa: F401

import numpy as np

from ._jit import jit_inline

__all__ = ["sincos"]

TWO_OVER_PI = 6.36619772367581382433e-01  # 0x3FE45F306DC9C883
PIO2_1 = 1.57079632673412561417e00  # first 33 bits of pi/2
PIO2_2 = 6.07710050630396597660e-11  # next 33 bits (fdlibm's pio2_2)
PIO2_3 = 2.02226624879595063154e-21  # the rest, rounded (fdlibm's pio2_2t)

# Taylor coefficients (-1)^j / (2j+1)! and (-1)^j / (2j)!, rounded to double
S1, S2, S3, S4 = -1.0 / 6.0, 1.0 / 120.0, -1.0 / 5040.0, 1.0 / 362880.0
S5, S6, S7 = -1.0 / 39916800.0, 1.0 / 6227020800.0, -1.0 / 1307674368000.0
C1, C2, C3, C4 = -0.5, 1.0 / 24.0, -1.0 / 720.0, 1.0 / 40320.0
C5, C6, C7, C8 = -1.0 / 3628800.0, 1.0 / 479001600.0, -1.0 / 87178291200.0, 1.0 / 20922789888000.0


@jit_inline
def sincos(x: float) -> tuple[float, float]:
    """``(sin x, cos x)`` by reduction by ``π/2`` and Taylor polynomials, without branches.

    Parameters
    ----------
    x : float
        Angle (rad); within 2 ulp of libm for ``|x| <= 1e6`` (module docstring).

    Returns
    -------
    (s, c) : tuple of float

    Examples
    --------
    >>> s, c = sincos(math.pi / 6)
    >>> round(s, 15), round(c, 15)
    (0.5, 0.866025403784439)
    """
    k = float(np.floor(x * TWO_OVER_PI + 0.5))  # float(): a Python float without numba
    r = ((x - k * PIO2_1) - k * PIO2_2) - k * PIO2_3
    z = r * r
    s = r + r * z * (S1 + z * (S2 + z * (S3 + z * (S4 + z * (S5 + z * (S6 + z * S7))))))
    c = 1.0 + z * (C1 + z * (C2 + z * (C3 + z * (C4 + z * (C5 + z * (C6 + z * (C7 + z * C8)))))))
    q = k - 4.0 * float(np.floor(0.25 * k))  # the quadrant, 0.0 to 3.0
    odd = (q == 1.0) | (q == 3.0)
    sin_sign = -1.0 if q >= 2.0 else 1.0
    cos_sign = -1.0 if (q == 1.0) | (q == 2.0) else 1.0
    s_out = (c if odd else s) * sin_sign
    # r + r z (...) is +0.0 at r = -0.0: keep the sign of a zero angle, as libm does
    return (x if x == 0.0 else s_out), (s if odd else c) * cos_sign

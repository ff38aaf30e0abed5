r"""The project's own ``sin``, ``cos`` and ``atan2``: branch-free, so that LLVM vectorises a loop of them.

:func:`sincos` is used by every compiled path that evaluates the chains of the
kinematics (:func:`ntrailer.model.vehicle.rate`, :func:`ntrailer.model.vehicle.tractor_input`
and their callers) and by the lane engine (:mod:`ntrailer.engine.lanes`), so that one run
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
(where :data:`ntrailer.engine.metrics.STATE_LIMIT` declares a run diverged) the error is
``6e-8``; from ``|x| ≈ 1e16`` on the results are meaningless, and from ``≈ 1e300`` they
overflow (``±inf``). ``±inf`` and NaN give NaN; ``±0.0`` and a tiny ``x`` give
``(x, 1.0)`` exactly, the sign of a zero kept.

:func:`atan2` is the law's (:func:`ntrailer.control.law.law`, eq. 16), on every path for the
same reason. Method (fdlibm's ``atan``, its branches turned into selects and the
quadrant folded into the constant it adds):

* ``a = min(|x|, |y|) / max(|x|, |y|)`` in ``[0, 1]`` (``0`` for two zeros, ``1`` for two
  infinities), ``atan2(|y|, |x|)`` being ``atan a`` or ``π/2 - atan a``;
* ``a`` reduced about ``c = 0, 1/2`` or ``1`` (from ``a = 7/16`` and ``11/16`` on):
  ``t = (a - c) / (1 + c a)``, ``|t| <= 7/16``, ``atan a = atan c + atan t``;
* ``atan t = t - t·(s_1 + s_2)`` with fdlibm's polynomial of degree 22 in ``t`` (its
  coefficients ``aT``, error below ``2^-56`` on ``|t| <= 7/16``);
* the result ``B - ((±t·(s_1 + s_2) - B_lo) - ±t)``, where ``B + B_lo`` is, to twice double
  precision, ``atan c``, ``π/2 ± atan c`` or ``π - atan c`` as the quadrant and the swap of
  ``x`` and ``y`` say, and the sign of ``y`` copied onto it last.

Accuracy (``tests/test_trig.py``): within 2 ulp of numpy's ``arctan2`` (the C library's,
correctly rounded in practice) over the plane, tested on random points of every
magnitude from ``1e-300`` to ``1e300``, on the axes, the diagonals and next to the
reduction's edges (the quotient ``a`` is rounded once, half an ulp of ``a``, which is
up to one ulp of a result in the binade below; 12 % of random points in a square
differ from numpy by 1 ulp, none by more than 2); the special values are numpy's: ``atan2(±0, +0) = ±0``,
``atan2(±0, -0) = ±π``, ``atan2(±0, x < 0) = ±π``, ``atan2(y ≠ 0, ±0) = ±π/2``,
``atan2(±y, ±inf)`` and ``atan2(±inf, ±inf)`` the limits (``±0``, ``±π``, ``±π/4``,
``±3π/4``), NaN for a NaN in either argument.
"""

# ruff: noqa: E501

from __future__ import annotations

import math  # noqa: F401

import numpy as np

from ._jit import jit

__all__ = ["atan2", "sincos"]

TWO_OVER_PI = 6.36619772367581382433e-01  # 0x3FE45F306DC9C883
PIO2_1 = 1.57079632673412561417e00  # first 33 bits of pi/2
PIO2_2 = 6.07710050630396597660e-11  # next 33 bits (fdlibm's pio2_2)
PIO2_3 = 2.02226624879595063154e-21  # the rest, rounded (fdlibm's pio2_2t)

# Taylor coefficients (-1)^j / (2j+1)! and (-1)^j / (2j)!, rounded to double
S1, S2, S3, S4 = -1.0 / 6.0, 1.0 / 120.0, -1.0 / 5040.0, 1.0 / 362880.0
S5, S6, S7 = -1.0 / 39916800.0, 1.0 / 6227020800.0, -1.0 / 1307674368000.0
C1, C2, C3, C4 = -0.5, 1.0 / 24.0, -1.0 / 720.0, 1.0 / 40320.0
C5, C6, C7, C8 = -1.0 / 3628800.0, 1.0 / 479001600.0, -1.0 / 87178291200.0, 1.0 / 20922789888000.0


@jit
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


# fdlibm's aT: atan t = t - t (s1 + s2) on |t| <= 7/16
AT0, AT1, AT2 = 3.33333333333329318027e-01, -1.99999999998764832476e-01, 1.42857142725034663711e-01
AT3, AT4, AT5 = -1.11111104054623557880e-01, 9.09088713343650656196e-02, -7.69187620504482999495e-02
AT6, AT7, AT8 = 6.66107313738753120669e-02, -5.83357013379057348645e-02, 4.97687799461593236017e-02
AT9, AT10 = -3.65315727442169155270e-02, 1.62858201153657823623e-02

# the constants B + B_lo (to twice double precision) that atan2 adds to atan t
ATAN_HALF, ATAN_HALF_LO = 0.4636476090008061, 2.2698777452961687e-17  # atan(1/2)
PI_4, PI_4_LO = 0.7853981633974483, 3.061616997868383e-17  # π/4 = atan(1)
ATAN_TWO, ATAN_TWO_LO = 1.1071487177940904, 9.40447137356638e-17  # π/2 - atan(1/2)
PI_2, PI_2_LO = 1.5707963267948966, 6.123233995736766e-17  # π/2
PI_2_HALF, PI_2_HALF_LO = 2.0344439357957027, 2.841996617907152e-17  # π/2 + atan(1/2)
PI_3_4, PI_3_4_LO = 2.356194490192345, 9.184850993605148e-17  # 3π/4
PI_HALF, PI_HALF_LO = 2.677945044588987, 1.5527705369303147e-16  # π - atan(1/2)
PI, PI_LO = 3.141592653589793, 1.2246467991473532e-16  # π


@jit
def atan2(y: float, x: float) -> float:
    """``atan2(y, x)`` (rad, in ``[-π, π]``) without branches, within 2 ulp of numpy's.

    Parameters
    ----------
    y, x : float
        The point's coordinates (module docstring: the method, the special values).

    Returns
    -------
    float

    Examples
    --------
    >>> atan2(1.0, -1.0) == 3 * math.pi / 4
    True
    """
    ax, ay = abs(x), abs(y)
    swap = ay > ax  # atan2(|y|, |x|) = π/2 - atan(|x| / |y|)
    num = ax if swap else ay
    den = ay if swap else ax
    a = num / (den if den != 0.0 else 1.0)  # two zeros: a = 0 (and never a division by 0)
    a = 1.0 if (num == math.inf) & (den == math.inf) else a  # two infinities
    mid = a >= 0.4375
    top = a >= 0.6875
    c = 1.0 if top else (0.5 if mid else 0.0)
    t = (a - c) / (1.0 + c * a)  # exact c a; c = 0 gives t = a
    z = t * t
    w = z * z
    s1 = z * (AT0 + w * (AT2 + w * (AT4 + w * (AT6 + w * (AT8 + w * AT10)))))
    s2 = w * (AT1 + w * (AT3 + w * (AT5 + w * (AT7 + w * AT9))))
    neg = math.copysign(1.0, x) < 0.0  # x < 0 or x = -0.0
    # B for x >= 0: atan c, or π/2 - atan c if swapped; for x < 0: π - atan c, or π/2 + atan c
    b0 = PI_4 if top else (ATAN_HALF if mid else 0.0)
    b0l = PI_4_LO if top else (ATAN_HALF_LO if mid else 0.0)
    b1 = PI_4 if top else (ATAN_TWO if mid else PI_2)
    b1l = PI_4_LO if top else (ATAN_TWO_LO if mid else PI_2_LO)
    b2 = PI_3_4 if top else (PI_HALF if mid else PI)
    b2l = PI_3_4_LO if top else (PI_HALF_LO if mid else PI_LO)
    b3 = PI_3_4 if top else (PI_2_HALF if mid else PI_2)
    b3l = PI_3_4_LO if top else (PI_2_HALF_LO if mid else PI_2_LO)
    b = (b3 if swap else b2) if neg else (b1 if swap else b0)
    bl = (b3l if swap else b2l) if neg else (b1l if swap else b0l)
    st = -t if neg != swap else t
    r = b - ((st * (s1 + s2) - bl) - st)
    return math.copysign(r, y)

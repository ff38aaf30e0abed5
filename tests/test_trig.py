"""The project's sincos against numpy over the angles the engine sees (ntrailer._trig)."""

import math

import numba
import numpy as np
import pytest

from ntrailer._trig import sincos


@numba.njit(cache=False)
def _many(x, s, c):
    for i in range(x.shape[0]):
        s[i], c[i] = sincos(x[i])


def _both(x):
    x = np.asarray(x, dtype=float)
    s, c = np.empty_like(x), np.empty_like(x)
    _many(x, s, c)
    return s, c


def _ulps(got, want):
    """Error in units of the last place of the larger of |want| and 2^-1022."""
    return np.abs(got - want) / np.spacing(np.maximum(np.abs(want), 2.0**-1022))


@pytest.mark.parametrize("bound", [math.pi, 100.0, 1e5, 1e6])
def test_within_two_ulp_of_numpy(bound):
    x = np.random.default_rng(int(bound)).uniform(-bound, bound, 200_000)
    s, c = _both(x)
    for got, want in ((s, np.sin(x)), (c, np.cos(x))):
        assert np.abs(got - want).max() <= 2.3e-16
        large = np.abs(want) >= 1e-3
        assert _ulps(got[large], want[large]).max() <= 2.0


def test_multiples_of_quarter_pi_and_their_neighbours():
    """The reduction's edges: k switches at odd multiples of pi/4; zeros at pi/2 multiples."""
    k = np.arange(-20_000, 20_001)
    x = np.concatenate([k * (math.pi / 4), k * (math.pi / 2), [math.pi, -math.pi]])
    x = np.concatenate([x, np.nextafter(x, np.inf), np.nextafter(x, -np.inf)])
    s, c = _both(x)
    for got, want in ((s, np.sin(x)), (c, np.cos(x))):
        assert np.abs(got - want).max() <= 2.3e-16
        # near a zero of the result (a multiple of pi/2), the relative error stays small
        assert np.array_equal(got[want == 0.0], want[want == 0.0])
        tiny = (np.abs(want) < 1e-3) & (want != 0.0)
        assert (np.abs(got - want)[tiny] / np.abs(want[tiny])).max() <= 3e-16


def test_the_select_paths_agree_with_the_scalar_call():
    """The vectorised loop and a call from Python compute the same bits."""
    x = np.random.default_rng(1).uniform(-50, 50, 1000)
    s, c = _both(x)
    one = np.array([sincos(v) for v in x])
    assert np.array_equal(one[:, 0], s) and np.array_equal(one[:, 1], c)


def test_zeros_tiny_and_non_finite():
    for x in (0.0, -0.0, 1e-300, -1e-300, 5e-324, 1e-9):
        s, c = sincos(x)
        assert s == x and math.copysign(1.0, s) == math.copysign(1.0, x)
        assert c == math.cos(x)
    for x in (math.inf, -math.inf, math.nan):
        s, c = sincos(x)
        assert math.isnan(s) and math.isnan(c)


def test_large_angles_lose_accuracy_as_documented():
    x = np.random.default_rng(2).uniform(-1e9, 1e9, 10_000)
    s, c = _both(x)
    assert np.abs(s - np.sin(x)).max() < 1e-7 and np.abs(c - np.cos(x)).max() < 1e-7

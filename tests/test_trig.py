"""The project's sincos against numpy over the angles the engine sees (ntrailer._trig)."""

import math

import numba
import numpy as np
import pytest

from ntrailer._trig import atan2, sincos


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


@numba.njit(cache=False, error_model="numpy")
def _atan2_many(y, x, out):
    for i in range(x.shape[0]):
        out[i] = atan2(y[i], x[i])


def _atan2(y, x):
    y, x = np.broadcast_arrays(np.asarray(y, dtype=float), np.asarray(x, dtype=float))
    out = np.empty(x.size)
    _atan2_many(y.ravel(), x.ravel(), out)
    return out.reshape(x.shape)


def _same_bits(got, want):
    same = (got == want) & (np.signbit(got) == np.signbit(want))
    return same | (np.isnan(got) & np.isnan(want))


def test_atan2_within_two_ulp_of_numpy_over_the_plane():
    rng = np.random.default_rng(3)
    square = rng.uniform(-5.0, 5.0, (2, 400_000))
    sign = rng.choice([-1.0, 1.0], (2, 400_000))
    every_magnitude = sign * 10.0 ** rng.uniform(-300.0, 300.0, (2, 400_000))
    for y, x in (square, every_magnitude):
        got, want = _atan2(y, x), np.arctan2(y, x)
        assert _ulps(got, want).max() <= 2.0
        assert (got == want).mean() > 0.85  # most are numpy's bits


def test_atan2_on_the_axes_diagonals_and_the_reduction_edges():
    """|y|/|x| next to 7/16 and 11/16 (where c switches), 1 (the swap), 0 and inf."""
    r = np.array([7 / 16, 11 / 16, 1.0, 16 / 7, 16 / 11, 1e-20, 1e20])
    r = np.concatenate([r, np.nextafter(r, 0.0), np.nextafter(r, np.inf)])
    x = np.repeat(10.0 ** np.arange(-5.0, 6.0), r.size)
    y = np.tile(r, 11) * x
    for sy in (1.0, -1.0):
        for sx in (1.0, -1.0):
            got, want = _atan2(sy * y, sx * x), np.arctan2(sy * y, sx * x)
            assert _ulps(got, want).max() <= 2.0
    axes = np.array([1e-300, 0.5, 1.0, 3.0, 1e300])
    for y, x in ((axes, 0.0 * axes), (0.0 * axes, axes), (axes, axes), (axes, -axes)):
        for s in (1.0, -1.0):
            assert np.array_equal(_atan2(s * y, x), np.arctan2(s * y, x))
            assert np.array_equal(_atan2(s * x, -y), np.arctan2(s * x, -y))


def test_atan2_special_values_are_numpys():
    """Signed zeros, subnormals, infinities, NaN: every pair, bit for bit (sign included)."""
    values = [0.0, -0.0, 5e-324, -5e-324, 1e-310, 1.0, -1.0, -2.5, 1e308]
    values += [math.inf, -math.inf, math.nan]
    y, x = np.meshgrid(values, values)
    got, want = _atan2(y, x), np.arctan2(y, x)
    assert _same_bits(got, want).all()
    one = np.array([atan2(a, b) for a, b in zip(y.ravel(), x.ravel())])  # a call from Python
    assert _same_bits(one, got.ravel()).all()


def test_atan2_select_paths_agree_with_the_scalar_call():
    y, x = np.random.default_rng(4).uniform(-3.0, 3.0, (2, 1000))
    one = np.array([atan2(a, b) for a, b in zip(y, x)])
    assert np.array_equal(one, _atan2(y, x))

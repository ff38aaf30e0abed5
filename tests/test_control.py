"""The law of eq. (16), the Lyapunov function of eq. (15), frames and wrapping."""

import math

import numpy as np
import pytest

from ntrailer.control.law import Gains, goal_frame, lyapunov, paper_law, sign, wrap_angle

RNG = np.random.default_rng(7)


def test_wrap_angle_range_and_values():
    for a in RNG.uniform(-50, 50, 200):
        w = wrap_angle(a)
        assert -math.pi < w <= math.pi
        assert math.isclose(math.cos(w), math.cos(a), abs_tol=1e-12)
        assert math.isclose(math.sin(w), math.sin(a), abs_tol=1e-12)
    assert wrap_angle(math.pi) == math.pi
    assert wrap_angle(-math.pi) == math.pi
    assert wrap_angle(3 * math.pi) == pytest.approx(math.pi)


def test_sign_is_plus_minus_one():
    # eq. (14) read literally gives 0 for x < 0; the fixed sign is +-1.
    assert sign(0.0) == 1.0 and sign(2.0) == 1.0 and sign(-1e-9) == -1.0


def _grad_v(x, y):
    """Gradient of V = exp(-|x|/r^2), written out by hand."""
    r2 = x * x + y * y
    V = math.exp(-abs(x) / r2)
    s = 1.0 if x >= 0 else -1.0
    dVdx = V * (-s / r2 + 2 * abs(x) * x / r2**2)
    dVdy = V * (2 * abs(x) * y / r2**2)
    return V, dVdx, dVdy


def test_u_is_a_negative_multiple_of_the_lyapunov_gradient():
    g = Gains(10.0, 3.0)
    for _ in range(200):
        x, y = RNG.uniform(-3, 3, 2)
        th = RNG.uniform(-math.pi, math.pi)
        V, vx, vy = _grad_v(x, y)
        _, u = paper_law(x, y, th, g)
        r2 = x * x + y * y
        alpha = g.alpha_u * r2 * r2 / V
        assert u == pytest.approx(
            -alpha * (vx * math.cos(th) + vy * math.sin(th)), rel=1e-9, abs=1e-12
        )
        # so that dV/dt = grad V . (u e(th)) <= 0
        assert (vx * math.cos(th) + vy * math.sin(th)) * u <= 1e-15


def test_omega_aligns_with_the_dipole_field():
    g = Gains(10.0, 3.0)
    for _ in range(100):
        x, y = RNG.uniform(-3, 3, 2)
        th = RNG.uniform(-math.pi, math.pi)
        w, _ = paper_law(x, y, th, g)
        target = 2 * math.atan2(y, x)
        err = wrap_angle(target - th)
        assert w == pytest.approx(3.0 * err, abs=1e-9)
        assert abs(w) <= 3.0 * math.pi + 1e-12


def test_law_at_goal_is_zero():
    assert paper_law(0.0, 0.0, 0.0) == (0.0, 0.0)


def test_lyapunov_values():
    V = lyapunov([0.0, 0.0, 1.0, -1.0, 1e-3], [0.0, 2.0, 0.0, 0.0, 0.0])
    np.testing.assert_allclose(V, [0.0, 1.0, math.exp(-1.0), math.exp(-1.0), 0.0], atol=1e-300)
    assert np.all((V >= 0) & (V <= 1))


def test_goal_frame_rotates_and_wraps():
    goal = (2.0, -1.0, math.pi / 2)
    x, y, th = goal_frame(2.0, 0.5, math.pi / 2 + 0.25 + 4 * math.pi, goal)
    assert (x, y) == pytest.approx((1.5, 0.0), abs=1e-12)
    assert th == pytest.approx(0.25, abs=1e-12)


@pytest.mark.parametrize("au, aw", [(0.0, 3.0), (-1.0, 3.0), (10.0, float("inf")), ("10", 3.0)])
def test_bad_gains(au, aw):
    with pytest.raises(ValueError, match="alpha_"):
        Gains(au, aw)

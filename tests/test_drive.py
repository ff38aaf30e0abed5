"""ntrailer.model.drive: wheel speeds and steering angles keep the documented conventions."""

import math

import numpy as np
import pytest

from ntrailer.model.drive import car_like, car_like_inverse, differential_drive

RNG = np.random.default_rng(4)


def test_differential_drive_straight_spin_and_scaling():
    straight = differential_drive([0.0, 0.8], track=0.5, wheel_radius=0.1)
    np.testing.assert_allclose(straight, [8.0, 8.0])
    spin = differential_drive([2.0, 0.0], track=0.5, wheel_radius=0.1)
    np.testing.assert_allclose(spin, [-5.0, 5.0])  # on the spot: opposite wheels
    v = RNG.normal(size=(4, 3, 2))
    assert differential_drive(v, 0.5, 0.1).shape == (4, 3, 2)
    np.testing.assert_allclose(differential_drive(v, 0.5, 0.2), differential_drive(v, 0.5, 0.1) / 2)


def test_car_like_angle_range_and_the_relation_it_inverts():
    v = RNG.normal(size=(500, 2))
    steer = car_like(v, wheelbase=1.2)
    phi = steer[:, 0]
    assert np.all((phi > -math.pi / 2) & (phi <= math.pi / 2))
    np.testing.assert_array_equal(steer[:, 1], v[:, 1])
    # ω_0 = u_0 tan φ / ℓ, forwards and in reverse
    np.testing.assert_allclose(v[:, 1] * np.tan(phi) / 1.2, v[:, 0], atol=1e-12)
    np.testing.assert_allclose(car_like_inverse(steer, 1.2), v, atol=1e-12)


def test_reversing_steers_the_other_way_and_spinning_needs_a_right_angle():
    fwd, rev = car_like([[0.4, 1.0], [0.4, -1.0]], wheelbase=0.5)[:, 0]
    assert fwd == pytest.approx(math.atan(0.5 * 0.4)) and rev == pytest.approx(-fwd)
    spin = car_like([[1.0, 0.0], [-1.0, 0.0], [0.0, 0.0]], wheelbase=0.5)[:, 0]
    np.testing.assert_allclose(spin, [math.pi / 2, math.pi / 2, 0.0])

"""Kinematics: joint matrices, chains, state derivative, positions, scalar kernels."""

import math

import numpy as np
import pytest

from ntrailer.model.vehicle import (
    Vehicle,
    forward_chain,
    inverse_chain,
    joint_angles,
    joint_matrix,
    joint_matrix_inverse,
    positions,
    state_derivative,
    state_labels,
    state_rate,
    tractor_velocity,
)

RNG = np.random.default_rng(20261214)
MIXED = Vehicle.uniform(4, L=[0.05, 0.3, 0.8, 0.2], Lh=[0.17, -0.25, 0.4, 0.1])


@pytest.mark.parametrize("L, Lh", [(0.05, 0.17), (1.2, -0.4), (0.3, 2.0)])
def test_joint_matrix_times_inverse_is_identity(L, Lh):
    beta = RNG.uniform(-3.0, 3.0, size=50)
    prod = joint_matrix(beta, L, Lh) @ joint_matrix_inverse(beta, L, Lh)
    np.testing.assert_allclose(prod, np.broadcast_to(np.eye(2), prod.shape), atol=1e-12)
    np.testing.assert_allclose(np.linalg.det(joint_matrix(beta, L, Lh)), -Lh / L, rtol=1e-12)


def test_joint_matrix_inverse_refuses_on_axle_hitch():
    with pytest.raises(ValueError, match="Lh = 0"):
        joint_matrix_inverse(0.3, 0.5, 0.0)


def test_forward_then_inverse_chain_is_identity():
    q = RNG.normal(size=(20, MIXED.state_size))
    v0 = RNG.normal(size=(20, 2))
    v = forward_chain(q, v0, MIXED)
    back = inverse_chain(q, v[:, -1], MIXED)
    np.testing.assert_allclose(back, v, rtol=1e-10, atol=1e-12)


def test_forward_chain_is_product_of_joint_matrices():
    q = RNG.normal(size=MIXED.state_size)
    v0 = np.array([0.4, -1.3])
    beta = joint_angles(q)
    v = v0
    for i in range(MIXED.n):
        v = joint_matrix(beta[i], MIXED.L[i], MIXED.Lh[i]) @ v
    np.testing.assert_allclose(forward_chain(q, v0, MIXED)[-1], v, rtol=1e-12)


def test_lone_tractor_is_a_unicycle():
    veh = Vehicle.uniform(0)
    q = np.array([1.0, 2.0, 0.7])
    qdot = state_derivative(q, [0.3, 2.0], veh, slip=[0.1, -0.5])
    np.testing.assert_allclose(qdot, [1.5 * math.cos(0.7), 1.5 * math.sin(0.7), 0.4], rtol=1e-14)


def test_one_trailer_matches_hitch_velocity_formula():
    # Independent derivation: the hitch H = P0 - Lh e(th0) moves with
    # u0 e(th0) - Lh w0 e_perp(th0); the trailer axle P1 = H - L e(th1) has no
    # lateral velocity, so u1 = <H', e(th1)> and w1 = <H', e_perp(th1)> / L.
    L, Lh = 0.7, 0.4
    veh = Vehicle.uniform(1, L, Lh)
    th0, th1, w0, u0 = 0.9, 0.2, -0.6, 1.4
    e0, p0 = np.array([math.cos(th0), math.sin(th0)]), np.array([-math.sin(th0), math.cos(th0)])
    e1, p1 = np.array([math.cos(th1), math.sin(th1)]), np.array([-math.sin(th1), math.cos(th1)])
    hdot = u0 * e0 - Lh * w0 * p0
    u1, w1 = hdot @ e1, hdot @ p1 / L
    qdot = state_derivative([0.0, 0.0, th0, th1], [w0, u0], veh)
    np.testing.assert_allclose(qdot, [u1 * e1[0], u1 * e1[1], w0, w1], rtol=1e-12)


def test_positions_keep_hitch_lengths():
    q = RNG.normal(size=(10, MIXED.state_size))
    axles, hitches = positions(q, MIXED)
    for i in range(MIXED.n):
        d_front = np.linalg.norm(axles[:, i] - hitches[:, i], axis=-1)
        d_back = np.linalg.norm(hitches[:, i] - axles[:, i + 1], axis=-1)
        np.testing.assert_allclose(d_front, abs(MIXED.Lh[i]), rtol=1e-12)
        np.testing.assert_allclose(d_back, MIXED.L[i], rtol=1e-12)
    np.testing.assert_array_equal(axles[:, -1], q[:, :2])


def test_pure_functions_do_not_modify_inputs():
    q = RNG.normal(size=MIXED.state_size)
    v0 = np.array([0.2, 0.9])
    q0, v00 = q.copy(), v0.copy()
    state_derivative(q, v0, MIXED, [0.1, 0.1])
    forward_chain(q, v0, MIXED)
    inverse_chain(q, v0, MIXED)
    positions(q, MIXED)
    np.testing.assert_array_equal(q, q0)
    np.testing.assert_array_equal(v0, v00)


@pytest.mark.parametrize("n", [0, 1, 3, 7])
def test_scalar_kernels_match_reference(n):
    veh = Vehicle.uniform(n, RNG.uniform(0.05, 1.0, n).tolist(), RNG.uniform(0.1, 1.0, n).tolist())
    for _ in range(20):
        q = RNG.normal(size=n + 3)
        w, u, dw, du = RNG.normal(size=4)
        ref = state_derivative(q, [w, u], veh, [dw, du])
        fast = state_rate(q, w, u, veh, dw, du)
        np.testing.assert_allclose(fast, ref, rtol=1e-13, atol=1e-13)
        ref0 = inverse_chain(q, [w, u], veh)[0]
        fast0 = tractor_velocity(q, w, u, veh)
        np.testing.assert_allclose(fast0, ref0, rtol=1e-13, atol=1e-13)


def test_state_labels():
    assert state_labels(2) == ("x_n", "y_n", "theta_0", "theta_1", "theta_2")


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"n": 2, "L": [0.1, -0.2]}, "L_2 = -0.2 m must be > 0"),
        ({"n": 2, "L": 0.0}, "L_1 = 0 m must be > 0"),
        ({"n": 3, "L": [0.1, 0.2]}, "L has 2 values; give 1"),
        ({"n": 3, "Lh": [0.1, 0.2]}, "Lh has 2 values; give 1"),
        ({"n": 2, "Lh": float("nan")}, "Lh_1 = nan is not a finite number"),
        ({"n": -1}, "trailers = -1"),
        ({"n": 2.5}, "trailers = 2.5"),
    ],
)
def test_bad_geometry_is_refused(kwargs, message):
    with pytest.raises(ValueError, match=message.replace("(", r"\(").replace(")", r"\)")):
        Vehicle.uniform(**kwargs)


def test_on_axle_vehicle_is_not_invertible():
    veh = Vehicle.uniform(2, 0.5, [0.3, 0.0])
    assert not veh.invertible
    with pytest.raises(ValueError, match="Lh_2 = 0 .on-axle hitch."):
        veh.require_invertible()


def test_equal_vehicles_share_one_read_only_table_but_a_signed_zero_hitch_keeps_its_sign():
    a = Vehicle((0.05, 0.3), (0.17, -0.1))
    b = Vehicle((0.05, 0.3), (0.17, -0.1))
    assert a is not b and a.coefficients is b.coefficients
    assert not a.coefficients.flags.writeable
    plus, minus = Vehicle((0.05,), (0.0,)), Vehicle((0.05,), (-0.0,))
    assert plus == minus  # equal as values, so equal keys of a cache
    assert plus.coefficients[0, 5] == math.inf and minus.coefficients[0, 5] == -math.inf

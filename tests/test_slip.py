"""Slip profiles (eq. 26 and others) and the two slip estimators (eqs. 17-19)."""

import math

import numpy as np
import pytest

from ntrailer.model.slip import SlipProfile, estimate_model, estimate_paper, parse_slip


def test_paper_pulse():
    p = parse_slip("paper")
    assert p(0.0) == (0.0, 0.0) and p(0.0499) == (0.0, 0.0)
    assert p(0.05) == (1.0, 1.0) and p(0.2) == (1.0, 1.0)
    assert p(0.2001) == (0.0, 0.0)


@pytest.mark.parametrize(
    "spec, t, expected",
    [
        ("none", 3.0, (0.0, 0.0)),
        ("constant:0.5,-0.2", 7.0, (0.5, -0.2)),
        ("step:1,0.3,0.4", 0.99, (0.0, 0.0)),
        ("step:1,0.3,0.4", 1.0, (0.3, 0.4)),
        ("pulse:1,2,0.3,0.4", 1.5, (0.3, 0.4)),
        ("pulse:1,2,0.3,0.4", 2.5, (0.0, 0.0)),
        ("sine:0.5,0.2,2", 0.125, (0.5, 0.2)),
        ("sine:0.5,0.2,2,1.5707963267948966", 0.0, (0.5, 0.2)),
        (" Constant : 1 , 2 ", 0.0, (1.0, 2.0)),
    ],
)
def test_profiles(spec, t, expected):
    assert parse_slip(spec)(t) == pytest.approx(expected, abs=1e-12)


@pytest.mark.parametrize("spec", ["none", "paper", "constant:0.5,-0.2", "sine:0.5,0.2,2,0.3"])
def test_spec_round_trip(spec):
    p = parse_slip(spec)
    assert parse_slip(p.spec) == p


@pytest.mark.parametrize(
    "spec, message",
    [
        ("wobble", "unknown slip profile 'wobble'"),
        ("constant:1", "takes DW,DU, got 1"),
        ("constant:1,2,3", "takes DW,DU, got 3"),
        ("constant:a,2", "'a' is not a number"),
        ("constant:", "has no values"),
        ("step:1,nan,2", "DW = nan is not a finite"),
        ("pulse:2,1,1,1", "T1 = 1 s is before T0 = 2 s"),
        ("sine:1,1,-2", "FREQ = -2 Hz must be >= 0"),
        ("paper:1", "takes no values"),
    ],
)
def test_bad_specs(spec, message):
    with pytest.raises(ValueError, match=message):
        parse_slip(spec)


def test_unknown_kind_in_dataclass():
    with pytest.raises(ValueError, match="unknown slip profile"):
        SlipProfile("bogus")


def test_paper_estimator_exact_for_straight_motion():
    # Straight motion at constant velocity plus constant slip: the finite
    # difference recovers the slip exactly (no drift within the sample).
    dt, th = 0.01, 0.4
    u, du = 1.5, 0.3
    q_prev = [0.0, 0.0, th, th]
    q = [(u + du) * math.cos(th) * dt, (u + du) * math.sin(th) * dt, th, th]
    assert estimate_paper(q, q_prev, (0.0, u), dt) == pytest.approx((0.0, du), abs=1e-12)


def test_paper_estimator_reads_heading_slip():
    dt = 0.002
    q_prev = [1.0, 2.0, 0.1, 0.3]
    q = [1.0, 2.0, 0.1, 0.3 + (0.5 + 0.25) * dt]
    assert estimate_paper(q, q_prev, (0.5, 0.0), dt) == pytest.approx((0.25, 0.0), abs=1e-12)


def test_model_estimator_projects_the_residual():
    dt, th = 0.001, 1.1
    pred = [0.3, 0.4, 0.0, th]
    q = [0.3 + 0.2 * math.cos(th) * dt, 0.4 + 0.2 * math.sin(th) * dt, 0.0, th + 0.7 * dt]
    est = estimate_model(q, pred, dt)
    assert est[0] == pytest.approx(0.7, rel=1e-9)
    assert est[1] == pytest.approx(0.2, rel=1e-6)
    # A lateral residual (not reachable by slip along the axle) is projected out.
    q_lat = [0.3 - 0.5 * math.sin(th) * dt, 0.4 + 0.5 * math.cos(th) * dt, 0.0, th]
    assert estimate_model(q_lat, pred, dt) == pytest.approx((0.0, 0.0), abs=1e-9)


def test_model_estimator_with_sensitivity_solves_least_squares():
    dt = 0.001
    pred = np.array([0.0, 0.0, 0.0, 0.2])
    sw = np.array([0.0001, 0.0002, 0.0, 0.001])  # response to a unit delta_w
    su = np.array([0.001, 0.0003, 0.0, -0.00005])  # response to a unit delta_u
    truth = (0.8, -0.35)
    q = pred + truth[0] * sw + truth[1] * su
    est = estimate_model(list(q), list(pred), dt, (list(pred + sw), list(pred + su)))
    assert est == pytest.approx(truth, rel=1e-9)


def test_paper_estimator_does_not_read_a_saturated_input_as_slip():
    """It compares the motion with the velocity of the input applied, not the one asked for."""
    import ntrailer as nt

    r = nt.simulate(estimator="paper", u_max=0.5, duration=2.0)
    assert np.abs(r.tractor_command[:, 1]).max() > 5.0  # the limit cuts the command hard
    # what remains is the drift within a sample that eqs. (17)-(19) read as slip
    assert np.abs(r.slip_estimate_raw[1:]).max() < 0.02
    pulse = nt.simulate(estimator="paper", u_max=0.5, slip="paper", duration=0.4)
    inside = (pulse.t[:-1] >= 0.1) & (pulse.t[:-1] <= 0.2)
    np.testing.assert_allclose(pulse.slip_estimate_raw[inside, 1], 1.0, atol=0.05)

"""model.path: path files and refusals, the table, curvature, the follow radius, metrics."""

import dataclasses
import math
import runpy
import sys
from pathlib import Path as FilePath

import numpy as np
import pytest

import ntrailer.model.path as P
from ntrailer import InputError, Vehicle
from ntrailer.model.path import (
    Path,
    lateral_errors,
    load_path,
    min_follow_radius,
    nearest,
    steady_turn,
    tracking_metrics,
)
from ntrailer.model.vehicle import inverse_chain

EXAMPLES = FilePath(__file__).resolve().parent.parent / "examples" / "paths"
PAPER = Vehicle()
TRAINS = [  # the paper's, and trains of docs/strategy.md
    PAPER,
    Vehicle.uniform(1, L=0.3, Lh=0.2),
    Vehicle.uniform(2, L=(0.4, 0.2), Lh=(0.3, 0.15)),
    Vehicle.uniform(4, L=(0.1, 0.2, 0.15, 0.1), Lh=(0.17, 0.1, 0.2, 0.12)),
    Vehicle.uniform(5, L=(0.3, 0.2, 0.25, 0.2, 0.3), Lh=(0.2, 0.25, 0.2, 0.3, 0.2)),
]


def circle(R, step=0.01, angle=math.pi, ccw=True):
    """Points on a circle of radius R through the origin, heading -x at the start."""
    m = math.ceil(R * angle / step)
    a = np.linspace(0.0, angle, m + 1) * (1 if ccw else -1)
    # centre (0, -R) for a counter-clockwise turn of the points' direction from -x
    c = -R if ccw else R
    return np.stack([-R * np.sin(np.abs(a)), c + (-c) * np.cos(a)], axis=1)


def write(tmp_path, text, name="p.csv"):
    f = tmp_path / name
    if isinstance(text, bytes):
        f.write_bytes(text)
    else:
        f.write_text(text, encoding="utf-8")
    return f


def refused(call, *words):
    with pytest.raises(InputError) as info:
        call()
    message = str(info.value)
    assert "\n" not in message, message
    for word in words:
        assert word in message, message
    return message


# --- bad files -------------------------------------------------------------------------

# (file content, the words the one-line message must contain)
BAD_FILES = [
    ("", ["is empty", "header 'x,y'"]),
    ("\n\n", ["is empty"]),
    ("0,0\n1,1\n", ["line 1", "no header", "'0,0'"]),
    ("x,z\n0,0\n1,1\n", ["line 1", "unknown column 'z'"]),
    ("x\n0\n1\n", ["line 1", "no column 'y'"]),
    ("x,y,x\n0,0,0\n", ["line 1", "column 'x' appears twice"]),
    ("x,y\n", ["has 0 point(s)", "at least 2"]),
    ("x,y\n0,0\n", ["has 1 point(s)", "at least 2"]),
    ("x,y\n0,0\n1,abc\n", ["line 3", "y = 'abc' is not a number"]),
    ("x,y\n0,0\n,1\n", ["line 3", "x = '' is not a number"]),
    ("x,y\n0,0\nnan,1\n", ["line 3", "x = 'nan' is not a finite number"]),
    ("x,y\n0,0\n1,inf\n", ["line 3", "y = 'inf' is not a finite number"]),
    ("x,y\n0,0\n1,-Infinity\n", ["line 3", "y = '-Infinity' is not a finite number"]),
    ("x,y\n0,0\n1,0,2\n", ["line 3", "3 value(s)", "2 column(s)"]),
    ("x,y\n0,0\n1,0\n1,0\n2,0\n", ["line 4", "(1, 0) repeats", "zero-length segment"]),
    ("x,y\n0,0\n0,0\n", ["line 3", "(0, 0) repeats"]),
    ("x,y,direction\n0,0,-1\n1,0,0\n2,0,-1\n", ["line 3", "direction = '0' is not +1 or -1"]),
    ("x,y,direction\n0,0,2\n1,0,-1\n", ["line 2", "direction = '2'"]),
    ("x,y,direction\n0,0,0.5\n1,0,-1\n", ["line 2", "direction = '0.5'"]),
    ("x,y,direction\n0,0,back\n1,0,-1\n", ["line 2", "direction = 'back'"]),
    ("x,y,direction\n0,0,nan\n1,0,-1\n", ["line 2", "direction = 'nan'"]),
    ("x,y,direction\n0,0,\n1,0,-1\n2,0,-1\n", ["line 2", "direction is empty"]),
    ("x,y,direction\n0,0,-1\n1,0,-1\n2,0,1\n", ["line 4", "direction = +1 differs", "(-1)"]),
    ("x,y,direction\n0,0,\n1,abc,-1\n", ["line 2", "direction is empty"]),  # the first error
    ("x,y\n0,0\n1e10,0\n", ["line 3", "x = 1e+10 m is beyond ±1e+09 m"]),
    ('x,y\n0,0\n"1,0\n', ["line 3", "1 value(s)"]),  # an open quote
    ("x,y\n0,0\n1,\x000\n", ["line 3", "y = '\\x000' is not a number"]),
    ("x,y\n0,0\n1," + "0" * 200_000 + "\n", ["line 3", "not CSV", "field larger"]),
    # blank lines are skipped but counted
    ("x,y\n\n0,0\n\n1,abc\n", ["line 5", "y = 'abc'"]),
    (b"x,y\n0,0\n\xff,1\n", ["not UTF-8"]),
]


@pytest.mark.parametrize("text, words", BAD_FILES, ids=[str(i) for i in range(len(BAD_FILES))])
def test_a_bad_file_is_refused_in_one_line_naming_the_file_line_and_value(tmp_path, text, words):
    f = write(tmp_path, text)
    refused(lambda: load_path(f), f"path file {str(f)!r}", *words)


def test_a_missing_file_or_a_folder_is_refused(tmp_path):
    refused(lambda: load_path(tmp_path / "none.csv"), "none.csv", "does not exist")
    refused(lambda: load_path(tmp_path), "is a folder")


def test_a_turn_tighter_than_the_train_is_refused_naming_the_point_and_its_radius(tmp_path):
    # a 0.3 m circle, sampled every cm: tighter than the paper's train can follow
    xy = circle(0.3, angle=1.0)
    text = "x,y\n" + "".join(f"{x:.9f},{y:.9f}\n" for x, y in xy)
    f = write(tmp_path, text)
    radius = min_follow_radius(PAPER)
    message = refused(
        lambda: load_path(f, min_radius=radius),
        "line 3",  # point 1, the first interior point
        "with a radius of 0.3 m",
        "tighter than the 0.485 m",
    )
    assert "at (-0.00999815, -0.000166651)" in message  # the point's coordinates
    assert load_path(f, min_radius=0.29).points.shape == xy.shape
    assert load_path(f).points.shape == xy.shape  # no check without min_radius
    # a sharp corner of a coarse path: 90 degrees over 1 m segments, radius 2/pi m
    corner = write(tmp_path, "x,y\n0,0\n-1,0\n-1,1\n", "corner.csv")
    refused(lambda: load_path(corner, min_radius=1.0), "line 3", "radius of 0.637 m")
    assert load_path(corner, min_radius=0.6).length == 2.0


@pytest.mark.parametrize("bad", [0, 2, 0.5, "reverse", True, None])
def test_a_bad_direction_argument_is_refused(tmp_path, bad):
    f = write(tmp_path, "x,y\n0,0\n1,0\n")
    refused(lambda: load_path(f, direction=bad), "direction = ", "is not +1 or -1")


@pytest.mark.parametrize("bad", [-1.0, math.nan, math.inf, "1", True])
def test_a_bad_min_radius_is_refused(tmp_path, bad):
    f = write(tmp_path, "x,y\n0,0\n1,0\n")
    refused(lambda: load_path(f, min_radius=bad), "min_radius = ")


def test_too_many_points_are_refused(tmp_path, monkeypatch):
    monkeypatch.setattr(P, "MAX_POINTS", 3)
    f = write(tmp_path, "x,y\n0,0\n1,0\n2,0\n3,0\n")
    refused(lambda: load_path(f), "more than 3 points")
    refused(lambda: Path.from_arrays([[0, 0], [1, 0], [2, 0], [3, 0]]), "at most 3")


# --- good files ------------------------------------------------------------------------


def test_the_direction_column_and_the_default_direction(tmp_path):
    plain = write(tmp_path, "x,y\n0,0\n-1,0\n-2,0\n", "a.csv")
    assert load_path(plain).directions.tolist() == [-1, -1]
    assert load_path(plain, direction=1).directions.tolist() == [1, 1]
    # the column wins over the argument; a last row may be empty or match the one before
    for last in ("1", "", "+1", "1.0"):
        f = write(tmp_path, f"x,y,direction\n0,0,-1\n-1,0,1\n0.5,0,{last}\n", "b.csv")
        path = load_path(f, direction=-1)
        assert path.directions.tolist() == [-1, 1]
        assert path.cusps.tolist() == [1]
    # any order, spaces, case, a byte-order mark, CRLF, blank lines
    f = write(tmp_path, "\ufeff Direction , Y ,X\r\n\r\n-1 , 0, 0\r\n-1,0,-1\r\n,1,-1\r\n", "c.csv")
    path = load_path(f)
    assert path.points.tolist() == [[0, 0], [-1, 0], [-1, 1]]
    assert path.directions.tolist() == [-1, -1]


def test_from_arrays_applies_the_same_checks_naming_the_point():
    ok = [[0, 0], [1, 0], [2, 0]]
    refused(lambda: Path.from_arrays([[0, 0]]), "path has 1 point(s)", "at least 2")
    refused(lambda: Path.from_arrays([0, 1, 2]), "shape (3,)", "(N, 2)")
    refused(lambda: Path.from_arrays([["a", 0], [1, 0]]), "not an array of numbers")
    refused(lambda: Path.from_arrays([[0, 0], [1, np.nan]]), "point 1", "y = nan")
    refused(lambda: Path.from_arrays([[0, 0], [np.inf, 1]]), "point 1", "x = inf")
    refused(lambda: Path.from_arrays([[0, 0], [1, 0], [1, 0]]), "point 2", "(1, 0) repeats")
    refused(lambda: Path.from_arrays(ok, [1, 0]), "point 1", "direction = 0 ")
    refused(lambda: Path.from_arrays(ok, [1, 0.5]), "point 1", "direction = 0.5 ")
    refused(lambda: Path.from_arrays(ok, [1]), "3 points but 1 directions")
    refused(lambda: Path.from_arrays(ok, ["a", "b"]), "1-D array of +1 and -1")
    refused(lambda: Path.from_arrays(ok, direction=0), "direction = 0 ")
    refused(lambda: Path.from_arrays(ok, [-1, 1, -1]), "point 2", "must match")
    assert Path.from_arrays(ok, [-1, 1, 1]).directions.tolist() == [-1, 1]  # one per point
    assert Path.from_arrays(ok, [1.0, -1.0]).directions.dtype == np.int64
    corner = [[0, 0], [-1, 0], [-1, 1]]
    refused(lambda: Path.from_arrays(corner, min_radius=1.0), "point 1:", "radius of 0.637 m")
    # the constructor checks as well (all but the curvature, which needs a train)
    refused(lambda: Path(np.array([[0.0, 0.0], [0.0, 0.0]]), np.array([-1])), "repeats")
    refused(lambda: Path(np.array(ok, float), np.array([1, 3])), "direction = 3 ")


def test_a_path_is_immutable_comparable_and_hashable():
    a = Path.from_arrays([[0, 0], [-1, 0], [-2, 1]])
    b = Path.from_arrays(np.array([[0, 0], [-1, 0], [-2, 1]], dtype=float), [-1, -1])
    assert a == b and hash(a) == hash(b) and a != Path.from_arrays([[0, 0], [-1, 0]])
    with pytest.raises(dataclasses.FrozenInstanceError):
        a.points = np.zeros((2, 2))  # type: ignore[misc]
    with pytest.raises(ValueError):
        a.points[0, 0] = 1.0
    with pytest.raises(ValueError):
        a.directions[0] = 1
    table = a.table
    table[0, 0] = 5.0  # a fresh copy: the path is unchanged
    assert a.points[0, 0] == 0.0
    assert repr(a) == "Path(3 points, 2.414 m, reverse, 0 cusp(s))"


# --- the table, lengths, headings, curvature -------------------------------------------


def test_table_length_cusps_and_sections_by_hand():
    # reverse 3 m along -x, stop, forward 4 m along +y
    path = Path.from_arrays([[0, 0], [-3, 0], [-3, 4], [-3, 5]], [-1, 1, 1])
    assert path.length == 8.0
    np.testing.assert_array_equal(
        path.table,
        [[0, 0, 0, -1], [-3, 0, 3, 1], [-3, 4, 7, 1], [-3, 5, 8, 1]],
    )
    assert path.table.dtype == np.float64 and path.table.flags.c_contiguous
    assert P.TABLE_COLUMNS == ("x", "y", "s", "direction")
    assert path.cusps.tolist() == [1]
    assert path.sections == ((0, 1), (1, 3))
    np.testing.assert_allclose(path.heading, [math.pi, math.pi / 2, math.pi / 2])
    # the trailer: heading 0 reversing towards -x, then pi/2 going forward along +y
    np.testing.assert_allclose(path.trailer_heading, [0, math.pi / 2, math.pi / 2])
    # turning angle over the mean length: pi/2 over (3 + 4)/2 at the cusp, 0 after
    np.testing.assert_allclose(path.curvature, [(math.pi / 2) / 3.5, 0.0])
    np.testing.assert_array_equal(path.start_state(2), [0, 0, 0, 0, 0])
    two = Path.from_arrays([[0, 0], [1, 1]], direction=1)
    assert two.sections == ((0, 1),) and two.cusps.size == 0 and two.curvature.size == 0
    np.testing.assert_allclose(two.table[:, 2:], [[0, 1], [math.sqrt(2), 1]])


def test_a_cusp_that_goes_straight_back_has_no_curvature():
    path = Path.from_arrays([[0, 0], [-1, 0], [-2, 0], [-1, 0], [0, 0]], [-1, -1, 1, 1])
    np.testing.assert_allclose(path.curvature, 0.0, atol=1e-15)
    np.testing.assert_allclose(path.trailer_heading, 0.0, atol=1e-15)
    assert path.cusps.tolist() == [2] and path.length == 4.0
    # the same polyline without the cusp folds by pi: the tightest turn there is
    folded = Path.from_arrays([[0, 0], [-1, 0], [-2, 0], [-1, 0], [0, 0]])
    assert folded.curvature[1] == pytest.approx(math.pi)


@pytest.mark.parametrize("R", [0.3, 1.0, 1.5, 10.0])
@pytest.mark.parametrize("step", [0.01, 0.1])
@pytest.mark.parametrize("ccw", [True, False])
@pytest.mark.parametrize("direction", [-1, 1])
def test_a_sampled_circle_has_curvature_one_over_r(R, step, ccw, direction):
    path = Path.from_arrays(circle(R, step=step, ccw=ccw), direction=direction)
    kappa = path.curvature
    np.testing.assert_allclose(np.abs(kappa), 1.0 / R, rtol=0.01)
    assert np.all(np.sign(kappa) == (1 if ccw else -1))  # left turns are positive
    m = len(path.points) - 1  # chords of delta = pi / m: 2 R sin(delta / 2) each
    assert path.length == pytest.approx(m * 2 * R * math.sin(math.pi / m / 2), rel=1e-12)
    assert path.table[-1, 2] == path.length
    # the trailer's heading turns by the same angle, either direction of travel
    turned = path.trailer_heading[-1] - path.trailer_heading[0]
    assert turned == pytest.approx((1 if ccw else -1) * math.pi * (1 - step / (math.pi * R)), 0.02)


# --- the train: steady turn and follow radius -------------------------------------------


@pytest.mark.parametrize("vehicle", TRAINS, ids=lambda v: f"n{v.n}")
@pytest.mark.parametrize("R", [0.9, 1.5, 4.0])
@pytest.mark.parametrize("u", [-0.5, 0.5])
def test_the_steady_turn_is_the_fixed_point_of_the_inverse_chain(vehicle, R, u):
    beta, radii = steady_turn(vehicle, R)
    # the headings of a train bent by beta, the last trailer at heading 0
    theta = np.concatenate([np.cumsum(beta[::-1])[::-1], [0.0]])
    q = np.concatenate([[0.0, 0.0], theta])
    v = inverse_chain(q, [u / R, u], vehicle)
    # every unit turns at the last trailer's rate (so no joint moves) on its own radius
    np.testing.assert_allclose(v[:, 0], u / R, rtol=1e-12)
    np.testing.assert_allclose(v[:, 1] / v[:, 0], radii, rtol=1e-12)
    assert np.all(beta > 0)  # a left turn bends every joint left


def test_steady_turn_by_hand():
    beta, radii = steady_turn(Vehicle.uniform(1, L=1.0, Lh=0.0), [1.0, 2.0])
    np.testing.assert_allclose(beta[:, 0], [math.pi / 4, math.atan(0.5)])
    np.testing.assert_allclose(radii, [[math.sqrt(2), 1], [math.sqrt(5), 2]])
    # no steady turn once the tractor would turn about a point ahead of its axle
    beta, radii = steady_turn(Vehicle.uniform(1, L=0.05, Lh=0.17), 0.1)
    assert np.isnan(beta[0]) and np.isnan(radii[0]) and radii[1] == 0.1
    assert steady_turn(Vehicle.uniform(0), 1.0)[0].shape == (0,)


@pytest.mark.parametrize("vehicle", TRAINS, ids=lambda v: f"n{v.n}")
def test_min_follow_radius_is_where_the_steady_joints_reach_beta_max(vehicle):
    R = min_follow_radius(vehicle)
    assert np.abs(steady_turn(vehicle, R)[0]).max() == pytest.approx(math.pi / 6, abs=1e-8)
    assert np.abs(steady_turn(vehicle, R * (1 - 1e-6))[0]).max() > math.pi / 6
    radii = R * np.geomspace(1, 100, 200)
    assert np.all(np.abs(steady_turn(vehicle, radii)[0]) <= math.pi / 6 + 1e-9)
    # a tighter bound asks for a wider circle; so does a car-like tractor
    assert min_follow_radius(vehicle, beta_max=0.2) > R
    wide = min_follow_radius(vehicle, tractor_radius=2.0)
    assert steady_turn(vehicle, wide)[1][0] == pytest.approx(2.0, rel=1e-8)


def test_min_follow_radius_values():
    assert min_follow_radius(PAPER) == pytest.approx(0.48455, abs=1e-5)
    # the safe strategy's train radius, twice the longest unit, bends the paper's train 34 deg
    assert np.degrees(steady_turn(PAPER, 0.44)[0].max()) == pytest.approx(34.3, abs=0.1)
    assert min_follow_radius(Vehicle.uniform(0)) == 0.0
    assert min_follow_radius(Vehicle.uniform(0), tractor_radius=0.7) == 0.7
    # one on-axle trailer: beta = atan(L/R) = 30 deg at R = L sqrt(3)
    assert min_follow_radius(Vehicle.uniform(1, 0.5, 0.0)) == pytest.approx(0.5 * math.sqrt(3))
    for bad in (0.0, math.pi / 2, -0.1, math.nan, "0.5", True):
        refused(lambda bad=bad: min_follow_radius(PAPER, beta_max=bad), "beta_max = ")
    for bad in (-1.0, math.inf, math.nan, None):
        refused(lambda bad=bad: min_follow_radius(PAPER, tractor_radius=bad), "tractor_radius")


def reverse_along_arcs(vehicle, curvatures, arc, u=-0.5, dt=0.01):
    """Max |beta| when the last trailer reverses exactly along arcs of given curvatures.

    RK4 of the inverse chain, the last trailer's (omega_n, u_n) = (u kappa, u), from a
    straight train; one arc of length ``arc`` (m) per curvature.
    """

    def rate(q, kappa):
        v = inverse_chain(q, [u * kappa, u], vehicle)
        return np.concatenate([[u * math.cos(q[-1]), u * math.sin(q[-1])], v[:, 0]])

    q = np.zeros(vehicle.n + 3)
    peaks = []
    for kappa in curvatures:
        peak = 0.0
        for _ in range(round(arc / abs(u) / dt)):
            k1 = rate(q, kappa)
            k2 = rate(q + 0.5 * dt * k1, kappa)
            k3 = rate(q + 0.5 * dt * k2, kappa)
            k4 = rate(q + dt * k3, kappa)
            q = q + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
            peak = max(peak, float(np.abs(q[2:-1] - q[3:]).max()))
        peaks.append(peak)
    return peaks


@pytest.mark.parametrize("vehicle", TRAINS, ids=lambda v: f"n{v.n}")
def test_reversing_at_the_follow_radius_keeps_the_joints_within_60_degrees(vehicle):
    # the measurement quoted in min_follow_radius's docstring: an S-curve of two arcs
    # at the tightest radius, long enough for the joints to settle on each
    R = min_follow_radius(vehicle)
    arc = max(3.0, 16 * max(vehicle.Lh))
    into, flip = reverse_along_arcs(vehicle, [1 / R, -1 / R], arc)
    beta_max = math.pi / 6
    assert into <= beta_max * (1 + 1e-3)  # from straight: no overshoot
    assert flip <= 1.56 * beta_max * (1 + 1e-3)  # the flip: at most 1.56 beta_max
    assert flip < math.radians(60)
    if vehicle == PAPER:
        assert flip == pytest.approx(1.04 * beta_max, abs=0.01 * beta_max)


# --- metrics ---------------------------------------------------------------------------


def test_lateral_errors_by_hand():
    # an L: (0, 0) -> (-2, 0) -> (-2, 2)
    path = Path.from_arrays([[0, 0], [-2, 0], [-2, 2]])
    on = [[0, 0], [-1, 0], [-2, 0], [-2, 1.5], [-2, 2]]
    np.testing.assert_array_equal(lateral_errors(path, on), 0.0)
    off = [[-1, 0.3], [-1, -0.3], [-1.5, 1.0], [-2.5, 1.0], [1, 0], [0.3, -0.4], [-2, 3]]
    # beside a segment; inside the corner the nearer segment counts; beyond an end,
    # the distance to that end (3-4-5 off the first point)
    np.testing.assert_allclose(lateral_errors(path, off), [0.3, 0.3, 0.5, 0.5, 1, 0.5, 1])
    # outside the corner: the distance to the corner point
    assert lateral_errors(path, [[-3, -1]])[0] == pytest.approx(math.sqrt(2))
    distance, s, segment = nearest(path, [[-1, 0.3], [-2.5, 1.0], [1, 0], [-2, 3]])
    np.testing.assert_allclose(s, [1, 3, 0, 4])
    assert segment.tolist() == [0, 1, 0, 1]
    # any leading shape
    assert lateral_errors(path, np.zeros((3, 4, 2))).shape == (3, 4)
    assert lateral_errors(path, [-1, 0.25]).shape == ()
    refused(lambda: lateral_errors(path, [[1, 2, 3]]), "shape (1, 3)")


def test_lateral_errors_on_a_circle_and_in_blocks(monkeypatch):
    R = 1.5
    path = Path.from_arrays(circle(R, step=0.01))
    a = np.linspace(0.05, 3.0, 57)
    for offset in (-0.2, 0.0, 0.1):
        r = R + offset  # points at a known distance from the circle's centre (0, -R)
        xy = np.stack([-r * np.sin(a), -R + r * np.cos(a)], axis=1)
        # the chords lie inside the circle by at most R (1 - cos(delta/2)) ~ 8 um
        np.testing.assert_allclose(lateral_errors(path, xy), abs(offset), atol=1e-5)
    # blocks of a few pairs give the same answer as one block
    rng = np.random.default_rng(0)
    xy = rng.uniform(-3, 1, size=(300, 2))
    whole = lateral_errors(path, xy)
    monkeypatch.setattr(P, "_BLOCK", 7 * 471)
    np.testing.assert_array_equal(lateral_errors(path, xy), whole)
    # against a brute-force loop over the segments
    A, B = path.points[:-1], path.points[1:]
    for p, d in zip(xy[:20], whole[:20]):
        t = np.clip(((p - A) * (B - A)).sum(1) / ((B - A) ** 2).sum(1), 0, 1)
        assert d == pytest.approx(np.hypot(*(A + t[:, None] * (B - A) - p).T).min())


def test_tracking_metrics_by_hand():
    path = Path.from_arrays([[0, 0], [-2, 0]])
    # the last trailer at 3, 4, 0 cm off the path, the end 5 cm short and 0 cm aside
    q = np.array([[0, 0.03, 0, 0, 0], [-1, -0.04, 0, 0, 0], [-1.95, 0.0, 0.1, 0.1, 0.1]])
    m = tracking_metrics(path, q)
    assert set(m) == {"tracking_error_rms", "tracking_error_max", "end_error"}
    assert m["tracking_error_rms"] == pytest.approx(math.sqrt((0.03**2 + 0.04**2) / 3))
    assert m["tracking_error_max"] == pytest.approx(0.04)
    assert m["end_error"] == pytest.approx(0.05)
    assert all(type(v) is float for v in m.values())
    # beyond the end, the lateral error is the distance to the end point as well
    m = tracking_metrics(path, [[-2.3, 0.4, 0, 0]])
    assert m["tracking_error_max"] == pytest.approx(0.5) == m["end_error"]
    q[1, 0] = np.nan
    assert all(math.isnan(v) for k, v in tracking_metrics(path, q).items() if k != "end_error")
    refused(lambda: tracking_metrics(path, np.zeros(5)), "state of shape (5,)")
    refused(lambda: tracking_metrics(path, np.zeros((0, 5))), "state of shape (0, 5)")


# --- the example files -----------------------------------------------------------------


def test_the_example_paths_load_and_are_what_the_readme_says():
    radius = min_follow_radius(PAPER)
    s = load_path(EXAMPLES / "s_curve.csv", min_radius=radius)
    assert s.points.shape == (401, 2) and s.length == pytest.approx(4.0, abs=1e-5)  # chords
    assert set(s.directions.tolist()) == {-1} and s.cusps.size == 0
    kappa = s.curvature
    np.testing.assert_allclose(kappa[:199], -1 / 1.5, rtol=0.01)  # clockwise first
    np.testing.assert_allclose(kappa[200:], 1 / 1.5, rtol=0.01)
    np.testing.assert_allclose(s.points[-1], [-2.9158, 2.2943], atol=1e-4)
    assert s.trailer_heading[0] == pytest.approx(0.0, abs=0.004)
    assert s.trailer_heading.min() == pytest.approx(-4 / 3, abs=0.004)
    np.testing.assert_array_equal(s.points[0], [0, 0])
    assert load_path(EXAMPLES / "s_curve.csv", direction=1).directions[0] == 1

    arc = load_path(EXAMPLES / "arc.csv", min_radius=radius)
    np.testing.assert_allclose(arc.curvature, 1.0, rtol=0.01)
    assert arc.length == pytest.approx(math.pi / 2, rel=1e-4)
    np.testing.assert_allclose(arc.points[-1], [-1, -1], atol=1e-9)

    cusp = load_path(EXAMPLES / "cusp.csv", min_radius=radius)
    assert cusp.cusps.tolist() == [218] and cusp.sections == ((0, 218), (218, 436))
    assert cusp.directions[0] == -1 and cusp.directions[-1] == 1
    assert cusp.length == pytest.approx(4.356, abs=1e-3)
    assert np.all(np.abs(np.diff(cusp.trailer_heading)) < 0.01)  # no jump at the cusp
    assert cusp.trailer_heading[-1] == pytest.approx(-math.pi / 2, abs=1e-6)


def test_make_paths_reproduces_the_example_files(tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(sys, "argv", ["make_paths.py", str(tmp_path)])
    runpy.run_path(str(EXAMPLES / "make_paths.py"), run_name="__main__")
    for name in ("s_curve.csv", "arc.csv", "cusp.csv"):
        assert (tmp_path / name).read_bytes() == (EXAMPLES / name).read_bytes(), name
    assert "cusp.csv: Path(437 points" in capsys.readouterr().out

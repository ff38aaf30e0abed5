"""Exact footprint distances (ntrailer.model.geometry) against shapely, an independent oracle."""

import math

import numpy as np
import pytest

from ntrailer.errors import InputError
from ntrailer.model import geometry as g
from ntrailer.model.vehicle import Vehicle, positions

shapely = pytest.importorskip("shapely")
from shapely.geometry import LineString, Point, Polygon, box  # noqa: E402

ATOL = 1e-9  # m: both compute the same Euclidean distances in double precision


def random_polygon(rng, centre, radius, k):
    """A simple (star-shaped) polygon of k vertices around centre."""
    angles = np.sort(rng.uniform(0.0, 2 * math.pi, k))
    radii = rng.uniform(0.3, 1.0, k) * radius
    pts = np.c_[centre[0] + radii * np.cos(angles), centre[1] + radii * np.sin(angles)]
    if rng.random() < 0.5:
        pts = pts[::-1]  # either orientation
    return pts


def unit_rects(q, vehicle, fp):
    """Each unit's rectangle as a shapely polygon, built from vehicle.positions (numpy)."""
    axles, _ = positions(q, vehicle)
    out = []
    for i in range(vehicle.n + 1):
        th = q[2 + i]
        e = np.array([math.cos(th), math.sin(th)])
        nrm = np.array([-math.sin(th), math.cos(th)])
        hw = fp.width[i] / 2
        pts = [
            axles[i] + a * e + b * nrm
            for a, b in [
                (-fp.rear[i], -hw),
                (fp.front[i], -hw),
                (fp.front[i], hw),
                (-fp.rear[i], hw),
            ]
        ]
        out.append(Polygon(pts))
    return out


def compiled(yard, q, vehicle, fp):
    w, f, r = fp.arrays()
    return g.train_clearance(
        np.asarray(q, float), np.array(vehicle.L), np.array(vehicle.Lh), w, f, r, yard.pack()
    )


def test_axle_points_match_the_numpy_positions():
    rng = np.random.default_rng(1)
    for n in (0, 1, 3, 5):
        vehicle = Vehicle.uniform(n, L=list(rng.uniform(0.5, 2, n)), Lh=list(rng.uniform(-1, 1, n)))
        q = np.r_[rng.uniform(-5, 5, 2), rng.uniform(-3, 3, n + 1)]
        out = np.empty((n + 1, 2))
        g.axle_points(q, np.array(vehicle.L), np.array(vehicle.Lh), out)
        np.testing.assert_allclose(out, positions(q, vehicle)[0], rtol=0, atol=1e-12)


def test_corners_span_the_footprint():
    fp = g.Footprint(width=(2.0,), front=(3.0,), rear=(1.0,))
    C = g.unit_corners(np.array([0.0, 0.0, math.pi / 2]), np.empty(0), np.empty(0), *fp.arrays())
    # heading +y: 3 m ahead (y = 3), 1 m behind (y = -1), 1 m either side
    np.testing.assert_allclose(C[0], [[1, -1], [1, 3], [-1, 3], [-1, -1]], rtol=0, atol=1e-12)


def test_default_footprint_neighbours_touch_when_straight():
    vehicle = Vehicle.uniform(3, L=[2.0, 3.0, 4.0], Lh=[0.5, -0.5, 1.0])
    fp = g.Footprint.default(vehicle.L, vehicle.Lh)
    q = np.r_[0.0, 0.0, np.zeros(4)]
    rects = unit_rects(q, vehicle, fp)
    for i in range(3):
        assert rects[i].intersection(rects[i + 1]).area == pytest.approx(0.0, abs=1e-12)
        assert rects[i].distance(rects[i + 1]) == pytest.approx(0.0, abs=1e-12)
    assert fp.front == (1.25, 1.25, 1.25, 2.5) and fp.rear == (1.25, 1.25, 2.5, 2.5)


@pytest.mark.parametrize("seed", range(6))
def test_train_clearance_equals_shapely_on_random_yards(seed):
    rng = np.random.default_rng(seed)
    n = int(rng.integers(0, 4))
    vehicle = Vehicle.uniform(n, L=list(rng.uniform(1, 3, n)), Lh=list(rng.uniform(0.2, 1, n)))
    fp = g.Footprint.build(vehicle.L, vehicle.Lh, width=float(rng.uniform(0.5, 2)))
    entries = []
    for _ in range(int(rng.integers(1, 5))):
        c = rng.uniform(-12, 12, 2)
        if rng.random() < 0.7:
            entries.append(
                {
                    "polygon": random_polygon(
                        rng, c, rng.uniform(0.5, 4), int(rng.integers(3, 9))
                    ).tolist()
                }
            )
        else:
            entries.append({"circle": [*c, float(rng.uniform(0.2, 2))]})
    yard = g.Yard.from_obstacles(entries, bounds=(-20, 20, -15, 15))

    def oracle(rect, o):
        e = entries[o]
        if "polygon" in e:
            return rect.distance(Polygon(e["polygon"]))
        return max(0.0, rect.distance(Point(*e["circle"][:2])) - e["circle"][2])

    wall = box(-20, -15, 20, 15).exterior
    hits = 0
    for _ in range(150):
        beta = rng.uniform(-1.2, 1.2, n)  # joint angles: θ_i = θ_{i-1} - β_i
        q = np.r_[
            rng.uniform(-12, 12, 2), rng.uniform(-math.pi, math.pi) - np.r_[0.0, np.cumsum(beta)]
        ]
        rects = unit_rects(q, vehicle, fp)
        # the oracle: least over units and obstacles of shapely's distance, the wall's too
        best = math.inf
        where = None
        for i, rect in enumerate(rects):
            for o in range(len(entries)):
                d = oracle(rect, o)
                if d < best:
                    best, where = d, (i, o)
            inside = box(-20, -15, 20, 15).contains(rect)
            dw = rect.distance(wall) if inside else 0.0
            if dw < best:
                best, where = dw, (i, g.WALL)
        self_hit = any(
            rects[i].intersection(rects[j]).area > 1e-12
            for i in range(n + 1)
            for j in range(i + 2, n + 1)
        )
        d, unit, obstacle = compiled(yard, q, vehicle, fp)
        if best > 0 and not self_hit:
            assert d == pytest.approx(best, rel=0, abs=ATOL)
            # where it says the least distance is, shapely measures the same
            rect = rects[unit]
            there = oracle(rect, obstacle) if obstacle >= 0 else rect.distance(wall)
            assert there == pytest.approx(best, rel=0, abs=ATOL), where
        else:
            hits += 1
            assert d == 0.0
    assert 0 < hits < 150  # the sample has both cases


def test_containment_is_distance_zero():
    fp = g.Footprint(width=(1.0,), front=(0.5,), rear=(0.5,))
    big = g.Yard.from_obstacles([{"polygon": [[-5, -5], [5, -5], [5, 5], [-5, 5]]}])
    assert g.clearance(big, [0, 0, 0.3], (), (), fp) == (0.0, 0, 0)  # the unit inside the obstacle
    small = g.Yard.from_obstacles([{"polygon": [[-0.1, -0.1], [0.1, -0.1], [0.0, 0.1]]}])
    assert g.clearance(small, [0, 0, 0.3], (), (), fp)[0] == 0.0  # the obstacle inside the unit


def test_wall_distance_and_outside():
    fp = g.Footprint(width=(1.0,), front=(1.0,), rear=(1.0,))
    yard = g.Yard(bounds=(-10, 10, -3, 3))
    d, unit, obstacle = g.clearance(yard, [0, 0, 0], (), (), fp)
    assert (d, unit, obstacle) == (2.5, 0, g.WALL)
    d, _, _ = g.clearance(yard, [0, 0, math.pi / 4], (), (), fp)
    half_diag = math.hypot(1.0, 0.5) * math.sin(math.pi / 4 + math.atan2(0.5, 1.0))
    assert d == pytest.approx(3 - half_diag, abs=1e-12)
    assert g.clearance(yard, [9.5, 0, 0], (), (), fp)[0] == 0.0  # reaches past x1


def test_folded_train_hits_itself_and_neighbours_do_not_count():
    vehicle = Vehicle.uniform(2, L=1.0, Lh=1.0)
    fp = g.Footprint.build(vehicle.L, vehicle.Lh, width=1.0)
    empty = g.Yard()
    straight = np.array([0, 0, 0, 0, 0.0])
    assert g.clearance(empty, straight, vehicle.L, vehicle.Lh, fp) == (math.inf, -1, g.NOTHING)
    # the tractor folded back over the last trailer: units 0 and 2 overlap
    folded = np.array([0, 0, 0.0, math.pi - 0.2, 0.0])
    rects = unit_rects(folded, vehicle, fp)
    assert rects[0].intersection(rects[2]).area > 0
    assert g.clearance(empty, folded, vehicle.L, vehicle.Lh, fp) == (0.0, 0, g.self_code(2))
    w, f, r = fp.arrays()
    args = (np.array(vehicle.L), np.array(vehicle.Lh), w, f, r, empty.pack())
    assert not g.train_free(folded, *args, 0.0)
    assert g.train_free(straight, *args, 0.0)


def test_train_free_agrees_with_the_distance():
    rng = np.random.default_rng(7)
    vehicle = Vehicle.uniform(2, L=2.0, Lh=0.5)
    fp = g.Footprint.default(vehicle.L, vehicle.Lh)
    yard = g.Yard.from_obstacles(
        [{"polygon": random_polygon(rng, (3, 3), 2, 6).tolist()}, {"circle": [-3, 2, 1]}],
        bounds=(-10, 10, -8, 8),
    )
    w, f, r = fp.arrays()
    args = (np.array(vehicle.L), np.array(vehicle.Lh), w, f, r, yard.pack())
    for _ in range(300):
        q = np.r_[rng.uniform(-8, 8, 2), rng.uniform(-3, 3), 0, 0]
        q[3:] = q[2] + rng.uniform(-0.5, 0.5, 2)
        d, _, _ = g.train_clearance(q, *args)
        for c in (0.0, 0.5, 1.5):
            assert g.train_free(q, *args, c) == (d >= c and d > 0)


def test_segment_distance_against_shapely():
    rng = np.random.default_rng(3)
    for _ in range(2000):
        a, b, c, d = rng.uniform(-1, 1, (4, 2))
        want = LineString([a, b]).distance(LineString([c, d]))
        got = g._segment_segment(*a, *b, *c, *d)
        assert got == pytest.approx(want, abs=1e-12)


@pytest.mark.parametrize(
    "polygon, words",
    [
        ([[0, 0], [1, 0]], "at least 3"),
        ([[0, 0], [1, 0], [2, 1e-15]], "zero area"),
        ([[0, 0], [1, 0], [2, 0]], "folds back"),
        ([[0, 0], [2, 2], [2, 0], [0, 2]], "self-intersecting"),
        ([[0, 0], [1, 0], [1, 1], [1, 0], [0, 1]], "repeats a vertex"),
        ([[0, 0], [2, 0], [1, 0], [1, 1]], "folds back"),
        ([[0, 0], [1, 0], ["a", 1]], "list of [x, y]"),
    ],
)
def test_bad_polygons_are_refused(polygon, words):
    with pytest.raises(InputError, match=words.replace("[", r"\[").replace("]", r"\]")):
        g.Yard.from_obstacles([{"ok": 1}, {"polygon": polygon}][1:])


def test_bad_entries_and_bounds_are_refused():
    with pytest.raises(InputError, match=r"obstacles\[1\]: circle radius"):
        g.Yard.from_obstacles([{"circle": [0, 0, 1]}, {"circle": [0, 0, 0]}])
    with pytest.raises(InputError, match=r"obstacles\[0\]: must be"):
        g.Yard.from_obstacles([{"square": [0, 0, 1]}])
    with pytest.raises(InputError, match="x0 < x1"):
        g.Yard(bounds=(1, 0, 0, 1))
    with pytest.raises(InputError, match="clearance"):
        g.Yard(clearance=-1)


def test_yard_keeps_the_users_order():
    entries = [{"circle": [0, 0, 1]}, {"polygon": [[3, 0], [4, 0], [4, 1]]}, {"circle": [9, 9, 1]}]
    yard = g.Yard.from_obstacles(entries)
    assert yard.ids == (1, 0, 2)
    assert yard.obstacles() == [
        {"circle": [0.0, 0.0, 1.0]},
        {"polygon": [[3.0, 0.0], [4.0, 0.0], [4.0, 1.0]]},
        {"circle": [9.0, 9.0, 1.0]},
    ]
    fp = g.Footprint(width=(0.2,), front=(0.1,), rear=(0.1,))
    assert g.clearance(yard, [3.5, -0.5, 0], (), (), fp)[2] == 1  # the polygon, index 1


def test_rectangle_to_polygon_distance_against_shapely():
    rng = np.random.default_rng(11)
    fp = g.Footprint(width=(1.0,), front=(1.5,), rear=(0.5,))
    zero = hit = 0
    for _ in range(3000):
        poly = random_polygon(
            rng, rng.uniform(-3, 3, 2), rng.uniform(0.3, 3), int(rng.integers(3, 10))
        )
        q = np.array([*rng.uniform(-3, 3, 2), rng.uniform(-math.pi, math.pi)])
        C = g.unit_corners(q, np.empty(0), np.empty(0), *fp.arrays())
        got = g.rect_polygon_distance(C, 0, poly, 0, len(poly), math.inf)
        want = Polygon(C[0]).distance(Polygon(poly))
        assert got == pytest.approx(want, abs=1e-9)
        zero += want == 0.0
        hit += want > 0.0
    assert zero > 100 and hit > 100  # both overlaps and gaps were tried


def test_states_free_stops_at_the_first_state_that_is_not_free():
    rng = np.random.default_rng(5)
    vehicle = Vehicle.uniform(2, L=2.0, Lh=0.5)
    fp = g.Footprint.default(vehicle.L, vehicle.Lh)
    yard = g.Yard.from_obstacles([{"circle": [0.0, 0.0, 1.0]}], bounds=(-12, 12, -12, 12))
    w, f, r = fp.arrays()
    args = (np.array(vehicle.L), np.array(vehicle.Lh), w, f, r, yard.pack())
    for _ in range(50):
        # a straight drive past (or through) the circle, heading +x
        y = rng.uniform(-4, 4)
        Q = np.zeros((60, 5))
        Q[:, 0] = np.linspace(-10, 4, 60)
        Q[:, 1] = y
        free = [g.train_free(q, *args, 0.3) for q in Q]
        want = free.index(False) if False in free else -1
        assert g.states_free(Q, *args, 0.3) == want
        table = g.states_clearance(Q, *args)
        np.testing.assert_array_equal(table[:, 0], [g.train_clearance(q, *args)[0] for q in Q])

"""Yards as run keys: refusals of bad yards, and the clearance a run keeps, measured.

The clearance of a run is recomputed here from its recorded states with shapely (an
independent implementation of the distances), never read back from the engine.
"""

import json
import math

import numpy as np
import pytest

import ntrailer as nt
from ntrailer.cli import main
from ntrailer.config.run import RunConfig
from ntrailer.engine.batch import simulate_batch
from ntrailer.errors import InputError
from ntrailer.model.vehicle import positions

shapely = pytest.importorskip("shapely")
from shapely.geometry import Point, Polygon, box  # noqa: E402

# a short run of the paper's train: from (1, 0.5) to the origin, obstacles close by
NEAR = dict(duration=4.0, dt=0.005)
OBSTACLES = [
    {"polygon": [[0.2, -0.25], [0.6, -0.25], [0.6, -0.15], [0.2, -0.15]]},
    {"circle": [1.2, 0.75, 0.1]},
]


def rects(q, vehicle, fp):
    axles, _ = positions(q, vehicle)
    out = []
    for i in range(vehicle.n + 1):
        th = q[2 + i]
        e = np.array([math.cos(th), math.sin(th)])
        nrm = np.array([-e[1], e[0]])
        hw = fp.width[i] / 2
        corners = [(-fp.rear[i], -hw), (fp.front[i], -hw), (fp.front[i], hw), (-fp.rear[i], hw)]
        out.append(Polygon([axles[i] + a * e + b * nrm for a, b in corners]))
    return out


def shapely_clearance(result):
    """The least distance over every recorded sample, unit and obstacle (and its time)."""
    cfg = result.config
    shapes = []

    def polygon(p):
        return lambda r: r.distance(p)

    def circle(c, rad):
        return lambda r: max(0.0, r.distance(c) - rad)

    for o in cfg["obstacles"]:
        if "polygon" in o:
            shapes.append(polygon(Polygon(o["polygon"])))
        else:
            x, y, rad = o["circle"]
            shapes.append(circle(Point(x, y), rad))
    if cfg["bounds"] is not None:
        x0, x1, y0, y1 = cfg["bounds"]
        wall = box(x0, y0, x1, y1)
        shapes.append(lambda r: r.distance(wall.exterior) if wall.contains(r) else 0.0)
    best, when, overlap = math.inf, None, False
    for k, q in enumerate(result.state):
        for r in rects(q, result.vehicle, result.footprint):
            for f in shapes:
                d = f(r)
                overlap |= d <= 0.0
                if d < best:
                    best, when = d, result.t[k]
    return best, when, overlap


def test_min_clearance_is_the_least_distance_over_the_run():
    r = nt.simulate(obstacles=OBSTACLES, bounds=(-1.0, 2.0, -1.0, 1.2), **NEAR)
    s = r.summary
    best, when, overlap = shapely_clearance(r)
    assert 0.0 < best < 0.2  # the run passes near an obstacle, without touching
    assert s["min_clearance"] == pytest.approx(best, abs=1e-9)
    assert s["min_clearance_time"] == pytest.approx(when, abs=1e-12)
    assert s["collision"] is False and not overlap
    # the recorded clearance (for the plots) is the same distance, per sample
    c = r.clearances
    assert c[:, 0].min() == pytest.approx(best, abs=1e-9)
    assert int(c[np.argmin(c[:, 0]), 2]) == s["min_clearance_obstacle"]


def test_collision_is_measured_not_prevented():
    # a wall across the way: the train drives through it, the run says so
    wall = {"polygon": [[0.5, 0.38], [0.55, 0.38], [0.55, 0.42], [0.5, 0.42]]}
    r = nt.simulate(obstacles=[wall], duration=4.0, dt=0.005)
    best, _, overlap = shapely_clearance(r)
    assert overlap and best == 0.0
    assert r.summary["collision"] is True and r.summary["min_clearance"] == 0.0
    assert r.summary["min_clearance_obstacle"] == 0


def test_batch_accounts_as_the_single_run_does():
    base = RunConfig(obstacles=OBSTACLES, **NEAR)
    configs = [base.replace(initial=(1.0, y, 0.0, 0.0, 0.0, 0.0)) for y in (0.5, -0.4, 0.3)]
    batch = simulate_batch(configs, threads=1)
    for i, c in enumerate(configs):
        single = nt.simulate(c).summary
        got = batch.summary(i)
        for key in ("min_clearance", "min_clearance_unit", "min_clearance_obstacle", "collision"):
            assert got[key] == single[key], key
    with pytest.raises(InputError, match="engine = 'lanes' does not support a yard"):
        simulate_batch(configs, engine="lanes")


def test_json_keeps_the_yard(tmp_path):
    r = nt.simulate(obstacles=OBSTACLES, clearance=0.01, footprint_width=0.2, **NEAR)
    path = tmp_path / "r.json"
    r.to_json(path)
    data = json.loads(path.read_text())
    assert data["config"]["obstacles"] == [
        {"polygon": [[0.2, -0.25], [0.6, -0.25], [0.6, -0.15], [0.2, -0.15]]},
        {"circle": [1.2, 0.75, 0.1]},
    ]
    back = nt.Result.from_json(path)
    assert back.yard == r.yard and back.footprint == r.footprint
    assert RunConfig.from_mapping(data["config"]).yard == r.yard
    assert back.summary["min_clearance"] == r.summary["min_clearance"]
    from ntrailer.io.npz import read_npz, write_npz

    write_npz(r, tmp_path / "r.npz")
    binary = read_npz(tmp_path / "r.npz")
    assert binary.yard == r.yard and binary.footprint == r.footprint
    np.testing.assert_array_equal(binary.clearances, r.clearances)


def test_a_run_without_a_yard_has_no_clearance_keys():
    s = nt.simulate(duration=0.2).summary
    assert "min_clearance" not in s and "collision" not in s


# --- refusals: one line, exit 2, no file ---------------------------------------------

BAD = [
    (["--obstacles", "polygon:0,0,1,1,1,0,0,1"], "obstacles[0]: polygon is self-intersecting"),
    (["--obstacles", "polygon:0,0,1,0,2,0"], "obstacles[0]: polygon folds back"),
    (["--obstacles", "polygon:0,0,1,0"], "obstacles[0]: a polygon needs at least 3"),
    (["--obstacles", "circle:5,5,0"], "obstacles[0]: circle radius 0 m must be > 0"),
    (["--obstacles", "square:1,2"], "--obstacles 'square:1,2' must be circle:X,Y,R or polygon"),
    # the start (1, 0.5) straight: units 3..0 along y = 0.5 from x = 0.89 to 1.77
    (
        ["--obstacles", "circle:9,9,1", "--obstacles", "circle:1.45,0.5,0.05"],
        "initial: unit 1's footprint overlaps obstacle 1 at the start",
    ),
    (
        ["--obstacles", "circle:1.5,0.7,0.05", "--clearance", "0.1"],
        "initial: unit 1's footprint is 0.062 m from obstacle 0 at the start, closer than "
        "clearance = 0.1 m",
    ),
    (
        ["--obstacles", "polygon:-0.05,-0.05,0.05,-0.05,0,0.05"],
        "goal: unit 3's footprint overlaps obstacle 0 at the goal",
    ),
    (["--bounds", "-0.1,3,-1,1"], "goal: unit 3's footprint reaches outside bounds"),
    (["--bounds", "-1,1.5,-1,1"], "initial: unit 0's footprint reaches outside bounds"),
    (["--bounds", "1,0,0,1"], "bounds = [1.0, 0.0, 0.0, 1.0] must have x0 < x1"),
    (["--initial", "0,0,3.1,0,0,0", "--footprint-width", "0.2"], "initial: unit 0 overlaps unit 2"),
    (["--footprint-front", "0.1,0.2"], "footprint_front has 2 values; give 1"),
]


@pytest.mark.parametrize("flags, message", BAD, ids=[m[:40] for _, m in BAD])
def test_bad_yard_is_refused_in_one_line(flags, message, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    code = main(["simulate", "--json", "out.json", "--plot", "out.png", *flags])
    err = capsys.readouterr().err
    assert code == 2
    assert message in err, err
    assert err.count("\n") == 1 and "Traceback" not in err
    assert list(tmp_path.iterdir()) == []


def test_bad_yard_in_a_toml_file(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "yard.toml").write_text(
        "obstacles = [ { circle = [3, 0, 1] }, { polygon = [[0, 0], [1, 1], [1, 0], [0, 1]] } ]\n"
    )
    assert main(["simulate", "--config", "yard.toml"]) == 2
    err = capsys.readouterr().err
    assert "obstacles[1]: polygon is self-intersecting" in err and err.count("\n") == 1


def test_the_run_figure_draws_the_yard_and_a_clearance_panel():
    from ntrailer.viz.plot import run_figure

    r = nt.simulate(obstacles=OBSTACLES, bounds=(-1.0, 2.0, -1.0, 1.2), **NEAR)
    fig = run_figure(r)
    labels = [ax.get_ylabel() for ax in fig.axes]
    assert labels[-1] == "clearance (m)" and len(labels) == 5
    path_ax = fig.axes[0]
    legend = [t.get_text() for t in path_ax.get_legend().get_texts()]
    assert {"obstacle", "wall (bounds)", "footprint", "swept path"} <= set(legend)
    # the clearance drawn is the one measured at every recorded sample
    line = fig.axes[-1].get_lines()[0]
    np.testing.assert_allclose(line.get_ydata(), r.clearances[:, 0], rtol=0, atol=0)


# --- the shipped yards -----------------------------------------------------------------

SHIPPED = ("loading_dock", "open_lot", "parking_lot", "warehouse_aisle")


def test_the_shipped_yards_are_listed_with_their_files(capsys):
    from ntrailer.config.yards import list_yards, yard_path

    assert tuple(list_yards()) == SHIPPED
    assert main(["yards"]) == 0
    out = capsys.readouterr().out
    for name in SHIPPED:
        assert name in out and f"--config {yard_path(name)}" in out


@pytest.mark.parametrize("name", SHIPPED)
def test_a_shipped_yard_keeps_its_clearance_at_start_and_goal(name):
    from ntrailer.config.yards import load_yard
    from ntrailer.model.geometry import clearance

    c = load_yard(name)
    assert c.yard.clearance > 0 and c.yard.bounds is not None
    n = c.vehicle.n
    x, y, th = c.goal
    for q in (c.initial, (x, y) + (th,) * (n + 2)):
        d, _, _ = clearance(c.yard, q, c.vehicle.L, c.vehicle.Lh, c.footprint)
        assert d >= c.yard.clearance
        # shapely agrees: every unit's rectangle is that far from every obstacle
        fp = c.footprint
        for rect in rects(np.asarray(q, float), c.vehicle, fp):
            for o in c.yard.obstacles():
                shape = Polygon(o["polygon"]) if "polygon" in o else Point(*o["circle"][:2])
                far = rect.distance(shape) - (o["circle"][2] if "circle" in o else 0.0)
                assert far >= c.yard.clearance - 1e-9


def test_yards_plot_draws_every_yard(tmp_path, capsys):
    assert main(["yards", "--plot", str(tmp_path)]) == 0
    assert sorted(p.name for p in tmp_path.iterdir()) == [f"{n}.png" for n in SHIPPED]
    assert main(["yards", "--plot", str(tmp_path / "nowhere")]) == 2
    assert "no such folder" in capsys.readouterr().err


def test_a_shipped_yard_runs_with_its_clearance_accounted(tmp_path):
    from ntrailer.config.yards import yard_path

    path = tmp_path / "r.json"
    assert main(["simulate", "--config", str(yard_path("parking_lot")), "--duration", "3",
                 "--json", str(path), "-q"]) == 0  # fmt: skip
    s = json.loads(path.read_text())["summary"]
    assert s["min_clearance"] > 0.2 and s["collision"] is False  # 3 s: still clear of the cars


def test_a_sweep_writes_each_runs_clearance(tmp_path):
    import csv

    from ntrailer.config.yards import yard_path

    out = tmp_path / "sw"
    argv = ["sweep", "--config", str(yard_path("parking_lot")), "--grid", "x=-10:-6:2,y=3",
            "--duration", "3", "--out", str(out), "-q"]  # fmt: skip
    assert main(argv) == 0
    rows = list(csv.DictReader((out / "runs.csv").open()))
    assert len(rows) == 2
    for row in rows:  # each run's own, as a single run of the same start measures it
        start = (float(row["x"]), float(row["y"]), 0.0, 0.0)
        s = nt.simulate(yard_config("parking_lot", initial=start, duration=3.0)).summary
        assert float(row["min_clearance"]) == pytest.approx(s["min_clearance"], abs=1e-12)
        assert row["collision"] == ("true" if s["collision"] else "false")
    summary = json.loads((out / "summary.json").read_text())
    assert summary["collisions"] == sum(r["collision"] == "true" for r in rows)
    assert summary["min_clearance"]["min"] == pytest.approx(
        min(float(r["min_clearance"]) for r in rows), abs=1e-12
    )


def yard_config(name, **changes):
    from ntrailer.config.yards import load_yard

    return load_yard(name).replace(**changes)


def test_the_physics_plant_accounts_its_clearance_too():
    pytest.importorskip("mujoco")
    # bounded inputs: the paper's unbounded law tips the physics plant over (issue 27)
    cfg = RunConfig(plant="mujoco", obstacles=OBSTACLES, bounds=(-1.0, 2.0, -1.0, 1.2),
                    duration=2.0, dt=0.01, u_max=0.5, w_max=2.0)  # fmt: skip
    r = nt.simulate(cfg)
    best, when, overlap = shapely_clearance(r)
    assert r.summary["min_clearance"] == pytest.approx(best, abs=1e-9)
    assert r.summary["min_clearance_time"] == pytest.approx(when, abs=1e-12)
    assert r.summary["collision"] is overlap


def test_animate_draws_the_yard_and_each_frames_footprints(tmp_path, monkeypatch):
    from ntrailer.viz import animate as animate_module
    from ntrailer.viz import yardplot

    r = nt.simulate(obstacles=OBSTACLES, bounds=(-1.0, 2.0, -1.0, 1.2), **NEAR)
    drawn = []
    real = yardplot.draw_footprints

    def counting(ax, q, *args, **kwargs):
        drawn.append(np.array(q))
        return real(ax, q, *args, **kwargs)

    monkeypatch.setattr(yardplot, "draw_footprints", counting)
    frames = animate_module.animate(r, tmp_path / "a.gif", fps=2, progress=False)
    assert (tmp_path / "a.gif").stat().st_size > 0
    assert len(drawn) == frames  # one footprint per frame, at that frame's state
    idx = animate_module.frame_indices(r, 2)
    np.testing.assert_array_equal(np.array(drawn), r.state[idx])

"""ntrailer.viz.plot: drawing primitives and the run figure; figures are returned, never saved."""

import ast
import math
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

import ntrailer as nt
from ntrailer.cli import main
from ntrailer.model.vehicle import positions
from ntrailer.viz import plot

SRC = Path(plot.__file__).parents[1]  # the package


def test_simulate_plot_writes_the_run_figure(tmp_path, capsys):
    path = tmp_path / "run.png"
    code = main(["simulate", "--duration", "2", "--plot", str(path), "-q"])
    assert code == 0, capsys.readouterr().err
    with Image.open(path) as im:
        assert im.size == (1300, 750)
        # not blank: many distinct colours
        pixels = np.asarray(im.convert("RGB")).reshape(-1, 3)
        assert len(np.unique(pixels, axis=0)) > 100
    assert [p.name for p in tmp_path.iterdir()] == ["run.png"]


def test_run_figure_returns_a_figure_and_writes_nothing(tmp_path, monkeypatch):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    monkeypatch.chdir(tmp_path)
    r = nt.simulate(duration=1.0)
    fig = plot.run_figure(r, snapshots=3)
    assert isinstance(fig, Figure) and isinstance(fig.canvas, FigureCanvasAgg)
    assert list(tmp_path.iterdir()) == []
    paths, errors, lyap, joints = fig.axes
    # one line per axle, n + 1 = 4, on the paths panel; three joint angles
    assert sum(line.get_label().startswith(("tractor", "trailer")) for line in paths.lines) == 4
    assert [line.get_label() for line in joints.lines[:3]] == ["beta_1", "beta_2", "beta_3"]
    # the V panel: -ln V (V of eq. 15 from the result) on its clipped log axis
    want = np.clip(-np.log(r.lyapunov), *lyap.get_ylim())
    np.testing.assert_allclose(lyap.lines[0].get_ydata(), want, rtol=1e-9)
    plot.save_figure(fig, tmp_path / "r.png")
    with Image.open(tmp_path / "r.png") as im:
        assert im.size == (1300, 750)


def test_plot_run_is_deprecated_but_still_writes(tmp_path):
    r = nt.simulate(duration=0.5)
    with pytest.deprecated_call(match="run_figure"):
        plot.plot_run(r, tmp_path / "old.png")
    with Image.open(tmp_path / "old.png") as im:
        assert im.size == (1300, 750)


def test_lazy_matplotlib_agg_and_no_pyplot_state():
    # a fresh interpreter, with a GUI backend asked for: the figures must not care
    code = textwrap.dedent(
        """
        import sys
        import ntrailer as nt
        import ntrailer.viz.figures.paper, ntrailer.viz.figures.roa, ntrailer.viz.plot as plot
        assert "matplotlib" not in sys.modules, "matplotlib imported before drawing"
        fig = plot.run_figure(nt.simulate(duration=0.2))
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        assert isinstance(fig.canvas, FigureCanvasAgg), type(fig.canvas)
        fig.canvas.draw()
        assert "matplotlib.pyplot" not in sys.modules, "pyplot was imported"
        print("ok")
        """
    )
    path = os.pathsep.join(filter(None, [str(SRC.parent), os.environ.get("PYTHONPATH")]))
    env = {**os.environ, "MPLBACKEND": "TkAgg", "PYTHONPATH": path}
    done = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=120
    )
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == "ok"


def _imported_modules(path):
    tree = ast.parse(path.read_text(encoding="utf-8"))
    found = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom):
            found.add("." * node.level + (node.module or ""))
        elif isinstance(node, ast.Import):
            found.update(alias.name for alias in node.names)
    return found


def test_plot_imports_no_command_and_no_figure_module():
    imported = _imported_modules(SRC / "viz/plot.py")
    for forbidden in ("reproduce", "sweep", "cli", "animate", "figures"):
        assert not [m for m in imported if forbidden in m.split(".")], forbidden
    for module in (SRC / "viz" / "figures").glob("*.py"):
        imported = _imported_modules(module)
        for forbidden in ("reproduce", "sweep", "cli"):
            assert not [m for m in imported if forbidden in m.split(".")], (module, forbidden)


@pytest.mark.parametrize("n", [0, 1, 3])
def test_vehicle_shape_joins_the_bodies_at_the_hitches(n):
    veh = nt.Vehicle.uniform(n, 0.4, 0.3)
    rng = np.random.default_rng(n)
    q = np.concatenate([rng.normal(size=2), rng.uniform(-0.6, 0.6, n + 1)])
    shape = plot.vehicle_shape(q, veh)
    axles, hitches = positions(q, veh)
    np.testing.assert_allclose(shape.axles, axles)
    np.testing.assert_allclose(shape.hitches, hitches)
    assert shape.bodies.shape == (n + 1, 4, 2) and shape.wheels.shape == (n + 1, 2, 4, 2)
    assert shape.drawbars.shape == (2 * n, 2, 2)
    for i in range(n):
        # the bar from unit i's rear ends at the hitch, the bar to unit i + 1 starts there
        np.testing.assert_allclose(shape.drawbars[2 * i, 1], hitches[i])
        np.testing.assert_allclose(shape.drawbars[2 * i + 1, 0], hitches[i])
    # every body is centred on its axle line: its corners straddle the axle midpoint
    centres = shape.bodies.mean(axis=1)
    heading = np.stack([np.cos(q[2:]), np.sin(q[2:])], axis=-1)
    normal = np.stack([-heading[:, 1], heading[:, 0]], axis=-1)
    np.testing.assert_allclose(np.sum((centres - axles) * normal, axis=-1), 0.0, atol=1e-12)


def _rectangles_overlap(a, b):
    """Separating-axis test of two convex quadrilaterals (corners in order)."""
    for poly in (a, b):
        for i in range(4):
            edge = poly[(i + 1) % 4] - poly[i]
            axis = np.array([-edge[1], edge[0]])
            pa, pb = a @ axis, b @ axis
            if pa.max() <= pb.min() or pb.max() <= pa.min():
                return False
    return True


def _snapshots_overlap(r, a, b):
    A = plot.vehicle_shape(r.state[a], r.vehicle).bodies
    B = plot.vehicle_shape(r.state[b], r.vehicle).bodies
    return any(_rectangles_overlap(x, y) for x in A for y in B)


SNAPSHOT_RUNS = {
    "default": dict(),
    "short": dict(duration=3.0),
    "jackknife": dict(initial=(-1.0, 1.0, 0.0, 0.0, 0.0, 0.0)),
    "safe": dict(initial=(-1.0, 1.0, 0.0, 0.0, 0.0, 0.0), strategy="safe", duration=30.0),
}


@pytest.mark.parametrize("name", list(SNAPSHOT_RUNS))
def test_snapshots_keep_the_start_and_end_and_never_overlap(name):
    r = nt.simulate(**SNAPSHOT_RUNS[name])
    idx = plot.snapshot_indices(r, 5)
    last = len(r.t) - 1
    assert idx[0] == 0 and idx[-1] == last and idx == sorted(set(idx)) and len(idx) <= 5
    for i, a in enumerate(idx):
        for b in idx[i + 1 :]:
            if (a, b) != (0, last):  # a short run may end where it began
                assert not _snapshots_overlap(r, a, b), (name, a, b)
    if name == "safe":  # a long path has room for more than its ends
        assert len(idx) >= 4


@pytest.mark.parametrize("name", ["default", "jackknife", "safe"])
def test_the_time_labels_of_the_run_figure_never_overlap(name):
    r = nt.simulate(**SNAPSHOT_RUNS[name])
    fig = plot.run_figure(r)
    fig.canvas.draw()  # the labels are placed at draw time, after the layout
    renderer = fig.canvas.get_renderer()
    labels = [t for t in fig.axes[0].texts if t.get_text().startswith("t = ")]
    assert len(labels) == len(plot.snapshot_indices(r, 5))
    shown = [t for t in labels if t.get_visible()]
    texts = [t.get_text() for t in shown]
    assert f"t = {r.t[0]:.2f} s" in texts and f"t = {r.t[-1]:.2f} s" in texts
    boxes = [t.get_window_extent(renderer) for t in shown]
    for i, a in enumerate(boxes):
        for b in boxes[i + 1 :]:
            assert not a.overlaps(b), texts


def _exponent_from_states(r):
    """-ln V = |x| / (x² + y²) of eq. 15 from the recorded states, in the goal's frame."""
    xg, yg, thg = r.config["goal"]
    dx, dy = r.state[:, 0] - xg, r.state[:, 1] - yg
    x = math.cos(thg) * dx + math.sin(thg) * dy
    y = -math.sin(thg) * dx + math.cos(thg) * dy
    with np.errstate(divide="ignore"):
        return np.abs(x) / (x**2 + y**2)


@pytest.mark.parametrize(
    "changes",
    [dict(), dict(law="normalized", duration=30.0), dict(initial=(0.0, 1.0, 0, 0, 0, 0))],
)
def test_the_v_panel_plots_the_exponent_of_v_on_a_readable_axis(changes):
    """-ln V = |x|/(x²+y²) (eq. 15), from the states, within 1e-3..1e6 and <= 9 decades."""
    r = nt.simulate(**changes)
    ax = plot.run_figure(r).axes[2]
    label = ax.get_ylabel()
    assert "Lyapunov V (eq. 15)" in label and "−ln V = |x| / (x² + y²)" in label
    lo, hi = ax.get_ylim()
    assert 1e-3 <= lo < hi <= 1e6 and math.log10(hi / lo) <= 9
    assert ax.get_yscale() == "log"
    want = _exponent_from_states(r)
    got = ax.lines[0].get_ydata()
    np.testing.assert_allclose(got, np.clip(want, lo, hi), rtol=1e-9)
    inside = (want > lo) & (want < hi)
    assert inside.mean() > 0.9  # the curve is on the axis, not clipped away
    # V itself: exp(-exponent), non-increasing along a paper-law run
    assert np.all(np.diff(want) >= -1e-9 * np.maximum(want[1:], 1.0))


def test_a_jackknife_is_in_the_run_figures_title():
    r = nt.simulate(**SNAPSHOT_RUNS["jackknife"])
    j = r.summary["jackknife"]
    title = plot.run_figure(r).axes[0].get_title()
    assert f"JACKKNIFE: joint {j['joint']} at {j['time']:.2f} s" in title
    assert "JACKKNIFE" not in plot.run_figure(nt.simulate(duration=2.0)).axes[0].get_title()


def test_a_physics_run_over_ice_is_titled_with_its_measured_slip():
    pytest.importorskip("mujoco")
    from ntrailer.config.run import RunConfig, load_preset

    cfg = RunConfig.from_mapping(load_preset("agv")).replace(
        duration=2.0, plant="mujoco", patch=((-5.0, 5.0, -5.0, 5.0, 0.1),)
    )
    r = nt.simulate(cfg)
    title = plot.run_figure(r).axes[0].get_title()
    assert "slip none" not in title
    most = np.abs(r.slip).max(axis=0)
    assert most[1] > 1e-3  # the wheels do slip on ice
    assert "wheel slip from the physics (μ = 0.9, 1 patch of μ = 0.1" in title
    assert f"|δ_u| = {most[1]:.3g} m/s" in title


def test_the_v_panel_of_a_docked_run_ends_at_the_dock_and_says_so():
    """At the goal V is 0 to round-off: the curve ends at the dock time, a note says why."""
    r = nt.simulate(strategy="dock", duration=25.0)
    docked = r.summary["dock_time"]
    assert docked is not None and docked < 20.0
    ax = plot.run_figure(r).axes[2]
    lo, hi = ax.get_ylim()
    want = _exponent_from_states(r)
    got = np.asarray(ax.lines[0].get_ydata(), dtype=float)
    before = r.t <= docked
    np.testing.assert_allclose(got[before], np.clip(want[before], lo, hi), rtol=1e-9)
    assert np.isnan(got[~before]).all() and (~before).sum() > 1000
    notes = [t.get_text() for t in ax.texts]
    assert any(f"docked at {docked:.2f} s" in t and "V = 0" in t for t in notes), notes

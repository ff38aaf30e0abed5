"""ntrailer.plot: drawing primitives and the run figure; figures are returned, never saved."""

import ast
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

import ntrailer as nt
from ntrailer import plot
from ntrailer.cli import main
from ntrailer.vehicle import positions

SRC = Path(plot.__file__).parent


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
    np.testing.assert_array_equal(lyap.lines[0].get_ydata(), np.maximum(r.lyapunov, 1e-300))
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
        import ntrailer.figures.paper, ntrailer.figures.roa, ntrailer.plot as plot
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
    imported = _imported_modules(SRC / "plot.py")
    for forbidden in ("reproduce", "sweep", "cli", "animate", "figures"):
        assert not [m for m in imported if forbidden in m.split(".")], forbidden
    for module in (SRC / "figures").glob("*.py"):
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


def test_snapshots_are_evenly_spaced_along_the_path():
    r = nt.simulate(duration=3.0)
    idx = plot.snapshot_indices(r, 5)
    assert idx[0] == 0 and idx[-1] == len(r.t) - 1 and idx == sorted(set(idx))
    p = r.state[:, :2]
    s = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(p, axis=0).T))])
    np.testing.assert_allclose(np.diff(s[idx]), s[-1] / 4, rtol=0.02)

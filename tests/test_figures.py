"""ntrailer.viz.figures: the paper's gallery and the region of attraction, returned as Figures."""

from dataclasses import dataclass
from types import SimpleNamespace

import numpy as np
import pytest
from matplotlib.figure import Figure

import ntrailer as nt
from ntrailer.viz.figures import paper, roa

# pixels at 100 dpi (one start per slip column: 6 in wide)
SIZES = {
    "fig3.png": (1000, 850),
    "fig4.png": (1200, 500),
    "fig5.png": (1200, 500),
    "fig6.png": (1100, 700),
    "fig7.png": (1200, 550),
    "fig8.png": (1000, 850),
    "fig9.png": (600, 1100),
    "fig10.png": (600, 1100),
}


@dataclass(frozen=True)
class Run:
    """Any object with these four attributes describes a run to the gallery."""

    label: str
    scenario: str
    set: str
    variant: str


def _short(initial, **kw):
    return nt.simulate(initial=initial, duration=1.0, dt=0.002, **kw)


@pytest.fixture(scope="module")
def runs():
    runs = [
        (Run("A", "A", "positions", "nominal"), _short((1.0, 0.5, 0, 0, 0, 0))),
        (Run("B", "B", "positions", "nominal"), _short((-0.5, 0.8, 0, 0, 0, 0))),
        (Run("O", "O", "orientations", "nominal"), _short((-0.8, -0.6, 1, 1, 1, 1))),
        (Run("C no slip", "C", "slip", "nominal"), _short((0.9, -0.4, 0, 0, 0, 0))),
    ]
    for est in ("none", "model"):
        slipped = _short((0.9, -0.4, 0, 0, 0, 0), slip="paper", estimator=est)
        runs.append((Run(f"C slip+{est}", "C", "slip", est), slipped))
    return runs


def _size(fig):
    return tuple(int(round(v)) for v in fig.get_size_inches() * fig.dpi)


def test_gallery_yields_every_figure_in_order_without_writing(runs, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    jobs, results = zip(*runs)
    made = paper.gallery(jobs, results)
    assert not isinstance(made, list | tuple)  # lazy: built one at a time
    names = []
    for name, fig in made:
        assert isinstance(fig, Figure), name
        assert _size(fig) == SIZES[name], name
        names.append(name)
    assert tuple(names) == paper.FIGURES == tuple(SIZES)
    assert list(tmp_path.iterdir()) == []


def test_paths_figure_draws_one_path_per_run_and_a_legend_entry_each(runs):
    items = [(j.label, r) for j, r in runs if j.set == "positions"]
    fig = paper.paths_figure(items, "title")
    (ax,) = fig.axes
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    assert labels[0].startswith("A: (1.00, 0.50) m") and labels[1].startswith("B: (-0.50, 0.80)")
    assert "goal" in labels and "tractor P_0" in labels
    last = [line for line in ax.lines if line.get_label().startswith("A:")][0]
    np.testing.assert_array_equal(last.get_xydata(), items[0][1].state[:, :2])
    assert ax.get_title() == "title"


def test_error_figure_plots_the_chosen_error(runs):
    items = [(j.label, r) for j, r in runs if j.set == "positions"]
    fig = paper.error_figure(items, 1, "y", "Fig. 5")
    linear, loglog = fig.axes
    r = items[0][1]
    np.testing.assert_array_equal(linear.lines[0].get_ydata(), r.errors[r.t <= 5.0, 1])
    assert loglog.get_yscale() == loglog.get_xscale() == "log"
    assert fig.get_suptitle() == "Fig. 5"


def test_slip_figures_have_one_column_per_start(runs):
    groups = paper._by_scenario(*zip(*runs))
    assert list(groups) == ["C"] and set(groups["C"]) == {"nominal", "none", "model"}
    two = {"C": groups["C"], "D": groups["C"]}
    assert _size(paper.slip_paths_figure(two)) == (1200, 1100)
    fig = paper.slip_errors_figure(two)
    assert len(fig.axes) == 3 * 2
    # the estimate panel shows the model estimator and the true slip
    labels = [line.get_label() for line in fig.axes[2].lines]
    assert "slip, model estimator" in labels and "true slip" in labels


def _table(columns, values, clean, converged, settle):
    table = {"run": np.arange(len(clean))}
    table.update({c: np.asarray(v, float) for c, v in zip(columns, values)})
    table["clean"] = np.asarray(clean)
    table["converged"] = np.asarray(converged)
    table["settling_time"] = np.asarray(settle, float)
    return table


def _plan(columns, duration=4.0):
    return SimpleNamespace(columns=tuple(columns), base=nt.RunConfig(duration=duration))


def test_roa_figure_counts_outcomes_per_panel():
    X, Y = np.meshgrid([-1.0, 0.0, 1.0, 2.0], [-1.0, 1.0])
    x, y = X.ravel(), Y.ravel()
    clean = np.array([1, 1, 1, 1, 0, 0, 0, 0], bool)
    converged = np.array([1, 1, 1, 1, 1, 1, 0, 0], bool)
    settle = np.where(clean, 2.0, np.nan)
    fig = roa.roa_figure(_plan(["x", "y"]), _table(["x", "y"], [x, y], clean, converged, settle))
    assert isinstance(fig, Figure)
    ax = fig.axes[0]
    assert ax.get_title() == "clean 50.0%, folded 25.0%, not settled 25.0%, failed 0.0%"
    assert (ax.get_xlabel(), ax.get_ylabel()) == ("x (m)", "y (m)")
    assert "8 runs of 4 s" in fig.get_suptitle()
    clean_dots, folded, unsettled, failed = ax.collections[:4]
    assert len(clean_dots.get_offsets()) == 4 and len(unsettled.get_offsets()) == 2
    assert len(failed.get_offsets()) == 0
    np.testing.assert_array_equal(folded.get_offsets(), [[-1.0, 1.0], [0.0, 1.0]])


def test_roa_figure_one_panel_per_parameter_value_and_a_cap():
    x = np.tile([-1.0, 1.0], 3)
    y = np.zeros(6)
    alpha = np.repeat([5.0, 10.0, 20.0], 2)
    ones = np.ones(6, bool)
    table = _table(["x", "y", "alpha_u"], [x, y, alpha], ones, ones, np.full(6, 1.5))
    fig = roa.roa_figure(_plan(["x", "y", "alpha_u"]), table)
    titles = [ax.get_title() for ax in fig.axes if ax.get_visible() and ax.get_title()]
    shares = "clean 100.0%, folded 0.0%, not settled 0.0%, failed 0.0%"
    assert titles == [f"alpha_u = {a:g}: {shares}" for a in (5, 10, 20)]
    capped = roa.roa_figure(_plan(["x", "y", "alpha_u"]), table, max_panels=2)
    assert "(first 2 of 3 panels)" in capped.get_suptitle()


def test_marker_size_tiles_the_grid():
    coarse = np.meshgrid(np.linspace(-2, 2, 11), np.linspace(-2, 2, 11))
    fine = np.meshgrid(np.linspace(-2, 2, 41), np.linspace(-2, 2, 41))
    big = roa._marker_size(coarse[0].ravel(), coarse[1].ravel(), 3.0)
    small = roa._marker_size(fine[0].ravel(), fine[1].ravel(), 3.0)
    # marker side (sqrt of the area) scales with the grid spacing: 4x finer, 4x smaller
    assert np.sqrt(big / small) == pytest.approx(4.0)
    assert roa._marker_size(coarse[0].ravel(), coarse[1].ravel(), 5.0) == 400.0  # capped
    assert 1.0 <= roa._marker_size(np.zeros(1), np.zeros(1), 5.0) <= 400.0


def test_axis_labels_carry_units():
    assert roa._axis_label("x") == "x (m)"
    assert roa._axis_label("alpha_u") == "alpha_u (1/(m s))"
    assert roa._axis_label("beta_2") == "beta_2 (rad)"


def test_roa_figure_by_docked_colours_dock_times_and_three_other_outcomes():
    X, Y = np.meshgrid([-1.0, 0.0, 1.0, 2.0], [-1.0, 1.0])
    x, y = X.ravel(), Y.ravel()
    docked = np.array([1, 1, 1, 0, 0, 1, 0, 0], bool)
    jack = np.array([0, 0, 0, 0, 1, 1, 0, 0], bool)  # run 5 docked, but folded on the way
    failed = np.array([0, 0, 0, 0, 0, 0, 0, 1], bool)
    table = _table(["x", "y"], [x, y], docked & ~jack, docked, np.where(docked, 3.0, np.nan))
    table["docked"] = docked
    table["dock_time"] = np.where(docked, [5.0, 6.0, 7.0, 0, 0, 8.0, 0, 0], np.nan)
    table["jackknife"] = jack
    table["status"] = np.where(failed, "failed", "ok")
    fig = roa.roa_figure(_plan(["x", "y"]), table, color_by="docked")
    ax = fig.axes[0]
    assert ax.get_title() == "docked 37.5%, not docked 25.0%, folded 25.0%, failed 12.5%"
    good, not_docked, folded, bad = ax.collections[:4]
    np.testing.assert_array_equal(good.get_array(), [5.0, 6.0, 7.0])
    np.testing.assert_array_equal(not_docked.get_offsets(), [[2.0, -1.0], [1.0, 1.0]])
    np.testing.assert_array_equal(folded.get_offsets(), [[-1.0, 1.0], [0.0, 1.0]])
    np.testing.assert_array_equal(bad.get_offsets(), [[2.0, 1.0]])
    colours = {tuple(c.get_facecolor()[0]) for c in (not_docked, folded, bad)}
    assert len(colours) == 3  # distinct
    assert fig.axes[-1].get_ylabel() == "dock time, docked runs (s)"
    labels = [t.get_text() for t in fig.legends[0].get_texts()]
    assert len(labels) == 4 and labels[0].startswith("docked")
    with pytest.raises(ValueError, match="color_by 'time'"):
        roa.roa_figure(_plan(["x", "y"]), table, color_by="time")


def test_roa_figure_words_and_shares_are_summary_jsons(tmp_path):
    """A paper-law sweep: runs that did not settle are "not settled", not "failed"."""
    import csv
    import json
    import re

    from ntrailer.cli import main

    out = tmp_path / "roa"
    grid = "x=-2:2:5,y=-2:2:5,theta=0"
    assert main(["sweep", "-q", "--out", str(out), "--grid", grid, "--duration", "4"]) == 0
    summary = json.loads((out / "summary.json").read_text())
    with open(out / "runs.csv") as f:
        rows = list(csv.DictReader(f))
    table = {k: np.array([r[k] for r in rows]) for k in rows[0]}
    for k in ("x", "y", "theta", "settling_time"):
        table[k] = np.array([float(v) if v else np.nan for v in table[k]])
    for k in ("converged", "clean", "jackknife", "docked"):
        table[k] = table[k] == "true"
    table["run"] = table["run"].astype(int)
    fig = roa.roa_figure(_plan(["x", "y", "theta"]), table)
    title = fig.axes[0].get_title()
    shares = {w: float(v) / 100 for w, v in re.findall(r"([a-z ]+) ([0-9.]+)%", title)}
    c, runs = summary["counts"], summary["runs"]
    want = {
        "clean": c["clean"],
        "folded": c["converged_but_folded"],
        "not settled": c["not_converged"] - c["failed"],
        "failed": c["failed"],
    }
    assert {w.strip(", "): v for w, v in shares.items()} == pytest.approx(
        {w: n / runs for w, n in want.items()}, abs=5e-4
    )
    assert want["not settled"] > 0 and want["failed"] == 0  # the case of issue 26
    legend = [t.get_text() for t in fig.legends[0].get_texts()]
    assert "failed: the state stopped being finite" in legend

"""Issue 10: `--strategy follow --path FILE`, the last trailer along a path."""

import math
from pathlib import Path

import numpy as np
import pytest

import ntrailer as nt
from ntrailer.cli import main
from ntrailer.model.path import lateral_errors, load_path

PATHS = Path(__file__).resolve().parents[1] / "examples" / "paths"
STRAIGHT = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)


def _run(path, **kw):
    cfg = dict(strategy="follow", path=str(PATHS / path), initial=STRAIGHT, duration=30.0)
    cfg.update(u_max=0.5, w_max=4.0)
    cfg.update(kw)
    return nt.simulate(**cfg)


def test_reverse_s_curve_meets_the_issue_targets():
    """Two 2 m arcs of radius 1.5 m, reversing at 0.5 m/s: RMS <= 5 mm, max <= 2 cm."""
    r = _run("s_curve.csv")
    s = r.summary
    # the errors, computed here independently of the summary
    e = lateral_errors(load_path(PATHS / "s_curve.csv"), r.state[:, :2])
    assert s["tracking_error_rms"] == pytest.approx(math.sqrt(np.mean(e**2)), rel=1e-9)
    assert s["tracking_error_rms"] <= 0.005 and s["tracking_error_max"] <= 0.02
    assert s["end_error"] <= 0.01
    assert np.abs(r.joint_angles).max() < math.radians(60)
    assert [p["name"] for p in r.phases] == ["reverse", "stop"]
    assert np.abs(r.tractor_input[:, 1]).max() <= 0.5 + 1e-12
    k = round(r.phases[-1]["t"] / r.config["dt"])
    np.testing.assert_array_equal(r.tractor_input[k:], 0.0)  # stopped, and it stays
    assert np.all(r.trailer_command[:k, 1] <= 1e-12)  # the last trailer only reverses


def test_reverse_s_curve_with_the_slip_pulse_and_the_model_estimator():
    with_est = _run("s_curve.csv", slip="paper", estimator="model").summary
    without = _run("s_curve.csv", slip="paper").summary
    assert with_est["tracking_error_rms"] <= 0.01
    assert with_est["tracking_error_rms"] < without["tracking_error_rms"]


def test_a_circle_arc_is_followed_reversing_and_forward():
    rev = _run("arc.csv").summary
    assert rev["tracking_error_rms"] <= 0.005 and rev["end_error"] <= 0.01
    start = load_path(PATHS / "arc.csv", direction=1).start_state(3)
    fwd = _run("arc.csv", direction=1, initial=tuple(start)).summary
    # forward, the tractor leads (a last trailer pulled by the inverse chain folds): it
    # follows the path and the trailers off-track; measured RMS 8 cm, end 4 cm
    assert fwd["tracking_error_rms"] <= 0.1 and fwd["end_error"] <= 0.05
    assert fwd["jackknife"] is None


def test_a_cusp_stops_the_vehicle():
    r = _run("cusp.csv", duration=40.0)
    names = [p["name"] for p in r.phases]
    assert names == ["reverse", "forward", "stop"]
    k = round(r.phases[1]["t"] / r.config["dt"])
    # at the cusp the last trailer and the tractor stand (within one sample's ramp)
    ramp = 1.0 * r.config["dt"]
    assert abs(r.trailer_command[k - 1, 1]) <= ramp
    assert np.abs(r.tractor_input[k - 1]).max() <= 0.01
    assert r.summary["end_error"] <= 0.01


@pytest.mark.parametrize(
    "argv, message",
    [
        (["--strategy", "follow"], "strategy 'follow' needs a path"),
        (["--strategy", "follow", "--path", "no-such.csv"], "no-such.csv"),
    ],
)
def test_bad_follow_input_is_one_line_exit_2(argv, message, capsys, tmp_path):
    out = tmp_path / "r.json"
    code = main(["simulate", *argv, "--json", str(out), "-q"])
    err = capsys.readouterr().err
    assert code == 2 and message in err and err.count("\n") == 1
    assert not out.exists()


def test_a_path_too_tight_for_the_train_is_refused(tmp_path, capsys):
    t = np.linspace(0.0, math.pi, 60)
    tight = tmp_path / "tight.csv"
    tight.write_text(
        "x,y\n" + "".join(f"{0.2 * math.sin(a)},{0.2 * (1 - math.cos(a))}\n" for a in t)
    )
    code = main(["simulate", "--strategy", "follow", "--path", str(tight), "-q"])
    err = capsys.readouterr().err
    assert code == 2 and "radius" in err and err.count("\n") == 1


def test_a_follow_sweep_writes_each_runs_tracking_errors(tmp_path, capsys):
    """runs.csv and summary.json carry the tracking errors, equal to single runs'."""
    import csv
    import json

    out = tmp_path / "sw"
    flags = ["--strategy", "follow", "--path", str(PATHS / "arc.csv"), "--duration", "5"]
    flags += ["--u-max", "0.5", "--w-max", "4", "-q"]
    code = main(["sweep", "--out", str(out), "--grid", "x=-0.05|0.03,y=0|0.02,theta=0", *flags])
    assert code == 0, capsys.readouterr().err
    with open(out / "runs.csv") as f:
        rows = list(csv.DictReader(f))
    summary = json.loads((out / "summary.json").read_text())
    assert list(rows[0])[-3:] == ["tracking_error_rms", "tracking_error_max", "end_error"]
    rms = []
    for row in rows:
        x, y = float(row["x"]), float(row["y"])
        s = _run("arc.csv", initial=(x, y, 0.0, 0.0, 0.0, 0.0), duration=5.0).summary
        for key in ("tracking_error_rms", "tracking_error_max", "end_error"):
            assert float(row[key]) == pytest.approx(s[key], rel=1e-12)
        rms.append(s["tracking_error_rms"])
    assert summary["tracking_error_rms"]["max"] == pytest.approx(max(rms))
    assert summary["tracking_error_rms"]["median"] == pytest.approx(np.median(rms))
    assert min(rms) < 0.01 < max(float(r["tracking_error_max"]) for r in rows) < 0.1


def test_a_follow_result_keeps_its_path_through_json_and_npz(tmp_path):
    from ntrailer.io.npz import read_npz, write_npz

    r = _run("cusp.csv", duration=1.0)
    path = load_path(PATHS / "cusp.csv")
    np.testing.assert_array_equal(r.reference_path[:, :2], path.points)
    assert set(np.unique(r.reference_path[:, 2])) == {-1.0, 1.0}  # the cusp's two sections
    r.to_json(tmp_path / "r.json")
    back = nt.Result.from_json(tmp_path / "r.json")
    np.testing.assert_array_equal(back.reference_path, r.reference_path)
    write_npz(r, tmp_path / "r.npz")
    np.testing.assert_array_equal(read_npz(tmp_path / "r.npz").reference_path, r.reference_path)
    assert nt.simulate(duration=0.1).reference_path is None
    data = r.to_dict()
    data["reference_path"] = [[0.0, 0.0, 2.0], [1.0, 0.0, 1.0]]
    with pytest.raises(nt.InputError, match="reference_path"):
        nt.Result.from_dict(data)


def test_the_run_figure_of_a_follow_run_draws_the_path_and_its_tracking_error():
    from ntrailer.viz.plot import run_figure

    r = _run("arc.csv", duration=3.0)
    fig = run_figure(r)
    paths, errors = fig.axes[0], fig.axes[1]
    ref = [ln for ln in paths.get_lines() if ln.get_label() == "reference path"]
    assert len(ref) == 1
    np.testing.assert_array_equal(ref[0].get_xydata(), r.reference_path[:, :2])
    labels = [ln.get_label() for ln in errors.get_lines()]
    assert "distance from path (m)" in labels and "distance to goal (m)" not in labels
    lateral = errors.get_lines()[labels.index("distance from path (m)")].get_ydata()
    assert np.sqrt(np.mean(lateral**2)) == pytest.approx(r.summary["tracking_error_rms"], rel=1e-6)


def test_a_follow_run_is_judged_against_its_paths_end():
    r = _run("arc.csv", duration=12.0)
    path = load_path(PATHS / "arc.csv")
    end = (*path.points[-1], path.trailer_heading[-1])
    assert r.goal == pytest.approx(end, abs=1e-15)
    s = r.summary
    assert s["final_position_error"] == pytest.approx(s["end_error"], rel=1e-12)
    np.testing.assert_allclose(np.hypot(*r.errors[-1, :2]), s["end_error"], rtol=1e-12)
    assert s["end_error"] <= 0.01 and abs(s["final_heading_error"]) < math.radians(1)
    assert s["settling_time"] is not None  # settled at the path's end, not at the origin

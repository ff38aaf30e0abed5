"""`ntrailer reproduce`: scenarios, the figures it writes, its summary."""

import json
import math

import numpy as np
import pytest
from PIL import Image

import ntrailer as nt
from ntrailer.cli import main
from ntrailer.study.reproduce import FIGURES, load_scenarios, reproduce, run_jobs

SHORT = """
[common]
duration = 1.0
dt = 0.002

[slip]
estimators = ["none", "model"]

[[run]]
name = "A"
set = "positions"
initial = [1.0, 0.5, 0.0, 0.0, 0.0, 0.0]

[[run]]
name = "B"
set = "orientations"
initial = [-0.8, -0.6, 1.0, 1.0, 1.0, 1.0]

[[run]]
name = "C"
set = "slip"
initial = [0.9, -0.4, 0.0, 0.0, 0.0, 0.0]
"""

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


@pytest.fixture()
def short_file(tmp_path):
    p = tmp_path / "short.toml"
    p.write_text(SHORT)
    return p


def test_shipped_scenarios_cover_quadrants_and_headings():
    sc = load_scenarios()
    by_set = {}
    for job in sc.jobs:
        by_set.setdefault(job.set, []).append(job)
    assert set(by_set) == {"positions", "orientations", "slip"}
    for name in ("positions", "orientations"):
        starts = [j.mapping["initial"] for j in by_set[name]]
        quadrants = {(math.copysign(1, q[0]), math.copysign(1, q[1])) for q in starts}
        assert len(quadrants) == 4, name
    headings = {round(j.mapping["initial"][-1], 3) for j in by_set["orientations"]}
    assert len(headings) >= 4
    variants = {j.variant for j in by_set["slip"]}
    assert variants == {"nominal", "none", "paper", "model"}
    assert all(j.mapping["slip"] == "paper" for j in by_set["slip"] if j.variant != "nominal")


def test_reproduce_writes_every_file_and_agrees_with_simulate(short_file, tmp_path):
    out = tmp_path / "figs"
    written = reproduce(out, short_file, workers=2, progress=False)
    names = {p.name for p in written}
    assert names == set(FIGURES) | {"summary.md", "summary.json"}
    for name, size in SIZES.items():
        with Image.open(out / name) as im:
            assert im.format == "PNG"
            assert im.size == size, name
    data = json.loads((out / "summary.json").read_text())
    rows = {r["label"]: r for r in data["runs"]}
    assert set(rows) == {"A", "B", "C no slip", "C slip+none", "C slip+model"}
    # every row equals a direct simulate run of the same scenario
    direct = nt.simulate(initial=(1.0, 0.5, 0, 0, 0, 0), duration=1.0, dt=0.002)
    assert rows["A"]["final_position_error"] == direct.summary["final_position_error"]
    assert rows["A"]["settling_time"] == direct.summary["settling_time"]
    assert rows["A"]["max_abs_u0"] == direct.summary["max_abs_u0"]
    nominal = nt.simulate(initial=(0.9, -0.4, 0, 0, 0, 0), duration=1.0, dt=0.002)
    slipped = nt.simulate(
        initial=(0.9, -0.4, 0, 0, 0, 0), duration=1.0, dt=0.002, slip="paper", estimator="model"
    )
    dev = np.linalg.norm(slipped.state[:, :2] - nominal.state[:, :2], axis=-1).max()
    assert rows["C slip+model"]["max_deviation_from_slip_free"] == pytest.approx(dev, rel=1e-12)
    assert rows["C no slip"]["max_deviation_from_slip_free"] is None
    assert rows["C slip+none"]["max_deviation_from_slip_free"] > dev
    md = (out / "summary.md").read_text()
    table = [line for line in md.splitlines() if line.startswith("|")]
    assert len(table) == 2 + len(rows)  # header, rule, one line per run


def test_workers_one_and_two_agree(short_file):
    jobs = load_scenarios(short_file).jobs
    a = run_jobs(jobs, workers=1, progress=False)
    b = run_jobs(jobs, workers=2, progress=False)
    for ra, rb in zip(a, b):
        np.testing.assert_array_equal(ra.state, rb.state)
        assert not rb.state.flags.writeable


@pytest.mark.parametrize(
    "text, message",
    [
        ("[common]\nspeed = 3\n[[run]]\nset='positions'\n", "[common]: unknown key 'speed'"),
        ("colour = 1\n", "unknown key 'colour'"),
        (
            "[[run]]\nname='X'\nset='positions'\ninitial=[1.0, 2.0]\n",
            "run 'X': initial has 2 values; with 3 trailer(s) it needs n + 3 = 6",
        ),
        ("[[run]]\nname='X'\nset='nowhere'\n", "run 'X': set = 'nowhere'"),
        ("[[run]]\nname='X'\nset='positions'\nwheel=1\n", "run 'X': unknown key 'wheel'"),
        ("[[run]]\nname='X'\nset='slip'\n[[run]]\nname='X'\nset='slip'\n", "used twice"),
        ("[slip]\nestimators=['kalman']\n[[run]]\nset='slip'\n", "unknown estimator 'kalman'"),
        ("[slip]\nprofile='wobble'\n[[run]]\nname='X'\nset='slip'\n", "unknown slip profile"),
        ("[common]\nduration = 1.0\n", "needs at least one [[run]]"),
        ("[[run]\n", "does not parse"),
    ],
)
def test_bad_scenario_files(tmp_path, capsys, text, message):
    p = tmp_path / "bad.toml"
    p.write_text(text)
    with pytest.raises(ValueError) as info:
        load_scenarios(p)
    assert message in str(info.value)
    out = tmp_path / "figs"
    assert main(["reproduce", "--out", str(out), "--scenarios", str(p), "-q"]) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1
    assert not out.exists()


def test_missing_scenario_file(tmp_path, capsys):
    assert (
        main(["reproduce", "--out", str(tmp_path / "o"), "--scenarios", str(tmp_path / "no.toml")])
        == 2
    )
    assert "does not exist" in capsys.readouterr().err

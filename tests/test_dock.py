"""Issue 10: ``--strategy dock`` docks (the whole train straight and stopped at the goal).

Every property is checked on the recorded arrays (states and applied inputs), not only
on the summary; where the summary is checked, it is against those arrays.
"""

import csv
import json
import math

import numpy as np
import pytest

import ntrailer as nt
from ntrailer.cli import main

DEG = math.radians(1.0)
POS_TOL = 0.01  # m: docked means within 1 cm ...
LIMITS = {"u_max": 1.0, "w_max": 4.0}  # the actuator limits

MINUS_X = [
    (-2.0, 1.5, 0.0),
    (-0.5, -1.5, 0.0),
    (-1.0, 1.5, math.pi / 2),
    (-2.0, -1.5, math.pi / 2),
    (-0.5, 1.5, math.pi / 2),
]


def _start(x, y, th, n=3):
    return (x, y, *(th,) * (n + 1))


def _wrap(a):
    return (np.asarray(a) + math.pi) % (2.0 * math.pi) - math.pi


def _goal_errors(r):
    """(distance, wrapped heading error) of the last trailer at every sample, from the state."""
    xd, yd, thd = r.config["goal"]
    q = r.state
    return np.hypot(q[:, 0] - xd, q[:, 1] - yd), _wrap(q[:, -1] - thd)


def _joint_angles(r):
    """β_i at every sample from the state, tracked from a start wrapped to (-π, π]."""
    q = r.state
    beta = q[:, 2:-1] - q[:, 3:]
    b0 = beta[0]
    return beta - (b0 - (math.pi - np.remainder(math.pi - b0, 2.0 * math.pi)))


def _dock_time_from_arrays(r):
    """The first sample time after which the run is docked to the end (None if not docked).

    Docked at sample k: within 1 cm and 1° of the goal, every |β_i| <= 1°, and the input
    applied over [t_k, t_k+1) exactly (0, 0) (at the last sample: the last input).
    """
    dist, eth = _goal_errors(r)
    straight = np.all(np.abs(_joint_angles(r)) <= DEG, axis=1)
    posed = (dist <= POS_TOL) & (np.abs(eth) <= DEG) & straight
    u = r.tractor_input
    zero = np.all(u == 0.0, axis=1)
    zero = np.append(zero, zero[-1])  # the last sample holds the last input
    ok = posed & zero
    if not ok[-1]:
        return None
    bad = np.flatnonzero(~ok)
    k = 0 if not len(bad) else bad[-1] + 1
    return float(r.t[k])


def _assert_docked(r, duration):
    """The train docked: checked on the arrays, and the summary agrees with them."""
    s = r.summary
    dist, eth = _goal_errors(r)
    beta = _joint_angles(r)
    assert dist[-1] < POS_TOL and abs(eth[-1]) < DEG
    assert np.all(np.abs(beta[-1]) <= DEG)
    t_dock = _dock_time_from_arrays(r)
    assert t_dock is not None and t_dock < duration
    k = int(round(t_dock / r.config["dt"]))
    assert np.all(r.tractor_input[k:] == 0.0)  # (0, 0) held from the dock time to the end
    assert np.all(r.state[k:] == r.state[k])  # and the train stands still
    assert s["docked"] is True
    assert s["dock_time"] == pytest.approx(t_dock, abs=1e-9)
    assert s["final_joint_angles"] == pytest.approx(list(beta[-1]), abs=1e-12)
    return t_dock


@pytest.mark.parametrize("start", MINUS_X, ids=lambda s: f"{s[0]:g},{s[1]:g},{s[2]:.2f}")
def test_from_the_minus_x_side_the_train_docks_without_folding(start):
    duration = 40.0
    r = nt.simulate(initial=_start(*start), strategy="dock", duration=duration, **LIMITS)
    _assert_docked(r, duration)
    beta = _joint_angles(r)
    assert np.abs(beta).max() < math.pi / 2  # beta_max, the default
    assert r.summary["jackknife"] is None
    assert r.summary["max_joint_angle"] == pytest.approx(np.abs(beta).max(), abs=1e-12)
    assert r.summary["max_joint_angle"] < math.pi / 2
    assert np.abs(r.tractor_input[:, 1]).max() <= LIMITS["u_max"] + 1e-12
    assert np.abs(r.tractor_input[:, 0]).max() <= LIMITS["w_max"] + 1e-12
    assert [p["name"] for p in r.phases] == ["approach", "reverse", "stop"]


@pytest.mark.parametrize("x0", [1.5, 0.8])
def test_a_straight_start_on_the_goal_axis_is_a_straight_reverse(x0):
    r = nt.simulate(initial=(x0, 0.0, 0.0, 0.0, 0.0, 0.0), strategy="dock", duration=10.0)
    names = [p["name"] for p in r.phases]
    assert names[0] == "reverse" and names == ["reverse", "stop"]
    w0, u0 = r.tractor_input[:, 0], r.tractor_input[:, 1]
    assert np.abs(w0).max() <= 1e-12
    assert u0.max() <= 0.0  # never forward
    assert np.abs(r.state[:, 1]).max() <= 1e-12  # y_n stays 0
    assert np.abs(r.state[:, 2:]).max() <= 1e-12  # every heading stays 0
    x = r.state[:, 0]
    assert np.all(np.diff(x) <= 0.0)  # the last trailer's x decreases monotonically ...
    moving = np.flatnonzero(np.diff(x) < 0.0)
    k_stop = moving[-1] + 1  # ... and stops, in finite time, at the goal
    assert r.t[k_stop] < 5.0
    assert np.all(x[k_stop:] == x[k_stop]) and abs(x[k_stop]) < 1e-4
    assert np.all(u0[k_stop:] == 0.0)
    t_dock = _assert_docked(r, 10.0)
    assert t_dock == pytest.approx(r.t[k_stop], abs=2e-3)


@pytest.mark.parametrize("start", MINUS_X[:3], ids=lambda s: f"{s[0]:g},{s[1]:g},{s[2]:.2f}")
def test_under_a_real_tugs_speed_and_acceleration_limits_it_docks(start):
    duration = 40.0
    dt = 1e-3
    r = nt.simulate(
        initial=_start(*start),
        strategy="dock",
        duration=duration,
        dt=dt,
        u_max=1.0,
        du_max=2.0,
        w_max=4.0,
    )
    u0 = r.tractor_input[:, 1]
    assert np.abs(u0).max() <= 1.0 + 1e-12
    assert np.abs(np.diff(u0)).max() / dt <= 2.0 + 1e-6
    assert abs(u0[0]) / dt <= 2.0 + 1e-6  # from standing still
    _assert_docked(r, duration)
    assert r.summary["jackknife"] is None


@pytest.mark.parametrize("start", MINUS_X[:3], ids=lambda s: f"{s[0]:g},{s[1]:g},{s[2]:.2f}")
def test_under_the_slip_pulse_with_the_model_estimator_it_docks(start):
    duration = 40.0
    r = nt.simulate(
        initial=_start(*start),
        strategy="dock",
        duration=duration,
        slip="paper",
        estimator="model",
        **LIMITS,
    )
    assert np.abs(r.slip).max() > 0.5  # the pulse acted
    _assert_docked(r, duration)
    assert r.summary["jackknife"] is None


@pytest.mark.parametrize("start", MINUS_X[:3], ids=lambda s: f"{s[0]:g},{s[1]:g},{s[2]:.2f}")
def test_with_measurement_noise_it_docks(start):
    duration = 40.0
    r = nt.simulate(
        initial=_start(*start),
        strategy="dock",
        duration=duration,
        noise=(0.0005, 0.005),
        seed=1,
        **LIMITS,
    )
    assert r.measured_state is not None and np.abs(r.measured_state - r.state[:-1]).max() > 1e-3
    _assert_docked(r, duration)
    assert r.summary["jackknife"] is None


def test_the_summary_says_not_docked_when_the_run_is_too_short():
    r = nt.simulate(initial=_start(-1.0, 1.0, 0.0), strategy="dock", duration=5.0, **LIMITS)
    assert _dock_time_from_arrays(r) is None
    assert r.summary["docked"] is False and r.summary["dock_time"] is None


def _read(folder):
    with open(folder / "runs.csv") as f:
        rows = list(csv.DictReader(f))
    return rows, json.loads((folder / "summary.json").read_text())


def test_a_dock_sweep_writes_docked_columns_that_agree_with_simulate(tmp_path, capsys):
    out = tmp_path / "sw"
    flags = ["--strategy", "dock", "--u-max", "1", "--w-max", "4", "--duration", "20"]
    grid = "x=-1.5|1.5,y=-1|0.5,theta=0|1.5708"
    code = main(["sweep", "--out", str(out), "--grid", grid, *flags, "--chunk", "3"])
    captured = capsys.readouterr()
    assert code == 0, captured.err
    rows, summary = _read(out)
    assert len(rows) == 8 == summary["runs"]
    header = list(rows[0])
    # the new columns come after the old ones, in this order
    assert header[-3:] == ["docked", "dock_time", "final_max_joint_angle"]
    assert header.index("park_time") == len(header) - 4
    docked_rows = 0
    times = []
    for row in rows:
        x, y, th = float(row["x"]), float(row["y"]), float(row["theta"])
        r = nt.simulate(initial=_start(x, y, th), strategy="dock", duration=20.0, **LIMITS)
        s = r.summary
        assert row["docked"] == ("true" if s["docked"] else "false")
        if s["docked"]:
            docked_rows += 1
            times.append(s["dock_time"])
            assert float(row["dock_time"]) == pytest.approx(s["dock_time"], abs=1e-9)
        else:
            assert row["dock_time"] == ""
        final = max(abs(b) for b in s["final_joint_angles"])
        assert float(row["final_max_joint_angle"]) == pytest.approx(final, abs=1e-9)
        assert float(row["final_max_joint_angle"]) == pytest.approx(
            np.abs(_joint_angles(r)[-1]).max(), abs=1e-9
        )
    assert docked_rows >= 6  # 20 s is enough for most of these starts
    assert summary["counts"]["docked"] == docked_rows
    assert summary["docked_share"] == pytest.approx(docked_rows / 8)
    assert summary["dock_time"]["median"] == pytest.approx(np.median(times))
    assert summary["dock_time"]["max"] == pytest.approx(max(times))
    assert summary["final_max_joint_angle"]["max"] == pytest.approx(
        max(float(r["final_max_joint_angle"]) for r in rows)
    )
    assert f"docked {docked_rows / 8:.1%}" in captured.out


def test_a_paper_sweep_has_the_columns_and_docks_nothing(tmp_path, capsys):
    out = tmp_path / "sw"
    code = main(["sweep", "--out", str(out), "--grid", "x=-1|1,y=0.5", "--duration", "2", "-q"])
    assert code == 0, capsys.readouterr().err
    rows, summary = _read(out)
    assert all(r["docked"] == "false" and r["dock_time"] == "" for r in rows)
    assert all(float(r["final_max_joint_angle"]) >= 0.0 for r in rows)
    assert summary["docked_share"] == 0.0 and summary["dock_time"] is None
    assert summary["counts"]["docked"] == 0


@pytest.mark.parametrize("color_by", ["settling", "docked"])
def test_color_by_is_accepted_and_bad_values_are_refused(tmp_path, capsys, color_by):
    out = tmp_path / color_by
    args = ["sweep", "--out", str(out), "--grid", "x=1.5,y=0", "--duration", "4", "-q"]
    assert main([*args, "--strategy", "dock", "--color-by", color_by]) == 0
    assert (out / "roa.png").exists()
    bad = tmp_path / "bad"
    code = main(["sweep", "--out", str(bad), "--grid", "x=1", "--color-by", "time", "-q"])
    err = capsys.readouterr().err
    assert code == 2 and "--color-by 'time'" in err and err.count("\n") == 1
    assert not bad.exists()


# --- phases in figures and animations ---------------------------------------------------


def test_the_run_figure_draws_every_dock_phase_in_its_colour():
    from matplotlib.colors import to_rgba

    from ntrailer.viz.plot import PHASE_COLORS, phase_spans, run_figure

    r = nt.simulate(initial=_start(-1.0, 1.0, 0.0), strategy="dock", duration=20.0, **LIMITS)
    spans = phase_spans(r)
    assert [name for name, _, _ in spans] == ["approach", "reverse", "stop"]
    assert spans[0][1] == 0.0 and spans[-1][2] == pytest.approx(20.0)
    assert all(a[2] == b[1] for a, b in zip(spans, spans[1:]))
    fig = run_figure(r)
    paths, errors = fig.axes[:2]
    assert "docked at" in paths.get_title()
    assert [t.get_text() for t in errors.texts] == ["approach", "reverse", "stop"]
    for name, text in zip(["approach", "reverse", "stop"], errors.texts):
        assert to_rgba(text.get_color()) == to_rgba(PHASE_COLORS[name])
    shaded = {to_rgba(p.get_facecolor(), 1.0) for p in errors.patches}
    assert {to_rgba(PHASE_COLORS[n], 1.0) for n in ("approach", "reverse", "stop")} <= shaded
    # the switches are marked on the path, in the colour of the phase they begin
    marks = [line for line in paths.lines if line.get_marker() == "D"]
    assert [to_rgba(m.get_markerfacecolor()) for m in marks] == [
        to_rgba(PHASE_COLORS["reverse"]),
        to_rgba(PHASE_COLORS["stop"]),
    ]
    assert any(t.get_text().startswith("stop at") for t in paths.texts)


def test_the_animation_colours_the_vehicle_by_phase(tmp_path, capsys):
    from PIL import Image

    from ntrailer.viz.plot import PHASE_COLORS

    js = tmp_path / "r.json"
    args = ["--initial", "-1,1,0,0,0,0", "--strategy", "dock", "--u-max", "1", "--w-max", "4"]
    every = ["--record-stride", "1"]  # every sample in the JSON: --stride counts samples
    assert main(["simulate", *args, "--duration", "16", *every, "--json", str(js), "-q"]) == 0
    gif = tmp_path / "r.gif"
    assert main(["animate", "--from", str(js), "--out", str(gif), "--stride", "2000", "-q"]) == 0
    from matplotlib.colors import to_rgb

    def has(frame, color):
        rgb = np.asarray(frame.convert("RGB")).reshape(-1, 3).astype(float)
        # the bodies are drawn at alpha 0.85 over white
        want = 255.0 * (0.85 * np.array(to_rgb(color)) + 0.15)
        return int((np.abs(rgb - want).max(axis=1) <= 6).sum())

    with Image.open(gif) as im:
        assert im.n_frames == 9
        im.seek(0)
        first = im.copy()
        im.seek(im.n_frames - 1)
        last = im.copy()
    # the last frame (stop) shows more of the stop colour than the first (approach)
    assert has(last, PHASE_COLORS["stop"]) > has(first, PHASE_COLORS["stop"]) + 50
    assert has(first, PHASE_COLORS["approach"]) > has(last, PHASE_COLORS["approach"]) + 50


SHORT = """
[common]
duration = 20.0
dt = 0.002
u_max = 1.0
w_max = 4.0

[slip]
estimators = ["model"]

[[run]]
name = "A"
set = "positions"
initial = [-1.0, 0.5, 0.0, 0.0, 0.0, 0.0]

[[run]]
name = "B"
set = "orientations"
initial = [-0.8, -0.6, 1.0, 1.0, 1.0, 1.0]

[[run]]
name = "C"
set = "slip"
initial = [-0.9, 0.4, 0.0, 0.0, 0.0, 0.0]
"""


def test_reproduce_with_the_dock_strategy_reports_every_dock(tmp_path, capsys):
    from PIL import Image

    scenarios = tmp_path / "short.toml"
    scenarios.write_text(SHORT)
    out = tmp_path / "figs"
    args = ["reproduce", "--out", str(out), "--scenarios", str(scenarios), "--strategy", "dock"]
    assert main([*args, "--workers", "1", "-q"]) == 0, capsys.readouterr().err
    data = json.loads((out / "summary.json").read_text())
    rows = {r["label"]: r for r in data["runs"]}
    assert set(rows) == {"A", "B", "C no slip", "C slip+model"}
    for row in rows.values():
        assert row["strategy"] == "dock"
        assert [p["name"] for p in row["phases"]] == ["approach", "reverse", "stop"]
        assert row["docked"] is True and 0.0 < row["dock_time"] < 20.0
    direct = nt.simulate(
        initial=(-1.0, 0.5, 0, 0, 0, 0), duration=20.0, dt=0.002, strategy="dock", **LIMITS
    )
    assert rows["A"]["dock_time"] == direct.summary["dock_time"]
    assert rows["A"]["final_joint_angles"] == direct.summary["final_joint_angles"]
    md = (out / "summary.md").read_text()
    header = [line for line in md.splitlines() if line.startswith("|")][0]
    assert header.endswith("| docked (s) |")
    assert f"| {rows['A']['dock_time']:.2f} |" in md
    with Image.open(out / "fig3.png") as im:
        assert im.format == "PNG"


# --- docs/dock.md: its commands run, and its Python reads what they write ---------------


def _dock_page():
    from pathlib import Path

    return (Path(__file__).resolve().parents[1] / "docs" / "dock.md").read_text(encoding="utf-8")


def test_the_dock_page_commands_run_and_its_python_reads_their_outputs(
    tmp_path, monkeypatch, capsys
):
    import re
    import shlex

    page = _dock_page()
    block = page[page.index("## Reproduce") :]
    (sh,) = re.findall(r"```sh\n(.*?)```", block, re.S)
    (py,) = re.findall(r"```python\n(.*?)```", block, re.S)
    lines = [line for line in sh.splitlines() if line.startswith("ntrailer sweep")]
    assert len(lines) == 13
    monkeypatch.chdir(tmp_path)
    tiny = "x=1.5|2,y=0|0.05,theta=0"  # starts that dock within a few seconds
    for line in lines:
        args = shlex.split(line.replace('"$G"', tiny))[1:]
        args = [tiny if a.startswith("x=-4:4") else a for a in args]
        k = args.index("--duration")
        args[k + 1] = "12"
        assert main([*args, "-q"]) == 0, (line, capsys.readouterr().err)
    capsys.readouterr()
    exec(compile(py, "docs/dock.md", "exec"), {})
    out = capsys.readouterr().out.splitlines()
    assert len(out) == 6
    assert out[0].startswith("| dock | 1.0000 | 1.0000 |")
    assert out[-1].startswith("4 starts clean under the paper's law")


def test_the_dock_page_quotes_the_example_run():
    page = " ".join(_dock_page().split())
    r = nt.simulate(initial=(-1, 1, 0, 0, 0, 0), strategy="dock", duration=30.0, **LIMITS)
    s = r.summary
    names = [(p["name"], p["t"]) for p in r.phases]
    assert [n for n, _ in names] == ["approach", "reverse", "stop"]

    def e(x):  # 2.5e-7, as the page writes it
        mantissa, exponent = f"{x:.1e}".split("e")
        return f"{mantissa}e{int(exponent)}"

    quoted = (
        f"The first docks at {s['dock_time']:.2f} s: approach 0–{names[1][1]:.2f} s, "
        f"reverse {names[1][1]:.2f}–{names[2][1]:.2f} s, then stop, with final errors of "
        f"{e(s['final_position_error'])} m and {e(abs(s['final_heading_error']))} rad and "
        f"every joint within {e(max(map(abs, s['final_joint_angles'])))} rad of straight."
    )
    assert quoted in page


# --- a car-like tractor whose inverse chain oversteers: the LQ reverse ------------------

# the truck with two off-axle trailers of fatrop's OCP example (docs/dock.md)
TRUCK = {
    "vehicle": nt.Vehicle((1.1, 0.8), (0.1, 0.2)),
    "wheelbase": 0.4,
    "steer_max": math.pi / 6,
    "steer_rate_max": math.pi / 10,
    "u_max": 0.2,
    "du_max": 1.0,
    "beta_max": (math.pi / 2, math.pi / 2),
    "initial": (0.0,) * 5,
    "strategy": "dock",
}


def _car_constraints_hold(r, ell, phi_max, phi_rate):
    w, u = r.tractor_input.T
    assert np.all(np.abs(w) <= np.abs(u) * math.tan(phi_max) / ell * (1 + 1e-12) + 1e-15)
    car = r.drive["car_like"]
    assert car["max_abs_steering_angle"] <= phi_max + 1e-12
    assert car["max_abs_steering_rate"] <= phi_rate * (1 + 1e-9)


def test_the_lq_gains_stabilise_the_linearised_reverse():
    """Checked on a linearisation made here from the numpy model (not the compiled one)."""
    from ntrailer.control.strategy import reverse_gains
    from ntrailer.model.vehicle import state_derivative

    for veh, ell, phi, rate in [
        (nt.Vehicle((1.1, 0.8), (0.1, 0.2)), 0.4, math.pi / 6, math.pi / 10),
        (nt.Vehicle(), 0.4, 0.5, 0.6),
        (nt.Vehicle((0.5,), (0.3,)), 1.0, 0.6, math.inf),
    ]:
        K, decay = reverse_gains(veh, ell, phi, rate, speed=0.5)
        n = veh.n
        assert K.shape == (n + 3,)

        def g(z, veh=veh):  # (y_n, θ_0..θ_n, κ): per metre of the tractor, reversing
            q = np.r_[0.0, z[:-1]]
            return state_derivative(q, (z[-1], -1.0), veh)[1:]

        A = np.zeros((n + 3, n + 3))
        for j in range(n + 3):
            e = np.zeros(n + 3)
            e[j] = 1e-7
            A[: n + 2, j] = (g(e) - g(-e)) / 2e-7
        B = np.zeros((n + 3, 1))
        B[-1] = 1.0
        eig = np.linalg.eigvals(A - B @ K[None, :])
        assert eig.real.max() < 0.0
        assert decay == pytest.approx(-eig.real.max(), rel=1e-5)
        assert not np.all(np.linalg.eigvals(A).real < 0.0)  # the reverse alone is not stable


def test_the_chain_is_kept_where_it_does_not_oversteer_the_tractor():
    from ntrailer.control.controller import params

    paper = params(strategy="dock", wheelbase=0.4, steer_max=0.5, steer_rate_max=0.6)
    assert paper.view.rev == 0.0 and not paper.view.gains.any()  # the chain, results unchanged
    truck = params(nt.RunConfig(**TRUCK, goal=(0.0, -2.0, math.pi / 2)))
    assert truck.view.rev == 1.0 and truck.view.gains.any()


def test_the_truck_reverses_straight_into_a_goal_behind_it():
    """On the axis 8 m out: the profile's time, 8 m at 0.2 m/s plus the ramps."""
    r = nt.simulate(nt.RunConfig(**TRUCK, goal=(-8.0, 0.0, 0.0), duration=45.0))
    s = r.summary
    ramps = 0.2 / (2 * 1.0) + 0.2 / (2 * 0.5)  # accel 1 m/s², the stop's decel 0.5 m/s²
    assert s["docked"] and s["dock_time"] == pytest.approx(8.0 / 0.2 + ramps, abs=0.1)
    assert [p["name"] for p in r.phases] == ["reverse", "stop"]
    _car_constraints_hold(r, 0.4, math.pi / 6, math.pi / 10)


def test_the_truck_docks_at_fatrops_goal_within_its_steering():
    """The inverse chain folded it (beta_1 0.63 rad, then stood still): docs/dock.md."""
    r = nt.simulate(nt.RunConfig(**TRUCK, goal=(0.0, -2.0, math.pi / 2), duration=320.0))
    s = r.summary
    assert s["docked"] and s["jackknife"] is None
    assert s["final_position_error"] <= 1e-4 and max(map(abs, s["final_joint_angles"])) < 1e-3
    _car_constraints_hold(r, 0.4, math.pi / 6, math.pi / 10)
    assert [p["name"] for p in r.phases] == ["approach", "reverse", "stop"]


def test_the_riccati_solver_agrees_with_scipys():
    """strategy.care against scipy (in the dev extra, through python-control)."""
    linalg = pytest.importorskip("scipy.linalg")
    from ntrailer.control.strategy import care

    rng = np.random.default_rng(3)
    for size in (2, 4, 6, 9):
        A = rng.normal(size=(size, size)) / math.sqrt(size)
        B = rng.normal(size=(size, 1))
        Q = np.diag(rng.uniform(0.5, 400.0, size))
        R = np.array([[rng.uniform(0.01, 2.0)]])
        X = care(A, B, Q, R)
        np.testing.assert_allclose(X, linalg.solve_continuous_are(A, B, Q, R), rtol=1e-7, atol=1e-9)
    with pytest.raises(ValueError, match="stabilising|inaccurate"):  # a mode B cannot reach
        care(np.diag([1.0, -1.0]), np.array([[0.0], [1.0]]), np.eye(2), np.eye(1))


@pytest.mark.parametrize("strategy", ["safe", "dock"])
def test_a_start_folded_past_beta_max_is_refused_before_it_runs(strategy, capsys):
    start = "1,0,0,2,0,0"  # beta_1 = -2 rad, past the default pi/2
    code = main(["simulate", "--strategy", strategy, "--initial", start, "--duration", "1"])
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1
    assert "initial beta_1 = -2 rad is past beta_max_1 = 1.571 rad" in err
    with pytest.raises(nt.InputError, match="initial beta_3 = -2 rad"):
        nt.RunConfig(strategy=strategy, initial=(1, 0, 0, 0, 0, 2.0 + 2 * math.pi))  # wrapped
    # within its bound it runs, and the paper's law takes any start (a folded one is reported)
    nt.RunConfig(strategy=strategy, initial=(1, 0, 0, 1.5, 0, 0))
    assert nt.simulate(initial=(1, 0, 0, 2, 0, 0), duration=0.01).summary["jackknife"]


def test_the_cli_summary_says_when_the_run_docked(capsys, tmp_path):
    out = tmp_path / "r.json"
    args = [
        "simulate",
        "--preset",
        "truck",
        "--planner",
        "none",
        "--goal=-8,0,0",
        "--duration",
        "45",
    ]
    assert main([*args, "--json", str(out)]) == 0
    text = capsys.readouterr().out
    t = json.loads(out.read_text())["summary"]["dock_time"]
    assert f"  docked                {t:.3f} s" in text.splitlines()
    assert main([*args[:-1], "20"]) == 0  # 20 s: not there yet
    assert "  docked                no" in capsys.readouterr().out.splitlines()
    assert main(["simulate", "--duration", "1"]) == 0  # the paper's law: no docking line
    assert "docked" not in capsys.readouterr().out

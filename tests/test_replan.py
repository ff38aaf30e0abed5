"""Replanning a searched dock in the run (ntrailer.planning.replan), and runs with no plan.

Docked and clear are measured here from the recorded states: the pose against the
goal, and every footprint's distance to the yard with shapely (the footprints built
from :func:`ntrailer.model.vehicle.positions`, as in ``test_search.py``), never read back
from the run's own summary.
"""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import numpy as np
import pytest

from ntrailer.cli import main
from ntrailer.config.run import RunConfig, load_toml
from ntrailer.planning.replan import ReplanTrigger, tracking_errors

shapely = pytest.importorskip("shapely")
from test_search import LOT, _boxed, _least_clearance, _toml  # noqa: E402

YARDS = Path(__file__).resolve().parents[1] / "src" / "ntrailer" / "data" / "yards"


def _config(name: str, **changes: object) -> RunConfig:
    return RunConfig.from_mapping({**load_toml(YARDS / f"{name}.toml"), **changes})


def _wrap(a: np.ndarray) -> np.ndarray:
    return (a + np.pi) % (2 * np.pi) - np.pi


def _docked(q: np.ndarray, config: RunConfig) -> bool:
    xg, yg, thg = config.goal
    return (
        math.hypot(q[0] - xg, q[1] - yg) <= 0.01
        and abs(_wrap(q[-1] - thg)) <= math.radians(1.0)
        and float(np.max(np.abs(_wrap(q[2:-1] - q[3:])))) <= math.radians(1.0)
    )


def _every_sample_clearance(states: np.ndarray, config: RunConfig) -> float:
    """The yard's exact checker (held to shapely in test_geometry.py) on every recorded state."""
    from ntrailer.model.geometry import states_clearance

    veh = config.vehicle
    w, f, r = (np.ascontiguousarray(a, dtype=float) for a in config.footprint.arrays())
    L, Lh = np.array(veh.L, dtype=float), np.array(veh.Lh, dtype=float)
    Q = np.ascontiguousarray(states, dtype=float)
    return float(states_clearance(Q, L, Lh, w, f, r, config.yard.pack())[:, 0].min())


def _clear(states: np.ndarray, config: RunConfig) -> None:
    """At least 0.8 x clearance: shapely on every 4th state, the exact checker on all."""
    keep = 0.8 * config.yard.clearance
    assert _least_clearance(states[::4], config) >= keep
    assert _every_sample_clearance(states, config) >= keep


def test_the_trigger_is_a_quarter_of_the_clearance_and_the_farthest_corner() -> None:
    cfg = _config("loading_dock")
    g = ReplanTrigger.for_config(cfg)
    # clearance 0.3 m: lateral 0.075 m; the trailer's corner 7.5 m ahead, 1.25 m aside
    rho = math.hypot(7.5, 1.25)
    assert g.lateral == pytest.approx(0.075) and g.longitudinal == pytest.approx(0.15)
    assert g.heading == pytest.approx(max(0.075 / rho, 0.01)) and g.joint == pytest.approx(
        2 * g.heading
    )
    bare = ReplanTrigger.for_config(RunConfig(strategy="dock"))  # no yard: 0.1 m
    assert bare.lateral == 0.1 and bare.longitudinal == 0.2


def test_tracking_errors_are_in_the_last_trailers_frame() -> None:
    ref = np.array([1.0, 2.0, 0.5 * math.pi + 0.1, 0.5 * math.pi])  # facing +y
    q = ref + np.array([0.1, 0.3, 0.0, 0.02])  # 0.1 m to its right, 0.3 m ahead
    lon, lat, head, joint = tracking_errors(q, ref)
    assert lon == pytest.approx(0.3) and lat == pytest.approx(-0.1)
    assert head == pytest.approx(0.02) and joint == pytest.approx(0.02)
    q[3] += 2 * math.pi  # a heading a turn off is the same heading
    assert tracking_errors(q, ref)[2] == pytest.approx(0.02)


def _pulse_run(**changes: object):  # type: ignore[no-untyped-def]
    from ntrailer.engine.simulate import simulate

    cfg = _config("parking_lot", planner="search", slip="pulse:0.05,0.2,2,2", estimator="model",
                  **changes)  # fmt: skip
    r = simulate(cfg)
    s = r.summary
    assert s["replans"] >= 1 and s["replan_failures"] == 0 and len(s["replan_at"]) == s["replans"]
    assert _docked(r.state[-1], cfg)
    assert np.all(r.tractor_input[-1] == 0.0)
    _clear(r.state, cfg)
    return r


def test_simulate_replans_after_the_slip_pulse_of_eq26_and_docks_clear() -> None:
    """The parking lot with eq. 26's pulse scaled to the truck's speed (2 m/s: δ = (2, 2)
    for 0.15 s) and the model estimator, from 7 m in front of the space (a short plan):
    off its plan at once, it stops, plans again from where it stands and docks, every
    footprint at least 0.8 x clearance from the yard."""
    _pulse_run(initial=[1.75, 3.0, 0.5 * math.pi, 0.5 * math.pi], duration=40.0)


@pytest.mark.slow
def test_the_picture_of_a_replanned_run_marks_the_replans() -> None:
    """The same from 8 m out; the run's picture marks the replans."""
    from ntrailer.viz.plot import run_figure

    r = _pulse_run(initial=[1.75, 4.0, 0.5 * math.pi, 0.5 * math.pi], duration=40.0)
    fig = run_figure(r)
    labels = [t.get_text() for ax in fig.axes if ax.get_legend() for t in ax.get_legend().texts]
    assert f"replanned ({r.summary['replans']})" in labels


def test_a_start_with_no_plan_fails_the_sweep_run_and_is_counted(tmp_path: Path) -> None:
    toml = tmp_path / "boxed.toml"
    toml.write_text(_toml({**_boxed(), "planner": "search", "duration": 5.0}), encoding="utf-8")
    x0 = float(_boxed()["initial"][0])  # type: ignore[index]
    out = tmp_path / "sw"
    argv = ["sweep", "--config", str(toml), "--grid", f"x={x0}:{x0 + 0.05}:2", "--out", str(out),
            "-q", "--workers", "1"]  # fmt: skip
    assert main(argv) == 0
    rows = list(csv.DictReader((out / "runs.csv").open()))
    assert len(rows) == 2
    for row in rows:
        assert row["status"] == "failed" and row["failure"].startswith("no plan")
        assert row["docked"] == "false" and row["replans"] == ""
    summary = json.loads((out / "summary.json").read_text())
    assert summary["counts"]["failed"] == 2 and summary["failures"] == {"no plan": 2}


def test_simulate_with_no_plan_says_why_in_one_line_and_exits_1(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    toml = tmp_path / "boxed.toml"
    toml.write_text(_toml({**_boxed(), "planner": "search"}), encoding="utf-8")
    js = tmp_path / "run.json"
    code = main(["simulate", "--config", str(toml), "--json", str(js)])
    err = capsys.readouterr().err.strip()
    assert code == 1 and "\n" not in err
    assert "run failed: no plan: start boxed in" in err
    assert not js.exists()


@pytest.mark.slow
def test_a_sweep_replans_and_writes_how_often(tmp_path: Path) -> None:
    """Two parking-lot starts 7 and 8 m in front of the space under eq. 26's scaled pulse:
    each docks, with its replans."""
    out = tmp_path / "sw"
    argv = ["sweep", "--config", str(LOT), "--planner", "search", "--slip", "pulse:0.05,0.2,2,2",
            "--estimator", "model", "--grid", f"x=1.75,y=3:4:2,theta={0.5 * math.pi}",
            "--duration", "40", "--out", str(out), "-q", "--workers", "1"]  # fmt: skip
    assert main(argv) == 0
    rows = list(csv.DictReader((out / "runs.csv").open()))
    assert [r["status"] for r in rows] == ["ok", "ok"]
    assert all(r["docked"] == "true" and float(r["replans"]) >= 1 for r in rows)
    assert all(r["collision"] == "false" for r in rows)
    summary = json.loads((out / "summary.json").read_text())
    assert summary["replans"]["min"] >= 1


@pytest.mark.slow
def test_a_users_loop_replans_after_the_slip_pulse() -> None:
    """Controller(strategy="dock", planner="search") stepped by hand, the slip of eq. 26
    scaled to 2 m/s in the plant: it plans again and docks clear."""
    from ntrailer.control.controller import Controller
    from ntrailer.model.slip import parse_slip
    from ntrailer.plants.kinematic import KinematicPlant

    data = load_toml(LOT)
    data.pop("strategy", None)
    data.pop("planner", None)  # the shipped yard's own: search
    data["initial"] = [1.75, 3.0, 0.5 * math.pi, 0.5 * math.pi]  # 7 m in front of the space
    c = Controller(strategy="dock", planner="search", estimator="model", **data)
    cfg = c.params.config
    plant = KinematicPlant(cfg.vehicle)
    slip = parse_slip("pulse:0.05,0.2,2,2")
    q = np.array(cfg.initial, dtype=float)
    plant.reset(q)
    t, dt = 0.0, cfg.dt
    states = [q]
    for _ in range(int(40.0 / dt)):
        w, u = c.step(t, q)
        q = plant.advance(t, (w, u), dt, slip)
        states.append(q)
        t += dt
    assert c.replans and all(why is None for _, why in c.replans)
    assert _docked(q, cfg) and c.command == (0.0, 0.0)
    _clear(np.array(states), cfg)


@pytest.mark.slow
def test_the_mujoco_plant_docks_clear_at_the_loading_dock() -> None:
    """The searched plan tracked on the MuJoCo plant (a plant the plan was not made on),
    from the yard's own start: docked, every footprint >= 0.8 x clearance from the yard
    (the study over 20 starts: docs/yards-planner.md, bench/bench_yard_runs.py)."""
    pytest.importorskip("mujoco")
    from ntrailer.engine.simulate import simulate

    cfg = _config("loading_dock", planner="search", plant="mujoco")
    r = simulate(cfg)
    assert r.plant != "kinematic"
    assert _docked(r.state[-1], cfg) and np.all(r.tractor_input[-1] == 0.0)
    _clear(r.state, cfg)


def test_a_controller_with_no_plan_stands_and_says_why() -> None:
    from ntrailer.control.controller import Controller

    data = _boxed()
    data.pop("strategy", None)
    data.pop("planner", None)
    c = Controller(strategy="dock", planner="search", **data)
    assert c.plan_failure is not None and c.plan_failure.startswith("start boxed in")
    assert c.step(0.0, data["initial"]) == (0.0, 0.0)
    assert c.step(0.01, data["initial"]) == (0.0, 0.0)


@pytest.mark.slow
def test_measurement_noise_alone_does_not_trip_a_replan() -> None:
    """0.5 mm and 5 mrad of noise (σ; the heading bound is 0.0138 rad here): no replan,
    thanks to the PERSIST samples a bound must be broken in a row, and docked clear."""
    from ntrailer.engine.simulate import simulate

    cfg = _config("parking_lot", planner="search", noise=(0.0005, 0.005), seed=1,
                  initial=[1.75, 3.0, 0.5 * math.pi, 0.5 * math.pi], duration=40.0)  # fmt: skip
    r = simulate(cfg)
    assert r.summary["replans"] == 0
    assert _docked(r.state[-1], cfg)
    _clear(r.state, cfg)


def test_the_aisles_tug_tracks_its_plan_through_the_bays_mouth_and_docks_clear() -> None:
    """The warehouse aisle's tug (it turns in place, tracked as a car of the plan's virtual
    wheelbase) with its 3 carts, from the yard's own start: the virtual steering starts
    where the plan's does and moves as commanded, so the train follows the whole 76 s
    plan within a few cm and never replans (it had left its plan 0.83 s into every
    plan, its virtual steering held at 0). Docked and clear from the recorded states."""
    from ntrailer.engine.simulate import simulate
    from ntrailer.planning.replan import tracking_errors

    cfg = _config("warehouse_aisle")
    r = simulate(cfg)
    assert r.summary["replans"] == 0
    plan, table, h = cfg.dock_plan
    m = cfg.vehicle.n + 3
    worst = np.zeros(4)
    for q, t in zip(r.state, r.t):  # against the plan's reference at each recorded time
        k = min(int(round(t / h)), table.shape[0] - 1)
        worst = np.maximum(worst, np.abs(tracking_errors(q, table[k, :m])))
    assert worst[0] <= 0.03 and worst[1] <= 0.02 and worst[2] <= 0.02 and worst[3] <= 0.05, worst
    assert _docked(r.state[-1], cfg) and np.all(r.tractor_input[-1] == 0.0)
    _clear(r.state, cfg)
    assert _every_sample_clearance(r.state, cfg) >= cfg.yard.clearance  # all of it kept


def test_a_pulse_that_pushes_the_tug_within_the_clearance_replans_with_what_is_left() -> None:
    """The aisle's tug, 0.19 m from the rack, pushed 8 cm towards it by the slip pulse of
    eq. 26 (its u_max: 1 rad/s, 1 m/s for 0.15 s): the replan from inside the clearance
    keeps the distance it has, or half of it where no manoeuvre leaves it keeping all
    (planning from there had been refused: start boxed in), and the tug docks. Measured
    from the recorded states: within the clearance after the pulse, never in contact,
    and never closer than half the distance the replan started from."""
    from ntrailer.engine.simulate import simulate
    from ntrailer.planning.replan import RECOVERY

    cfg = _config(
        "warehouse_aisle",
        planner="search",
        initial=(-13.1041, 0.0147, 0.1521, 0.1521, 0.1521, 0.1521),
        slip="pulse:0.05,0.2,1,1",
        estimator="model",
    )
    r = simulate(cfg)
    c = cfg.yard.clearance
    assert r.summary["replans"] == 1 and r.summary["no_plan"] is None
    at = r.summary["replan_at"][0]
    from ntrailer.model.geometry import states_clearance

    veh = cfg.vehicle
    w, f, rr = (np.ascontiguousarray(a, dtype=float) for a in cfg.footprint.arrays())
    Q = np.ascontiguousarray(r.state, dtype=float)
    L, Lh = np.array(veh.L, float), np.array(veh.Lh, float)
    d = states_clearance(Q, L, Lh, w, f, rr, cfg.yard.pack())[:, 0]
    k = int(np.searchsorted(r.t, at))
    assert d[0] > c and 0.0 < d[k] < 0.8 * c  # pushed well within the clearance
    assert d[k:].min() >= RECOVERY * d[k] * (1.0 - 1e-9)
    assert _docked(r.state[-1], cfg) and np.all(r.tractor_input[-1] == 0.0)

"""Sensor faults (issue 24): the measurement gate, dropouts, outliers, irregular time, --faults."""

import math

import numpy as np
import pytest

import ntrailer as nt
from ntrailer.cli import main
from ntrailer.config.run import load_preset
from ntrailer.control.controller import JUMP_CONFIRM, STOP_DECEL
from ntrailer.control.layout import STATE
from ntrailer.errors import InputError
from ntrailer.plants.kinematic import KinematicPlant

# the paper geometry with limits, docking
DOCK = dict(strategy="dock", u_max=1.0, w_max=4.0, du_max=2.0, dw_max=20.0, duration=30.0)


@pytest.fixture(scope="module")
def clean_dock():
    return nt.simulate(**DOCK)


def test_a_null_fault_runs_the_faulted_loop_bit_for_bit_as_the_engine(clean_dock):
    # samples exactly on schedule: the faulted loop must be today's loop, bit for bit
    r = nt.simulate(**DOCK, faults=["jitter:0"])
    assert np.array_equal(r.state, clean_dock.state)
    assert np.array_equal(r.tractor_input, clean_dock.tractor_input)
    assert r.summary["dock_time"] == clean_dock.summary["dock_time"]
    f = r.summary["faults"]
    assert (f["dropouts"], f["rejected_samples"], f["refused_samples"]) == (0, 0, 0)


def test_a_dropout_past_dropout_max_ends_in_a_controlled_stop_and_the_run_docks(clean_dock):
    t0, t1 = 6.0, 7.0  # the dock reverses at u_max = 1 m/s from 5.8 s to 8.5 s
    r = nt.simulate(**DOCK, faults=[f"dropout:{t0},{t1}"])
    dt, du_max = r.config["dt"], DOCK["du_max"]
    t = r.t[:-1]
    w, u = r.tractor_input[:, 0], r.tractor_input[:, 1]
    assert abs(u[int(round(t0 / dt))]) == pytest.approx(1.0, abs=1e-3)
    # the stop: from dropout_max after the last measurement to the measurements' return
    stop = (t >= t0 + r.config["dropout_max"]) & (t < t1)
    k = np.flatnonzero(stop)
    decel = np.abs(np.diff(u[k[0] - 1 : k[-1] + 1])) / dt  # from the recorded inputs
    assert decel.max() <= du_max * (1 + 1e-9) + 1e-9
    assert decel.max() >= 0.99 * du_max  # it does brake, at the limit
    assert np.all(np.diff(np.abs(u[k])) <= 1e-12)  # |u_0| never grows while stopping
    assert np.all(u[k][-10:] == 0.0)  # standstill before the measurements return
    turn = np.abs(np.diff(w[k[0] - 1 : k[-1] + 1])) / dt  # no steering step
    assert turn.max() <= DOCK["dw_max"] * (1 + 1e-9) + 1e-9
    # the law still holds the joints on the prediction while the train slows
    assert r.summary["jackknife"] is None
    assert r.summary["max_joint_angle"] <= clean_dock.summary["max_joint_angle"] + 0.1
    # the stop distance reported is the last trailer's path length from the states
    f = r.summary["faults"]
    assert f["controlled_stops"] == 1 and len(f["stops"]) == 1
    s = f["stops"][0]
    a, b = int(round(s["t"] / dt)), int(round(s["resumed"] / dt))
    path = np.hypot(*np.diff(r.state[a : b + 1, :2], axis=0).T).sum()
    assert s["distance"] == pytest.approx(path, rel=1e-6, abs=1e-9)
    assert s["distance"] <= 1.0**2 / (2 * du_max) * 1.2  # v^2 / 2a, the hitch amplifies a bit
    assert s["resumed"] == pytest.approx(t1, abs=1.5 * dt)  # the first sample after T1
    # and it docks after the measurements return
    assert r.summary["docked"] and r.summary["dock_time"] > t1
    assert f["commands_outside_limits"] == 0 and f["worst_command_step"]["rate_ratio"] <= 1 + 1e-6


def _agv(**changes):
    m = load_preset("agv")
    m.update(changes)
    return nt.RunConfig.from_mapping(m)


def test_a_one_radian_outlier_on_a_hitch_angle_does_not_move_the_command():
    T, dt = 5.0, 0.01
    k = int(round(T / dt))
    clean = nt.simulate(_agv(duration=10.0))
    hit = nt.simulate(_agv(duration=10.0, faults=[f"outlier:{T},3,1.0"]))  # theta_1: beta_1, 2
    open_gate = nt.simulate(
        _agv(duration=10.0, faults=[f"outlier:{T},3,1.0"], gate_angle="inf", gate_position="inf")
    )
    # the bound: the largest change of the command from one sample to the next that the
    # clean run makes around T (no rate limits here: only the gate keeps the command)
    window = slice(k - 50, k + 50)
    steps = np.abs(np.diff(clean.tractor_input[window], axis=0)).max(axis=0)
    bound = 2.0 * steps + 1e-9
    jump = np.abs(hit.tractor_input[k] - hit.tractor_input[k - 1])
    assert np.all(jump <= bound), (jump, bound)
    assert np.abs(hit.tractor_input - clean.tractor_input).max() <= bound.max()
    # without the gate the same outlier does move it (the test can fail)
    wild = np.abs(open_gate.tractor_input[k] - open_gate.tractor_input[k - 1])
    assert wild.max() > 10 * bound.max()
    f = hit.summary["faults"]
    assert f["rejected_samples"] == 1 and f["rejected_times"] == [pytest.approx(T)]


def test_repeated_or_backwards_time_is_refused_without_a_state_change():
    ctrl = nt.Controller(**{k: v for k, v in DOCK.items() if k != "duration"})
    ctrl.reset()
    q = np.array(ctrl.config.initial)
    ctrl.step(0.0, q)
    ctrl.step(0.001, q)
    before = ctrl.state
    for t in (0.001, 0.0005, -1.0):
        with pytest.raises(InputError, match="not after the last step"):
            ctrl.step(t, q)
        assert np.array_equal(ctrl.state, before, equal_nan=True)
    ctrl.step(0.002, q)  # and it goes on
    view = STATE.view(ctrl.state, n=ctrl.config.vehicle.n, delay=ctrl.config.delay)
    assert view.k == 3  # samples stepped


def test_step_with_none_predicts_then_stops_then_resumes():
    config = nt.RunConfig(**DOCK)
    ctrl, plant = nt.Controller(config), KinematicPlant(config.vehicle)
    ctrl.reset(config.initial)
    plant.reset(config.initial)
    dt = config.dt
    t, held = 0.0, (0.0, 0.0)
    seen = []
    for k in range(6000):  # 2 s measured, 1 s nothing, 3 s measured
        t = k * dt
        q = None if 2.0 <= t < 3.0 else plant.state()
        held = ctrl.step(t, q)
        seen.append((t, ctrl.measurement, ctrl.measurement_age, held[1]))
        plant.advance(t, held, dt, config.slip)
    status = {s for _, s, _, _ in seen}
    assert status == {"measured", "predicted", "stopped: sensor dropout"}
    first_stop = next(x for x in seen if x[1].startswith("stopped"))
    assert first_stop[0] == pytest.approx(2.0 + config.dropout_max, abs=1.5 * dt)
    assert first_stop[2] > config.dropout_max
    u = np.array([x[3] for x in seen])
    ks = [i for i, x in enumerate(seen) if x[1].startswith("stopped")]
    assert np.abs(np.diff(u[ks[0] - 1 : ks[-1] + 1])).max() <= DOCK["du_max"] * dt * (1 + 1e-9)
    assert seen[3000][1] == "measured"  # measurements back: control resumes
    assert ctrl.faults["controlled_stops"] == 1 and ctrl.faults["dropouts"] == 1
    assert ctrl.faults["predicted_time"] == pytest.approx(1.0, abs=2 * dt)


def test_a_missing_pose_with_the_hitch_encoders_reading_is_predicted_entry_by_entry():
    config = nt.RunConfig(**DOCK)
    ctrl = nt.Controller(config)
    ctrl.reset()
    q = np.array(config.initial)
    ctrl.step(0.0, q)
    partial = q.copy()
    partial[:2] = np.nan
    w, u = ctrl.step(config.dt, partial)
    assert math.isfinite(w) and math.isfinite(u)
    assert ctrl.measurement == "predicted"
    _, _, info = nt.control.controller.step(ctrl.params, ctrl.state, 2 * config.dt, q)
    assert info["measurement"] == "measured"
    with pytest.raises(InputError, match="entry 1"):
        ctrl.step(3 * config.dt, [1.0, math.inf, 0.0, 0.0, 0.0, 0.0])  # inf is not missing


def test_a_true_jump_is_accepted_after_the_documented_consistent_samples():
    config = nt.RunConfig(**DOCK)
    ctrl = nt.Controller(config)
    ctrl.reset()
    q = np.array(config.initial)
    ctrl.step(0.0, q)
    moved = q + np.array([1.0, 0.0, 0.0, 0.0, 0.0, 0.0])  # relocalised 1 m away
    status = []
    for k in range(1, JUMP_CONFIRM + 2):  # 1 .. JUMP_CONFIRM + 1
        ctrl.step(k * config.dt, moved)
        status.append(ctrl.measurement)
    # rejected JUMP_CONFIRM - 1 times, taken at the JUMP_CONFIRM-th (still "predicted":
    # the age runs on), measured again from the next sample that agrees with it
    assert status[:JUMP_CONFIRM] == ["predicted"] * JUMP_CONFIRM
    assert status[JUMP_CONFIRM] == "measured"
    assert ctrl.faults["rejected_samples"] == JUMP_CONFIRM - 1
    offset = nt.control.controller.gate_offset(ctrl.state, 6)
    assert ctrl.state[offset] == moved[0]  # in the estimate


def test_irregular_time_keeps_every_command_within_the_rate_limits_over_its_real_interval():
    config = nt.RunConfig(**DOCK)
    ctrl, plant = nt.Controller(config), KinematicPlant(config.vehicle)
    ctrl.reset(config.initial)
    plant.reset(config.initial)
    rng = np.random.default_rng(3)
    dt, t, prev, held = config.dt, 0.0, None, (0.0, 0.0)
    for _ in range(3000):
        span = dt * (1 + 0.3 * rng.standard_normal()) if rng.random() > 0.01 else 3 * dt
        span = max(span, 0.05 * dt)
        plant.advance(t, held, span, config.slip)
        t += span
        w, u = ctrl.step(t, plant.state())
        if prev is not None:
            assert abs(u - prev[1]) <= DOCK["du_max"] * min(span, 2 * dt) * (1 + 1e-9) + 1e-12
            assert abs(w - prev[0]) <= DOCK["dw_max"] * min(span, 2 * dt) * (1 + 1e-9) + 1e-12
        assert abs(u) <= DOCK["u_max"] and abs(w) <= DOCK["w_max"]
        prev = held = (w, u)
    assert ctrl.faults["rejected_samples"] == 0


def test_the_default_gate_rejects_nothing_in_noise_free_and_noisy_runs():
    for extra in ({}, {"noise": (0.0005, 0.005), "slip": "paper", "estimator": "model"}):
        r = nt.simulate(duration=10.0, faults=["jitter:0"], **extra)
        f = r.summary["faults"]
        assert f["rejected_samples"] == 0 and f["dropouts"] == 0, extra


def test_the_stop_without_du_max_uses_the_documented_deceleration():
    r = nt.simulate(_agv(duration=12.0, strategy="dock", faults=["dropout:1.0,3.0"]))
    u = r.tractor_input[:, 1]
    t = r.t[:-1]
    dt = r.config["dt"]
    k = np.flatnonzero((t >= 1.0 + r.config["dropout_max"]) & (t < 3.0))
    decel = np.abs(np.diff(u[k[0] - 1 : k[-1] + 1])) / dt
    assert decel.max() <= STOP_DECEL * (1 + 1e-9)
    assert np.all(u[k][-5:] == 0.0)


@pytest.mark.parametrize("decel", [0.25, 0.6])
def test_the_stop_brakes_at_stop_deceleration_and_never_harder(decel):
    faults = ["dropout:1.0,6.0"]  # from 0.8 m/s, 3.2 s of braking at 0.25 m/s²
    r = nt.simulate(_agv(duration=70.0, strategy="dock", faults=faults, stop_deceleration=decel))
    default = nt.simulate(_agv(duration=70.0, strategy="dock", faults=faults))
    t, dt = r.t[:-1], r.config["dt"]
    u = r.tractor_input[:, 1]
    k = np.flatnonzero((t >= 1.0 + r.config["dropout_max"]) & (t < 6.0))
    decel_seen = np.abs(np.diff(u[k[0] - 1 : k[-1] + 1])) / dt  # from the recorded inputs
    assert decel_seen.max() <= decel * (1 + 1e-9)
    assert decel_seen.max() >= 0.99 * decel  # it brakes at that rate, not gentler
    assert np.all(u[k][-5:] == 0.0)  # standing before the measurements return
    # the stop takes the distance of a braking from the speed it began at: v² / (2 a)
    stop = r.summary["faults"]["stops"][0]
    assert stop["distance"] == pytest.approx(stop["speed"] ** 2 / (2 * decel), rel=0.05)
    gentle = decel < STOP_DECEL
    longer = stop["distance"] > default.summary["faults"]["stops"][0]["distance"]
    assert longer == gentle
    assert r.summary["docked"]


def test_a_stop_deceleration_above_du_max_is_refused_in_one_line(capsys):
    assert main(["simulate", "-q", "--du-max", "2", "--stop-deceleration", "3"]) == 2
    err = capsys.readouterr().err
    assert "stop_deceleration = 3 m/s² is above du_max = 2" in err and err.count("\n") == 1, err


@pytest.mark.parametrize(
    "spec, says",
    [
        ("dropout:2", "takes 2 value"),
        ("dropout:3,2", "0 <= T0 < T1"),
        ("outlier:1,9,1.0", "INDEX = 9"),
        ("outlier:1,1.5,1.0", "INDEX = 1.5"),
        ("jitter:-1", "SIGMA_S"),
        ("jitter:0.002", "below dt"),
        ("late:2,0.01", "P = 2"),
        ("late:0.1,nan", "finite"),
        ("bogus:1", "not a fault spec"),
        ("jitter:abc", "not a number"),
    ],
)
def test_bad_fault_specs_are_refused_in_one_line(capsys, spec, says):
    code = main(["simulate", "--duration", "1", "--faults", "jitter:0", "--faults", spec])
    out, err = capsys.readouterr()
    assert code == 2
    assert says in err and err.count("\n") == 1 and "Traceback" not in err


def test_faults_from_the_command_line_are_reported(capsys, tmp_path):
    path = tmp_path / "r.json"
    argv = ["simulate", "--duration", "3", "--strategy", "dock", "--u-max", "1"]
    argv += ["--faults", "dropout:1.0,1.5", "--faults", "outlier:2,0,0.8", "--json", str(path)]
    argv += ["--plot", str(tmp_path / "r.png")]
    assert main(argv) == 0
    out, _ = capsys.readouterr()
    assert "sensor faults" in out and "controlled stops" in out
    import json

    data = json.loads(path.read_text())
    f = data["summary"]["faults"]
    assert f["controlled_stops"] == 1 and f["rejected_samples"] == 1
    assert data["config"]["faults"] == ["dropout:1.0,1.5", "outlier:2.0,0,0.8"]
    assert (tmp_path / "r.png").stat().st_size > 0


def _study():
    import importlib.util
    from pathlib import Path

    path = Path(__file__).resolve().parents[1] / "examples" / "fault_study.py"
    spec = importlib.util.spec_from_file_location("fault_study", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _meets_the_targets(r):
    f, c = r["faults"], r["clean"]
    assert f["jackknifes"] == 0 and c["jackknifes"] == 0, r
    assert f["runs_with_commands_outside_limits"] == 0, r
    assert f["worst_rate_ratio"] <= 1 + 1e-6, r
    assert f["docked_share"] >= 0.98 and c["docked_share"] >= 0.98, r
    assert abs(f["dock_time_change"]) <= 0.10, r
    assert f["of_which_docked_after"] == f["runs_with_a_controlled_stop"], r


def test_the_fault_study_meets_its_targets_on_a_few_agv_starts():
    _meets_the_targets(_study().run_case("agv", 2, threads=1))


@pytest.mark.slow
@pytest.mark.parametrize("case", ["paper n = 3", "agv"])
def test_the_fault_study_of_docs_faults_md_meets_its_targets(case):
    _meets_the_targets(_study().run_case(case, 11))


def test_a_gap_longer_than_dropout_max_counts_as_a_dropout_and_the_command_does_not_jump():
    config = nt.RunConfig(**DOCK)
    ctrl, plant = nt.Controller(config), KinematicPlant(config.vehicle)
    ctrl.reset(config.initial)
    plant.reset(config.initial)
    dt, held, t = config.dt, (0.0, 0.0), 0.0
    for k in range(2000):  # 2 s on schedule
        t = k * dt
        held = ctrl.step(t, plant.state())
        plant.advance(t, held, dt, config.slip)
    gap = 0.5  # then nothing for 0.5 s (the plant in steps of dt: one RK4 step each)
    for j in range(1, int(round(gap / dt))):
        plant.advance(t + j * dt, held, dt, config.slip)
    w, u = ctrl.step(t + gap, plant.state())
    assert ctrl.measurement == "measured"  # the prediction over the gap agrees
    assert ctrl.faults["dropouts"] == 1
    assert ctrl.faults["predicted_time"] == pytest.approx(gap)
    # the rate limits allow 2 dt of change after a gap, not 0.5 s of it
    assert abs(u - held[1]) <= DOCK["du_max"] * 2 * dt * (1 + 1e-9)
    assert abs(w - held[0]) <= DOCK["dw_max"] * 2 * dt * (1 + 1e-9)


# --- the gate's cost (controller.within_gate): the same verdicts without the prediction ---


def test_the_bound_of_within_gate_holds_the_rk4_prediction_from_random_states():
    """The bound on how far the prediction moves q̂, against the plant's own RK4 step."""
    rng = np.random.default_rng(24)
    config = nt.RunConfig(gate_position=1e6, gate_angle=1e6)  # (finite: the bound is computed)
    p = nt.control.controller.params(config)
    vehicle = config.vehicle
    m = vehicle.n + 3
    W = np.zeros(nt.control.controller.work_size(vehicle.n))
    for _ in range(300):
        S = nt.control.controller.init(p)
        q = np.concatenate([rng.uniform(-3, 3, 2), rng.uniform(-0.6, 0.6, m - 2)])
        qe = nt.control.controller.gate_offset(S, m)
        S[qe : qe + m] = q
        dw, du = rng.uniform(-1, 1, 2)
        S[nt.control.controller.S_DW], S[nt.control.controller.S_DU] = dw, du
        aw, au = rng.uniform(-4, 4), rng.uniform(-2, 2)
        step = config.dt * rng.choice([1.0, 2.0, 3.5])
        ok, bp, ba = nt.control.controller.within_gate(p.P, p.G, S, W, q.copy(), step, aw, au)
        assert ok
        plant = KinematicPlant(vehicle)
        plant.reset(q)
        nsub = int(math.ceil(step / config.dt - 1e-9))
        slip = nt.SlipProfile("constant", (dw, du))
        pred = q
        for _ in range(nsub):  # the prediction's RK4 steps, by the plant
            pred = plant.advance(0.0, (aw, au), step / nsub, slip)
        assert np.hypot(*(pred[:2] - q[:2])) <= bp
        assert np.abs(pred[2:] - q[2:]).max() <= ba


def test_controller_step_gives_the_pure_steps_commands_and_verdicts_bit_for_bit():
    """The gate that predicts only when needed (Controller) against the one that always does."""
    config = nt.RunConfig(**DOCK, noise=(5e-4, 5e-3), seed=3)
    ctrl = nt.Controller(config)
    ctrl.reset()
    p = ctrl.params
    S = nt.control.controller.init(p)
    plant = KinematicPlant(config.vehicle)
    plant.reset(config.initial)
    rng = np.random.default_rng(1)
    innov = [nt.control.controller.S_INNOVP, nt.control.controller.S_INNOVA]
    predicted = 0
    for k in range(3000):
        t = k * config.dt
        q = plant.state() + rng.normal(0, [5e-4, 5e-4, 5e-3, 5e-3, 5e-3, 5e-3])
        if 1000 <= k < 1100:
            q[:2] = np.nan  # a dropout of the position fix
        if k % 397 == 5:
            q[3] += 1.0  # an outlier
        mine = ctrl.step(t, q)
        command, S, info = nt.control.controller.step(p, S, t, q)
        assert mine == command
        keep = np.ones(S.size, bool)
        keep[innov] = False
        assert np.array_equal(ctrl.state[keep], S[keep], equal_nan=True)
        predicted += info["measurement"] != "measured"
        plant.advance(t, command, config.dt, config.slip)
    assert ctrl.faults == nt.control.controller.fault_counts(S)
    assert ctrl.faults["rejected_samples"] >= 5 and predicted >= 100


def test_a_run_without_noise_or_faults_runs_its_gate_open_and_one_with_noise_does_not():
    # dt = 0.1 s and a slip of 3 m/s the estimator does not know: the innovation of an
    # exact measurement is about 0.3 m, past the 0.2 m gate; the engine's exact run must
    # not reject the truth, and gives the run with the gates opened by hand, bit for bit
    base = dict(dt=0.1, duration=20.0, slip="constant:0,3", estimator="none", u_max=1.0, w_max=4.0)
    r = nt.simulate(**base)
    opened = nt.simulate(**base, gate_position=math.inf, gate_angle=math.inf)
    assert np.array_equal(r.state, opened.state)
    # the same with the Controller in a loop (the configured gate): it rejects the truth
    ctrl = nt.Controller(nt.RunConfig(**base))
    plant = KinematicPlant(ctrl.config.vehicle)
    plant.reset(ctrl.config.initial)
    for k in range(50):
        command = ctrl.step(k * 0.1, plant.state())
        plant.advance(k * 0.1, command, 0.1, ctrl.config.slip)
    assert ctrl.faults["rejected_samples"] > 0


def test_a_sweep_with_faults_writes_each_runs_fault_columns_as_its_single_run_reports(
    capsys, tmp_path
):
    import csv
    import json

    faults = ["dropout:1.0,1.5", "outlier:2,0,0.8", "jitter:0.0001"]
    argv = ["sweep", "--out", str(tmp_path / "s"), "--grid", "x=1|1.5", "--duration", "3"]
    argv += ["--strategy", "dock", "--u-max", "1", "--du-max", "2", "-q"]
    for f in faults:
        argv += ["--faults", f]
    assert main(argv) == 0
    with open(tmp_path / "s" / "runs.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    summary = json.loads((tmp_path / "s" / "summary.json").read_text())
    stops = 0
    for row in rows:  # each run alone, as simulate reports it
        alone = nt.simulate(
            strategy="dock",
            u_max=1.0,
            du_max=2.0,
            duration=3.0,
            faults=faults,
            initial=(float(row["x"]), 0.5, 0.0, 0.0, 0.0, 0.0),
        ).summary["faults"]
        assert int(float(row["dropouts"])) == alone["dropouts"] >= 1
        assert float(row["predicted_time"]) == pytest.approx(alone["predicted_time"], abs=1e-12)
        assert int(float(row["rejected_samples"])) == alone["rejected_samples"]
        assert int(float(row["refused_samples"])) == alone["refused_samples"]
        assert int(float(row["controlled_stops"])) == alone["controlled_stops"] == 1
        farthest = max(s["distance"] for s in alone["stops"])
        assert float(row["stop_distance_max"]) == pytest.approx(farthest, abs=1e-12)
        ratio = alone["worst_command_step"]["rate_ratio"]
        assert float(row["worst_rate_ratio"]) == pytest.approx(ratio, abs=1e-12)
        assert 0.0 < ratio <= 1.0 + 1e-6  # the rate limit du_max is reached, never passed
        assert int(float(row["commands_outside_limits"])) == alone["commands_outside_limits"] == 0
        stops += alone["controlled_stops"]
    f = summary["faults"]
    assert f["controlled_stops"] == stops and f["runs_with_a_stop"] == len(rows)
    assert f["commands_outside_limits"] == 0
    assert f["predicted_time"]["max"] == pytest.approx(
        max(float(r["predicted_time"]) for r in rows), abs=1e-12
    )


def test_a_sweep_without_faults_has_no_fault_columns(capsys, tmp_path):
    argv = ["sweep", "--out", str(tmp_path / "s"), "--grid", "x=1|1.5", "--duration", "1", "-q"]
    assert main(argv) == 0
    header = (tmp_path / "s" / "runs.csv").read_text().splitlines()[0].split(",")
    assert header[-1] == "final_max_joint_angle" and "dropouts" not in header


def test_a_stop_faked_by_an_outlier_inside_the_gate_reverses_again_and_docks(clean_dock):
    # the reverse stops on the first measurement at the goal's line (x_n <= 0): an outlier
    # of -0.15 m on x_n (inside the 0.2 m gate) 0.15 m short of it fakes that measurement
    x = clean_dock.state[:-1, 0]  # the goal is the origin, heading 0: x_n is the line's
    t = clean_dock.t[:-1]
    k = int(np.flatnonzero((clean_dock.tractor_input[:, 1] < 0) & (x <= 0.15))[0])
    r = nt.simulate(**DOCK, faults=[f"outlier:{float(t[k])!r},0,-0.15"])
    names = [(p["name"], p["t"]) for p in r.phases]
    stops = [at for name, at in names if name == "stop"]
    assert stops[0] == pytest.approx(t[k], abs=1e-9)  # the false stop, at the outlier
    resumed = [at for name, at in names if name == "reverse" and at > stops[0]]
    assert resumed and resumed[0] - stops[0] == pytest.approx(0.05, abs=2e-3)
    s = r.summary
    assert s["docked"] and s["final_position_error"] <= 0.01
    assert abs(r.state[-1, 0]) <= 0.01  # on the line, not 0.15 m short of it
    # one such outlier at a docked train moves it not at all
    at = float(clean_dock.summary["dock_time"]) + 1.0
    late = nt.simulate(**DOCK, faults=[f"outlier:{at!r},0,0.15"])
    assert np.array_equal(late.state, clean_dock.state)
    assert late.summary["dock_time"] == clean_dock.summary["dock_time"]

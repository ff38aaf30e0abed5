"""Issue 4: actuator and joint limits, noisy sensing, the normalized law, drive outputs, presets."""

import json
import math

import numpy as np
import pytest

import ntrailer as nt
from ntrailer.cli import main
from ntrailer.config.run import RunConfig, list_presets, load_preset
from ntrailer.model.drive import (
    car_like,
    car_like_inverse,
    differential_drive,
    differential_drive_inverse,
)
from ntrailer.model.limits import Limits, limit_input
from ntrailer.model.vehicle import forward_chain
from ntrailer.study.reproduce import Job, load_scenarios, run_jobs

RNG = np.random.default_rng(44)


@pytest.mark.parametrize("mode", ["scale", "clip"])
def test_limits_are_never_exceeded(mode):
    lim = dict(u_max=0.6, w_max=1.5, du_max=2.0, dw_max=5.0)
    r = nt.simulate(initial=(-1, 1, 0, 0, 0, 0), duration=8.0, saturation=mode, **lim)
    v = r.tractor_input
    assert np.abs(v[:, 1]).max() <= lim["u_max"]
    assert np.abs(v[:, 0]).max() <= lim["w_max"]
    rate = np.abs(np.diff(np.vstack([[0.0, 0.0], v]), axis=0)) / r.config["dt"]
    assert rate[:, 1].max() <= lim["du_max"] * (1 + 1e-9)
    assert rate[:, 0].max() <= lim["dw_max"] * (1 + 1e-9)
    # the limits were active: the law asked for more
    assert np.abs(r.tractor_command[:, 1]).max() > 2 * lim["u_max"]


def test_limit_input_scale_keeps_direction_and_clip_does_not():
    lim = Limits(w_max=1.0, u_max=2.0, mode="scale")
    for _ in range(200):
        w, u = RNG.normal(scale=5.0, size=2)
        ws, us = limit_input(w, u, 0.0, 0.0, lim, 0.01)
        assert abs(ws) <= 1.0 and abs(us) <= 2.0
        assert ws * u - us * w == pytest.approx(0.0, abs=1e-9)  # parallel
        assert ws * w + us * u >= 0.0  # same sense
    wc, uc = limit_input(3.0, 0.5, 0.0, 0.0, Limits(w_max=1.0, u_max=2.0, mode="clip"), 0.01)
    assert (wc, uc) == (1.0, 0.5)


def test_scale_saturation_keeps_v_non_increasing_and_the_trailer_direction():
    # dV/dt = c * dV/dt|unlimited with c > 0, since every J_i is linear in (omega, u)
    r = nt.simulate(initial=(1.2, -0.9, 0.4, 0.4, 0.4, 0.4), duration=25.0, u_max=0.4, w_max=1.0)
    V = r.lyapunov
    assert np.all(np.diff(V) <= 1e-6 * V[:-1] + 1e-12)
    vn = forward_chain(r.state[:-1], r.tractor_input, r.vehicle)[:, -1]
    cmd = r.trailer_command
    cross = vn[:, 0] * cmd[:, 1] - vn[:, 1] * cmd[:, 0]
    dot = np.sum(vn * cmd, axis=1)
    scale = np.hypot(*cmd.T)
    np.testing.assert_allclose(cross / np.maximum(scale**2, 1e-300), 0.0, atol=1e-9)
    assert np.all(dot >= -1e-12)
    ratio = np.hypot(*vn.T)[scale > 1e-6] / scale[scale > 1e-6]
    assert ratio.max() <= 1 + 1e-9 and ratio.min() < 0.2  # it really saturated
    assert r.summary["final_position_error"] < 0.01


def _scenario_jobs(sets=("positions",), **changes):
    return [
        Job(j.label, j.scenario, j.set, j.variant, {**j.mapping, **changes})
        for j in load_scenarios().jobs
        if j.set in sets
    ]


def test_limited_runs_still_converge_from_the_reproduce_starts():
    jobs = _scenario_jobs(u_max=0.5, w_max=2.0, duration=40.0)
    for job, r in zip(jobs, run_jobs(jobs, workers=2, progress=False)):
        V = r.lyapunov
        assert np.all(np.diff(V) <= 1e-6 * V[:-1] + 1e-12), job.label
        assert r.summary["final_position_error"] < 0.01, job.label
        assert abs(r.summary["final_heading_error"]) < math.radians(2), job.label
        assert r.summary["max_abs_u0"] <= 0.5 and r.summary["max_abs_w0"] <= 2.0


def test_normalized_law_is_faster_on_every_reproduce_scenario():
    sets = ("positions", "orientations")
    paper = _scenario_jobs(sets)
    fast = _scenario_jobs(sets, law="normalized")
    results = run_jobs(paper + fast, workers=2, progress=False)
    rp, rf = results[: len(paper)], results[len(paper) :]
    for job, a, b in zip(paper, rp, rf):
        ta, tb = a.summary["settling_time"], b.summary["settling_time"]
        assert ta is not None and tb is not None, job.label
        assert tb < 0.6 * ta, (job.label, ta, tb)
        V = b.lyapunov
        assert np.all(np.diff(V) <= 1e-6 * V[:-1] + 1e-12), job.label


def test_normalized_law_is_the_paper_law_scaled():
    for _ in range(100):
        x, y, th = RNG.uniform(-2, 2, 3)
        wp, up = nt.paper_law(x, y, th)
        wn, un = nt.control.law.normalized_law(x, y, th)
        assert wn == wp
        assert un == pytest.approx(up / math.sqrt(math.hypot(x, y)), rel=1e-12)


def test_jackknife_is_flagged_at_the_right_sample_and_stops_cleanly():
    kw = dict(initial=(-1, 1, 0, 0, 0, 0), duration=3.0, beta_max=[2.0, 1.0, 2.5])
    full = nt.simulate(**kw)
    beta = np.abs(full.joint_angles)
    over = beta > np.array([2.0, 1.0, 2.5])
    k = int(np.flatnonzero(over.any(axis=1))[0])
    jk = full.summary["jackknife"]
    assert jk["time"] == pytest.approx(full.t[k], abs=1e-12)
    assert jk["joint"] == int(np.flatnonzero(over[k])[0]) + 1
    stopped = nt.simulate(stop_on_jackknife=True, **kw)
    assert stopped.summary["stopped_on_jackknife"] is True
    assert len(stopped.t) == k + 1 and stopped.t[-1] == pytest.approx(full.t[k])
    np.testing.assert_array_equal(stopped.state, full.state[: k + 1])
    assert stopped.summary["jackknife"] == jk
    assert full.summary["stopped_on_jackknife"] is False


def test_stop_on_jackknife_from_the_cli_writes_the_partial_result(tmp_path, capsys):
    path = tmp_path / "jk.json"
    code = main(
        ["simulate", "--initial", "-1,1,0,0,0,0", "--stop-on-jackknife", "--json", str(path)]
    )
    assert code == 0
    out = capsys.readouterr().out
    assert "JACKKNIFE" in out
    data = json.loads(path.read_text())
    assert data["summary"]["stopped_on_jackknife"] is True
    assert data["t"][-1] == pytest.approx(data["summary"]["jackknife"]["time"])
    assert len(data["state"]) == len(data["t"]) == len(data["tractor_input"]) + 1


def test_noise_is_seeded_and_has_the_right_size():
    kw = dict(duration=2.0, noise=(0.002, 0.01), slip="paper", estimator="model")
    a = nt.simulate(seed=3, **kw)
    b = nt.simulate(seed=3, **kw)
    c = nt.simulate(seed=4, **kw)
    np.testing.assert_array_equal(a.state, b.state)
    np.testing.assert_array_equal(a.slip_estimate, b.slip_estimate)
    assert np.abs(a.state - c.state).max() > 1e-6
    err = a.measured_state - a.state[:-1]
    assert np.std(err[:, :2]) == pytest.approx(0.002, rel=0.05)
    assert np.std(err[:, 2:]) == pytest.approx(0.01, rel=0.05)
    assert a.config["kz"] == 10.0  # the filter is on by default with noise


def test_kz_filter_is_first_order():
    r = nt.simulate(duration=0.5, noise=(1e-4, 1e-4), slip="paper", estimator="model", kz=20.0)
    a = 1 - math.exp(-20.0 * r.config["dt"])
    raw, out = r.slip_estimate_raw, r.slip_estimate
    expected = np.zeros_like(raw)
    for k in range(1, len(raw)):
        expected[k] = expected[k - 1] + a * (raw[k] - expected[k - 1])
    np.testing.assert_allclose(out, expected, atol=1e-12)


def test_delay_shifts_the_measurement():
    r = nt.simulate(duration=20.0, delay=5)
    np.testing.assert_array_equal(r.measured_state[5:], r.state[:-6])
    np.testing.assert_array_equal(r.measured_state[:5], np.repeat(r.state[:1], 5, axis=0))
    # 5 ms late, the paper's vehicle still converges, but its joints swing wider
    assert r.summary["final_position_error"] < 0.01
    assert r.summary["max_joint_angle"] > nt.simulate(duration=20.0).summary["max_joint_angle"]


def test_drive_outputs_invert():
    v = RNG.normal(size=(100, 2))
    np.testing.assert_allclose(
        differential_drive_inverse(differential_drive(v, 0.45, 0.08), 0.45, 0.08), v, atol=1e-12
    )
    np.testing.assert_allclose(car_like_inverse(car_like(v, 1.2), 1.2), v, atol=1e-12)
    # a left turn at speed: the left wheel is slower
    wl, wr = differential_drive([0.5, 1.0], 0.4, 0.1)
    assert wl == pytest.approx((1.0 - 0.1) / 0.1) and wr == pytest.approx((1.0 + 0.1) / 0.1)


def test_drive_outputs_in_json(tmp_path, capsys):
    path = tmp_path / "d.json"
    code = main(
        [
            "simulate",
            "--duration",
            "1",
            "--u-max",
            "1",
            "--track",
            "0.4",
            "--wheel-radius",
            "0.1",
            "--wheelbase",
            "0.3",
            "--steer-max",
            "0.6",
            "--json",
            str(path),
            "-q",
        ]
    )
    assert code == 0, capsys.readouterr().err
    data = json.loads(path.read_text())
    diff = np.array(data["drive"]["differential"]["values"])
    v0 = np.array(data["tractor_input"])
    np.testing.assert_allclose(differential_drive_inverse(diff, 0.4, 0.1), v0, atol=1e-12)
    car = data["drive"]["car_like"]
    assert car["units"] == ["rad", "m/s"] and np.shape(car["values"]) == (1000, 2)
    phi = np.array(car["values"])[:, 0]
    assert car["over_limit"] == int((np.abs(phi) > 0.6).sum())


def test_presets():
    presets = list_presets()
    assert {"paper", "agv"} <= set(presets)
    assert all(presets.values())
    cfg = RunConfig.from_mapping(load_preset("agv"))
    assert cfg.u_max is not None and cfg.w_max is not None and cfg.track is not None
    r = nt.simulate(cfg)
    assert r.summary["final_position_error"] < 0.01
    assert r.summary["max_abs_u0"] <= cfg.u_max and r.summary["max_abs_w0"] <= cfg.w_max
    assert r.summary["jackknife"] is None
    paper = RunConfig.from_mapping(load_preset("paper"))
    assert paper == RunConfig()


def test_preset_then_config_then_flags(tmp_path, capsys):
    toml = tmp_path / "c.toml"
    toml.write_text("u_max = 0.3\nduration = 2.0\n")
    path = tmp_path / "o.json"
    assert (
        main(
            [
                "simulate",
                "--preset",
                "agv",
                "--config",
                str(toml),
                "--duration",
                "1",
                "--json",
                str(path),
                "-q",
            ]
        )
        == 0
    )
    cfg = json.loads(path.read_text())["config"]
    assert cfg["trailers"] == 2 and cfg["u_max"] == 0.3 and cfg["duration"] == 1.0
    assert main(["presets"]) == 0
    assert "agv" in capsys.readouterr().out


BAD = [
    (["--u-max", "0"], "u_max = 0 m/s must be > 0"),
    (["--w-max", "-1"], "w_max = -1 rad/s must be > 0"),
    (["--du-max", "nan"], "du_max = nan is not a finite number"),
    (["--dw-max", "x"], "--dw-max 'x' is not a number"),
    (["--saturation", "squash"], "unknown saturation 'squash'; use one of: scale, clip"),
    (["--beta-max", "1,2"], "beta_max has 2 values; give 1 (for every joint) or n = 3"),
    (["--beta-max", "1,-2,1"], "beta_max_2 = -2 rad must be > 0"),
    (["--noise", "0.1"], "noise has 1 values; it needs 2"),
    (["--noise", "0.1,-0.1"], "noise: sigma_ang = -0.1 rad must be >= 0"),
    (["--seed", "1.5"], "--seed '1.5' is not an integer"),
    (["--delay", "-1"], "delay = -1 samples must be >= 0"),
    (["--kz", "0"], "kz = 0 rad/s must be > 0"),
    (["--law", "magic"], "unknown law 'magic'; use one of: paper, normalized"),
    (["--track", "0.4"], "track and wheel_radius go together"),
    (["--steer-max", "0.5"], "steer_max needs wheelbase"),
    (["--wheelbase", "1", "--steer-max", "1.6"], "steer_max = 1.6 rad must be < pi/2"),
    (["--preset", "nope"], "unknown preset 'nope'; use one of:"),
]


@pytest.mark.parametrize("flags, message", BAD)
def test_bad_new_flags(tmp_path, capsys, flags, message):
    path = tmp_path / "o.json"
    assert main(["simulate", *flags, "--json", str(path)]) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1
    assert not path.exists()


def test_car_like_tractor_constraints_hold_under_dock():
    """|ω_0| <= |u_0| tan(φ_max)/ℓ and |dφ/dt| <= φ_rate on every applied input."""
    import math

    import numpy as np

    import ntrailer as nt

    ell, phi_max, phi_rate = 0.4, 0.5, 0.6
    r = nt.simulate(
        initial=(-1.0, 1.0, 0, 0, 0, 0),
        strategy="dock",
        u_max=1.0,
        w_max=4.0,
        wheelbase=ell,
        steer_max=phi_max,
        steer_rate_max=phi_rate,
        duration=40.0,
    )
    w, u = r.tractor_input.T
    assert np.all(np.abs(w) <= np.abs(u) * math.tan(phi_max) / ell * (1 + 1e-12) + 1e-15)
    car = r.drive["car_like"]
    assert car["max_abs_steering_angle"] <= phi_max + 1e-12
    assert car["max_abs_steering_rate"] <= phi_rate * (1 + 1e-9)
    assert car["over_limit"] == 0 and car["over_rate_limit"] == 0
    assert r.summary["docked"] and r.summary["jackknife"] is None


def test_the_paper_law_reports_how_far_it_oversteps_a_car_like_tractor():
    import ntrailer as nt

    r = nt.simulate(wheelbase=0.4, steer_max=0.5, steer_rate_max=0.6, duration=5.0)
    car = r.drive["car_like"]
    # the law turns the tractor in place as u_n -> 0: far past what front wheels can do
    assert car["max_abs_steering_angle"] > 0.5 and car["over_limit"] > 0
    assert car["max_abs_steering_rate"] > 0.6 and car["over_rate_limit"] > 0

"""Issue 6: the safe strategy (tractor-led approach, then the paper's law)."""

import json
import math

import numpy as np
import pytest

import ntrailer as nt
from ntrailer.cli import main
from ntrailer.control.strategy import SafeStrategy, approach_input, tractor_pose
from ntrailer.engine.batch import METRICS, simulate_batch

MINUS_X = [
    (-1.0, 1.0, 0.0),
    (-1.5, -0.5, 0.0),
    (-2.0, 2.0, math.pi / 2),
    (-0.5, -1.8, math.pi),
    (-1.2, 0.0, -math.pi / 2),
    (0.3, 1.5, 0.0),
]


def _start(x, y, th, n=3):
    return (x, y, *(th,) * (n + 1))


@pytest.mark.parametrize("start", MINUS_X)
def test_from_the_minus_x_side_it_stays_clean_and_converges(start):
    r = nt.simulate(initial=_start(*start), strategy="safe", duration=30.0)
    s = r.summary
    assert s["jackknife"] is None and s["max_joint_angle"] < math.pi / 2
    assert s["settling_time"] is not None
    assert s["final_position_error"] < 0.01
    names = [p["name"] for p in r.phases]
    assert names == ["approach", "park"]
    # the paper's law alone folds the train from these starts
    if start[0] < 0:
        assert nt.simulate(initial=_start(*start), duration=3.0).summary["jackknife"] is not None


def test_phase_records_are_in_order():
    r = nt.simulate(initial=_start(-1.0, 1.0, 0.0), strategy="safe", duration=20.0)
    times = [p["t"] for p in r.phases]
    assert times[0] == 0.0 and times == sorted(times) and len(set(times)) == len(times)
    switch = int(round(times[1] / r.config["dt"]))
    # in the approach the tractor drives forward; from the switch on, the law reverses
    assert np.all(r.tractor_input[:switch, 1] >= 0.0)
    assert r.tractor_input[switch, 1] < 0.0
    # the staging pose: past x_stage on the goal's +x side, straight, aligned
    st = SafeStrategy.for_vehicle(r.vehicle)
    e = r.errors[switch]
    assert e[0] >= st.x_stage and abs(e[2]) < 0.4
    assert np.abs(r.joint_angles[switch]).max() <= st.STAGE_BETA
    data = r.to_dict()
    assert data["phases"] == [{"t": 0.0, "name": "approach"}, {"t": times[1], "name": "park"}]


def test_reduces_to_the_paper_law_where_that_is_clean():
    start = _start(1.0, 0.3, 0.0)
    safe = nt.simulate(initial=start, strategy="safe", duration=15.0)
    assert [p["name"] for p in safe.phases] == ["park"]
    st = SafeStrategy.for_vehicle(nt.Vehicle())
    paper = nt.simulate(initial=start, duration=15.0, u_max=st.park_u_max, w_max=st.park_w_max)
    np.testing.assert_array_equal(safe.state, paper.state)
    assert paper.summary["jackknife"] is None


def test_approach_respects_its_curvature_and_rates():
    veh = nt.Vehicle()
    st = SafeStrategy.for_vehicle(veh)
    r = nt.simulate(initial=_start(-1.0, -1.0, math.pi), strategy="safe", duration=6.0)
    switch = int(round(r.phases[1]["t"] / r.config["dt"]))
    v = r.tractor_input[:switch]
    assert np.all(np.abs(v[:, 0]) <= v[:, 1] / st.radius + 1e-12)  # radius >= R
    dv = np.abs(np.diff(np.vstack([[0.0, 0.0], v]), axis=0)) / r.config["dt"]
    assert dv[:, 1].max() <= st.accel * (1 + 1e-9)
    assert dv[:, 0].max() <= st.steer_rate * (1 + 1e-9)


def test_tractor_pose_matches_positions():
    veh = nt.Vehicle.uniform(3, [0.2, 0.3, 0.1], [0.1, 0.2, 0.3])
    q = [0.3, -0.2, 0.5, 0.2, -0.1, 0.4]
    x, y, th = tractor_pose(q, veh)
    np.testing.assert_allclose([x, y], nt.positions(q, veh)[0][0], atol=1e-12)
    assert th == q[2]
    w, u = approach_input(q, veh, (0.0, 0.0, 0.0), SafeStrategy.for_vehicle(veh), (0.0, 0.0), 0.001)
    assert u == pytest.approx(0.001) and abs(w) <= u / SafeStrategy.for_vehicle(veh).radius


def test_with_limits_slip_and_estimator():
    r = nt.simulate(
        initial=_start(-1.5, 0.5, 0.0),
        strategy="safe",
        duration=60.0,
        u_max=0.5,
        w_max=2.0,
        slip="paper",
        estimator="model",
    )
    s = r.summary
    assert s["jackknife"] is None and s["settling_time"] is not None
    assert s["max_abs_u0"] <= 0.5 and s["max_abs_w0"] <= 2.0


@pytest.mark.parametrize(
    "n, L, Lh",
    [
        (1, [0.3], [0.2]),
        (2, [0.4, 0.2], [0.3, 0.15]),
        (4, [0.1, 0.2, 0.15, 0.1], [0.17, 0.1, 0.2, 0.12]),
        (5, [0.05] * 5, [0.17] * 5),
    ],
)
def test_other_trains(n, L, Lh):
    veh = nt.Vehicle.uniform(n, L, Lh)
    configs = [
        nt.RunConfig(vehicle=veh, initial=_start(x, y, 0.0, n), strategy="safe", duration=60.0)
        for x, y in ((-1.5, 1.0), (-1.0, -1.5), (1.5, -1.0))
    ]
    batch = simulate_batch(configs)
    for i in range(len(configs)):
        s = batch.summary(i)
        assert s["jackknife"] is None, (n, i, s)
        assert s["settling_time"] is not None, (n, i, s)


def test_batch_equals_single_runs_with_the_strategy():
    configs = [
        nt.RunConfig(initial=_start(*st), strategy="safe", duration=8.0) for st in MINUS_X[:3]
    ]
    configs.append(
        configs[0].replace(u_max=0.5, w_max=2.0, du_max=3.0, slip="paper", estimator="paper")
    )
    b = simulate_batch(configs, record=True)
    for i, c in enumerate(configs):
        r = nt.simulate(c)
        np.testing.assert_allclose(b.states[i], r.state, atol=1e-9)
        park = [p["t"] for p in r.phases if p["name"] == "park"]
        assert b.metrics[i, METRICS.index("park_time")] == pytest.approx(park[0])


def test_plot_and_animation_show_phases(tmp_path, capsys):
    from PIL import Image

    js = tmp_path / "r.json"
    png = tmp_path / "r.png"
    assert (
        main(
            [
                "simulate",
                "--initial",
                "-1,1,0,0,0,0",
                "--strategy",
                "safe",
                "--duration",
                "6",
                "--record-stride",  # every sample in the JSON: phase_at(r, k) by sample
                "1",
                "--json",
                str(js),
                "--plot",
                str(png),
                "-q",
            ]
        )
        == 0
    )
    assert json.loads(js.read_text())["phases"][1]["name"] == "park"
    gif = tmp_path / "r.gif"
    assert main(["animate", "--from", str(js), "--out", str(gif), "--stride", "500", "-q"]) == 0
    with Image.open(png) as im:
        assert im.size == (1300, 750)
    from ntrailer.viz.plot import phase_at

    r = nt.Result.from_json(js)
    switch = int(round(r.phases[1]["t"] / 1e-3))
    assert phase_at(r, switch - 1) == "approach" and phase_at(r, switch) == "park"


@pytest.mark.parametrize(
    "flags, message",
    [
        (["--strategy", "careful"], "unknown strategy 'careful'; use one of: paper, safe"),
        (["--strategy", "safe", "--open-loop", "0.1,0.2"], "strategy 'safe' needs closed loop"),
        (["--strategy", "safe", "--Lh", "0.17,-0.1,0.17"], "strategy 'safe' needs every Lh_i > 0"),
        (["--strategy", "safe", "--beta-max", "0.1"], "beta_max_1 = 0.1 rad is too small for"),
    ],
)
def test_bad_strategy_input(tmp_path, capsys, flags, message):
    out = tmp_path / "o.json"
    assert main(["simulate", *flags, "--json", str(out)]) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1
    assert not out.exists()

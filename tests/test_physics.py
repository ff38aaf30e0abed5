"""The MuJoCo plant: the model builder, bad parameters, and validation against eqs. (1)-(4)."""

import json
import math
import sys

import numpy as np
import pytest

import ntrailer as nt
from ntrailer.cli import main
from ntrailer.config.run import RunConfig, load_preset
from ntrailer.errors import InputError
from ntrailer.model.vehicle import positions
from ntrailer.plants.mujoco import MujocoPlant, Patch, PhysicsParams, mjcf

mujoco = pytest.importorskip("mujoco")

AGV = nt.Vehicle.uniform(2, L=[0.5, 0.5], Lh=[0.25, 0.2])


def steady_angles(vehicle, radius):
    """Kinematic steady-state joint angles of a circle of tractor radius ``radius`` (eq. 4).

    On a steady circle every unit turns at the tractor's rate: omega_i = omega_{i-1}
    in eq. (4) gives R_{i-1} sin(beta_i) - Lh_i cos(beta_i) = L_i, and then
    R_i = Lh_i sin(beta_i) + R_{i-1} cos(beta_i).
    """
    out, r = [], radius
    for L, Lh in zip(vehicle.L, vehicle.Lh):
        b = math.asin(L / math.hypot(r, Lh)) + math.atan2(Lh, r)
        out.append(b)
        r = Lh * math.sin(b) + r * math.cos(b)
    return np.array(out)


@pytest.mark.parametrize("n", range(6))
def test_model_builder_any_n_per_joint_lengths_both_signs(n):
    L = [0.4 + 0.1 * i for i in range(n)]
    Lh = [0.2 * (-1) ** i for i in range(n)]
    vehicle = nt.Vehicle.uniform(n, L=L, Lh=Lh)
    beta_max = [1.2 + 0.1 * i for i in range(n)]
    params = PhysicsParams(
        patches=((0, 1, -1, 1, 0.1),), wheel_friction=tuple(0.5 + 0.05 * i for i in range(n + 1))
    )
    plant = MujocoPlant(vehicle, params, beta_max=beta_max or 1.0, track=0.4, wheel_radius=0.07)
    m = plant.model
    assert m.nbody == 1 + 3 * (n + 1)  # world, units, two wheels each
    assert m.nu == 2 and m.npair == (2 * (n + 1) + 1) * 2  # tyres and caster x (ground, patch)
    for i in range(1, n + 1):
        j = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, f"hitch{i}")
        assert m.jnt_range[j] == pytest.approx([-(beta_max[i - 1] + 0.1), beta_max[i - 1] + 0.1])
    # a contact's friction is the smaller of the tyre's and the surface's
    tyres = m.pair_dim == 3  # the caster's pairs are frictionless (condim 1)
    assert tyres.sum() == 2 * (n + 1) * 2
    fr = sorted({round(float(f), 6) for f in m.pair_friction[tyres, 0]})
    assert fr[0] == 0.1 and fr[-1] == pytest.approx(min(0.9, 0.5 + 0.05 * n))
    # reset puts every axle where the kinematic model has it
    rng = np.random.default_rng(n)
    q0 = np.r_[rng.uniform(-2, 2, 2), rng.uniform(-0.5, 0.5, n + 1)]
    plant.reset(q0)
    axles, _ = positions(q0, vehicle)
    for i in range(n + 1):
        b = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, f"unit{i}")
        np.testing.assert_allclose(plant.data.xpos[b, :2], axles[i], atol=1e-12)
        assert plant.data.xpos[b, 2] == pytest.approx(0.07)
    np.testing.assert_allclose(plant.state(), q0, atol=1e-12)


BAD = [
    (dict(friction=0.0), "friction = 0 must be > 0"),
    (dict(friction=-0.5), "friction = -0.5 must be > 0"),
    (dict(tractor_mass=0.0), "tractor_mass = 0 kg must be > 0"),
    (dict(masses=(10.0, 0.0, 5.0)), "masses[1] = 0 kg must be > 0"),
    (dict(wheel_mass=0), "wheel_mass = 0 kg must be > 0"),
    (dict(patches=((2.0, 1.0, 0.0, 1.0, 0.1),)), "patch x1 = 1 m must be > x0 = 2 m"),
    (dict(patches=((0.0, 1.0, 1.0, 1.0, 0.1),)), "patch y1 = 1 m must be > y0 = 1 m"),
    (dict(patches=((0.0, 1.0, 0.0, 1.0, 0.0),)), "patch mu = 0 must be > 0"),
    (dict(patches=("0,1,2",)), "has 3 values; give X0,X1,Y0,Y1,MU"),
    (dict(wheel_friction=(0.9, -1.0)), "wheel_friction[1] = -1 must be > 0"),
    (dict(timestep=0.004), "must be at most half the contact time constant"),
    (dict(kv=0), "kv = 0 N m s/rad must be > 0"),
]


@pytest.mark.parametrize("kw, message", BAD, ids=[m for _, m in BAD])
def test_bad_physics_parameters_are_refused(kw, message):
    with pytest.raises(InputError, match=None) as info:
        PhysicsParams(**kw)
    assert message in str(info.value) and "\n" not in str(info.value)


def test_per_unit_tuples_and_timestep_must_fit():
    with pytest.raises(InputError, match="masses has 2 values; give none or one per unit"):
        mjcf(AGV, PhysicsParams(masses=(1.0, 2.0)))
    plant = MujocoPlant(AGV, PhysicsParams(timestep=0.002))
    plant.reset(np.zeros(5))
    with pytest.raises(InputError, match="whole multiple of the physics timestep 0.002 s"):
        plant.advance(0.0, (0.0, 0.1), 0.003)


@pytest.mark.parametrize("vehicle", [AGV, nt.Vehicle.uniform(2, L=0.5, Lh=[-0.2, 0.3])])
@pytest.mark.parametrize("w0", [0.2, -0.2])
def test_steady_circles_give_the_kinematic_hitch_angles(vehicle, w0):
    u0, radius = 0.3, 0.3 / abs(w0)  # 1.5 m, lateral 0.06 m/s^2 on mu = 0.9
    plant = MujocoPlant(vehicle, beta_max=1.75, track=0.45, wheel_radius=0.08)
    plant.reset(np.zeros(5))
    for k in range(3000):  # 30 s: about 7 time constants L / u
        q = plant.advance(0.01 * k, (w0, u0), 0.01)
    beta = q[2:-1] - q[3:]
    want = math.copysign(1.0, w0) * steady_angles(vehicle, radius)
    assert np.degrees(np.abs(beta - want)).max() < 1.0, (np.degrees(beta), np.degrees(want))
    assert np.degrees(np.abs(beta - want)).max() > 1e-6  # it is a different model


def test_agv_closed_loop_follows_the_kinematic_path():
    base = RunConfig.from_mapping(load_preset("agv"))
    kin = nt.simulate(base)
    phy = nt.simulate(base.replace(plant="mujoco"))
    assert phy.plant == "mujoco" and kin.plant == "kinematic"
    e_k, e_p = kin.summary["final_position_error"], phy.summary["final_position_error"]
    assert abs(e_p - e_k) < 0.01
    # the path: every physics position within 2 cm of the kinematic path (a polyline)
    a, b = kin.state[:-1, :2], kin.state[1:, :2]
    ab = b - a
    worst = 0.0
    for p in phy.state[::5, :2]:
        s = np.clip(((p - a) * ab).sum(1) / np.maximum((ab * ab).sum(1), 1e-18), 0, 1)
        worst = max(worst, float(np.hypot(*(a + s[:, None] * ab - p).T).min()))
    assert worst < 0.02
    # same seconds: only the start differs (the physics must accelerate: mu g = 8.8 m/s^2)
    d = np.hypot(*(kin.state[:, :2] - phy.state[:, :2]).T)
    assert d[int(5.0 / base.dt) :].max() < 0.02


def test_low_friction_gives_slip_only_where_demand_exceeds_mu_g():
    def run(u0):
        cfg = RunConfig(
            vehicle=AGV,
            initial=(0.0,) * 5,
            open_loop=(u0 / 1.5, u0),
            dt=0.01,
            duration=15.0,
            track=0.45,
            wheel_radius=0.08,
            plant="mujoco",
            friction=0.1,
        )
        return np.abs(nt.simulate(cfg).slip[-500:]).mean(axis=0)

    calm = run(0.3)  # u^2 / R = 0.06 m/s^2 < mu g = 0.98 m/s^2
    skid = run(1.5)  # 1.5 m/s^2 > mu g
    assert calm.max() < 2e-3
    assert skid[0] > 0.03 and skid[0] > 50 * calm[0]


def test_runs_are_deterministic_and_the_result_names_its_plant(tmp_path):
    cfg = RunConfig.from_mapping(load_preset("agv")).replace(
        duration=2.0, plant="mujoco", patch=((1.0, 5.0, -5.0, 5.0, 0.1),), estimator="model"
    )
    r1, r2 = nt.simulate(cfg), nt.simulate(cfg)
    assert np.array_equal(r1.state, r2.state) and np.array_equal(r1.slip, r2.slip)
    r1.to_json(tmp_path / "r.json")
    data = json.loads((tmp_path / "r.json").read_text())
    assert data["plant"] == "mujoco" and data["config"]["patch"] == [[1.0, 5.0, -5.0, 5.0, 0.1]]
    back = nt.Result.from_dict(data)
    assert back.plant == "mujoco"
    again = RunConfig.from_mapping(data["config"])
    assert again == cfg


def test_cli_patches_friction_and_mjcf(tmp_path, capsys):
    xml = tmp_path / "agv.xml"
    out = tmp_path / "r.json"
    code = main(
        [
            "simulate", "--preset", "agv", "--duration", "1", "--plant", "mujoco",
            "--friction", "0.5", "--patch", "1,2,-5,5,0.1", "--patch", "0,0.5,-1,1,0.3",
            "--write-mjcf", str(xml), "--json", str(out),
        ]
    )  # fmt: skip
    assert code == 0
    assert "plant mujoco" in capsys.readouterr().out
    m = mujoco.MjModel.from_xml_path(str(xml))
    assert m.ngeom and m.npair == (2 * 3 + 1) * 3
    cfg = json.loads(out.read_text())["config"]
    assert cfg["friction"] == 0.5 and len(cfg["patch"]) == 2
    for flags, message in (
        (["--patch", "2,1,0,1,0.1"], "patch x1 = 1 m must be > x0 = 2 m"),
        (["--friction", "0"], "friction = 0 must be > 0"),
        (["--patch", "0,1,0,a,0.1"], "--patch '0,1,0,a,0.1': 'a' is not a number"),
        (["--slip", "paper"], "slip = 'paper' acts on the kinematic plant only"),
    ):
        assert main(["simulate", "--plant", "mujoco", *flags]) == 2
        err = capsys.readouterr().err
        assert message in err and err.count("\n") == 1


def test_without_mujoco_one_line_says_how_to_install(monkeypatch, capsys):
    monkeypatch.setitem(sys.modules, "mujoco", None)  # import mujoco raises ImportError
    with pytest.raises(InputError, match=r"pip install 'ntrailer\[physics\]'"):
        MujocoPlant(AGV)
    assert main(["simulate", "--preset", "agv", "--plant", "mujoco", "--duration", "1"]) == 2
    err = capsys.readouterr().err
    assert "pip install 'ntrailer[physics]'" in err and err.count("\n") == 1


def test_patch_dataclass():
    p = Patch(0, 1, -2, 2, 0.1)
    assert p.contains(0.5, 0.0) and not p.contains(1.5, 0.0)


def test_physics_sweep_runs_in_processes_and_matches_single_runs(tmp_path):
    import csv

    from ntrailer.study.sweep import plan_sweep, run_sweep

    base = RunConfig.from_mapping(load_preset("agv")).replace(
        duration=1.0, plant="mujoco", friction=0.5
    )
    sweep = plan_sweep(base, grid={"x": [2.0, 3.0], "y": [0.3]})
    run_sweep(sweep, tmp_path / "sw", workers=2, progress=False)
    rows = list(csv.DictReader(open(tmp_path / "sw" / "runs.csv")))
    assert len(rows) == 2
    for i, row in enumerate(rows):
        one = nt.simulate(sweep.config(i))
        assert float(row["final_position_error"]) == pytest.approx(
            one.summary["final_position_error"], rel=1e-12
        )


def test_plot_and_animation_draw_the_patches(tmp_path):
    from ntrailer.viz.animate import animate
    from ntrailer.viz.plot import draw_patches, run_figure

    cfg = RunConfig.from_mapping(load_preset("agv")).replace(
        duration=0.5, plant="mujoco", patch=((1.0, 2.0, -5.0, 5.0, 0.1), (0.0, 0.5, -1, 1, 0.3))
    )
    r = nt.simulate(cfg)
    fig = run_figure(r)
    rects = [p for p in fig.axes[0].patches if p.get_label() == "low-friction patch"]
    assert len(rects) == 1 and "plant mujoco" in fig.axes[0].get_title()
    assert draw_patches(fig.axes[0], nt.simulate(cfg.replace(plant="kinematic"))) == 0
    assert animate(r, tmp_path / "a.gif", fps=5, progress=False) >= 2


def test_torque_limits_slow_the_tractor_down():
    def distance(torque_max):
        plant = MujocoPlant(AGV, PhysicsParams(torque_max=torque_max), track=0.45,
                            wheel_radius=0.08)  # fmt: skip
        plant.reset(np.zeros(5))
        for k in range(50):  # 0.5 s at 0.5 m/s asked from rest
            q = plant.advance(0.01 * k, (0.0, 0.5), 0.01)
        return q[0]

    free, limited = distance(None), distance(0.2)
    assert 0.2 < free < 0.25  # 0.25 m kinematically, less the servo's lag
    # 2 wheels x 0.2 N m / 0.08 m = 5 N on 43 kg: 0.116 m/s^2, 0.0145 m in 0.5 s (less
    # the wheels' own inertia and the trailers' rolling)
    assert 0.8 * 0.0145 < limited < 0.0145


# --- issue 27: a physics run that blows up fails, and MuJoCo's messages stay out of sight --


@pytest.mark.parametrize(
    "flags",
    [["--gains", "1e4,1e4"], ["--open-loop", "1e5,0"], ["--open-loop", "0,-1e4"]],
    ids=["gains", "open-loop-spin", "open-loop-reverse"],
)
def test_a_physics_run_that_blows_up_fails_with_time_and_reason(flags, tmp_path, monkeypatch,
                                                                capfd):  # fmt: skip
    monkeypatch.chdir(tmp_path)
    argv = ["simulate", "--plant", "mujoco", *flags, "--duration", "1", "--json", "o.json"]
    code = main(argv)
    out, err = capfd.readouterr()  # file-descriptor level: MuJoCo prints from C
    assert code == 1, err
    assert err.count("\n") == 1 and "run failed: the physics became unstable" in err, err
    t = float(err.split(" at t = ")[1].split(" s")[0])
    assert 0.0 < t <= 1.0
    assert "WARNING" not in out + err and "internal error" not in err
    assert list(tmp_path.iterdir()) == []  # no o.json, no MUJOCO_LOG.TXT


def _spin(plant, samples=50, v0=(1e5, 0.0)):
    for k in range(samples):
        plant.advance(0.01 * k, v0, 0.01)
        if plant.failure() is not None:
            return k
    return None


def test_mujoco_warnings_end_the_run_and_are_caught(tmp_path, monkeypatch, capfd):
    """With the acceleration bound lifted, MuJoCo's own check ends the run: read from its
    counters, never printed or logged, and a user's own warning handler is put back."""
    monkeypatch.chdir(tmp_path)
    mine = []
    mujoco.set_mju_user_warning(mine.append)
    try:
        plant = MujocoPlant(AGV, PhysicsParams(acceleration_max=1e10), beta_max=1.75,
                            track=0.45, wheel_radius=0.08)  # fmt: skip
        plant.reset(np.zeros(5))
        k = _spin(plant)
        assert mujoco.get_mju_user_warning() == mine.append
    finally:
        mujoco.set_mju_user_warning(None)
    assert k is not None, "the blow-up was not noticed"
    t, reason = plant.failure()
    assert 0.0 < t <= 0.01 * (k + 1) + 1e-12
    assert reason.startswith("the physics became unstable (MuJoCo: Nan, Inf or huge value")
    assert int(plant.data.warning.number.sum()) >= 1  # MuJoCo's counters say so too
    assert mine == []  # caught by the plant, not passed on
    out, err = capfd.readouterr()
    assert out == "" and err == ""
    assert list(tmp_path.iterdir()) == []  # no MUJOCO_LOG.TXT
    # no automatic reset to the default pose: the state the run reached is kept
    q = plant.state()
    assert not np.isfinite(q).all() or np.abs(q).max() > 1.0 or k == 0
    # a failed plant stays failed (no more steps) until reset, then runs normally
    assert np.array_equal(plant.advance(1.0, (0.0, 0.1), 0.01), q, equal_nan=True)
    plant.reset(np.zeros(5))
    assert plant.failure() is None and _spin(plant, 20, (0.0, 0.3)) is None
    assert 0.03 < plant.state()[0] < 0.07  # 0.2 s at up to 0.3 m/s


def test_physics_bounds_tilt_hitch_and_acceleration():
    plant = MujocoPlant(AGV, beta_max=1.0, track=0.45, wheel_radius=0.08)
    # tipped over: the tractor rolled 70 degrees
    plant.reset(np.zeros(5))
    a = math.radians(70.0)
    plant.data.qpos[3:7] = (math.cos(a / 2), math.sin(a / 2), 0.0, 0.0)
    mujoco.mj_forward(plant.model, plant.data)
    plant.advance(0.0, (0.0, 0.0), 0.01)
    t, reason = plant.failure()
    assert t == pytest.approx(0.01) and reason.startswith("unit 0 tipped over (")
    assert 60 <= float(reason.split("(")[1].split(" deg")[0]) <= 80
    # a hitch past its stop (1.0 + 0.1 rad) by more than the margin: the stop broke
    plant.reset(np.zeros(5))
    plant.data.qpos[plant._hitch_qpos[1]] = 1.5
    mujoco.mj_forward(plant.model, plant.data)
    plant.advance(0.0, (0.0, 0.0), 0.01)
    assert plant.failure() is not None and "hitch 2" in plant.failure()[1]
    # an acceleration past the bound: the default run, with the bound set below it
    low = MujocoPlant(AGV, PhysicsParams(acceleration_max=1.0), track=0.45, wheel_radius=0.08)
    low.reset(np.zeros(5))
    k = _spin(low, 20, (0.0, 0.5))
    assert k is not None and "past acceleration_max = 1)" in low.failure()[1]
    with pytest.raises(InputError, match="acceleration_max = 0"):
        PhysicsParams(acceleration_max=0)


def test_a_physics_sweep_marks_blown_up_runs_failed(tmp_path, monkeypatch, capfd):
    import csv

    monkeypatch.chdir(tmp_path)
    argv = ["sweep", "--plant", "mujoco", "--gains", "1e4,1e4", "--grid", "x=1|1.1"]
    code = main([*argv, "--duration", "0.2", "--workers", "1", "--out", "o"])
    out, err = capfd.readouterr()
    assert code == 0 and err == "", err
    assert "WARNING" not in out and not (tmp_path / "MUJOCO_LOG.TXT").exists()
    rows = list(csv.DictReader(open(tmp_path / "o" / "runs.csv")))
    assert [r["status"] for r in rows] == ["failed", "failed"]
    for r in rows:
        assert r["failure"].startswith("the physics became unstable at t = ")
        assert r["final_position_error"] == "" and r["converged"] == "false"
    summary = json.loads((tmp_path / "o" / "summary.json").read_text())
    assert summary["counts"]["failed"] == 2
    assert summary["failures"] == {"the physics became unstable": 2}


def test_overlapping_patches_the_last_listed_applies():
    """Where patches overlap the last listed lies on top: its mu alone decides the grip."""
    big = (-50.0, 50.0, -50.0, 50.0)

    def skid(patches):  # a circle of 1.5 m at 1.5 m/s: 1.5 m/s^2 of lateral demand
        cfg = RunConfig(
            vehicle=AGV, initial=(0.0,) * 5, open_loop=(1.0, 1.5), dt=0.01, duration=10.0,
            track=0.45, wheel_radius=0.08, plant="mujoco", patch=patches,
        )  # fmt: skip
        return float(np.abs(nt.simulate(cfg).slip[-300:, 0]).mean())

    icy_last, dry_last = skid((big + (0.9,), big + (0.1,))), skid((big + (0.1,), big + (0.9,)))
    dry = skid(())  # the ground's 0.9, no patch
    assert dry < 5e-3 and icy_last > 0.03  # mu g = 0.98 m/s^2 < 1.5 on ice
    assert dry_last == pytest.approx(dry, abs=1e-6)  # the ice below changes nothing
    plant = MujocoPlant(AGV, PhysicsParams(patches=(big + (0.1,), big + (0.9,))))
    tops = [plant.model.geom(f"patch{j}").pos[2] + plant.model.geom(f"patch{j}").size[2]
            for j in range(2)]  # fmt: skip
    assert tops == pytest.approx([0.0005, 0.001])

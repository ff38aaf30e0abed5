"""ROS 2 bags, Foxglove MCAP files and `ntrailer replay` (docs/ros.md), read back independently."""

import json
import math
import shutil
from pathlib import Path

import numpy as np
import pytest

import ntrailer as nt
from ntrailer.cli import main

rosbags = pytest.importorskip("rosbags")
pytest.importorskip("mcap")

from mcap.reader import make_reader  # noqa: E402
from rosbags.highlevel import AnyReader  # noqa: E402
from rosbags.rosbag2 import StoragePlugin, Writer  # noqa: E402
from rosbags.typesys import Stores, get_typestore  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
TS = get_typestore(Stores.ROS2_HUMBLE)
SLIP_RUN = ["--slip", "paper", "--estimator", "model", "--duration", "1.5"]


def _wrap(a):
    return math.pi - np.remainder(math.pi - np.asarray(a), 2 * math.pi)


def _axles(q, L, Lh):
    """Every unit's axle midpoint from q, walking forward from the last trailer."""
    n = len(L)
    th = q[2:]
    pts = [np.array(q[:2])]
    for i in range(n, 0, -1):  # P_{i-1} = P_i + L_i e(θ_i) + Lh_i e(θ_{i-1})
        p = pts[-1] + L[i - 1] * np.array([math.cos(th[i]), math.sin(th[i])])
        p = p + Lh[i - 1] * np.array([math.cos(th[i - 1]), math.sin(th[i - 1])])
        pts.append(p)
    return pts[::-1]


def _yaw(r):
    return 2.0 * math.atan2(r.z, r.w) if (r.x, r.y) == (0.0, 0.0) else None


def _read_bag(path):
    """Every message of a bag, deserialized by rosbags: {topic: [(log ns, msg)]}."""
    out = {}
    with AnyReader([Path(path)], default_typestore=TS) as reader:
        types = {c.topic: c.msgtype for c in reader.connections}
        for conn, stamp, raw in reader.messages():
            out.setdefault(conn.topic, []).append((stamp, reader.deserialize(raw, conn.msgtype)))
    return types, out


def _ns(header):
    return header.stamp.sec * 1_000_000_000 + header.stamp.nanosec


@pytest.fixture(scope="module")
def slip_run(tmp_path_factory):
    """A run with slip and the model estimator, written by the CLI as JSON, bag and MCAP."""
    d = tmp_path_factory.mktemp("ros")
    args = ["simulate", *SLIP_RUN, "-q", "--json", str(d / "run.json")]
    args += ["--rosbag", str(d / "bag"), "--mcap", str(d / "run.mcap")]
    assert main(args) == 0
    return d, nt.Result.from_json(d / "run.json")


def test_the_bag_holds_every_topic_with_its_counts_stamps_and_final_state(slip_run):
    d, r = slip_run
    assert sorted(p.name for p in (d / "bag").iterdir()) == ["bag.mcap", "metadata.yaml"]
    types, msgs = _read_bag(d / "bag")
    assert types == {
        "/tf": "tf2_msgs/msg/TFMessage",
        "/joint_states": "sensor_msgs/msg/JointState",
        "/cmd_vel": "geometry_msgs/msg/TwistStamped",
        "/slip": "geometry_msgs/msg/TwistStamped",
        "/slip_estimate": "geometry_msgs/msg/TwistStamped",
        "/markers": "visualization_msgs/msg/MarkerArray",
    }
    K = len(r.t) - 1
    want_ns = [round(t * 1e9) for t in r.t.tolist()]
    n, L, Lh = 3, r.config["L"], r.config["Lh"]
    for topic, count in (("/tf", K + 1), ("/joint_states", K + 1), ("/cmd_vel", K)):
        assert len(msgs[topic]) == count, topic
    assert len(msgs["/slip"]) == len(msgs["/slip_estimate"]) == K
    assert [s for s, _ in msgs["/tf"]] == want_ns  # log time = header stamp = the run's t
    assert [_ns(m.transforms[0].header) for _, m in msgs["/tf"]] == want_ns
    assert [_ns(m.header) for _, m in msgs["/cmd_vel"]] == want_ns[:-1]
    assert [s for s, _ in msgs["/markers"]] == [0, 1_000_000_000]  # 1 Hz: t = 0 and 1 s
    # the last transform is the final state, to 1e-12
    last = msgs["/tf"][-1][1].transforms
    assert [tr.header.frame_id for tr in last] == ["world"] * (n + 1)
    assert [tr.child_frame_id for tr in last] == [f"unit_{i}" for i in range(n + 1)]
    q = r.state[-1]
    for i, (tr, p) in enumerate(zip(last, _axles(q, L, Lh))):
        assert abs(tr.transform.translation.x - p[0]) <= 1e-12
        assert abs(tr.transform.translation.y - p[1]) <= 1e-12
        assert abs(_wrap(_yaw(tr.transform.rotation) - q[2 + i])) <= 1e-12
    # joints: beta_i, and velocities that agree with the angles' finite differences
    js = [m for _, m in msgs["/joint_states"]]
    assert list(js[0].name) == ["hitch_1", "hitch_2", "hitch_3"]
    beta = np.array([m.position for m in js])
    np.testing.assert_allclose(beta, r.state[:, 2:-1] - r.state[:, 3:], atol=1e-12)
    assert np.array([m.velocity for m in js]).shape == beta.shape  # rates: the next test
    # (ω, u) order: ROS's linear.x is u, angular.z is ω
    cmd = np.array([(m.twist.angular.z, m.twist.linear.x) for _, m in msgs["/cmd_vel"]])
    np.testing.assert_array_equal(cmd, r.tractor_input)
    assert {m.header.frame_id for _, m in msgs["/cmd_vel"]} == {"unit_0"}
    slip = np.array([(m.twist.angular.z, m.twist.linear.x) for _, m in msgs["/slip"]])
    est = np.array([(m.twist.angular.z, m.twist.linear.x) for _, m in msgs["/slip_estimate"]])
    np.testing.assert_array_equal(slip, r.slip)
    np.testing.assert_array_equal(est, r.slip_estimate)
    assert np.abs(slip).max() == 1.0  # the paper's pulse is in the bag
    # markers: a frame-locked box per unit and the goal arrow
    markers = msgs["/markers"][0][1].markers
    boxes = [m for m in markers if m.ns == "units"]
    assert [b.header.frame_id for b in boxes] == [f"unit_{i}" for i in range(n + 1)]
    assert all(b.type == 1 and b.frame_locked and b.scale.x > 0 for b in boxes)
    (goal,) = [m for m in markers if m.ns == "goal"]
    assert goal.type == 0 and goal.header.frame_id == "world"
    assert (goal.pose.position.x, goal.pose.position.y) == (0.0, 0.0)


def test_joint_velocities_are_the_angles_rates(tmp_path):
    """Under a constant input (open loop) the rates match the angles' central differences."""
    bag = tmp_path / "open"
    args = ["simulate", "--open-loop", "0.4,-0.3", "--duration", "0.5", "--L", "0.3"]
    assert main([*args, "--json", str(tmp_path / "o.json"), "--rosbag", str(bag), "-q"]) == 0
    r = nt.Result.from_json(tmp_path / "o.json")
    js = [m for _, m in _read_bag(bag)[1]["/joint_states"]]
    beta = np.array([m.position for m in js])
    rate = np.array([m.velocity for m in js])
    central = (beta[2:] - beta[:-2]) / (r.t[2:] - r.t[:-2])[:, None]
    assert np.abs(central).max() > 0.1  # the joints do turn
    np.testing.assert_allclose(rate[1:-1], central, rtol=0, atol=1e-5 * np.abs(central).max())


def test_the_mcap_file_holds_foxglove_schemas_and_the_final_state(slip_run):
    d, r = slip_run
    K = len(r.t) - 1
    seen = {}
    with open(d / "run.mcap", "rb") as f:
        for schema, channel, message in make_reader(f).iter_messages(log_time_order=True):
            assert channel.message_encoding == "json" and schema.encoding == "jsonschema"
            seen.setdefault(channel.topic, (schema.name, []))[1].append(
                (message.log_time, json.loads(message.data))
            )
    assert {k: v[0] for k, v in seen.items()} == {
        "/tf": "foxglove.FrameTransforms",
        "/scene": "foxglove.SceneUpdate",
        "/ntrailer/sample": "ntrailer.Sample",
    }
    tf = seen["/tf"][1]
    assert len(tf) == K + 1 and len(seen["/ntrailer/sample"][1]) == K
    assert [s for s, _ in tf] == [round(t * 1e9) for t in r.t.tolist()]
    q = r.state[-1]
    last = tf[-1][1]["transforms"]
    for i, (tr, p) in enumerate(zip(last, _axles(q, r.config["L"], r.config["Lh"]))):
        assert (tr["parent_frame_id"], tr["child_frame_id"]) == ("world", f"unit_{i}")
        assert abs(tr["translation"]["x"] - p[0]) <= 1e-12
        assert abs(tr["translation"]["y"] - p[1]) <= 1e-12
        yaw = 2 * math.atan2(tr["rotation"]["z"], tr["rotation"]["w"])
        assert abs(_wrap(yaw - q[2 + i])) <= 1e-12
    scene = seen["/scene"][1][0][1]["entities"]
    cubes = [e for e in scene if e.get("cubes")]
    assert [e["frame_id"] for e in cubes] == [f"unit_{i}" for i in range(4)]
    assert all(e["frame_locked"] for e in cubes)
    assert any(e["id"] == "goal" and e["arrows"] for e in scene)
    sample = seen["/ntrailer/sample"][1][-1][1]
    assert sample["tractor_input"] == r.tractor_input[-1].tolist()


def test_a_follow_run_has_its_path_and_record_stride_decimates(tmp_path):
    bag = tmp_path / "follow"
    args = ["simulate", "--strategy", "follow", "--path", str(ROOT / "examples/paths/s_curve.csv")]
    args += ["--initial", "0,0,0,0,0,0", "--u-max", "0.5", "--w-max", "4", "--duration", "2"]
    args += ["--record-stride", "10", "--json", str(tmp_path / "f.json"), "--rosbag", str(bag)]
    assert main([*args, "-q"]) == 0
    r = nt.Result.from_json(tmp_path / "f.json")
    types, msgs = _read_bag(bag)
    assert types["/path"] == "nav_msgs/msg/Path" and "/plan" not in types
    assert len(msgs["/tf"]) == len(r.t) == 201  # every 10th of 2000 samples, and the last
    poses = msgs["/path"][0][1].poses
    ref = r.reference_path
    assert len(poses) == len(ref)
    pts = np.array([(p.pose.position.x, p.pose.position.y) for p in poses])
    np.testing.assert_array_equal(pts, ref[:, :2])


def _replay(tmp_path, bag, *flags):
    out = tmp_path / "replay.json"
    status = main(["replay", "--bag", str(bag), *flags, "--json", str(out), "-q"])
    return status, (json.loads(out.read_text()) if out.exists() else None)


def test_a_replayed_bag_reproduces_the_runs_commands_and_slip_estimate(slip_run, tmp_path):
    d, r = slip_run
    status, data = _replay(tmp_path, d / "bag", *SLIP_RUN)
    assert status == 0
    back = nt.Result.from_dict(data)  # the result schema, checked
    assert back.plant == "replay" and len(back.t) == len(r.t)
    np.testing.assert_allclose(back.tractor_input, r.tractor_input, rtol=0, atol=1e-9)
    np.testing.assert_allclose(back.slip_estimate, r.slip_estimate, rtol=0, atol=1e-9)
    np.testing.assert_allclose(back.state, r.state, rtol=0, atol=1e-12)
    assert np.abs(back.slip_estimate).max() > 0.5  # the estimator saw the pulse
    np.testing.assert_array_equal(back.slip, r.slip)  # the logged true slip
    rep = data["replay"]
    assert rep["applied"] == "logged" and rep["issues"] == [] and rep["skipped"] == 0
    assert rep["command_difference"]["compared"] == len(r.t) - 1
    assert rep["command_difference"]["max_abs_u0"] <= 1e-9
    assert back.summary["settling_time"] == r.summary["settling_time"]
    assert [dict(p) for p in back.phases] == [dict(p) for p in r.phases]


def test_a_replay_on_its_own_commands_agrees_until_the_law_switches(slip_run, tmp_path):
    """``--applied commanded`` feeds back its own commands: equal to the run's up to
    rounding, until eq. 16's discontinuity amplifies a rounding difference in the pulse."""
    d, r = slip_run
    status, data = _replay(tmp_path, d / "bag", *SLIP_RUN, "--applied", "commanded")
    assert status == 0 and data["replay"]["applied"] == "commanded"
    back = nt.Result.from_dict(data)
    np.testing.assert_allclose(back.tractor_input[:100], r.tractor_input[:100], atol=1e-9)
    np.testing.assert_allclose(back.slip_estimate[:100], r.slip_estimate[:100], atol=1e-9)


def _damaged_bag(src, dst):
    """The bag's /tf, /joint_states and /cmd_vel with a gap, a duplicate, two stamps swapped
    and a NaN: samples 100-104 dropped, 200 twice, 300 and 301 in each other's place, a
    NaN hitch angle at 400."""
    topics = ("/tf", "/joint_states", "/cmd_vel")
    with AnyReader([Path(src)], default_typestore=TS) as reader:
        conns = [c for c in reader.connections if c.topic in topics]
        rows = [(c.topic, c.msgtype, s, bytes(raw)) for c, s, raw in reader.messages(conns)]
    writer = Writer(dst, version=9, storage_plugin=StoragePlugin.MCAP)
    with writer:
        types = {t: m for t, m, _, _ in rows}
        conn = {t: writer.add_connection(t, m, typestore=TS) for t, m in types.items()}
        by_topic = {t: [(s, raw) for tt, _, s, raw in rows if tt == t] for t in topics}
        for t, items in by_topic.items():
            if t != "/cmd_vel":
                (s300, m300), (s301, m301) = items[300], items[301]
                items[300], items[301] = (s300, m301), (s301, m300)  # log times kept
            if t == "/joint_states":
                msg = TS.deserialize_cdr(items[400][1], "sensor_msgs/msg/JointState")
                msg.position = np.array([msg.position[0], np.nan, msg.position[2]])
                items[400] = (items[400][0], bytes(TS.serialize_cdr(msg, msg.__msgtype__)))
            items[200:201] = [items[200], items[200]]
            del items[100:105]
            for s, raw in items:
                writer.write(conn[t], s, raw)


def test_a_damaged_log_is_replayed_with_its_gaps_duplicates_swaps_and_nan_reported(
    slip_run, tmp_path
):
    d, r = slip_run
    bag = tmp_path / "damaged"
    _damaged_bag(d / "bag", bag)
    status, data = _replay(tmp_path, bag, *SLIP_RUN)
    assert status == 0
    kinds = {}
    for issue in data["replay"]["issues"]:
        kinds.setdefault(issue["kind"], []).append(round(issue["t"], 9))
    assert kinds["gap"] == [0.1, 0.4]  # samples 100-104, and 400 (its NaN)
    assert kinds["duplicate"] == [0.2, 0.2, 0.2]  # on /tf, /joint_states and /cmd_vel
    assert kinds["out_of_order"] == [0.3, 0.3]
    assert kinds["nan"] == [0.4]
    gaps = [i for i in data["replay"]["issues"] if i["kind"] == "gap"]
    assert gaps[0]["detail"].startswith("5 samples")
    back = nt.Result.from_dict(data)
    assert len(back.t) == len(r.t) and data["replay"]["skipped"] == 6
    # held over the gap, then the controller goes on from the measurements
    np.testing.assert_array_equal(back.tractor_input[100:105], back.tractor_input[[99] * 5])
    assert np.abs(back.tractor_input[:100] - r.tractor_input[:100]).max() <= 1e-9


def test_a_log_with_another_joint_count_is_refused_in_one_line(slip_run, tmp_path, capsys):
    d, _ = slip_run
    out = tmp_path / "no.json"
    status = main(["replay", "--bag", str(d / "bag"), "--trailers", "2", "--json", str(out)])
    err = capsys.readouterr().err.strip().splitlines()
    assert status == 2 and not out.exists()
    assert err == [
        "ntrailer replay: error: the log's /joint_states has 3 joints (hitch_1, hitch_2, "
        "hitch_3); the configuration has n = 2 trailers (--trailers)"
    ]


def test_a_tractor_pose_replays_like_the_last_trailers(slip_run, tmp_path):
    """A pose of the tractor (unit_0) rebuilds the same state through the chain."""
    d, r = slip_run
    status, data = _replay(tmp_path, d / "bag", *SLIP_RUN, "--pose-frame", "unit_0")
    assert status == 0
    back = nt.Result.from_dict(data)
    np.testing.assert_allclose(back.state, r.state, rtol=0, atol=1e-9)
    np.testing.assert_allclose(back.tractor_input, r.tractor_input, rtol=0, atol=1e-6)


def test_bad_ros_outputs_and_missing_libraries_are_one_line(tmp_path, capsys, monkeypatch):
    assert main(["simulate", "--duration", "0.1", "--mcap", str(tmp_path / "x.json")]) == 2
    (tmp_path / "full").mkdir()
    (tmp_path / "full" / "notes.txt").write_text("mine")
    assert main(["simulate", "--duration", "0.1", "--rosbag", str(tmp_path / "full")]) == 2
    assert (tmp_path / "full" / "notes.txt").read_text() == "mine"
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 2 and "must end in .mcap" in err[0] and "other files" in err[1]
    monkeypatch.setitem(__import__("sys").modules, "rosbags.typesys", None)
    assert main(["simulate", "--duration", "0.1", "--rosbag", str(tmp_path / "b")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [
        "ntrailer simulate: error: --rosbag needs the rosbags library: pip install 'ntrailer[ros]'"
    ]
    assert not (tmp_path / "b").exists()
    assert main(["replay", "--bag", str(tmp_path / "b")]) == 2


def test_an_existing_bag_is_replaced_whole(tmp_path):
    bag = tmp_path / "bag"
    assert main(["simulate", "--duration", "0.2", "-q", "--rosbag", str(bag)]) == 0
    assert main(["simulate", "--duration", "0.1", "-q", "--rosbag", str(bag)]) == 0
    _, msgs = _read_bag(bag)
    assert len(msgs["/tf"]) == 101
    shutil.rmtree(bag)


def test_a_sweep_writes_its_chosen_runs_as_bags(tmp_path, capsys):
    import csv

    out = tmp_path / "swp"
    grid = ["--grid", "x=-1:1:3,y=0|1", "--duration", "2", "-q"]
    assert main(["sweep", "--out", str(out), *grid, "--rosbag-runs", "5,1"]) == 0
    assert sorted(p.name for p in (out / "bags").iterdir()) == ["run_1", "run_5"]
    with open(out / "runs.csv", encoding="utf-8") as f:
        rows = {int(r["run"]): r for r in csv.DictReader(f)}
    for i in (1, 5):
        _, msgs = _read_bag(out / "bags" / f"run_{i}")
        first = msgs["/tf"][0][1].transforms[-1].transform.translation
        last = msgs["/tf"][-1][1].transforms[-1].transform.translation
        assert (first.x, first.y) == (float(rows[i]["x"]), float(rows[i]["y"]))
        err = math.hypot(last.x, last.y)  # the goal is the origin
        assert abs(err - float(rows[i]["final_position_error"])) <= 1e-9
    assert main(["sweep", "--out", str(tmp_path / "no"), *grid, "--rosbag-runs", "6"]) == 2
    assert "is not a run of this sweep (0 ... 5)" in capsys.readouterr().err
    assert not (tmp_path / "no").exists()


def test_a_sqlite_bag_replays_as_the_mcap_one(slip_run, tmp_path):
    """Another storage goes through rosbags' reader: the same replay."""
    d, r = slip_run
    sq = tmp_path / "sqlite_bag"
    with AnyReader([d / "bag"], default_typestore=TS) as reader:
        rows = [(c.topic, c.msgtype, s, bytes(raw)) for c, s, raw in reader.messages()]
    with Writer(sq, version=9, storage_plugin=StoragePlugin.SQLITE3) as writer:
        types = {t: m for t, m, _, _ in rows}
        conn = {t: writer.add_connection(t, m, typestore=TS) for t, m in types.items()}
        for t, _, s, raw in rows:
            writer.write(conn[t], s, raw)
    assert not list(sq.glob("*.mcap"))
    status, data = _replay(tmp_path, sq, *SLIP_RUN)
    assert status == 0
    back = nt.Result.from_dict(data)
    np.testing.assert_allclose(back.tractor_input, r.tractor_input, rtol=0, atol=1e-9)
    np.testing.assert_allclose(back.slip_estimate, r.slip_estimate, rtol=0, atol=1e-9)


@pytest.mark.parametrize("indexed", [True, False])
def test_the_mcap_scanner_reads_what_the_mcap_library_reads(tmp_path, indexed):
    from mcap.writer import CompressionType, IndexType
    from mcap.writer import Writer as McapWriter

    from ntrailer.io.replay import scan_mcap

    path = tmp_path / "x.mcap"
    rng = np.random.default_rng(3)
    with open(path, "wb") as f:
        w = McapWriter(
            f,
            chunk_size=2000,
            compression=CompressionType.ZSTD if indexed else CompressionType.LZ4,
            index_types=IndexType.ALL if indexed else IndexType.NONE,
            use_summary_offsets=indexed,
            use_statistics=indexed,
            repeat_channels=indexed,
            repeat_schemas=indexed,
        )
        w.start()
        sid = w.register_schema("s", "ros2msg", b"")
        a, b = w.register_channel("/a", "cdr", sid), w.register_channel("/b", "cdr", sid)
        sent = {"/a": [], "/b": []}
        for k in range(500):
            ch, topic = (a, "/a") if rng.random() < 0.6 else (b, "/b")
            data = rng.bytes(int(rng.integers(1, 40)))
            w.add_message(ch, k * 1000, data, k * 1000)
            sent[topic].append((data, k * 1000))
        w.finish()
    got = scan_mcap(path, ["/a"])
    assert list(got) == ["/a"]
    assert list(zip(*got["/a"])) == sent["/a"]


def test_the_ros_page_commands_run(tmp_path, monkeypatch, capsys):
    """Every command of docs/ros.md, in order, in one folder (the replays read the bag)."""
    import re
    import shlex

    text = (ROOT / "docs" / "ros.md").read_text(encoding="utf-8")
    lines = [
        line
        for block in re.findall(r"```sh\n(.*?)```", text, re.S)
        for line in block.splitlines()
        if line.startswith("ntrailer ")
    ]
    assert len(lines) == 6
    monkeypatch.chdir(tmp_path)
    for line in lines:
        assert main([*shlex.split(line)[1:], "-q"]) == 0, (line, capsys.readouterr().err)
    for name in ("paper_bag/metadata.yaml", "paper.mcap", "agv.gif", "agv_bag/agv_bag.mcap"):
        assert (tmp_path / name).is_file(), name
    assert sorted(p.name for p in (tmp_path / "roa" / "bags").iterdir()) == ["run_0", "run_12"]
    data = json.loads((tmp_path / "replayed.json").read_text())
    assert data["replay"]["command_difference"]["max_abs_u0"] <= 1e-9
    assert (tmp_path / "replayed.png").read_bytes()[:4] == b"\x89PNG"


def test_a_yards_obstacles_wall_and_footprint_are_drawn(tmp_path):
    """With ntrailer.model.geometry's yards: the polygon, the circle and the wall as outlines."""
    pytest.importorskip("ntrailer.model.geometry")
    from ntrailer.io.foxglove import write_mcap
    from ntrailer.io.rosbag import write_rosbag

    config = nt.RunConfig.from_mapping(
        {
            "duration": 0.2,
            "obstacles": [{"polygon": [[2, 2], [3, 2], [3, 3]]}, {"circle": [-3, 0, 0.5]}],
            "bounds": [-5, 5, -5, 5],
        }
    )
    r = nt.simulate(config)
    write_rosbag(r, tmp_path / "bag")
    markers = _read_bag(tmp_path / "bag")[1]["/markers"][0][1].markers
    outlines = [m for m in markers if m.ns == "obstacles"]
    assert len(outlines) == 3
    tri = [(p.x, p.y) for p in outlines[0].points]
    assert tri == [(2.0, 2.0), (3.0, 2.0), (3.0, 3.0), (2.0, 2.0)]  # closed
    ring = np.array([(p.x, p.y) for p in outlines[1].points])
    np.testing.assert_allclose(np.hypot(ring[:, 0] + 3, ring[:, 1]), 0.5, atol=1e-12)
    wall = {(p.x, p.y) for p in outlines[2].points}
    assert wall == {(-5.0, -5.0), (5.0, -5.0), (5.0, 5.0), (-5.0, 5.0)}
    boxes = [m for m in markers if m.ns == "units"]
    fp = r.footprint
    for i, b in enumerate(boxes):
        assert b.scale.x == pytest.approx(fp.front[i] + fp.rear[i], abs=1e-12)
        assert b.scale.y == pytest.approx(fp.width[i], abs=1e-12)
    write_mcap(r, tmp_path / "y.mcap")
    with open(tmp_path / "y.mcap", "rb") as f:
        scene = next(
            json.loads(m.data) for _, ch, m in make_reader(f).iter_messages(topics=["/scene"])
        )
    assert sum(1 for e in scene["entities"] if e.get("lines")) == 3


def test_a_plan_goes_to_plan_as_a_path_of_poses(tmp_path):
    from ntrailer.io.rosbag import write_rosbag

    r = nt.simulate(duration=0.3)
    poses = np.column_stack([np.linspace(2, 0, 7), np.linspace(1, 0, 7), np.full(7, 0.4)])
    counts = write_rosbag(r, tmp_path / "bag", plan=poses)
    assert counts["/plan"] == 1 and "/path" not in counts
    types, msgs = _read_bag(tmp_path / "bag")
    assert types["/plan"] == "nav_msgs/msg/Path"
    got = msgs["/plan"][0][1]
    assert got.header.frame_id == "world" and len(got.poses) == 7
    for p, want in zip(got.poses, poses):
        assert (p.pose.position.x, p.pose.position.y) == (want[0], want[1])
        assert abs(2 * math.atan2(p.pose.orientation.z, p.pose.orientation.w) - 0.4) <= 1e-15


def test_a_log_sampled_at_another_rate_says_so_and_replays_at_its_own_dt(tmp_path):
    bag = tmp_path / "strided"
    args = ["simulate", "--duration", "1", "--record-stride", "10", "-q", "--rosbag", str(bag)]
    assert main(args) == 0
    status, data = _replay(tmp_path, bag)
    assert status == 0
    (rate,) = [i for i in data["replay"]["issues"] if i["kind"] == "rate"]
    assert "every 0.01 s" in rate["detail"] and "dt = 0.001 s" in rate["detail"]
    status, data = _replay(tmp_path, bag, "--dt", "0.01")
    assert status == 0 and data["replay"]["issues"] == [] and len(data["t"]) == 101

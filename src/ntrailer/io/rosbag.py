"""A run as a ROS 2 bag in MCAP storage, for RViz, Foxglove and ``ros2 bag play``.

Written with the ``rosbags`` library (pure Python, no ROS install; ``pip install
'ntrailer[ros]'``), imported only when a bag is written or read. The topics, frames,
stamps and rates are documented in ``docs/ros.md``:

==================  =================================  ==================================
topic               type                               content, rate
==================  =================================  ==================================
``/tf``             ``tf2_msgs/msg/TFMessage``         ``world`` → ``unit_0..unit_n``, every
                                                       recorded sample
``/joint_states``   ``sensor_msgs/msg/JointState``     ``hitch_1..hitch_n``: β_i, dβ_i/dt
``/cmd_vel``        ``geometry_msgs/msg/TwistStamped`` the applied ``(u_0, ω_0)``, each interval
``/slip``           ``geometry_msgs/msg/TwistStamped`` the true slip of the last trailer
``/slip_estimate``  ``geometry_msgs/msg/TwistStamped`` the slip estimate used
``/markers``        ``visualization_msgs/msg/MarkerArray``  units, goal, obstacles; 1 Hz
``/path``           ``nav_msgs/msg/Path``              strategy ``follow``'s path; 1 Hz
``/plan``           ``nav_msgs/msg/Path``              a planned dock's reference; 1 Hz
==================  =================================  ==================================

The per-sample messages have a fixed layout (fixed frame names and array lengths), so
each topic's first message is serialized by ``rosbags`` with marker values in its
number fields, and every sample's message is that template with its numbers written in
place, for all samples at once (numpy): the paper's 20 s run at 1 kHz, 100 000
messages, is written in about a second (``docs/ros.md``).
"""

from __future__ import annotations

import shutil
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..errors import InputError
from .scene import (
    WORLD,
    footprints,
    goal_pose,
    joint_rates,
    obstacles,
    paths,
    second_rows,
    stamps_ns,
    time_order,
    unit_frame,
    unit_poses,
    yaw_quaternion,
)

__all__ = ["ROS_EXTRA", "TOPICS", "typestore", "write_rosbag"]

ROS_EXTRA = "pip install 'ntrailer[ros]'"
STORE = "ros2_humble"  # the message definitions written into the bag (Humble: an LTS)

TOPICS = {
    "/tf": "tf2_msgs/msg/TFMessage",
    "/joint_states": "sensor_msgs/msg/JointState",
    "/cmd_vel": "geometry_msgs/msg/TwistStamped",
    "/slip": "geometry_msgs/msg/TwistStamped",
    "/slip_estimate": "geometry_msgs/msg/TwistStamped",
    "/markers": "visualization_msgs/msg/MarkerArray",
    "/path": "nav_msgs/msg/Path",
    "/plan": "nav_msgs/msg/Path",
}
"""Every topic a bag may hold, with its message type (``/path``, ``/plan``: when present)."""

FloatArray = NDArray[np.floating[Any]]


def typestore(what: str = "a ROS 2 bag") -> Any:
    """The ``rosbags`` type store of ROS 2 Humble's messages; one line if rosbags is missing.

    One store per process: it keeps the (de)serializers it generates for each type.
    """
    try:
        from rosbags.typesys import Stores, get_typestore
    except ImportError:
        raise InputError(f"{what} needs the rosbags library: {ROS_EXTRA}") from None
    global _STORE
    if _STORE is None:
        _STORE = get_typestore(Stores(STORE))
    return _STORE


_STORE: Any = None


# ----------------------------------------------------------------------------- templates


def _sentinel(j: int) -> float:
    """A float64 marker value, distinct for each ``j``, that no message holds by chance."""
    return 8.125e11 + 3.0517578125e-5 * (2 * j + 1) + 1024.0 * j


def _sentinel_int(j: int) -> int:
    return 0x5A3C0000 + 17 * j + 1


@dataclass(frozen=True)
class _Template:
    """A serialized message and the byte offsets of its number fields."""

    data: bytes
    offsets: tuple[int, ...]
    kinds: tuple[str, ...]  # "f8" or "i4"/"u4" for each offset

    @classmethod
    def find(cls, data: bytes, fields: list[tuple[str, float | int]]) -> _Template:
        offsets = []
        for kind, value in fields:
            pattern = np.array([value], dtype="<" + kind).tobytes()
            at = data.find(pattern)
            if at < 0 or data.find(pattern, at + 1) >= 0:
                raise RuntimeError(f"template marker {value!r} found {'no' if at < 0 else 2} times")
            offsets.append(at)
        return cls(data, tuple(offsets), tuple(kind for kind, _ in fields))

    def rows(self, columns: list[NDArray[Any]]) -> NDArray[np.uint8]:
        """Every message, one row of bytes each, with ``columns[j]`` written at offset j."""
        count = len(columns[0])
        size = len(self.data)
        out = np.empty((count, size), dtype=np.uint8)
        out[:] = np.frombuffer(self.data, dtype=np.uint8)
        for at, kind, col in zip(self.offsets, self.kinds, columns):
            values = np.ascontiguousarray(np.asarray(col).astype("<" + kind))
            width = values.dtype.itemsize
            out[:, at : at + width] = values.view(np.uint8).reshape(count, width)
        return out


class _Messages:
    """Message constructors of one type store."""

    def __init__(self, ts: Any) -> None:
        self.ts = ts
        T = ts.types
        self.Time = T["builtin_interfaces/msg/Time"]
        self.Duration = T["builtin_interfaces/msg/Duration"]
        self.Header = T["std_msgs/msg/Header"]
        self.Vector3 = T["geometry_msgs/msg/Vector3"]
        self.Quaternion = T["geometry_msgs/msg/Quaternion"]
        self.Point = T["geometry_msgs/msg/Point"]
        self.Pose = T["geometry_msgs/msg/Pose"]
        self.PoseStamped = T["geometry_msgs/msg/PoseStamped"]
        self.Transform = T["geometry_msgs/msg/Transform"]
        self.TransformStamped = T["geometry_msgs/msg/TransformStamped"]
        self.Twist = T["geometry_msgs/msg/Twist"]
        self.TwistStamped = T["geometry_msgs/msg/TwistStamped"]
        self.TFMessage = T["tf2_msgs/msg/TFMessage"]
        self.JointState = T["sensor_msgs/msg/JointState"]
        self.Path = T["nav_msgs/msg/Path"]
        self.Marker = T["visualization_msgs/msg/Marker"]
        self.MarkerArray = T["visualization_msgs/msg/MarkerArray"]
        self.ColorRGBA = T["std_msgs/msg/ColorRGBA"]
        self.CompressedImage = T["sensor_msgs/msg/CompressedImage"]
        self.MeshFile = T.get("visualization_msgs/msg/MeshFile")

    def header(self, ns: int, frame: str) -> Any:
        sec, nsec = divmod(int(ns), 1_000_000_000)
        return self.Header(stamp=self.Time(sec=sec, nanosec=nsec), frame_id=frame)

    def serialize(self, msg: Any) -> bytes:
        return bytes(self.ts.serialize_cdr(msg, msg.__msgtype__))

    def pose(self, x: float, y: float, yaw: float, z: float = 0.0) -> Any:
        qz, qw = yaw_quaternion(np.array(yaw))
        return self.Pose(
            position=self.Point(x=float(x), y=float(y), z=float(z)),
            orientation=self.Quaternion(x=0.0, y=0.0, z=float(qz), w=float(qw)),
        )

    def marker(self, ns: int, frame: str, space: str, ident: int, kind: int, **kw: Any) -> Any:
        """A Marker with every field set (those not given: empty or zero)."""
        M = self.Marker
        fields = {
            "header": self.header(ns, frame),
            "ns": space,
            "id": ident,
            "type": kind,
            "action": M.ADD,
            "pose": kw.pop("pose", self.pose(0.0, 0.0, 0.0)),
            "scale": kw.pop("scale", self.Vector3(x=1.0, y=1.0, z=1.0)),
            "color": kw.pop("color", self.ColorRGBA(r=1.0, g=1.0, b=1.0, a=1.0)),
            "lifetime": self.Duration(sec=0, nanosec=0),  # 0: until replaced
            "frame_locked": kw.pop("frame_locked", False),
            "points": kw.pop("points", []),
            "colors": [],
            "texture_resource": "",
            "texture": self.CompressedImage(
                header=self.header(0, ""), format="", data=np.zeros(0, dtype=np.uint8)
            ),
            "uv_coordinates": [],
            "text": kw.pop("text", ""),
            "mesh_resource": "",
            "mesh_use_embedded_materials": False,
        }
        if self.MeshFile is not None:
            fields["mesh_file"] = self.MeshFile(filename="", data=np.zeros(0, dtype=np.uint8))
        return M(**fields)


def _tf_template(m: _Messages, units: int) -> tuple[_Template, list[int]]:
    """TFMessage of ``units`` transforms; columns per unit: sec, nsec, x, y, qz, qw."""
    transforms, fields = [], []
    for i in range(units):
        s, ns = _sentinel_int(2 * i), _sentinel_int(2 * i + 1)
        vals = [_sentinel(4 * i + j) for j in range(4)]
        transforms.append(
            m.TransformStamped(
                header=m.Header(stamp=m.Time(sec=s, nanosec=ns), frame_id=WORLD),
                child_frame_id=unit_frame(i),
                transform=m.Transform(
                    translation=m.Vector3(x=vals[0], y=vals[1], z=0.0),
                    rotation=m.Quaternion(x=0.0, y=0.0, z=vals[2], w=vals[3]),
                ),
            )
        )
        fields += [("i4", s), ("u4", ns)] + [("f8", v) for v in vals]
    data = m.serialize(m.TFMessage(transforms=transforms))
    return _Template.find(data, fields), []


def _joint_template(m: _Messages, n: int) -> _Template:
    """JointState of ``hitch_1..hitch_n``; columns: sec, nsec, β_1..β_n, dβ_1..dβ_n."""
    s, ns = _sentinel_int(0), _sentinel_int(1)
    pos = np.array([_sentinel(j) for j in range(n)])
    vel = np.array([_sentinel(n + j) for j in range(n)])
    msg = m.JointState(
        header=m.Header(stamp=m.Time(sec=s, nanosec=ns), frame_id=""),
        name=[f"hitch_{i}" for i in range(1, n + 1)],
        position=pos,
        velocity=vel,
        effort=np.zeros(0),
    )
    fields = [("i4", s), ("u4", ns)] + [("f8", float(v)) for v in (*pos, *vel)]
    return _Template.find(m.serialize(msg), fields)


def _twist_template(m: _Messages, frame: str) -> _Template:
    """TwistStamped in ``frame``; columns: sec, nsec, linear.x, angular.z."""
    s, ns = _sentinel_int(0), _sentinel_int(1)
    lx, az = _sentinel(0), _sentinel(1)
    msg = m.TwistStamped(
        header=m.Header(stamp=m.Time(sec=s, nanosec=ns), frame_id=frame),
        twist=m.Twist(linear=m.Vector3(x=lx, y=0.0, z=0.0), angular=m.Vector3(x=0.0, y=0.0, z=az)),
    )
    return _Template.find(m.serialize(msg), [("i4", s), ("u4", ns), ("f8", lx), ("f8", az)])


def _sec_nsec(ns: NDArray[np.int64]) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
    return ns // 1_000_000_000, ns % 1_000_000_000


# ----------------------------------------------------------------------------- content


def tf_columns(result: Any) -> tuple[NDArray[np.int64], list[NDArray[Any]]]:
    """The stamps (ns) and the template columns of ``/tf`` (one row per recorded sample)."""
    ns = stamps_ns(result.t)
    sec, nsec = _sec_nsec(ns)
    poses = unit_poses(result)
    cols: list[NDArray[Any]] = []
    for i in range(poses.shape[1]):
        qz, qw = yaw_quaternion(poses[:, i, 2])
        cols += [sec, nsec, poses[:, i, 0], poses[:, i, 1], qz, qw]
    return ns, cols


def _markers(m: _Messages, result: Any, ns: int) -> Any:
    """The MarkerArray: a box per unit (in its frame), the goal, the obstacles."""
    M = m.Marker
    out = []
    colors = [(0.85, 0.33, 0.1)] + [(0.0, 0.45, 0.74)] * (result.vehicle.n)
    for i, fp in enumerate(footprints(result)):
        r, g, b = colors[i]
        out.append(
            m.marker(
                ns,
                unit_frame(i),
                "units",
                i,
                M.CUBE,
                pose=m.pose(fp.center, 0.0, 0.0, z=0.5 * fp.height),
                scale=m.Vector3(x=fp.length, y=fp.width, z=fp.height),
                color=m.ColorRGBA(r=r, g=g, b=b, a=0.8),
                frame_locked=True,
            )
        )
    xg, yg, thg = goal_pose(result)
    size = max(fp.length for fp in footprints(result))
    out.append(
        m.marker(
            ns,
            WORLD,
            "goal",
            0,
            M.ARROW,
            pose=m.pose(xg, yg, thg),
            scale=m.Vector3(x=size, y=0.1 * size, z=0.1 * size),
            color=m.ColorRGBA(r=0.1, g=0.7, b=0.2, a=1.0),
        )
    )
    for j, poly in enumerate(obstacles(result)):
        ring = np.vstack([poly, poly[:1]])
        out.append(
            m.marker(
                ns,
                WORLD,
                "obstacles",
                j,
                M.LINE_STRIP,
                scale=m.Vector3(x=0.02 * size, y=0.0, z=0.0),
                color=m.ColorRGBA(r=0.3, g=0.3, b=0.3, a=1.0),
                points=[m.Point(x=float(x), y=float(y), z=0.0) for x, y in ring],
            )
        )
    return m.MarkerArray(markers=out)


def _path(m: _Messages, poses: FloatArray, ns: int) -> Any:
    return m.Path(
        header=m.header(ns, WORLD),
        poses=[m.PoseStamped(header=m.header(ns, WORLD), pose=m.pose(*p)) for p in poses],
    )


# ----------------------------------------------------------------------------- writer


def write_rosbag(result: Any, path: str | Path, plan: FloatArray | None = None) -> dict[str, int]:
    """Write a run as a ROS 2 bag (MCAP storage) in folder ``path``.

    Parameters
    ----------
    result : Result
        The run (every recorded sample is written; ``record_stride`` decimates).
    path : str or Path
        The bag's folder, which must not exist: it gets ``metadata.yaml`` and
        ``<name>.mcap``, as ``ros2 bag record -o path`` makes.
    plan : ndarray, shape (N, 3), optional
        A planned path of the last trailer (``x, y, θ``) for ``/plan``; default the
        result's own (:func:`ntrailer.io.scene.paths`).

    Returns
    -------
    dict
        The number of messages written on each topic.

    Raises
    ------
    InputError
        Without rosbags (one line saying what to install).
    """
    ts = typestore()
    from rosbags.rosbag2 import StoragePlugin, Writer

    m = _Messages(ts)
    n = result.vehicle.n
    ns_all = stamps_ns(result.t)
    ns_int = ns_all[:-1]  # interval rows: at the start of their interval
    batches: list[tuple[str, NDArray[np.int64], Any]] = []

    tf = _tf_template(m, n + 1)[0]
    _, cols = tf_columns(result)
    batches.append(("/tf", ns_all, tf.rows(cols)))

    sec, nsec = _sec_nsec(ns_all)
    beta = np.asarray(result.joint_angles)
    rates = joint_rates(result)
    if n:
        js = _joint_template(m, n)
        jcols = [sec, nsec, *beta.T, *rates.T]
        batches.append(("/joint_states", ns_all, js.rows(jcols)))
    else:
        msg = m.JointState(
            header=m.header(0, ""),
            name=[],
            position=np.zeros(0),
            velocity=np.zeros(0),
            effort=np.zeros(0),
        )
        batches.append(("/joint_states", ns_all[:1], [m.serialize(msg)]))

    isec, insec = _sec_nsec(ns_int)
    for topic, frame, values in (
        ("/cmd_vel", unit_frame(0), result.tractor_input),
        ("/slip", unit_frame(n), result.slip),
        ("/slip_estimate", unit_frame(n), result.slip_estimate),
    ):
        v = np.asarray(values, dtype=float)  # (ω, u): ROS's linear.x = u, angular.z = ω
        batches.append(
            (topic, ns_int, _twist_template(m, frame).rows([isec, insec, v[:, 1], v[:, 0]]))
        )

    rows = second_rows(result.t)
    batches.append(
        ("/markers", ns_all[rows], [m.serialize(_markers(m, result, int(ns_all[k]))) for k in rows])
    )
    for name, poses in paths(result, plan).items():
        stamps = ns_all[rows]
        batches.append((f"/{name}", stamps, [m.serialize(_path(m, poses, int(s))) for s in stamps]))

    target = Path(path)
    writer = Writer(target, version=9, storage_plugin=StoragePlugin.MCAP)
    try:
        writer.open()
        conns = {
            topic: writer.add_connection(topic, TOPICS[topic], typestore=ts)
            for topic, _, _ in batches
        }
        write = writer.write
        ids = [conns[topic] for topic, _, _ in batches]
        for j, k in time_order([stamps for _, stamps, _ in batches]):
            data = batches[j][2][k]
            write(
                ids[j], int(batches[j][1][k]), data if isinstance(data, bytes) else data.tobytes()
            )
        counts = {topic: len(stamps) for topic, stamps, _ in batches}
    except BaseException:
        try:
            writer.close()
        finally:
            shutil.rmtree(target, ignore_errors=True)
        raise
    writer.close()
    return counts


def stage_bag(staging: Path, name: str, result: Any, plan: FloatArray | None = None) -> None:
    """Write the bag's files straight into a staging folder (:class:`~ntrailer.io.outputs.Outputs`).

    ``rosbags`` names the MCAP file after the bag's folder, so the bag is written in
    ``staging/name`` and its files are moved up into ``staging``.
    """
    inner = staging / name
    write_rosbag(result, inner, plan)
    for f in inner.iterdir():
        f.rename(staging / f.name)
    inner.rmdir()


# ----------------------------------------------------------------------------- command line

BAG_BYTES_PER_SAMPLE = (250, 160, 20)  # fixed, per unit, per joint: measured 957 B at n = 3
MCAP_BYTES_PER_SAMPLE = (120, 50, 10)  # zstd chunks: measured 286 B at n = 3


def output_bytes(n: int, rows: int, kind: str) -> float:
    """About the bytes of a bag (``kind = "bag"``) or an MCAP file (``"mcap"``) of a run.

    For ``rows`` recorded samples of ``n`` trailers, on disk (and, about, in memory
    while it is made).
    """
    fixed, unit, joint = BAG_BYTES_PER_SAMPLE if kind == "bag" else MCAP_BYTES_PER_SAMPLE
    return float(rows) * (fixed + unit * (n + 1) + joint * n)


def check_bag_folder(flag: str, path: str | Path) -> Path:
    """Check ``--rosbag DIR`` before any work: rosbags present, a new folder or an old bag.

    A folder that exists must be empty or hold a bag (``metadata.yaml``), whose files of
    the same names are then replaced.
    """
    from .outputs import check_folder

    typestore(f"{flag}")
    p = Path(path)
    if p.is_dir() and any(p.iterdir()) and not (p / "metadata.yaml").is_file():
        raise InputError(
            f"{flag} {str(path)!r} is a folder holding other files than a bag; give a new folder"
        )
    return check_folder(flag, p)


def check_mcap_library(flag: str) -> None:
    """Refuse ``--mcap`` in one line when the mcap library is missing."""
    try:
        import mcap.writer  # noqa: F401
    except ImportError:
        raise InputError(f"{flag} needs the mcap library: {ROS_EXTRA}") from None

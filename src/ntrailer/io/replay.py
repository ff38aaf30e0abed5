"""Replay a recorded log: the controller and the slip estimator run on its measurements.

``ntrailer replay --bag DIR`` reads a ROS 2 bag (or a ROS 1 bag; ``rosbags``, extra
``ros``) holding the vehicle's measured pose and hitch angles, rebuilds the state
``q = (x_n, y_n, θ_0..θ_n)`` at each sample, and runs :class:`ntrailer.Controller`
sample by sample as if it were deployed on the vehicle: what it would have commanded,
its slip estimate, its phase, and how far that is from the commands in the log. Its
output is a :class:`~ntrailer.io.result.Result` of the usual schema (``plant =
"replay"``) plus a ``"replay"`` entry (``docs/ros.md``).

What is read (defaults: what ``--rosbag`` writes):

- the pose of one unit (``pose_frame``, default the last trailer's ``unit_n``) from a
  ``tf2_msgs/msg/TFMessage`` (the transform whose child is that frame), a
  ``geometry_msgs/msg/PoseStamped``, ``PoseWithCovarianceStamped`` or a
  ``nav_msgs/msg/Odometry``; headings from the quaternion's yaw;
- the hitch angles β_1..β_n from a ``sensor_msgs/msg/JointState`` (by the names
  ``hitch_1..hitch_n`` when it has them, else in order);
- the applied commands from a ``geometry_msgs/msg/TwistStamped`` or ``Twist``
  (``linear.x = u_0``, ``angular.z = ω_0``), optional;
- the true slip from ``/slip`` (``TwistStamped``), optional (zero without).

A log is not a simulation: samples may be missing, late, repeated or not numbers.
Every such sample is reported with its time and never stops the replay: a missing,
duplicate or NaN sample is skipped (the controller is not stepped, its command is
held, as a deployed loop that got no new measurement would); out-of-order stamps are
sorted; a stamp off the sample grid by more than a quarter sample is reported as
irregular and taken at its nearest sample. A log whose joint count is not the
configuration's is refused (:class:`~ntrailer.errors.InputError`).

The messages of one topic share their layout (the same frames and array lengths), so
they are decoded together: the first is decoded by ``rosbags``, and the others are
read as columns of numbers at the offsets it has, after checking that every other
byte is the same (a message that differs is decoded alone).

Why one module, over 800 lines: one task, a log read and replayed sample by sample.
Reading the message kinds, rebuilding the state and reporting every defect of a log
(gaps, duplicates, NaN, order) are most of its code and are used nowhere else; a fifth
of it is documentation.
"""

from __future__ import annotations

import dataclasses
import math
import struct
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..control._offsets import (
    ACC_SIZE,
    ESTIMATOR_NONE,
    M_SIZE,
    P_EST,
    P_OLU,
    P_OLW,
    REC_EST_U,
    REC_EST_W,
    REC_PHASE,
    REC_RAW_U,
    REC_RAW_W,
    REC_SIZE,
    REC_SLIP_U,
    REC_SLIP_W,
    REC_U0,
    REC_U0_WANTED,
    REC_UN,
    REC_W0,
    REC_W0_WANTED,
    REC_WN,
    S_DU,
    S_DW,
    S_PHASE,
    S_PTIME,
    S_RAWU,
    S_RAWW,
    S_UN,
    S_WANTU,
    S_WANTW,
    S_WN,
)
from ..errors import InputError
from .rosbag import _sentinel, _sentinel_int, _Template, typestore

__all__ = ["LogTopics", "MeasuredLog", "Replay", "read_log", "replay"]

FloatArray = NDArray[np.floating[Any]]
Path_ = tuple[Any, ...]

POSE_TYPES = (
    "tf2_msgs/msg/TFMessage",
    "geometry_msgs/msg/PoseStamped",
    "geometry_msgs/msg/PoseWithCovarianceStamped",
    "nav_msgs/msg/Odometry",
)
CMD_TYPES = ("geometry_msgs/msg/TwistStamped", "geometry_msgs/msg/Twist")


@dataclass(frozen=True)
class LogTopics:
    """Where a log keeps the measurements (defaults: what ``--rosbag`` writes).

    Attributes
    ----------
    pose : str
        Topic of the measured pose (:data:`POSE_TYPES`).
    pose_frame : str or None
        The unit whose pose it is, ``unit_<i>``; for a ``TFMessage`` also the child
        frame read. None: ``unit_n``, the last trailer.
    joints : str
        Topic of the hitch angles (``sensor_msgs/msg/JointState``).
    cmd : str
        Topic of the applied tractor command (:data:`CMD_TYPES`); ``""``: none.
    slip : str
        Topic of the true slip (``TwistStamped``), if the log has it; ``""``: none.
    """

    pose: str = "/tf"
    pose_frame: str | None = None
    joints: str = "/joint_states"
    cmd: str = "/cmd_vel"
    slip: str = "/slip"


@dataclass(frozen=True)
class MeasuredLog:
    """The measurements of a log on the sample grid ``t_k = k·dt`` from its first sample.

    Attributes
    ----------
    dt : float
        Sample time (s).
    start_ns : int
        The stamp of sample 0 (ns).
    state : ndarray, shape (K+1, n+3)
        The measured state at each sample (m, m, rad...; headings unwrapped); a
        missing sample's row holds the last one before it.
    present : ndarray of bool, shape (K+1,)
        Whether sample k was measured (a pose and the joint angles, finite).
    command : ndarray, shape (K, 2), or None
        The logged ``(ω_0, u_0)`` of each sample (held from the last logged before it;
        ``(0, 0)`` before the first); None when the log has no commands.
    command_present : ndarray of bool, shape (K,), or None
        Whether sample k has a logged command of its own.
    slip : ndarray, shape (K, 2), or None
        The logged true slip ``(δ_ω, δ_u)``; None without.
    issues : list of dict
        ``{"t": s, "kind": ..., "topic": ..., "detail": ...}`` in time order; kinds
        ``gap``, ``duplicate``, ``out_of_order``, ``nan``, ``irregular``,
        ``no_joints``, ``rate`` (the log's median step is not ``dt``).
    """

    dt: float
    start_ns: int
    state: FloatArray
    present: NDArray[np.bool_]
    command: FloatArray | None = None
    command_present: NDArray[np.bool_] | None = None
    slip: FloatArray | None = None
    issues: list[dict[str, Any]] = field(default_factory=list)

    @property
    def samples(self) -> int:
        """``K``: the samples of the log (its rows minus one)."""
        return len(self.state) - 1


# ----------------------------------------------------------------------------- decoding


def _marked(msg: Any, path: Path_, fields: list[tuple[Path_, str, float | int]]) -> Any:
    """A copy of ``msg`` with a marker value in every number field, recorded in ``fields``."""
    changes: dict[str, Any] = {}
    for f in dataclasses.fields(msg):
        if f.name.startswith("__"):
            continue
        v = getattr(msg, f.name)
        p = (*path, f.name)
        if isinstance(v, bool):
            continue
        if isinstance(v, float):
            s = _sentinel(len(fields))
            fields.append((p, "f8", s))
            changes[f.name] = s
        elif isinstance(v, int) and f.name in ("sec", "nanosec"):
            si = _sentinel_int(len(fields))
            fields.append((p, "i4" if f.name == "sec" else "u4", si))
            changes[f.name] = si
        elif isinstance(v, np.ndarray) and v.dtype == np.float64 and v.ndim == 1:
            arr = np.empty(len(v))
            for j in range(len(v)):
                arr[j] = _sentinel(len(fields))
                fields.append(((*p, j), "f8", float(arr[j])))
            changes[f.name] = arr
        elif isinstance(v, list):
            changes[f.name] = [
                _marked(x, (*p, i), fields) if dataclasses.is_dataclass(x) else x
                for i, x in enumerate(v)
            ]
        elif dataclasses.is_dataclass(v):
            changes[f.name] = _marked(v, p, fields)
    return dataclasses.replace(msg, **changes)


def _get(msg: Any, path: Path_) -> Any:
    for key in path:
        msg = msg[key] if isinstance(key, int) else getattr(msg, key)
    return msg


def decode_columns(
    ts: Any, msgtype: str, raws: Sequence[bytes], paths: Callable[[Any], list[Path_] | None]
) -> tuple[FloatArray, NDArray[np.bool_]]:
    """The numbers at ``paths(msg)`` of every message, shape (M, len(paths)), and which exist.

    ``paths`` maps a decoded message to the paths of the numbers wanted (``None``: the
    message has none of them, e.g. a ``/tf`` message of other frames). Messages of the
    first one's layout are read as columns; the others are decoded one by one.
    """
    count = len(raws)
    first = ts.deserialize_cdr(raws[0], msgtype) if count else None
    want = paths(first) if first is not None else None
    width = len(want) if want is not None else 0
    out = np.full((count, width), np.nan)
    found = np.zeros(count, dtype=bool)
    if first is None or want is None:
        return out, found
    fields: list[tuple[Path_, str, float | int]] = []
    template = bytes(ts.serialize_cdr(_marked(first, (), fields), msgtype))
    where = {p: (kind, value) for p, kind, value in fields}
    tmpl = _Template.find(template, [where[p] for p in want])
    every = _Template.find(template, [(kind, value) for _, kind, value in fields])
    size = len(template)
    same = np.array([len(r) == size for r in raws])
    fast = np.zeros(count, dtype=bool)
    if same.any():
        rows = np.frombuffer(b"".join(r for r, s in zip(raws, same) if s), dtype=np.uint8)
        rows = rows.reshape(-1, size)
        fixed = np.ones(size, dtype=bool)
        for at, kind in zip(every.offsets, every.kinds):
            fixed[at : at + int(kind[1])] = False
        ok = (rows[:, fixed] == np.frombuffer(template, dtype=np.uint8)[fixed]).all(axis=1)
        idx = np.flatnonzero(same)[ok]
        for j, (at, kind) in enumerate(zip(tmpl.offsets, tmpl.kinds)):
            w = int(kind[1])
            cells = np.ascontiguousarray(rows[ok, at : at + w])
            out[idx, j] = cells.view("<" + kind).reshape(-1)
        fast[idx] = True
        found[idx] = True
    for k in np.flatnonzero(~fast).tolist():
        msg = ts.deserialize_cdr(raws[k], msgtype)
        got = paths(msg)
        if got is not None and len(got) == width:
            out[k] = [float(_get(msg, p)) for p in got]
            found[k] = True
    return out, found


def _stamp_paths(header: Path_) -> list[Path_]:
    return [(*header, "stamp", "sec"), (*header, "stamp", "nanosec")]


def _pose_paths(msgtype: str, frame: str) -> Callable[[Any], list[Path_] | None]:
    """Paths of ``sec, nsec, x, y, qx, qy, qz, qw`` in a pose message."""

    def pose_at(base: Path_) -> list[Path_]:
        return [(*base, "position", "x"), (*base, "position", "y")] + [
            (*base, "orientation", c) for c in "xyzw"
        ]

    def tf(msg: Any) -> list[Path_] | None:
        for i, tr in enumerate(msg.transforms):
            if tr.child_frame_id == frame:
                base: Path_ = ("transforms", i)
                return (
                    _stamp_paths((*base, "header"))
                    + [(*base, "transform", "translation", "x")]
                    + [(*base, "transform", "translation", "y")]
                    + [(*base, "transform", "rotation", c) for c in "xyzw"]
                )
        return None

    if msgtype == "tf2_msgs/msg/TFMessage":
        return tf
    if msgtype == "geometry_msgs/msg/PoseStamped":
        return lambda msg: _stamp_paths(("header",)) + pose_at(("pose",))
    return lambda msg: _stamp_paths(("header",)) + pose_at(("pose", "pose"))


def _yaw(q: FloatArray) -> FloatArray:
    """The yaw (rad) of quaternions ``(x, y, z, w)`` (rows), about +z."""
    x, y, z, w = q.T
    return np.arctan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


# ----------------------------------------------------------------------------- reading


MCAP_MAGIC = b"\x89MCAP0\r\n"


def _decompress(kind: str, data: bytes, size: int) -> bytes:
    if kind == "":
        return data
    if kind == "zstd":
        import zstandard

        return bytes(zstandard.ZstdDecompressor().decompress(data, max_output_size=size))
    if kind == "lz4":
        import lz4.frame

        return bytes(lz4.frame.decompress(data))
    raise InputError(f"an MCAP chunk is compressed with {kind!r}, which this reader does not know")


def scan_mcap(
    path: Path, topics: Sequence[str], data: bytes | None = None
) -> dict[str, tuple[list[bytes], list[int]]]:
    """The messages of ``topics`` in an MCAP file: ``{topic: ([data], [log time ns])}``.

    A small reader of the MCAP records (channels, messages, chunks) that reads only
    what a replay needs, about 20 times faster than a general reader; messages of
    each topic in log-time order (stable).
    """
    if data is None:
        data = path.read_bytes()
    if not data.startswith(MCAP_MAGIC):
        raise InputError(f"{str(path)!r} is not an MCAP file")
    wanted = set(topics)
    channels: dict[int, str] = {}
    found: dict[str, tuple[list[bytes], list[int]]] = {}
    u16, u32, u64 = struct.Struct("<H"), struct.Struct("<I"), struct.Struct("<Q")

    def walk(buf: bytes, pos: int, end: int) -> None:
        view = memoryview(buf)
        while pos + 9 <= end:
            op = buf[pos]
            (length,) = u64.unpack_from(buf, pos + 1)
            body = pos + 9
            pos = body + length
            if op == 0x05:  # message
                topic = channels.get(u16.unpack_from(buf, body)[0])
                if topic is not None:
                    entry = found[topic]
                    entry[0].append(bytes(view[body + 22 : pos]))
                    entry[1].append(u64.unpack_from(buf, body + 6)[0])
            elif op == 0x04:  # channel
                (cid,) = u16.unpack_from(buf, body)
                (n,) = u32.unpack_from(buf, body + 4)
                topic = bytes(view[body + 8 : body + 8 + n]).decode()
                if topic in wanted:
                    channels[cid] = topic
                    found.setdefault(topic, ([], []))
            elif op == 0x06:  # chunk
                (size,) = u64.unpack_from(buf, body + 16)
                (n,) = u32.unpack_from(buf, body + 28)
                kind = bytes(view[body + 32 : body + 32 + n]).decode()
                at = body + 32 + n
                (records,) = u64.unpack_from(buf, at)
                inner = _decompress(kind, bytes(view[at + 8 : at + 8 + records]), size)
                walk(inner, 0, len(inner))
            elif op in (0x02, 0x0F):  # footer, data end: the summary follows
                return

    indexed = _scan_indexed(data, wanted)
    if indexed is not None:
        found = indexed
    else:
        walk(data, len(MCAP_MAGIC), len(data))
    out = {}
    for topic, (raws, stamps) in found.items():
        order = np.argsort(np.asarray(stamps, dtype=np.int64), kind="stable")
        out[topic] = ([raws[i] for i in order], [stamps[i] for i in order])
    return out


def mcap_summary(data: bytes) -> dict[int, tuple[str, str]] | None:
    """``{channel id: (topic, schema name)}`` from an MCAP file's summary (None without)."""
    u16, u32, u64 = struct.Struct("<H"), struct.Struct("<I"), struct.Struct("<Q")
    footer = len(data) - len(MCAP_MAGIC) - 9 - 20
    if footer < len(MCAP_MAGIC) or data[footer] != 0x02:
        return None
    (start,) = u64.unpack_from(data, footer + 9)
    if start == 0:
        return None
    schemas: dict[int, str] = {}
    channels: dict[int, tuple[str, int]] = {}
    pos = start
    while pos + 9 <= footer:
        op = data[pos]
        (length,) = u64.unpack_from(data, pos + 1)
        body = pos + 9
        if op == 0x03:  # schema: id, name, ...
            (sid,) = u16.unpack_from(data, body)
            (n,) = u32.unpack_from(data, body + 2)
            schemas[sid] = data[body + 6 : body + 6 + n].decode()
        elif op == 0x04:  # channel: id, schema id, topic, ...
            cid, sid = u16.unpack_from(data, body)[0], u16.unpack_from(data, body + 2)[0]
            (n,) = u32.unpack_from(data, body + 4)
            channels[cid] = (data[body + 8 : body + 8 + n].decode(), sid)
        pos = body + length
    return {cid: (topic, schemas.get(sid, "")) for cid, (topic, sid) in channels.items()}


def _channels(data: bytes, wanted: set[str]) -> dict[int, str] | None:
    """Channel ids of the wanted topics, from the summary section (None without one)."""
    summary = mcap_summary(data)
    if summary is None:
        return None
    return {cid: topic for cid, (topic, _) in summary.items() if topic in wanted}


def _scan_indexed(data: bytes, wanted: set[str]) -> dict[str, tuple[list[bytes], list[int]]] | None:
    """The wanted messages read through each chunk's message indexes, vectorized.

    The channels come from the summary section, and each chunk's message index records
    give the offsets of its messages in the chunk: their records are gathered with numpy,
    not walked one by one. None when the file has no summary or a chunk has no index
    (:func:`scan_mcap` then walks the records).
    """
    channels = _channels(data, wanted)
    if channels is None:
        return None
    u32, u64 = struct.Struct("<I"), struct.Struct("<Q")
    found: dict[str, tuple[list[bytes], list[int]]] = {t: ([], []) for t in channels.values()}
    pos, end = len(MCAP_MAGIC), len(data)
    chunk: NDArray[np.uint8] | None = None
    indexes = 0
    while pos + 9 <= end:
        op = data[pos]
        (length,) = u64.unpack_from(data, pos + 1)
        body = pos + 9
        pos = body + length
        if op == 0x06:  # chunk: its records, uncompressed
            if chunk is not None and indexes == 0:
                return None
            (size,) = u64.unpack_from(data, body + 16)
            (n,) = u32.unpack_from(data, body + 28)
            kind = data[body + 32 : body + 32 + n].decode()
            at = body + 32 + n
            (records,) = u64.unpack_from(data, at)
            inner = _decompress(kind, data[at + 8 : at + 8 + records], size)
            chunk = np.frombuffer(inner, dtype=np.uint8)
            indexes = 0
        elif op == 0x07 and chunk is not None:  # message index of the chunk before
            indexes += 1
            cid = int.from_bytes(data[body : body + 2], "little")
            topic = channels.get(cid)
            if topic is None:
                continue
            (count,) = u32.unpack_from(data, body + 2)
            pairs = np.frombuffer(data, dtype="<u8", count=count // 8, offset=body + 6)
            times, offs = pairs[0::2].astype(np.int64), pairs[1::2].astype(np.int64)
            if not len(offs):
                continue
            lens = chunk[offs[:, None] + np.arange(1, 9)].copy().view("<u8").reshape(-1)
            sizes = lens.astype(np.int64) - 22  # channel, sequence, log and publish times
            raws, stamps = found[topic]
            for size in np.unique(sizes).tolist():
                pick = np.flatnonzero(sizes == size)
                blob = chunk[(offs[pick] + 31)[:, None] + np.arange(size)].tobytes()
                raws.extend([blob[j : j + size] for j in range(0, len(blob), size)])
                stamps.extend(times[pick].tolist())
        elif op in (0x02, 0x0F):
            break
    if chunk is not None and indexes == 0:
        return None
    return found


def _read_mcap_bag(bag: Path, topics: Sequence[str], ts: Any) -> dict[str, Any] | None:
    """The topics of a bag of one MCAP file whose types the type store has, read directly.

    None for any other bag (another storage, several files, a type of the bag's own, no
    summary): ``rosbags`` then reads its connections and definitions.
    """
    files = sorted(bag.glob("*.mcap")) if bag.is_dir() else []
    if len(files) != 1 or not (bag / "metadata.yaml").is_file():
        return None
    data = files[0].read_bytes()
    summary = mcap_summary(data) if data.startswith(MCAP_MAGIC) else None
    if summary is None:
        return None
    types = {topic: name for topic, name in summary.values() if topic in topics}
    if len(set(types)) != len([1 for t, _ in summary.values() if t in topics]):
        return None  # a topic on two channels
    if any(name not in ts.types for name in types.values()):
        return None
    found = scan_mcap(files[0], list(types), data)
    return {t: (types[t], *found.get(t, ([], []))) for t in types}


def _read_topics(bag: Path, topics: Sequence[str]) -> tuple[Any, dict[str, Any]]:
    """Every message of ``topics``: ``{topic: (msgtype, [raw], [log time ns])}``.

    The connections and the message definitions come from ``rosbags``; the messages of
    an MCAP-stored bag from :func:`scan_mcap`, those of other storage from ``rosbags``.
    """
    ts = typestore("reading a bag")
    from rosbags.highlevel import AnyReader

    if not bag.exists():
        raise InputError(f"--bag {str(bag)!r} does not exist")
    quick = _read_mcap_bag(bag, topics, ts)
    if quick is not None:
        return ts, quick
    try:
        reader = AnyReader([bag], default_typestore=ts)
        reader.open()
    except Exception as exc:  # rosbags raises its own errors for a damaged bag
        raise InputError(f"--bag {str(bag)!r} is not a readable bag: {exc}") from None
    try:
        found: dict[str, Any] = {}
        conns = [c for c in reader.connections if c.topic in topics]
        for c in conns:
            found.setdefault(c.topic, (c.msgtype, [], []))
        files = sorted(bag.glob("*.mcap")) if bag.is_dir() else []
        if files:
            for f in files:
                for topic, (raws, stamps) in scan_mcap(f, list(found)).items():
                    found[topic][1].extend(raws)
                    found[topic][2].extend(stamps)
        else:
            for conn, stamp, raw in reader.messages(connections=conns):
                entry = found[conn.topic]
                entry[1].append(bytes(raw))
                entry[2].append(stamp)
        store = getattr(reader, "typestore", ts)  # with the bag's own definitions
    finally:
        reader.close()
    return store, found


def _grid(
    ns: NDArray[np.int64], start: int, dt: float, topic: str, issues: list[dict[str, Any]]
) -> NDArray[np.int64]:
    """Each stamp's sample index; irregular stamps (> dt/4 off the grid) reported."""
    rel = (ns - start) * 1e-9
    k = np.rint(rel / dt).astype(np.int64)
    off = np.abs(rel - k * dt) > 0.25 * dt
    for j in np.flatnonzero(off)[:1000]:
        issues.append(
            {
                "t": float(rel[j]),
                "kind": "irregular",
                "topic": topic,
                "detail": f"stamp {rel[j] - k[j] * dt:+.3g} s off sample {int(k[j])}",
            }
        )
    return k


def _order(
    ns: NDArray[np.int64], start: int, topic: str, issues: list[dict[str, Any]]
) -> NDArray[np.intp]:
    """The messages sorted by header stamp (stable); late ones reported."""
    late = np.flatnonzero(ns < np.maximum.accumulate(ns))
    for j in late[:1000]:
        issues.append(
            {
                "t": float((ns[j] - start) * 1e-9),
                "kind": "out_of_order",
                "topic": topic,
                "detail": "stamp earlier than a message logged before it",
            }
        )
    return np.argsort(ns, kind="stable")


def _by_sample(
    k: NDArray[np.int64], values: FloatArray, rows: int, topic: str, dt: float, issues: list[Any]
) -> tuple[FloatArray, NDArray[np.bool_]]:
    """One row per sample (the first message of each); later duplicates reported."""
    out = np.full((rows, values.shape[1]), np.nan)
    have = np.zeros(rows, dtype=bool)
    inside = np.flatnonzero((k >= 0) & (k < rows))
    _, first = np.unique(k[inside], return_index=True)
    keep = inside[first]
    out[k[keep]] = values[keep]
    have[k[keep]] = True
    again = np.setdiff1d(inside, keep)
    for j in again[:1000]:
        s = int(k[j])
        issues.append(
            {"t": s * dt, "kind": "duplicate", "topic": topic, "detail": f"sample {s} again"}
        )
    return out, have


def _runs(mask: NDArray[np.bool_]) -> list[tuple[int, int]]:
    """``(start, length)`` of each run of True in ``mask``."""
    d = np.diff(np.r_[0, mask.astype(np.int8), 0])
    starts, ends = np.flatnonzero(d == 1), np.flatnonzero(d == -1)
    return list(zip(starts.tolist(), (ends - starts).tolist()))


def _joint_order(msg: Any, n: int, topic: str) -> list[int]:
    names = list(msg.name)
    count = len(msg.position)
    if count != n:
        shown = ", ".join(names) if names else f"{count} unnamed"
        raise InputError(
            f"the log's {topic} has {count} joints ({shown}); the configuration has "
            f"n = {n} trailers (--trailers)"
        )
    wanted = [f"hitch_{i}" for i in range(1, n + 1)]
    if sorted(names) == sorted(wanted):
        return [names.index(w) for w in wanted]
    return list(range(n))


def read_log(
    bag: str | Path, config: Any, topics: LogTopics = LogTopics(), duration: float | None = None
) -> MeasuredLog:
    """Read the measurements of a bag onto the sample grid of ``config.dt``.

    Parameters
    ----------
    bag : str or Path
        A ROS 2 bag folder (MCAP or SQLite storage) or a ROS 1 ``.bag``.
    config : RunConfig
        Its vehicle (``n``, the lengths, for a pose of another unit than the last) and
        ``dt``.
    topics : LogTopics
    duration : float, optional
        Replay at most this long (s) from the log's first sample.

    Returns
    -------
    MeasuredLog

    Raises
    ------
    InputError
        A missing or unreadable bag, a missing topic, a message type that is not
        supported, no sample with both a pose and the joint angles, or a joint count
        that is not ``n``.
    """
    veh = config.vehicle
    n, dt = veh.n, float(config.dt)
    frame = topics.pose_frame or f"unit_{n}"
    if not (frame.startswith("unit_") and frame[5:].isdigit() and int(frame[5:]) <= n):
        raise InputError(f"pose frame {frame!r} must be unit_0 ... unit_{n}")
    unit = int(frame[5:])
    names = [topics.pose, topics.joints, topics.cmd, topics.slip]
    ts, found = _read_topics(Path(bag), [t for t in names if t])
    for topic, what in ((topics.pose, "pose"), (topics.joints, "joint angles")):
        if topic not in found:
            have = ", ".join(sorted(found)) or "none of the topics asked for"
            raise InputError(f"the bag has no {what} topic {topic!r} (it has: {have})")
    issues: list[dict[str, Any]] = []

    ptype, praws, _ = found[topics.pose]
    if ptype not in POSE_TYPES:
        raise InputError(f"pose topic {topics.pose!r} is a {ptype}; supported: {POSE_TYPES}")
    pose, pok = decode_columns(ts, ptype, praws, _pose_paths(ptype, frame))
    pose = pose[pok]
    if not len(pose):
        raise InputError(f"the bag's {topics.pose!r} has no pose of frame {frame!r}")
    jtype, jraws, _ = found[topics.joints]
    if jtype != "sensor_msgs/msg/JointState":
        raise InputError(
            f"joint topic {topics.joints!r} is a {jtype}, not sensor_msgs/msg/JointState"
        )
    first = ts.deserialize_cdr(jraws[0], jtype)
    order = _joint_order(first, n, topics.joints)

    def joint_paths(msg: Any) -> list[Path_] | None:
        if len(msg.position) != n:
            return None
        return _stamp_paths(("header",)) + [("position", j) for j in order]

    joints, jok = decode_columns(ts, jtype, jraws, joint_paths)
    if (~jok).any():
        t_bad = int(np.flatnonzero(~jok)[0])
        issues.append(
            {
                "t": None,
                "kind": "no_joints",
                "topic": topics.joints,
                "detail": f"{int((~jok).sum())} messages without {n} joints (first: #{t_bad})",
            }
        )
    joints = joints[jok]

    pns = pose[:, 0].astype(np.int64) * 1_000_000_000 + pose[:, 1].astype(np.int64)
    jns = joints[:, 0].astype(np.int64) * 1_000_000_000 + joints[:, 1].astype(np.int64)
    start = int(min(pns.min(), jns.min()))
    # the first sample is the first stamp with both a finite pose and finite joint angles
    fin_p = np.isfinite(pose[:, 2:]).all(axis=1)
    fin_j = np.isfinite(joints[:, 2:]).all(axis=1)
    common = np.intersect1d(pns[fin_p], jns[fin_j])
    if not len(common):
        raise InputError(
            f"no stamp of the bag has both a finite pose ({topics.pose}) and finite joint "
            f"angles ({topics.joints}) to start from"
        )
    start = int(common[0])
    last = int(max(pns.max(), jns.max()))
    rows = int(round((last - start) * 1e-9 / dt)) + 1
    if duration is not None:
        rows = min(rows, int(math.ceil(duration / dt - 1e-9)) + 1)

    steps = np.diff(np.unique(pns[pns >= start])).astype(float) * 1e-9
    step = float(np.median(steps)) if len(steps) else dt
    if abs(step - dt) > 0.01 * dt:
        issues.append(
            {
                "t": 0.0,
                "kind": "rate",
                "topic": topics.pose,
                "detail": f"the log is sampled every {step:.6g} s (median), "
                f"the controller every dt = {dt:g} s; give --dt to match",
            }
        )
    po = _order(pns, start, topics.pose, issues)
    jo = _order(jns, start, topics.joints, issues)
    pk = _grid(pns[po], start, dt, topics.pose, issues)
    jk = _grid(jns[jo], start, dt, topics.joints, issues)
    xy = np.column_stack([pose[po][:, 2:4], _yaw(pose[po][:, 4:8])])
    P, have_p = _by_sample(pk, xy, rows, topics.pose, dt, issues)
    B, have_j = _by_sample(jk, joints[jo][:, 2:], rows, topics.joints, dt, issues)
    nan_p = have_p & ~np.isfinite(P).all(axis=1)
    nan_j = have_j & ~np.isfinite(B).all(axis=1)
    for s in np.flatnonzero(nan_p | nan_j)[:1000]:
        which = [t for t, bad in ((topics.pose, nan_p[s]), (topics.joints, nan_j[s])) if bad]
        issues.append(
            {"t": s * dt, "kind": "nan", "topic": ", ".join(which), "detail": "not a number"}
        )
    present = have_p & have_j & ~nan_p & ~nan_j
    for s, length in _runs(~present):
        missing = [t for t, h in ((topics.pose, have_p), (topics.joints, have_j)) if not h[s]]
        issues.append(
            {
                "t": s * dt,
                "kind": "gap",
                "topic": ", ".join(missing) or "(not a number)",
                "detail": f"{length} sample{'s' if length > 1 else ''} "
                f"({length * dt:.6g} s) without a measurement",
            }
        )
    state = _states(P, B, present, veh, unit)

    command = command_present = slip = None
    if topics.cmd and topics.cmd in found:
        command, command_present = _twists(
            ts, found[topics.cmd], start, dt, rows - 1, issues, topics.cmd
        )
    if topics.slip and topics.slip in found:
        slip, _ = _twists(ts, found[topics.slip], start, dt, rows - 1, issues, topics.slip)
    issues.sort(key=lambda d: (d["t"] is None, d["t"] or 0.0))
    return MeasuredLog(dt, start, state, present, command, command_present, slip, issues)


def _states(
    P: FloatArray, B: FloatArray, present: NDArray[np.bool_], veh: Any, unit: int
) -> FloatArray:
    """``q`` at each sample from one unit's pose and the joint angles (held over gaps)."""
    rows, n = len(P), veh.n
    q = np.empty((rows, n + 3))
    idx = np.maximum.accumulate(np.where(present, np.arange(rows), 0))
    P, B = P[idx], B[idx]
    yaw = np.unwrap(P[:, 2])
    th = np.empty((rows, n + 1))
    th[:, unit] = yaw
    for i in range(unit, 0, -1):  # θ_{i-1} = θ_i + β_i
        th[:, i - 1] = th[:, i] + B[:, i - 1]
    for i in range(unit + 1, n + 1):  # θ_i = θ_{i-1} - β_i
        th[:, i] = th[:, i - 1] - B[:, i - 1]
    x, y = P[:, 0].copy(), P[:, 1].copy()
    for i in range(unit + 1, n + 1):  # P_i = P_{i-1} - Lh_i e(θ_{i-1}) - L_i e(θ_i)
        lh, ell = veh.Lh[i - 1], veh.L[i - 1]
        x -= lh * np.cos(th[:, i - 1]) + ell * np.cos(th[:, i])
        y -= lh * np.sin(th[:, i - 1]) + ell * np.sin(th[:, i])
    q[:, 0], q[:, 1], q[:, 2:] = x, y, th
    return q


def _twists(
    ts: Any, entry: Any, start: int, dt: float, rows: int, issues: list[Any], topic: str
) -> tuple[FloatArray, NDArray[np.bool_]]:
    """``(ω, u)`` per sample from a TwistStamped (header stamps) or Twist (log times)."""
    msgtype, raws, log_ns = entry
    if msgtype not in CMD_TYPES:
        raise InputError(f"command topic {topic!r} is a {msgtype}; supported: {CMD_TYPES}")
    stamped = msgtype == CMD_TYPES[0]
    base: Path_ = ("twist",) if stamped else ()
    want = [(*base, "angular", "z"), (*base, "linear", "x")]
    values, ok = decode_columns(
        ts, msgtype, raws, lambda m: (_stamp_paths(("header",)) if stamped else []) + want
    )
    if stamped:
        ns = values[:, 0].astype(np.int64) * 1_000_000_000 + values[:, 1].astype(np.int64)
        values = values[:, 2:]
    else:
        ns = np.asarray(log_ns, dtype=np.int64)
    order = _order(ns, start, topic, issues)
    k = _grid(ns[order], start, dt, topic, issues)
    per, have = _by_sample(k, values[order], rows, topic, dt, issues)
    good = have & np.isfinite(per).all(axis=1)
    early = values[order][k < 0]
    early = early[np.isfinite(early).all(axis=1)]
    last = early[-1] if len(early) else np.zeros(2)
    idx = np.maximum.accumulate(np.where(good, np.arange(rows), -1))
    held = np.where((idx >= 0)[:, None], per[np.maximum(idx, 0)], last)
    return held, have


# ----------------------------------------------------------------------------- replay


@dataclass(frozen=True)
class Replay:
    """What :func:`replay` gives: the result of the replayed log, and the comparison.

    Attributes
    ----------
    result : Result
        ``t``, ``state`` (the measurements), ``tractor_input`` (what the controller
        would have commanded, held over missing samples), ``slip`` (the logged slip, or
        zeros), ``slip_estimate``, ``phases``, ``summary``; ``plant = "replay"``.
    log : MeasuredLog
    report : dict
        The ``"replay"`` entry of the JSON: the topics, the applied input used, the
        samples replayed and skipped, the issues, and the difference from the logged
        commands.
    """

    result: Any
    log: MeasuredLog
    report: dict[str, Any]

    def to_dict(self) -> dict[str, Any]:
        """The result's JSON form with the ``"replay"`` entry."""
        data = self.result.to_dict()
        data["replay"] = self.report
        return data


def replay(
    config: Any, log: MeasuredLog, applied: str = "logged", topics: LogTopics = LogTopics()
) -> Replay:
    """Run :class:`ntrailer.Controller` on a log's measurements, sample by sample.

    Parameters
    ----------
    config : RunConfig
        The controller's configuration (its ``initial`` and ``duration`` are the
        log's: they are replaced).
    log : MeasuredLog
        From :func:`read_log`.
    applied : {"logged", "commanded"}
        What the tractor held over the previous sample, fed to the rate limits and
        the ``model`` estimator: the logged command (what the vehicle did; the
        default when the log has commands) or the controller's own previous command.
    topics : LogTopics
        Recorded in the report.

    Returns
    -------
    Replay
    """
    from ..control.controller import (
        Controller,
    )
    from ..engine import metrics as mt
    from ..engine.simulate import _result
    from ._replay import replay_loop

    if applied not in ("logged", "commanded"):
        raise InputError(f"applied = {applied!r} must be 'logged' or 'commanded'")
    use_log = applied == "logged" and log.command is not None
    K, dt = log.samples, log.dt
    if K < 1:
        raise InputError("the log has one sample; a replay needs at least 2")
    q0 = log.state[0]
    config = config.replace(initial=tuple(float(v) for v in q0), duration=K * dt)
    ctrl = Controller(config)
    ctrl.reset(q0)
    # Controller.step's compiled step, in one compiled loop over the samples
    # (ntrailer.io._replay); the measurements were checked as arrays when read
    S, W, cp = ctrl._S, ctrl._W, ctrl.params
    P, G, T = cp.P, cp.G, cp.T
    if callable(config.open_loop):
        raise InputError("a replay cannot run a callable open loop; give --open-loop W0,U0")
    olw, olu = float(P[P_OLW]), float(P[P_OLU])
    no_estimator = bool(P[P_EST] == ESTIMATOR_NONE)
    n = config.vehicle.n
    acc = np.empty(ACC_SIZE)
    offsets, max_beta = np.empty(n), np.empty(n)
    mt.start(acc, max_beta, offsets, q0)
    target = config.target
    goal = np.array([*target, math.cos(target[2]), math.sin(target[2])])
    beta_max = np.array(config.beta_max, dtype=float).reshape(n)
    logged = log.command
    slip = log.slip if log.slip is not None else np.zeros((K, 2))
    # the applied input of each step: the logged command of the sample before (or, with
    # applied = "commanded", the controller's own last command, inside the loop)
    held = np.zeros((K, 2))
    if use_log:
        assert logged is not None
        held[1:] = logged[:-1]
    snap = np.zeros((K, len(S)))  # the controller's state after each step
    outs = np.zeros((K, 2))
    states = np.ascontiguousarray(log.state, dtype=np.float64)
    stepped = int(
        replay_loop(
            P,
            G,
            S,
            W,
            T,
            states,
            log.present,
            held,
            use_log,
            olw,
            olu,
            dt,
            no_estimator,
            acc,
            max_beta,
            offsets,
            goal,
            beta_max,
            snap,
            outs,
        )
    )
    rec = np.zeros((K, REC_SIZE))
    rec[:, [REC_W0, REC_U0]] = outs
    cols = (S_WANTW, S_WANTU, S_WN, S_UN)
    rec[:, [REC_W0_WANTED, REC_U0_WANTED, REC_WN, REC_UN]] = snap[:, cols]
    rec[:, [REC_SLIP_W, REC_SLIP_U]] = slip
    estimates = [REC_RAW_W, REC_RAW_U, REC_EST_W, REC_EST_U, REC_PHASE]
    rec[:, estimates] = snap[:, (S_RAWW, S_RAWU, S_DW, S_DU, S_PHASE)]
    row = np.empty(M_SIZE)
    mt.finish(acc, states[K], goal, dt, S[S_PTIME], row)
    summary = mt.summary(row, max_beta, mt.final_joint_angles(q0, states[K]))
    result = _result(config, np.arange(K + 1), states, rec, None, summary, "replay", 1)
    report: dict[str, Any] = {
        "topics": dataclasses.asdict(topics),
        "applied": "logged" if use_log else "commanded",
        "start_stamp_ns": log.start_ns,
        "samples": K,
        "stepped": stepped,
        "skipped": K - stepped,
        "issues": log.issues,
        "issue_counts": _counts(log.issues),
    }
    if logged is not None:
        diff = rec[:, 0:2] - logged
        own = log.command_present if log.command_present is not None else np.ones(K, bool)
        both = own & log.present[:K]
        d = diff[both]
        report["logged_tractor_input"] = logged.tolist()
        report["command_difference"] = {
            "compared": int(both.sum()),
            "max_abs_w0": float(np.abs(d[:, 0]).max()) if len(d) else 0.0,
            "max_abs_u0": float(np.abs(d[:, 1]).max()) if len(d) else 0.0,
            "rms_w0": float(np.sqrt(np.mean(d[:, 0] ** 2))) if len(d) else 0.0,
            "rms_u0": float(np.sqrt(np.mean(d[:, 1] ** 2))) if len(d) else 0.0,
        }
    return Replay(result, log, report)


def _counts(issues: list[dict[str, Any]]) -> dict[str, int]:
    out: dict[str, int] = {}
    for d in issues:
        out[d["kind"]] = out.get(d["kind"], 0) + 1
    return out

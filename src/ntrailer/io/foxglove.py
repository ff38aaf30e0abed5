"""A run as an MCAP file of Foxglove's own message schemas (JSON), viewable with no ROS.

Foxglove's 3D panel recognises the schema names ``foxglove.FrameTransforms`` and
``foxglove.SceneUpdate`` (encoding ``jsonschema``, messages ``json``), so a file of
this module shows the train moving with no ROS install anywhere. Written with the
``mcap`` library (``pip install 'ntrailer[ros]'``), imported only when used. Topics
(``docs/ros.md``):

- ``/tf`` (``foxglove.FrameTransforms``): ``world`` → ``unit_0..unit_n``, every
  recorded sample;
- ``/scene`` (``foxglove.SceneUpdate``): a cube per unit in its frame (frame-locked),
  the goal as an arrow, the yard's obstacles as line loops, and the paths (strategy
  ``follow``'s path, a planned dock's plan) as line strips; at 1 Hz;
- ``/ntrailer/sample`` (``ntrailer.Sample``, a schema of this package): each interval
  row's tractor input, slip and slip estimate, and each sample's joint angles, for
  Foxglove's Plot panel.

The frames, stamps and units are those of the ROS 2 bag (:mod:`ntrailer.io.rosbag`): REP
103 axes, SI units, stamps the run's time from 0. Each per-sample message is a JSON
text with its numbers written by ``repr`` (exact round trip).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..errors import InputError
from .scene import (
    WORLD,
    footprints,
    goal_pose,
    obstacles,
    paths,
    second_rows,
    stamps_ns,
    time_order,
    unit_frame,
    unit_poses,
    yaw_quaternion,
)

__all__ = ["SCHEMAS", "TOPICS", "write_mcap"]

FloatArray = NDArray[np.floating[Any]]

TOPICS = {
    "/tf": "foxglove.FrameTransforms",
    "/scene": "foxglove.SceneUpdate",
    "/ntrailer/sample": "ntrailer.Sample",
}
"""The topics of a Foxglove MCAP file and their schema names."""

_NUM = {"type": "number"}
_TIME = {
    "type": "object",
    "properties": {"sec": {"type": "integer", "minimum": 0}, "nsec": {"type": "integer"}},
}
_VEC3 = {"type": "object", "properties": {"x": _NUM, "y": _NUM, "z": _NUM}}
_QUAT = {"type": "object", "properties": {"x": _NUM, "y": _NUM, "z": _NUM, "w": _NUM}}
_COLOR = {"type": "object", "properties": {"r": _NUM, "g": _NUM, "b": _NUM, "a": _NUM}}
_POSE = {"type": "object", "properties": {"position": _VEC3, "orientation": _QUAT}}


def _object(**props: Any) -> dict[str, Any]:
    return {"type": "object", "properties": props}


def _array(item: Any) -> dict[str, Any]:
    return {"type": "array", "items": item}


SCHEMAS: dict[str, dict[str, Any]] = {
    "foxglove.FrameTransforms": {
        "title": "foxglove.FrameTransforms",
        **_object(
            transforms=_array(
                _object(
                    timestamp=_TIME,
                    parent_frame_id={"type": "string"},
                    child_frame_id={"type": "string"},
                    translation=_VEC3,
                    rotation=_QUAT,
                )
            )
        ),
    },
    "foxglove.SceneUpdate": {
        "title": "foxglove.SceneUpdate",
        **_object(
            deletions=_array(
                _object(timestamp=_TIME, type={"type": "integer"}, id={"type": "string"})
            ),
            entities=_array(
                _object(
                    timestamp=_TIME,
                    frame_id={"type": "string"},
                    id={"type": "string"},
                    lifetime=_TIME,
                    frame_locked={"type": "boolean"},
                    cubes=_array(_object(pose=_POSE, size=_VEC3, color=_COLOR)),
                    arrows=_array(
                        _object(
                            pose=_POSE,
                            shaft_length=_NUM,
                            shaft_diameter=_NUM,
                            head_length=_NUM,
                            head_diameter=_NUM,
                            color=_COLOR,
                        )
                    ),
                    lines=_array(
                        _object(
                            type={"type": "integer"},
                            pose=_POSE,
                            thickness=_NUM,
                            scale_invariant={"type": "boolean"},
                            points=_array(_VEC3),
                            color=_COLOR,
                        )
                    ),
                )
            ),
        ),
    },
    "ntrailer.Sample": {
        "title": "ntrailer.Sample",
        "description": "One sample of an ntrailer run (rad, rad/s, m/s; velocity pairs omega, u)",
        **_object(
            timestamp=_TIME,
            t=_NUM,
            beta=_array(_NUM),
            tractor_input=_array(_NUM),
            slip=_array(_NUM),
            slip_estimate=_array(_NUM),
        ),
    },
}
"""The JSON schemas written into the file, by name (Foxglove's fields that are used)."""


def _mcap_writer() -> Any:
    try:
        from mcap.writer import CompressionType, Writer
    except ImportError:
        raise InputError("--mcap needs the mcap library: pip install 'ntrailer[ros]'") from None
    return Writer, CompressionType


def _time(ns: int) -> dict[str, int]:
    sec, nsec = divmod(int(ns), 1_000_000_000)
    return {"sec": sec, "nsec": nsec}


def _pose(x: float, y: float, yaw: float, z: float = 0.0) -> dict[str, Any]:
    qz, qw = yaw_quaternion(np.array(yaw))
    return {
        "position": {"x": float(x), "y": float(y), "z": float(z)},
        "orientation": {"x": 0.0, "y": 0.0, "z": float(qz), "w": float(qw)},
    }


def _color(r: float, g: float, b: float, a: float = 1.0) -> dict[str, float]:
    return {"r": r, "g": g, "b": b, "a": a}


def scene_update(result: Any, ns: int, plan: FloatArray | None = None) -> dict[str, Any]:
    """The ``/scene`` message at stamp ``ns``: unit cubes, the goal, obstacles, paths."""
    stamp = _time(ns)
    zero = {"sec": 0, "nsec": 0}
    fps = footprints(result)
    entities: list[dict[str, Any]] = []
    for i, fp in enumerate(fps):
        color = _color(0.85, 0.33, 0.1, 0.8) if i == 0 else _color(0.0, 0.45, 0.74, 0.8)
        entities.append(
            {
                "timestamp": stamp,
                "frame_id": unit_frame(i),
                "id": f"unit_{i}",
                "lifetime": zero,
                "frame_locked": True,
                "cubes": [
                    {
                        "pose": _pose(fp.center, 0.0, 0.0, 0.5 * fp.height),
                        "size": {"x": fp.length, "y": fp.width, "z": fp.height},
                        "color": color,
                    }
                ],
            }
        )
    size = max(fp.length for fp in fps)
    xg, yg, thg = goal_pose(result)
    entities.append(
        {
            "timestamp": stamp,
            "frame_id": WORLD,
            "id": "goal",
            "lifetime": zero,
            "frame_locked": False,
            "arrows": [
                {
                    "pose": _pose(xg, yg, thg),
                    "shaft_length": 0.7 * size,
                    "shaft_diameter": 0.05 * size,
                    "head_length": 0.3 * size,
                    "head_diameter": 0.15 * size,
                    "color": _color(0.1, 0.7, 0.2),
                }
            ],
        }
    )
    lines = []
    for poly in obstacles(result):
        lines.append((1, poly, _color(0.3, 0.3, 0.3)))  # LINE_LOOP
    colors = {"path": _color(0.5, 0.5, 0.5), "plan": _color(0.6, 0.2, 0.8)}
    for name, poses in paths(result, plan).items():
        lines.append((0, poses[:, :2], colors[name]))  # LINE_STRIP
    for j, (kind, pts, color) in enumerate(lines):
        entities.append(
            {
                "timestamp": stamp,
                "frame_id": WORLD,
                "id": f"line_{j}",
                "lifetime": zero,
                "frame_locked": False,
                "lines": [
                    {
                        "type": kind,
                        "pose": _pose(0.0, 0.0, 0.0),
                        "thickness": 0.02 * size,
                        "scale_invariant": False,
                        "points": [{"x": float(x), "y": float(y), "z": 0.0} for x, y in pts],
                        "color": color,
                    }
                ],
            }
        )
    return {"deletions": [], "entities": entities}


def _tf_texts(result: Any) -> list[str]:
    """Every ``/tf`` message as JSON text (numbers by ``repr``: exact)."""
    ns = stamps_ns(result.t)
    poses = unit_poses(result)
    units = poses.shape[1]
    parts = []
    for i in range(units):
        parts.append(
            '{"timestamp": {"sec": %d, "nsec": %d}, "parent_frame_id": "' + WORLD + '", '
            '"child_frame_id": "' + unit_frame(i) + '", '
            '"translation": {"x": %r, "y": %r, "z": 0.0}, '
            '"rotation": {"x": 0.0, "y": 0.0, "z": %r, "w": %r}}'
        )
    fmt = '{"transforms": [' + ", ".join(parts) + "]}"
    sec, nsec = ns // 1_000_000_000, ns % 1_000_000_000
    cols: list[Any] = []
    for i in range(units):
        qz, qw = yaw_quaternion(poses[:, i, 2])
        cols += [sec, nsec, poses[:, i, 0], poses[:, i, 1], qz, qw]
    rows = zip(*(np.asarray(c).tolist() for c in cols))
    return [fmt % row for row in rows]


def _sample_texts(result: Any) -> list[str]:
    """Every ``/ntrailer/sample`` message (one per interval row) as JSON text."""
    ns = stamps_ns(result.t)[:-1]
    t = np.asarray(result.t)[:-1]
    beta = np.asarray(result.joint_angles)[:-1]
    n = beta.shape[1]
    b = ", ".join(["%r"] * n)
    fmt = (
        '{"timestamp": {"sec": %d, "nsec": %d}, "t": %r, "beta": [' + b + "], "
        '"tractor_input": [%r, %r], "slip": [%r, %r], "slip_estimate": [%r, %r]}'
    )
    cols: list[Any] = [ns // 1_000_000_000, ns % 1_000_000_000, t, *beta.T]
    for arr in (result.tractor_input, result.slip, result.slip_estimate):
        a = np.asarray(arr)
        cols += [a[:, 0], a[:, 1]]
    rows = zip(*(np.asarray(c).tolist() for c in cols))
    return [fmt % row for row in rows]


def write_mcap(result: Any, path: str | Path, plan: FloatArray | None = None) -> dict[str, int]:
    """Write a run as an MCAP file of Foxglove's JSON schemas (zstd-compressed chunks).

    Parameters
    ----------
    result : Result
        The run (every recorded sample is written; ``record_stride`` decimates).
    path : str or Path
        The ``.mcap`` file.
    plan : ndarray, shape (N, 3), optional
        A planned path of the last trailer (``x, y, θ``), drawn in ``/scene``.

    Returns
    -------
    dict
        The number of messages written on each topic.

    Raises
    ------
    InputError
        Without the mcap library (one line saying what to install).
    """
    Writer, CompressionType = _mcap_writer()
    ns_all = stamps_ns(result.t)
    batches: list[tuple[str, list[int], list[str]]] = [
        ("/tf", ns_all.tolist(), _tf_texts(result)),
        ("/ntrailer/sample", ns_all[:-1].tolist(), _sample_texts(result)),
    ]
    rows = second_rows(result.t)
    scene_ns = ns_all[rows].tolist()
    batches.append(
        ("/scene", scene_ns, [json.dumps(scene_update(result, s, plan)) for s in scene_ns])
    )
    with open(path, "wb") as f:
        w = Writer(f, compression=CompressionType.ZSTD)
        w.start(profile="", library="ntrailer")
        channels = {}
        for topic, schema in TOPICS.items():
            sid = w.register_schema(schema, "jsonschema", json.dumps(SCHEMAS[schema]).encode())
            channels[topic] = w.register_channel(topic, "json", sid)
        add = w.add_message
        ids = [channels[topic] for topic, _, _ in batches]
        seq = [0] * len(batches)
        for j, k in time_order([np.asarray(s, dtype=np.int64) for _, s, _ in batches]):
            s = batches[j][1][k]
            add(ids[j], s, batches[j][2][k].encode(), s, seq[j])
            seq[j] += 1
        counts = {topic: len(stamps) for topic, stamps, _ in batches}
        w.finish()
    return counts

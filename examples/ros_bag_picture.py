"""Draw what a ROS 2 bag of ntrailer holds, read back with rosbags (the picture of docs/ros.md).

Run: python examples/ros_bag_picture.py --bag BAG --out ros-bag.png

No ROS and no viewer are needed: every message is read back from the bag with
``rosbags`` and drawn with matplotlib, as a 3D viewer would place it. Left, the scene
in the ``world`` frame: each unit's box (``/markers``, frame-locked to ``unit_i``)
placed by its ``/tf`` transform at six times, the last trailer's path traced by its
transforms, the goal arrow, and ``/path`` or ``/plan`` when the bag has them. Right,
against the messages' stamps: the hitch angles of ``/joint_states``, the tractor
command of ``/cmd_vel``, and ``/slip`` with ``/slip_estimate``.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import numpy as np
from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_typestore

from ntrailer.viz.plot import new_figure, save_figure


def _yaw(q) -> float:
    return math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))


def read(bag: Path) -> dict:
    """Every message of the bag: {topic: [(stamp s, message)]}."""
    out: dict = {}
    ts = get_typestore(Stores.ROS2_HUMBLE)
    with AnyReader([bag], default_typestore=ts) as reader:
        for conn, stamp, raw in reader.messages():
            out.setdefault(conn.topic, []).append(
                (stamp * 1e-9, reader.deserialize(raw, conn.msgtype))
            )
    return out


def draw(msgs: dict, title: str):
    fig = new_figure(11.0, 5.6)
    grid = fig.add_gridspec(3, 2, width_ratios=[1.35, 1.0])
    ax = fig.add_subplot(grid[:, 0])
    boxes = [m for m in msgs["/markers"][0][1].markers if m.ns == "units"]
    goal = next(m for m in msgs["/markers"][0][1].markers if m.ns == "goal")
    tf = msgs["/tf"]
    times = np.array([s for s, _ in tf])
    picks = np.unique(np.searchsorted(times, np.linspace(0, times[-1], 6)))
    shades = np.linspace(0.25, 1.0, len(picks))
    for shade, k in zip(shades, picks):
        for box, tr in zip(boxes, tf[k][1].transforms):
            x0, y0 = tr.transform.translation.x, tr.transform.translation.y
            th = _yaw(tr.transform.rotation)
            c, s = math.cos(th), math.sin(th)
            cx, hx, hy = box.pose.position.x, box.scale.x / 2, box.scale.y / 2
            corners = np.array([[cx + hx, hy], [cx + hx, -hy], [cx - hx, -hy], [cx - hx, hy]])
            world = np.c_[
                x0 + c * corners[:, 0] - s * corners[:, 1],
                y0 + s * corners[:, 0] + c * corners[:, 1],
            ]
            color = (box.color.r, box.color.g, box.color.b)
            ax.fill(world[:, 0], world[:, 1], color=color, alpha=0.55 * shade, lw=0)
            ax.plot(*np.vstack([world, world[:1]]).T, color=color, lw=0.6, alpha=shade)
    last = np.array(
        [
            (m.transforms[-1].transform.translation.x, m.transforms[-1].transform.translation.y)
            for _, m in tf
        ]
    )
    tractor = np.array(
        [
            (m.transforms[0].transform.translation.x, m.transforms[0].transform.translation.y)
            for _, m in tf
        ]
    )
    ax.plot(*last.T, color="C0", lw=1.0, label="unit_n (last trailer), /tf")
    ax.plot(*tractor.T, color="C1", lw=0.8, ls="--", label="unit_0 (tractor), /tf")
    for topic, style in (("/path", "k:"), ("/plan", "m:")):
        if topic in msgs:
            pts = np.array(
                [(p.pose.position.x, p.pose.position.y) for p in msgs[topic][0][1].poses]
            )
            ax.plot(*pts.T, style, lw=1.0, label=topic)
    gx, gy, gth = goal.pose.position.x, goal.pose.position.y, _yaw(goal.pose.orientation)
    ax.annotate(
        "",
        (gx + goal.scale.x * math.cos(gth), gy + goal.scale.x * math.sin(gth)),
        (gx, gy),
        arrowprops={"arrowstyle": "->", "color": "green", "lw": 1.5},
    )
    ax.plot([gx], [gy], "o", color="green", ms=4, label="goal, /markers")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x in world (m)")
    ax.set_ylabel("y in world (m)")
    ax.set_title(title, fontsize=9)
    ax.legend(fontsize=7, loc="best")
    ax.grid(alpha=0.3)
    js = msgs["/joint_states"]
    t = np.array([s for s, _ in js])
    a1 = fig.add_subplot(grid[0, 1])
    beta = np.array([m.position for _, m in js])
    for i in range(beta.shape[1]):
        a1.plot(t, beta[:, i], lw=0.9, label=js[0][1].name[i])
    a1.set_ylabel("β_i (rad)")
    a1.legend(fontsize=7, ncol=3)
    a2 = fig.add_subplot(grid[1, 1], sharex=a1)
    cmd = msgs["/cmd_vel"]
    tc = np.array([s for s, _ in cmd])
    a2.plot(tc, [m.twist.linear.x for _, m in cmd], lw=0.9, label="linear.x = u_0 (m/s)")
    a2.plot(tc, [m.twist.angular.z for _, m in cmd], lw=0.9, label="angular.z = ω_0 (rad/s)")
    a2.set_ylabel("/cmd_vel")
    a2.legend(fontsize=7)
    a3 = fig.add_subplot(grid[2, 1], sharex=a1)
    for topic, ls in (("/slip", "-"), ("/slip_estimate", "--")):
        m = msgs[topic]
        ts_ = np.array([s for s, _ in m])
        a3.plot(
            ts_, [x.twist.linear.x for _, x in m], ls, lw=0.9, label=f"{topic} linear.x = δ_u (m/s)"
        )
        a3.plot(
            ts_,
            [x.twist.angular.z for _, x in m],
            ls,
            lw=0.9,
            label=f"{topic} angular.z = δ_ω (rad/s)",
        )
    a3.set_xlim(0, t[-1])
    a3.set_xlabel("stamp (s)")
    a3.set_ylabel("slip")
    a3.legend(fontsize=6)
    for a in (a1, a2, a3):
        a.grid(alpha=0.3)
    return fig


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--bag", required=True, type=Path)
    ap.add_argument("--out", required=True, type=Path)
    args = ap.parse_args()
    msgs = read(args.bag)
    count = len(msgs["/tf"])
    title = f"{args.bag.name}: {count} /tf messages, boxes at six stamps (read back by rosbags)"
    save_figure(draw(msgs, title), args.out)


if __name__ == "__main__":
    main()

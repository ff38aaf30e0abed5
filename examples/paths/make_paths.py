"""Write the example path files of this folder (README.md describes them).

Each path is traced from the origin with the last trailer's heading 0 (the train
straight along +x, the tractor ahead of it), as pieces of constant curvature
sampled about every centimetre, exactly on the arcs. The files are then read back
with the checks of ``ntrailer.model.path.load_path`` against the paper's train.

    python examples/paths/make_paths.py [FOLDER]    # default: this script's folder
"""

import math
import sys
from pathlib import Path

import numpy as np

from ntrailer import Vehicle
from ntrailer.model.path import load_path, min_follow_radius

STEP = 0.01  # m: the largest spacing of the points


def trace(pieces, heading=math.pi, start=(0.0, 0.0)):
    """Points along pieces ``(length m, curvature 1/m, direction ±1)``.

    ``heading`` (rad) is the direction in which the points advance at the start;
    curvature is signed (positive turns the points' direction counter-clockwise). A
    change of direction between pieces is a cusp: the points then fold back, while
    the last trailer's heading goes on smoothly. Returns the points (N, 2) and the
    direction of each point's segment (N,), the last one repeating the one before.
    """
    x, y = start
    points, dirs = [(x, y)], []
    last = None
    for length, kappa, direction in pieces:
        if last is not None and direction != last:
            heading += math.pi  # a cusp: the points turn back where the trailer stops
        last = direction
        steps = math.ceil(length / STEP - 1e-9)
        for k in range(1, steps + 1):
            s = length * k / steps
            if kappa == 0.0:
                px, py = x + s * math.cos(heading), y + s * math.sin(heading)
            else:
                a = heading + kappa * s
                px = x + (math.sin(a) - math.sin(heading)) / kappa
                py = y - (math.cos(a) - math.cos(heading)) / kappa
            points.append((px, py))
            dirs.append(direction)
        x, y = points[-1]
        heading += kappa * length
    dirs.append(dirs[-1])
    return np.array(points), np.array(dirs)


def paths():
    """The example paths: name -> (points, directions or None for the default)."""
    r = 1.5  # m
    s_curve, _ = trace([(2.0, -1.0 / r, -1), (2.0, 1.0 / r, -1)])
    arc, _ = trace([(0.5 * math.pi * 1.0, 1.0, -1)])
    cusp = trace(
        [
            (0.5, 0.0, -1),
            (0.25 * math.pi * r, -1.0 / r, -1),
            (0.5, 0.0, -1),
            (0.5, 0.0, +1),
            (0.25 * math.pi * r, -1.0 / r, +1),
            (0.5, 0.0, +1),
        ]
    )
    return {"s_curve": (s_curve, None), "arc": (arc, None), "cusp": cusp}


def number(v):
    text = f"{v:.9f}"
    return "0.000000000" if float(text) == 0.0 else text  # no "-0.000000000"


def write(folder, name, points, directions):
    lines = ["x,y" if directions is None else "x,y,direction"]
    for k, (x, y) in enumerate(points):
        row = f"{number(x)},{number(y)}"
        if directions is not None:
            row += f",{int(directions[k]):d}"
        lines.append(row)
    target = Path(folder) / f"{name}.csv"
    target.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return target


def main(folder=None):
    folder = Path(folder) if folder else Path(__file__).resolve().parent
    radius = min_follow_radius(Vehicle())
    for name, (points, directions) in paths().items():
        target = write(folder, name, points, directions)
        path = load_path(target, min_radius=radius)
        print(f"{target.name}: {path!r}, start state {path.start_state(3).round(6).tolist()}")


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else None)

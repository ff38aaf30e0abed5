"""The shipped yards (``src/ntrailer/data/yards/*.toml``): run files with obstacles.

Each yard is a TOML file of run keys (``--config`` reads it): a vehicle with its
limits and footprint, the obstacles, the wall (``bounds``), the ``clearance``, a start
and a goal (``docs/yards.md``). ``ntrailer yards`` lists them with their files, and
``ntrailer yards --plot DIR`` draws each one.
"""

from __future__ import annotations

import tomllib
from pathlib import Path
from typing import Any

from ..errors import InputError
from .run import RunConfig, load_toml

__all__ = ["list_yards", "load_yard", "yard_figure", "yard_path"]


def _yard_files() -> dict[str, Path]:
    from importlib import resources

    folder = Path(str(resources.files("ntrailer") / "data" / "yards"))
    return {p.stem: p for p in sorted(folder.glob("*.toml"))}


def list_yards() -> dict[str, str]:
    """The yards shipped with the package: name -> one-line description."""
    out = {}
    for name, path in _yard_files().items():
        data = tomllib.loads(path.read_text(encoding="utf-8"))
        out[name] = str(data.get("description", ""))
    return out


def yard_path(name: str) -> Path:
    """The TOML file of a shipped yard (for ``--config``).

    Raises
    ------
    InputError
        For an unknown name (the known ones are listed).
    """
    files = _yard_files()
    if name not in files:
        raise InputError(f"unknown yard {name!r}; use one of: {', '.join(files)}")
    return files[name]


def load_yard(name: str) -> RunConfig:
    """The validated run of a shipped yard (its start and goal keep the clearance)."""
    path = yard_path(name)
    return RunConfig.from_mapping(load_toml(path), source=str(path.name))


def yard_figure(name: str) -> Any:
    """A picture of a shipped yard: obstacles, wall, the start and the goal footprints (m)."""
    from ..viz.plot import draw_goal, draw_vehicle, length_scale, new_figure
    from ..viz.yardplot import draw_footprints, draw_yard

    config = load_yard(name)
    yard, fp, veh = config.yard, config.footprint, config.vehicle
    fig = new_figure(9.0, 6.5)
    ax = fig.add_subplot()
    draw_yard(ax, yard, zorder=1.5)
    q0 = tuple(config.initial or ())  # set by now (the default start if none)
    x, y, th = config.target
    goal = (x, y) + (th,) * (veh.n + 2)
    draw_vehicle(ax, q0, veh, color="tab:orange", alpha=0.9)
    draw_footprints(ax, q0, veh, fp, color="tab:red", label="start footprint")
    draw_footprints(ax, goal, veh, fp, color="tab:green", label="goal footprint")
    draw_goal(ax, config.target, 0.6 * length_scale(veh) + 0.05)
    if yard.bounds is not None:
        x0, x1, y0, y1 = yard.bounds
        m = 0.03 * max(x1 - x0, y1 - y0)
        ax.set_xlim(x0 - m, x1 + m)
        ax.set_ylim(y0 - m, y1 + m)
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.grid(True, alpha=0.3)
    ax.set_title(
        f"{name}: n = {veh.n}, clearance {yard.clearance:g} m, "
        f"{len(yard.polygons) + len(yard.circles)} obstacles"
    )
    ax.legend(loc="upper right", fontsize=8)
    return fig

"""Drawing: the articulated vehicle, paths, goal and time histories, from Results.

One module for every picture (``simulate --plot``, ``reproduce``, ``animate``).
It reads :class:`~ntrailer.result.Result` objects and never simulates.
matplotlib is imported only when a function here is called, and only its
object-oriented API is used (no pyplot state): figures render with Agg.
"""

from __future__ import annotations

import io
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from .files import atomic_write
from .result import Result
from .vehicle import Vehicle, positions

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

__all__ = [
    "VehicleShape",
    "draw_goal",
    "draw_vehicle",
    "new_figure",
    "plot_run",
    "run_colors",
    "save_figure",
    "snapshot_indices",
    "vehicle_shape",
]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class VehicleShape:
    """Outlines of the vehicle at one state, all in world coordinates (m).

    Attributes
    ----------
    bodies : ndarray, shape (n+1, 4, 2)
        Rectangle corners of units 0..n.
    wheels : ndarray, shape (n+1, 2, 4, 2)
        Corners of the two wheels on every axle.
    drawbars : ndarray, shape (2n, 2, 2)
        Segments from the body ends to the hitch points.
    hitches : ndarray, shape (n, 2)
    axles : ndarray, shape (n+1, 2)
    """

    bodies: FloatArray
    wheels: FloatArray
    drawbars: FloatArray
    hitches: FloatArray
    axles: FloatArray


def length_scale(vehicle: Vehicle) -> float:
    """A typical unit length (m): the median of ``L_i + |Lh_i|``, or 0.2 m for a lone tractor."""
    if vehicle.n == 0:
        return 0.2
    return float(np.median(np.asarray(vehicle.L) + np.abs(vehicle.Lh)))


def _extents(vehicle: Vehicle) -> tuple[FloatArray, FloatArray, float]:
    """Front and rear extent of every body from its axle (m), and the body width."""
    n, s = vehicle.n, length_scale(vehicle)
    width = 0.32 * s
    front = np.empty(n + 1)
    rear = np.empty(n + 1)
    front[0] = max(0.5 * s, 0.5 * width)
    for i in range(1, n + 1):
        front[i] = max(0.6 * vehicle.L[i - 1], 0.25 * width)
    for i in range(n + 1):
        lh_next = vehicle.Lh[i] if i < n else 0.0
        rear[i] = max(0.75 * lh_next, 0.5 * width) if lh_next > 0 else 0.5 * width
    return front, rear, width


def vehicle_shape(q: Sequence[float] | FloatArray, vehicle: Vehicle) -> VehicleShape:
    """The outlines of the vehicle at state ``q`` (bodies sized from the geometry).

    Each body spans from ``0.6 L_i`` ahead of its axle (the tractor: half a unit
    length) to ``0.75 Lh_{i+1}`` behind it, and is ``0.32`` unit lengths wide;
    drawbars join the body ends to the hitch points.
    """
    q = np.asarray(q, dtype=float)
    axles, hitches = positions(q, vehicle)
    front, rear, width = _extents(vehicle)
    th = q[2:]
    e = np.stack([np.cos(th), np.sin(th)], axis=-1)
    p = np.stack([-np.sin(th), np.cos(th)], axis=-1)
    hw = 0.5 * width
    f = axles + front[:, None] * e
    r = axles - rear[:, None] * e
    bodies = np.stack([f + hw * p, f - hw * p, r - hw * p, r + hw * p], axis=1)
    wl, ww = 0.35 * width, 0.12 * width
    wheels = []
    for side in (1.0, -1.0):
        c = axles + side * hw * p
        wheels.append(
            np.stack(
                [
                    c + 0.5 * wl * e + 0.5 * ww * p,
                    c + 0.5 * wl * e - 0.5 * ww * p,
                    c - 0.5 * wl * e - 0.5 * ww * p,
                    c - 0.5 * wl * e + 0.5 * ww * p,
                ],
                axis=1,
            )
        )
    bars = []
    for i in range(vehicle.n):
        bars.append([r[i], hitches[i]])
        bars.append([hitches[i], f[i + 1]])
    return VehicleShape(
        bodies=bodies,
        wheels=np.stack(wheels, axis=1),
        drawbars=np.array(bars).reshape(-1, 2, 2),
        hitches=hitches,
        axles=axles,
    )


def run_colors(count: int) -> list[Any]:
    """One distinct colour per run (tab10, then tab20, then a continuous map)."""
    from matplotlib import colormaps

    if count <= 10:
        return [colormaps["tab10"](i) for i in range(count)]
    if count <= 20:
        return [colormaps["tab20"](i) for i in range(count)]
    return [colormaps["viridis"](x) for x in np.linspace(0.0, 0.95, count)]


def draw_vehicle(
    ax: Axes,
    q: Sequence[float] | FloatArray,
    vehicle: Vehicle,
    color: Any = "C0",
    alpha: float = 0.8,
    zorder: float = 3.0,
    label: str | None = None,
) -> list[Any]:
    """Draw the vehicle at state ``q`` on ``ax``; return the artists (for animation)."""
    from matplotlib.collections import LineCollection, PolyCollection

    shape = vehicle_shape(q, vehicle)
    face = [color] * len(shape.bodies)
    bodies = PolyCollection(
        list(shape.bodies),
        facecolors=face,
        edgecolors="black",
        linewidths=0.8,
        alpha=alpha,
        zorder=zorder,
        label=label,
    )
    wheels = PolyCollection(
        list(shape.wheels.reshape(-1, 4, 2)),
        facecolors="0.15",
        edgecolors="0.15",
        alpha=alpha,
        zorder=zorder + 0.1,
    )
    bars = LineCollection(
        list(shape.drawbars), colors="black", linewidths=1.2, alpha=alpha, zorder=zorder - 0.1
    )
    artists: list[Any] = [
        ax.add_collection(bodies),
        ax.add_collection(wheels),
        ax.add_collection(bars),
    ]
    if vehicle.n:
        (h,) = ax.plot(
            shape.hitches[:, 0],
            shape.hitches[:, 1],
            "o",
            ms=3.5,
            mfc="white",
            mec="black",
            mew=0.8,
            alpha=alpha,
            zorder=zorder + 0.2,
        )
        artists.append(h)
    return artists


def draw_goal(ax: Axes, goal: Sequence[float], size: float, label: str = "goal") -> None:
    """Mark the goal pose: a cross at the position and an arrow along the heading."""
    x, y, th = (float(v) for v in goal)
    ax.plot(
        [x],
        [y],
        marker="X",
        ms=10,
        color="crimson",
        mec="white",
        zorder=6,
        label=label,
        linestyle="none",
    )
    ax.annotate(
        "",
        xy=(x + size * math.cos(th), y + size * math.sin(th)),
        xytext=(x, y),
        arrowprops={"arrowstyle": "-|>", "color": "crimson", "lw": 1.8},
        zorder=6,
    )


def snapshot_indices(result: Result, count: int = 5) -> list[int]:
    """Samples at equal steps of the last trailer's path length (start and end included)."""
    p = result.state[:, :2]
    s = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(p, axis=0).T))])
    if s[-1] <= 0.0:
        return [0, len(p) - 1]
    idx = np.searchsorted(s, np.linspace(0.0, s[-1], count))
    return sorted({int(min(i, len(p) - 1)) for i in idx})


def new_figure(width: float, height: float, layout: Any = "constrained") -> Figure:
    """A Figure with the Agg canvas, not registered with pyplot (inches; 100 dpi)."""
    from matplotlib.figure import Figure

    return Figure(figsize=(width, height), dpi=100, layout=layout)


def save_figure(fig: Figure, path: str | Path, dpi: int = 100) -> None:
    """Render ``fig`` to PNG in memory and write it atomically."""
    path = Path(path)
    buf = io.BytesIO()
    fig.savefig(buf, format=path.suffix.lstrip(".").lower() or "png", dpi=dpi)
    atomic_write(path, lambda f: f.write(buf.getvalue()), mode="wb")


def _unit_label(i: int, n: int) -> str:
    if i == 0:
        return "tractor (P_0)"
    return f"trailer {i} (P_{i})" + (", controlled" if i == n else "")


def phase_at(result: Result, k: int) -> str:
    """The name of the strategy's phase at sample ``k``."""
    name = result.phases[0]["name"] if result.phases else ""
    for p in result.phases:
        if p["t"] <= result.t[k] + 1e-12:
            name = p["name"]
    return name


def draw_phases(ax: Axes, result: Result, on_path: bool) -> None:
    """Mark every phase switch after the start: on the path, or as a time line."""
    dt = float(result.config["dt"])
    for p in result.phases[1:]:
        k = min(int(round(p["t"] / dt)), len(result.t) - 1)
        if on_path:
            x, y = result.state[k, 0], result.state[k, 1]
            ax.plot([x], [y], marker="D", ms=7, color="black", mfc="gold", zorder=7)
            ax.annotate(
                f"{p['name']} at {p['t']:.2f} s",
                (x, y),
                xytext=(8, -12),
                textcoords="offset points",
                fontsize=8,
            )
        else:
            ax.axvline(p["t"], color="0.3", lw=0.8, ls="--")


def draw_paths(ax: Axes, result: Result, snapshots: int = 5) -> None:
    """Paths of every axle and the vehicle at a few instants, on equal axes in metres."""
    from matplotlib import colormaps

    veh = result.vehicle
    n = veh.n
    axles = result.axles
    cmap = colormaps["viridis"]
    for i in range(n + 1):
        c = cmap(0.85 * i / max(n, 1))
        ax.plot(
            axles[:, i, 0],
            axles[:, i, 1],
            color=c,
            lw=1.8 if i == n else 1.0,
            ls="-" if i in (0, n) else "--",
            label=_unit_label(i, n),
            zorder=4,
        )
    idx = snapshot_indices(result, snapshots)
    for j, k in enumerate(idx):
        a = 0.25 + 0.45 * j / max(len(idx) - 1, 1)
        draw_vehicle(ax, result.state[k], veh, color="tab:orange", alpha=a)
        P = axles[k, 0]
        ax.annotate(
            f"t = {result.t[k]:.2f} s", P, xytext=(6, 6), textcoords="offset points", fontsize=8
        )
    draw_goal(ax, result.goal, 0.6 * length_scale(veh) + 0.05)
    draw_phases(ax, result, on_path=True)
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best", fontsize=8)


def plot_run(result: Result, path: str | Path, snapshots: int = 5) -> None:
    """Write a PNG of one run: paths with the vehicle, errors, ``V`` and joint angles."""
    fig = new_figure(13.0, 7.5)
    grid = fig.add_gridspec(3, 2, width_ratios=[1.6, 1.0])
    ax = fig.add_subplot(grid[:, 0])
    draw_paths(ax, result, snapshots)
    cfg = result.config
    strategy = cfg.get("strategy", "paper")
    ax.set_title(
        f"n = {result.vehicle.n}, strategy {strategy}, slip {cfg['slip']}, "
        f"estimator {cfg['estimator']}"
    )
    t = result.t
    e = result.errors
    a1 = fig.add_subplot(grid[0, 1])
    dist = np.hypot(e[:, 0], e[:, 1])
    a1.semilogy(t, np.maximum(dist, 1e-12), label="distance to goal (m)")
    a1.semilogy(t, np.maximum(np.abs(e[:, 2]), 1e-12), label="|heading error| (rad)")
    a1.axhline(0.01, color="0.5", lw=0.8, ls=":", label="1 cm")
    a1.set_ylim(bottom=1e-4)
    a1.set_ylabel("error")
    a1.legend(fontsize=8)
    a2 = fig.add_subplot(grid[1, 1], sharex=a1)
    V = result.lyapunov
    a2.semilogy(t, np.maximum(V, 1e-300), color="tab:purple")
    a2.set_ylabel("V (eq. 15, 1)")
    a3 = fig.add_subplot(grid[2, 1], sharex=a1)
    beta = result.joint_angles
    for i in range(beta.shape[1]):
        a3.plot(t, beta[:, i], lw=1.0, label=f"beta_{i + 1}")
    for j, b in enumerate(sorted(set(np.atleast_1d(cfg["beta_max"]).tolist()))):
        a3.axhline(b, color="crimson", lw=0.8, ls=":")
        a3.axhline(-b, color="crimson", lw=0.8, ls=":", label="beta_max" if j == 0 else None)
    a3.set_ylabel("joint angle (rad)")
    a3.set_xlabel("t (s)")
    if beta.shape[1]:
        a3.legend(fontsize=8, ncol=2)
    for a in (a1, a2, a3):
        a.grid(True, alpha=0.3)
        draw_phases(a, result, on_path=False)
    save_figure(fig, path)


# --- Figures of `ntrailer reproduce` (the paper's Figs 3-10) ------------------------

VARIANT_STYLE = {
    "nominal": {"color": "black", "ls": "--", "label": "no slip"},
    "none": {"color": "tab:red", "ls": "-", "label": "slip, no estimator"},
    "paper": {"color": "tab:orange", "ls": "-", "label": "slip, paper estimator (eqs. 17-19)"},
    "model": {"color": "tab:green", "ls": "-", "label": "slip, model estimator"},
}


def _start_label(label: str, r: Result) -> str:
    q = r.config["initial"]
    return f"{label}: ({q[0]:.2f}, {q[1]:.2f}) m, θ = {q[-1]:.2f}"


def paths_figure(items: Sequence[tuple[str, Result]], title: str) -> Figure:
    """Paths of several runs (last trailer solid, tractor dashed), the vehicle at start and end."""
    fig = new_figure(10.0, 8.5)
    ax = fig.add_subplot()
    colors = run_colors(len(items))
    for (label, r), c in zip(items, colors):
        ax_ = r.axles
        ax.plot(
            ax_[:, -1, 0], ax_[:, -1, 1], color=c, lw=1.6, label=_start_label(label, r), zorder=4
        )
        ax.plot(ax_[:, 0, 0], ax_[:, 0, 1], color=c, lw=0.8, ls="--", alpha=0.7, zorder=4)
        draw_vehicle(ax, r.state[0], r.vehicle, color=c, alpha=0.55)
        draw_vehicle(ax, r.state[-1], r.vehicle, color=c, alpha=0.35)
    if items:
        draw_goal(ax, items[0][1].goal, 0.25)
    ax.plot([], [], color="0.3", lw=1.6, label="last trailer (controlled) P_n")
    ax.plot([], [], color="0.3", lw=0.8, ls="--", label="tractor P_0")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title(title)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8, loc="center left", bbox_to_anchor=(1.01, 0.5))
    return fig


def error_figure(items: Sequence[tuple[str, Result]], column: int, name: str, title: str) -> Figure:
    """One error of the last trailer against time: the start (linear) and all of it (log-log)."""
    fig = new_figure(12.0, 5.0)
    a1, a2 = fig.subplots(1, 2)
    colors = run_colors(len(items))
    for (label, r), c in zip(items, colors):
        e = r.errors[:, column]
        t = r.t
        keep = t <= 5.0
        a1.plot(t[keep], e[keep], color=c, lw=1.3, label=_start_label(label, r))
        a2.loglog(t[1:], np.maximum(np.abs(e[1:]), 1e-12), color=c, lw=1.1)
    tt = items[0][1].t[1:] if items else np.array([1.0])
    alpha_u = items[0][1].config["gains"][0] if items else 10.0
    a2.loglog(tt, 1.0 / (alpha_u * tt), color="0.4", lw=0.8, ls=":", label="1 / (α_u t)")
    a1.axhline(0.0, color="0.5", lw=0.6)
    a1.set_xlabel("t (s)")
    a1.set_ylabel(f"{name} error of the last trailer (m)")
    a1.set_title("first 5 s")
    a2.set_xlabel("t (s)")
    a2.set_ylabel(f"|{name} error| (m)")
    a2.set_ylim(1e-6, 10.0)
    a2.set_title("whole run, log-log")
    for a in (a1, a2):
        a.grid(True, alpha=0.3, which="both")
    a1.legend(fontsize=7)
    a2.legend(fontsize=8)
    fig.suptitle(title)
    return fig


def inputs_figure(items: Sequence[tuple[str, Result]], title: str, t_max: float = 3.0) -> Figure:
    """The tractor's inputs u_0 and ω_0 against time."""
    fig = new_figure(11.0, 7.0)
    a1, a2 = fig.subplots(2, 1, sharex=True)
    colors = run_colors(len(items))
    for (label, r), c in zip(items, colors):
        t = r.t[:-1]
        keep = t <= t_max
        a1.plot(t[keep], r.tractor_input[keep, 1], color=c, lw=1.1, label=_start_label(label, r))
        a2.plot(t[keep], r.tractor_input[keep, 0], color=c, lw=1.1)
    a1.set_ylabel("u_0 (m/s)")
    a2.set_ylabel("ω_0 (rad/s)")
    a2.set_xlabel("t (s)")
    a1.set_title(f"{title} (first {t_max:g} s; later both decay towards 0)")
    for a in (a1, a2):
        a.grid(True, alpha=0.3)
    a1.legend(fontsize=7, ncol=2)
    return fig


def lyapunov_figure(items: Sequence[tuple[str, Result]], title: str, t_zoom: float = 2.0) -> Figure:
    """V of eq. (15) against time: the first seconds (linear) and the whole run (log)."""
    fig = new_figure(12.0, 5.5)
    a1, a2 = fig.subplots(1, 2)
    colors = run_colors(len(items))
    for (label, r), c in zip(items, colors):
        V = r.lyapunov
        k = r.t <= t_zoom
        a1.plot(r.t[k], V[k], color=c, lw=1.2, label=_start_label(label, r))
        a2.semilogy(r.t, np.maximum(V, 1e-300), color=c, lw=1.2)
    a1.set_ylabel("V = exp(-|x| / (x² + y²))  (dimensionless)")
    a1.set_title(f"first {t_zoom:g} s")
    a1.set_ylim(-0.02, 1.02)
    a2.set_title("whole run, log scale: V never increases")
    for a in (a1, a2):
        a.set_xlabel("t (s)")
        a.grid(True, alpha=0.3)
    a1.legend(fontsize=7)
    fig.suptitle(title)
    return fig


def _by_scenario(jobs: Sequence[Any], results: Sequence[Result]) -> dict[str, dict[str, Result]]:
    groups: dict[str, dict[str, Result]] = {}
    for j, r in zip(jobs, results):
        if j.set == "slip":
            groups.setdefault(j.scenario, {})[j.variant] = r
    return groups


def slip_paths_figure(groups: Mapping[str, Mapping[str, Result]], t_zoom: float = 0.8) -> Figure:
    """Paths with and without slip and estimators: whole runs (top) and the pulse (bottom)."""
    cols = max(len(groups), 1)
    fig = new_figure(6.0 * cols, 11.0)
    axes = np.atleast_2d(fig.subplots(2, cols, squeeze=False))
    for j, (name, runs) in enumerate(groups.items()):
        top, bottom = axes[0, j], axes[1, j]
        for variant, r in runs.items():
            st = VARIANT_STYLE.get(variant, {"color": "C0", "ls": "-", "label": variant})
            p = r.state[:, :2]
            top.plot(p[:, 0], p[:, 1], color=st["color"], ls=st["ls"], lw=1.3, label=st["label"])
            k = r.t <= t_zoom
            bottom.plot(p[k, 0], p[k, 1], color=st["color"], ls=st["ls"], lw=1.5, label=st["label"])
            pulse = (r.slip[:, 0] != 0) | (r.slip[:, 1] != 0)
            if pulse.any():
                idx = np.flatnonzero(pulse)
                bottom.plot(p[idx[[0, -1]], 0], p[idx[[0, -1]], 1], "o", color=st["color"], ms=4)
        any_run = next(iter(runs.values()))
        draw_vehicle(top, any_run.state[0], any_run.vehicle, color="0.7", alpha=0.5)
        draw_goal(top, any_run.goal, 0.2)
        top.set_title(f"{_start_label(name, any_run)}: whole run")
        bottom.set_title(f"{name}: first {t_zoom:g} s (dots: pulse start and end)")
        for a in (top, bottom):
            a.set_aspect("equal", adjustable="datalim")
            a.set_xlabel("x (m)")
            a.set_ylabel("y (m)")
            a.grid(True, alpha=0.3)
        bottom.legend(fontsize=8)
    fig.suptitle("Last trailer's path under the slip pulse of eq. 26, with and without estimators")
    return fig


def slip_errors_figure(groups: Mapping[str, Mapping[str, Result]], t_max: float = 3.0) -> Figure:
    """Deviation from the slip-free run, and slip estimates against the true slip."""
    cols = max(len(groups), 1)
    fig = new_figure(6.0 * cols, 11.0)
    axes = fig.subplots(3, cols, squeeze=False)
    for j, (name, runs) in enumerate(groups.items()):
        nominal = runs.get("nominal")
        a_dev, a_w, a_u = axes[0, j], axes[1, j], axes[2, j]
        for variant, r in runs.items():
            st = VARIANT_STYLE.get(variant, {"color": "C0", "ls": "-", "label": variant})
            if nominal is not None and variant != "nominal":
                d = np.linalg.norm(r.state[:, :2] - nominal.state[:, :2], axis=-1)
                k = r.t <= t_max
                a_dev.semilogy(
                    r.t[k], np.maximum(d[k], 1e-9), color=st["color"], lw=1.3, label=st["label"]
                )
            if variant in ("paper", "model"):
                t = r.t[:-1]
                k = t <= 0.4
                a_w.plot(t[k], r.slip_estimate[k, 0], color=st["color"], lw=1.2, label=st["label"])
                a_u.plot(t[k], r.slip_estimate[k, 1], color=st["color"], lw=1.2, label=st["label"])
        slipped = next((r for v, r in runs.items() if v != "nominal"), None)
        if slipped is not None:
            t = slipped.t[:-1]
            k = t <= 0.4
            a_w.plot(t[k], slipped.slip[k, 0], color="black", lw=0.9, ls=":", label="true slip")
            a_u.plot(t[k], slipped.slip[k, 1], color="black", lw=0.9, ls=":", label="true slip")
        a_dev.set_title(f"{name}: distance from the slip-free path")
        a_dev.set_ylabel("deviation of P_n (m)")
        a_dev.set_xlabel("t (s)")
        a_dev.set_ylim(bottom=1e-7)
        a_w.set_ylabel("δ_ω, estimate (rad/s)")
        a_u.set_ylabel("δ_u, estimate (m/s)")
        a_u.set_xlabel("t (s)")
        for a in (a_dev, a_w, a_u):
            a.grid(True, alpha=0.3, which="both")
            a.legend(fontsize=7)
    fig.suptitle("Slip pulse of eq. 26: error from the slip-free run, and what the estimators see")
    return fig


def reproduce_figures(
    jobs: Sequence[Any], results: Sequence[Result], out: Path, progress: bool = True
) -> list[Path]:
    """Write ``fig3.png`` ... ``fig10.png`` of ``ntrailer reproduce`` into ``out``."""
    from tqdm import tqdm

    pos = [(j.label, r) for j, r in zip(jobs, results) if j.set == "positions"]
    ori = [(j.label, r) for j, r in zip(jobs, results) if j.set == "orientations"]
    groups = _by_scenario(jobs, results)
    makers = {
        "fig3.png": lambda: paths_figure(
            pos,
            "Fig. 3: 3-trailer vehicle from different initial "
            "positions (train straight, heading 0)",
        ),
        "fig4.png": lambda: error_figure(pos, 0, "x", "Fig. 4: x error of the last trailer"),
        "fig5.png": lambda: error_figure(pos, 1, "y", "Fig. 5: y error of the last trailer"),
        "fig6.png": lambda: inputs_figure(pos, "Fig. 6: tractor inputs"),
        "fig7.png": lambda: lyapunov_figure(
            pos, "Fig. 7: Lyapunov function V (eq. 15) along the runs of Fig. 3"
        ),
        "fig8.png": lambda: paths_figure(
            ori, "Fig. 8: different initial positions and orientations"
        ),
        "fig9.png": lambda: slip_paths_figure(groups),
        "fig10.png": lambda: slip_errors_figure(groups),
    }
    written = []
    for name, make in tqdm(makers.items(), desc="drawing", unit="fig", disable=not progress):
        fig = make()
        save_figure(fig, out / name)
        written.append(out / name)
    return written


# --- Region of attraction (ntrailer sweep) ----------------------------------------


def _marker_size(X: FloatArray, Y: FloatArray, panel_width_in: float) -> float:
    """Marker area (pt²) that about tiles the plane (grid spacing, or area per start)."""
    span = max(float(np.ptp(X)), float(np.ptp(Y)), 1e-9)
    points_per_unit = 0.7 * panel_width_in * 72.0 / (1.1 * span)
    ux, uy = np.unique(X), np.unique(Y)
    if len(ux) * len(uy) <= 1.05 * len(X) and len(ux) > 1:
        spacing = span / (max(len(ux), len(uy)) - 1)
    else:
        spacing = span / math.sqrt(max(len(X), 1))
    return float(np.clip((0.9 * spacing * points_per_unit) ** 2, 1.0, 400.0))


def _axis_label(name: str) -> str:
    unit = {
        "x": "m",
        "y": "m",
        "L": "m",
        "Lh": "m",
        "u_max": "m/s",
        "w_max": "rad/s",
        "kz": "rad/s",
        "alpha_u": "1/(m s)",
        "alpha_w": "1/s",
        "slip_scale": "1",
    }
    return f"{name} ({unit.get(name, 'rad')})"


def roa_figure(sweep: Any, table: Mapping[str, np.ndarray], max_panels: int = 12) -> Figure:
    """Start positions coloured by outcome: settling time if clean, else two colours.

    Converged-but-folded runs (some |β_i| past its limit) and failed ones (not
    settled within the duration) each have their own colour. One panel per
    combination of the varied columns other than the two plotted (``x`` and ``y``
    when they vary).
    """
    from matplotlib import colormaps
    from matplotlib.colors import Normalize
    from matplotlib.lines import Line2D

    cols = list(sweep.columns)
    if "x" in cols and "y" in cols:
        ax_cols = ["x", "y"]
    elif len(cols) >= 2:
        ax_cols = cols[:2]
    elif cols:
        ax_cols = [cols[0]]
    else:
        ax_cols = []
    rest = [c for c in cols if c not in ax_cols]
    keys = [tuple(table[c][i] for c in rest) for i in range(len(table["run"]))]
    combos = sorted(set(keys))
    shown = combos[:max_panels]
    ncol = min(len(shown), 3)
    nrow = math.ceil(len(shown) / ncol)
    fig = new_figure(max(9.0, 5.2 * ncol + 1.2), max(7.0, 4.8 * nrow + 1.0))
    axes = np.atleast_1d(fig.subplots(nrow, ncol, squeeze=False)).ravel()
    settle = table["settling_time"]
    norm = Normalize(vmin=0.0, vmax=float(np.nanmax(settle)) if np.isfinite(settle).any() else 1.0)
    cmap = colormaps["viridis"]
    runs = len(table["run"])
    mappable = None
    for ax, combo in zip(axes, shown):
        sel = np.array([k == combo for k in keys])
        X = table[ax_cols[0]][sel] if ax_cols else np.zeros(sel.sum())
        Y = table[ax_cols[1]][sel] if len(ax_cols) > 1 else np.zeros(sel.sum())
        size = _marker_size(X, Y, fig.get_figwidth() / ncol)
        clean = table["clean"][sel]
        folded = table["converged"][sel] & ~clean
        failed = ~table["converged"][sel]
        mappable = ax.scatter(
            X[clean],
            Y[clean],
            c=settle[sel][clean],
            cmap=cmap,
            norm=norm,
            s=size,
            marker="s",
            linewidths=0,
        )
        ax.scatter(X[folded], Y[folded], color="tab:orange", s=size, marker="s", linewidths=0)
        ax.scatter(X[failed], Y[failed], color="tab:red", s=size, marker="x", linewidths=1.0)
        if ax_cols[:2] == ["x", "y"]:
            draw_goal(ax, sweep.base.goal, 0.04 * (np.ptp(X) + np.ptp(Y) + 0.1))
            ax.set_aspect("equal", adjustable="datalim")
        if ax_cols:
            ax.set_xlabel(_axis_label(ax_cols[0]))
        if len(ax_cols) > 1:
            ax.set_ylabel(_axis_label(ax_cols[1]))
        n_sel = int(sel.sum())
        label = ", ".join(f"{c} = {v:g}" for c, v in zip(rest, combo))
        ax.set_title(
            f"{label + ': ' if label else ''}clean {clean.sum() / n_sel:.1%}, "
            f"folded {folded.sum() / n_sel:.1%}, failed {failed.sum() / n_sel:.1%}",
            fontsize=9,
        )
        ax.grid(True, alpha=0.3)
    for ax in axes[len(shown) :]:
        ax.set_visible(False)
    if mappable is not None:
        fig.colorbar(mappable, ax=list(axes[: len(shown)]), label="settling time, clean runs (s)")
    handles = [
        Line2D(
            [], [], marker="s", ls="none", color=cmap(0.5), label="clean: settled, no jackknife"
        ),
        Line2D(
            [],
            [],
            marker="s",
            ls="none",
            color="tab:orange",
            label="settled, but a joint passed beta_max",
        ),
        Line2D([], [], marker="x", ls="none", color="tab:red", label="not settled (1 cm, 1°)"),
    ]
    fig.legend(handles=handles, loc="lower center", ncol=3, fontsize=9, bbox_to_anchor=(0.5, 0.0))
    more = f" (first {max_panels} of {len(combos)} panels)" if len(combos) > max_panels else ""
    fig.suptitle(f"Region of attraction: {runs} runs of {sweep.base.duration:g} s{more}")
    engine = fig.get_layout_engine()
    if engine is not None:
        engine.set(rect=(0, 0.05, 1, 0.95))  # type: ignore[call-arg]
    return fig

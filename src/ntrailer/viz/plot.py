"""Drawing primitives: the articulated vehicle, its paths, the goal, phases, run figures.

Everything here reads :class:`~ntrailer.io.result.Result` objects and never simulates.
Functions draw on an ``Axes`` given to them or return a new ``Figure``; the caller
saves it (:func:`save_figure`) or shows it. The figures of the commands are built
from these in :mod:`ntrailer.viz.figures` (``reproduce``'s gallery, ``sweep``'s region of
attraction); this module imports neither those nor the commands.

matplotlib is imported only when a function here is called. Figures are made with
the object-oriented API on an Agg canvas and are never registered with pyplot, so no
global figure state is created or leaked, whatever ``MPLBACKEND`` says.
"""

from __future__ import annotations

import io
import math
import warnings
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from ..io.files import atomic_write
from ..io.result import Result
from ..model.vehicle import Vehicle, positions

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

__all__ = [
    "OTHER_PHASE_COLOR",
    "PHASE_COLORS",
    "PHASE_LABELS",
    "VehicleShape",
    "draw_goal",
    "draw_patches",
    "draw_paths",
    "draw_phases",
    "draw_vehicle",
    "length_scale",
    "new_figure",
    "phase_at",
    "phase_color",
    "phase_spans",
    "run_colors",
    "run_figure",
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


def body_circles(states: Any, vehicle: Vehicle) -> tuple[FloatArray, FloatArray]:
    """Every drawn body's centre (m, shape (K, n+1, 2)) and the radius of a circle around it.

    The bodies of :func:`vehicle_shape` at each row of ``states``: two snapshots whose
    circles do not meet cannot overlap.
    """
    states = np.atleast_2d(np.asarray(states, dtype=float))
    axles = positions(states, vehicle)[0]
    front, rear, width = _extents(vehicle)
    th = states[:, 2:]
    e = np.stack([np.cos(th), np.sin(th)], axis=-1)
    centres = axles + (0.5 * (front - rear))[None, :, None] * e
    radii = 0.5 * np.hypot(front + rear, width)
    return centres, radii


def snapshots_overlap(a: int, b: int, centres: FloatArray, radii: FloatArray) -> bool:
    """Whether the vehicle drawn at rows ``a`` and ``b`` may overlap (their circles meet)."""
    d = np.linalg.norm(centres[a][:, None, :] - centres[b][None, :, :], axis=-1)
    return bool((d < radii[:, None] + radii[None, :]).any())


def snapshot_indices(result: Result, count: int = 5) -> list[int]:
    """Up to ``count`` samples to draw the vehicle at, none overlapping another.

    The start and the end always; between them, the samples nearest to equal steps of
    the last trailer's path length whose drawn vehicle overlaps none already chosen
    (:func:`snapshots_overlap`), so that a train that moves little for its length is
    drawn fewer times rather than on top of itself.
    """
    p = result.state[:, :2]
    last = len(p) - 1
    s = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(p, axis=0).T))])
    if s[-1] <= 0.0 or count <= 2:
        return sorted({0, last})
    centres, radii = body_circles(result.state, result.vehicle)
    chosen = [0, last]
    for target in np.linspace(0.0, s[-1], count)[1:-1]:
        near = int(min(np.searchsorted(s, target), last))
        # candidates by their distance along the path from the target, nearest first
        for k in sorted(range(1, last), key=lambda k: abs(s[k] - s[near]))[:400]:
            if not any(snapshots_overlap(k, c, centres, radii) for c in chosen):
                chosen.append(k)
                break
    return sorted(chosen)


class TimeLabels:
    """Time labels of the snapshots, placed at draw time so that no two overlap.

    Each label is tried at a few offsets around its point, in order; the first whose
    box (measured by the renderer, after the layout) meets no label already placed
    is kept, and a label that fits nowhere is hidden. Labels given first are placed
    first (the start and the end).
    """

    OFFSETS = ((6, 6), (6, -14), (-62, 6), (-62, -14), (6, 18), (6, -26))

    def __init__(self, ax: Axes) -> None:
        from matplotlib.artist import Artist

        self.ax = ax
        self.texts: list[Any] = []
        labels = self

        class _Placer(Artist):  # drawn first (zorder), before the labels it moves
            def draw(self, renderer: Any) -> None:
                labels.place(renderer)

        placer = _Placer()
        placer.set_zorder(-10)
        ax.add_artist(placer)

    def add(self, text: str, xy: tuple[float, float]) -> None:
        """A label ``text`` at the data point ``xy``."""
        self.texts.append(
            self.ax.annotate(
                text, xy, xytext=self.OFFSETS[0], textcoords="offset points", fontsize=8, zorder=8
            )
        )

    def place(self, renderer: Any) -> None:
        """Choose every label's offset (or hide it): no two boxes overlap."""
        placed: list[Any] = []
        for t in self.texts:
            t.set_visible(True)
            for offset in self.OFFSETS:
                t.xyann = offset
                box = t.get_window_extent(renderer)
                if not any(box.overlaps(b) for b in placed):
                    placed.append(box)
                    break
            else:
                t.set_visible(False)


def new_figure(width: float, height: float, layout: Any = "constrained") -> Figure:
    """A Figure on an Agg canvas, not registered with pyplot.

    Parameters
    ----------
    width, height : float
        Size in inches (at 100 dpi: pixels / 100).
    layout : str or None
        matplotlib's layout engine (``"constrained"``), or None to place axes by hand.

    Returns
    -------
    matplotlib.figure.Figure
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(width, height), dpi=100, layout=layout)
    FigureCanvasAgg(fig)
    return fig


def save_figure(fig: Figure, path: str | Path, dpi: int = 100) -> None:
    """Render ``fig`` in memory and write it atomically (format from the suffix: PNG...).

    Parameters
    ----------
    fig : matplotlib.figure.Figure
    path : str or Path
        Its folder must exist; nothing is left there if rendering fails.
    dpi : int
        Pixels per inch.
    """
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


PHASE_COLORS = {
    "approach": "tab:blue",
    "park": "tab:green",
    "reverse": "tab:purple",
    "stop": "tab:red",
    "forward": "tab:cyan",
    "plan": "tab:orange",
}
"""The colour of every phase of the strategies (``ntrailer.control.strategy.PHASES``); a phase
of another name is drawn in :data:`OTHER_PHASE_COLOR`."""
OTHER_PHASE_COLOR = "0.3"
PHASE_LABELS = {
    "approach": "approach: tractor-led, forward",
    "park": "park: the paper's law",
    "reverse": "reverse: along the goal's axis",
    "stop": "stop: (ω_0, u_0) = (0, 0) held",
    "forward": "forward: tractor-led along the path",
    "plan": "plan: the planned manoeuvre, by TVLQR",
}
"""What every phase does, as the figures label it."""


def phase_color(name: str) -> str:
    """The colour a phase is drawn in (:data:`PHASE_COLORS`, else :data:`OTHER_PHASE_COLOR`)."""
    return PHASE_COLORS.get(name, OTHER_PHASE_COLOR)


def phase_spans(result: Result) -> list[tuple[str, float, float]]:
    """Every phase as ``(name, start, end)`` (s), in order, the last one ending at ``t_K``.

    Examples
    --------
    >>> import ntrailer as nt
    >>> phase_spans(nt.simulate(duration=0.5))
    [('park', 0.0, 0.5)]
    """
    end = float(result.t[-1])
    ps = result.phases
    return [
        (str(p["name"]), float(p["t"]), float(ps[j + 1]["t"]) if j + 1 < len(ps) else end)
        for j, p in enumerate(ps)
    ]


def draw_phases(ax: Axes, result: Result, on_path: bool, names: bool = False) -> None:
    """Mark every phase switch after the start, each in its phase's colour.

    Parameters
    ----------
    ax : Axes
    result : Result
    on_path : bool
        True: a diamond on the last trailer's path where each phase begins, with its
        name and time. False (a time axis): when the run has more than one phase,
        every phase's interval shaded in its colour and a dashed line at every switch.
    names : bool
        On a time axis, also write every phase's name above its interval (if it spans
        at least 4 % of the run).
    """
    dt = float(result.config["dt"])
    if on_path:
        for p in result.phases[1:]:  # the recorded row at the switch (any record stride)
            k = min(int(np.searchsorted(result.t, p["t"] - 1e-9 * dt)), len(result.t) - 1)
            x, y = result.state[k, 0], result.state[k, 1]
            color = phase_color(p["name"])
            ax.plot([x], [y], marker="D", ms=7, color="black", mfc=color, zorder=7)
            ax.annotate(
                f"{p['name']} at {p['t']:.2f} s",
                (x, y),
                xytext=(8, -12),
                textcoords="offset points",
                fontsize=8,
                color=color,
            )
        return
    if len(result.phases) < 2:
        return
    total = float(result.t[-1] - result.t[0])
    for j, (name, start, end) in enumerate(phase_spans(result)):
        color = phase_color(name)
        ax.axvspan(start, end, color=color, alpha=0.07, lw=0, zorder=0)
        if j:
            ax.axvline(start, color=color, lw=0.9, ls="--")
        if names and end - start >= 0.04 * total:  # too short a phase is not named
            ax.text(
                0.5 * (start + end),
                1.01,  # above the plot, clear of its legend
                name,
                transform=ax.get_xaxis_transform(),
                ha="center",
                va="bottom",
                fontsize=8,
                color=color,
            )


def slip_text(result: Result) -> str:
    """What slipped: the injected profile, or on the physics plant the measured slip.

    The physics plant ignores ``config.slip``: its wheels slip where the ground's
    friction cannot carry the demand (``docs/physics.md``), and the result's ``slip``
    rows are measured. A title then names the ground and the largest measured slip.
    """
    cfg = result.config
    if result.plant != "mujoco":
        return f"slip {cfg['slip']}"
    ground = f"μ = {float(cfg.get('friction', 0.9)):g}"
    patches = cfg.get("patch") or []
    if patches:
        mus = ", ".join(f"{float(p[4]):g}" for p in patches)
        ground += f", {len(patches)} patch{'es' * (len(patches) > 1)} of μ = {mus}"
    slip = np.abs(np.asarray(result.slip, dtype=float))
    most = slip.max(axis=0) if len(slip) else np.zeros(2)
    return (
        f"wheel slip from the physics ({ground}; measured up to "
        f"|δ_u| = {most[1]:.3g} m/s, |δ_ω| = {most[0]:.3g} rad/s)"
    )


def run_title(result: Result) -> str:
    """The title of a run's figure and animation: n, strategy, slip, estimator, plant."""
    cfg = result.config
    return (
        f"n = {result.vehicle.n}, strategy {cfg.get('strategy', 'paper')}, "
        f"{slip_text(result)}, estimator {cfg['estimator']}"
        + ("" if result.plant == "kinematic" else f", plant {result.plant}")
    )


def jackknife_text(result: Result) -> str:
    """``", JACKKNIFE: joint i at t s"`` when a joint passed its limit, else nothing."""
    j = result.summary.get("jackknife") if result.summary else None
    if not j:
        return ""
    return f", JACKKNIFE: joint {j['joint']} at {j['time']:.2f} s"


def _dock_text(result: Result) -> str:
    """``", docked at T s"`` or ``", not docked"`` for a dock run, else nothing."""
    if result.config.get("strategy") != "dock":
        return ""
    t = result.summary.get("dock_time")
    return ", not docked" if t is None else f", docked at {t:.2f} s"


def draw_patches(ax: Axes, result: Result) -> int:
    """The ground patches of a physics run (``config.patch``), shaded with their ``μ``.

    Draws nothing for a kinematic run, whose ground has no friction. Returns the number
    of patches drawn. The view is not widened for them (a patch may reach far out).
    """
    if result.plant != "mujoco":
        return 0
    from matplotlib.patches import Rectangle

    patches = result.config.get("patch") or []
    for j, (x0, x1, y0, y1, mu) in enumerate(patches):
        ax.add_patch(
            Rectangle(
                (x0, y0),
                x1 - x0,
                y1 - y0,
                facecolor="#a6cee3",
                edgecolor="#1f78b4",
                alpha=0.5,
                zorder=1,
                label="low-friction patch" if j == 0 else None,
            )
        )
        cx = min(max(0.5 * (x0 + x1), -1e3), 1e3)
        ax.annotate(
            f"μ = {mu:g}", (cx, min(y1, max(y0, 0.0))), fontsize=8, color="#1f78b4", zorder=2,
            annotation_clip=True,
        )  # fmt: skip
    return len(patches)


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
    labels = TimeLabels(ax)
    for j, k in enumerate(idx):
        a = 0.25 + 0.45 * j / max(len(idx) - 1, 1)
        draw_vehicle(ax, result.state[k], veh, color="tab:orange", alpha=a)
    for k in [idx[0], idx[-1], *idx[1:-1]]:  # the start and the end placed first
        labels.add(f"t = {result.t[k]:.2f} s", tuple(axles[k, 0]))
    ref = result.reference_path
    if ref is not None:  # strategy follow: the path and its end, not a goal pose
        ax.plot(ref[:, 0], ref[:, 1], color="k", lw=0.8, ls=":", label="reference path", zorder=3)
        ax.plot(*ref[-1, :2], "kx", ms=8, mew=1.5, zorder=5)
    else:
        draw_goal(ax, result.goal, 0.6 * length_scale(veh) + 0.05)
    draw_phases(ax, result, on_path=True)
    yard = result.yard
    if yard is not None:  # obstacles, walls, the swept path and the footprints at the snapshots
        from .yardplot import draw_footprints, draw_swept, draw_yard

        draw_yard(ax, yard)
        draw_swept(ax, result.state, veh, result.footprint)
        replans = result.summary.get("replan_at") or []
        if replans:  # a searched dock planned again here (ntrailer.planning.replan)
            at = np.asarray(replans, dtype=float)
            ks = np.searchsorted(result.t, at).clip(0, len(result.t) - 1)
            ax.plot(result.state[ks, 0], result.state[ks, 1], "D", color="tab:purple", ms=6,
                    mfc="none", mew=1.5, zorder=6, label=f"replanned ({len(replans)})")  # fmt: skip
        for j, k in enumerate(idx):
            draw_footprints(ax, result.state[k], veh, result.footprint,
                            label="footprint" if j == 0 else None)  # fmt: skip
    ax.autoscale_view()
    limits = ax.get_xlim(), ax.get_ylim()
    if draw_patches(ax, result):
        ax.set_xlim(*limits[0])
        ax.set_ylim(*limits[1])
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best", fontsize=8)


def lyapunov_exponent(
    result: Result, until: float | None = None
) -> tuple[FloatArray, tuple[float, float]]:
    """``−ln V = |x| / (x² + y²)`` along the run, and the limits of its log axis.

    ``V = exp(−|x| / (x² + y²))`` of eq. 15 (``(x, y)``: the last trailer in the goal
    frame) falls from about 1 to below 1e-300 as the trailer nears the goal, which on
    a log axis reads as a flat line and a cliff; its exponent rises over a few decades
    instead (V non-increasing: the exponent non-decreasing). Computed from the errors,
    not from V, so that it does not underflow. The limits span the run's values from
    1e-3 to 1e6 at most, with a decade's margin, rounded to whole decades; with
    ``until`` (s), only the samples up to that time set them (a docked train stands at
    the goal, where ``V`` is 0 to round-off and its exponent as large as ``1/|x|``).
    """
    e = result.errors
    r2 = e[:, 0] ** 2 + e[:, 1] ** 2
    with np.errstate(divide="ignore", invalid="ignore"):
        exponent = np.where(r2 > 0.0, np.abs(e[:, 0]) / np.where(r2 > 0.0, r2, 1.0), np.inf)
    shown = exponent if until is None else exponent[result.t <= until]
    finite = shown[np.isfinite(shown) & (shown > 0.0)]
    lo, hi = 1e-3, 1e6
    if finite.size:
        lo = max(lo, 10.0 ** math.floor(math.log10(float(finite.min()))))
        hi = min(hi, 10.0 ** math.ceil(math.log10(float(finite.max()))))
    if hi <= lo:
        hi = lo * 10.0
    return exponent, (lo, hi)


def run_figure(result: Result, snapshots: int = 5) -> Figure:
    r"""One run at a glance: paths with the vehicle, errors, ``V`` and joint angles.

    What ``ntrailer simulate --plot`` draws (13 x 7.5 in, 1300 x 750 pixels at 100 dpi).

    Parameters
    ----------
    result : Result
    snapshots : int
        How many instants the vehicle is drawn at, evenly along the last trailer's path.

    Returns
    -------
    matplotlib.figure.Figure
        Save it with :func:`save_figure`.

    Examples
    --------
    >>> import ntrailer as nt
    >>> fig = run_figure(nt.simulate(duration=0.5))
    >>> [round(v) for v in fig.get_size_inches() * fig.dpi]
    [1300, 750]
    >>> [ax.get_ylabel() for ax in fig.axes]
    ['y (m)', 'error', 'Lyapunov V (eq. 15):\n−ln V = |x| / (x² + y²)', 'joint angle (rad)']
    """
    fig = new_figure(13.0, 7.5)
    in_yard = result.yard is not None  # a fourth panel: the clearance over time
    grid = fig.add_gridspec(4 if in_yard else 3, 2, width_ratios=[1.6, 1.0])
    ax = fig.add_subplot(grid[:, 0])
    draw_paths(ax, result, snapshots)
    cfg = result.config
    ax.set_title(run_title(result) + _dock_text(result) + jackknife_text(result), fontsize=10)
    t = result.t
    e = result.errors
    a1 = fig.add_subplot(grid[0, 1])
    ref = result.reference_path
    if ref is None:
        dist = np.hypot(e[:, 0], e[:, 1])
        a1.semilogy(t, np.maximum(dist, 1e-12), label="distance to goal (m)")
        a1.semilogy(t, np.maximum(np.abs(e[:, 2]), 1e-12), label="|heading error| (rad)")
    else:  # strategy follow: the tracking error and the distance still to go
        from ..model.path import Path, lateral_errors

        path = Path.from_arrays(ref[:, :2], ref[:-1, 2])
        lateral = lateral_errors(path, result.state[:, :2])
        to_end = np.hypot(*(result.state[:, :2] - ref[-1, :2]).T)
        a1.semilogy(t, np.maximum(lateral, 1e-12), label="distance from path (m)")
        a1.semilogy(t, np.maximum(to_end, 1e-12), label="distance to its end (m)")
    a1.axhline(0.01, color="0.5", lw=0.8, ls=":", label="1 cm")
    a1.axhline(math.radians(1.0), color="0.5", lw=0.8, ls="-.", label="1° (rad)")
    a1.set_ylim(bottom=1e-4)
    a1.set_ylabel("error")
    a1.legend(fontsize=8)
    a2 = fig.add_subplot(grid[1, 1], sharex=a1)
    docked = result.summary.get("dock_time") if cfg.get("strategy") == "dock" else None
    exponent, (low, high) = lyapunov_exponent(result, until=docked)
    shown = np.clip(exponent, low, high)
    if docked is not None:  # standing at the goal: V is 0, its exponent only round-off
        shown = np.where(t <= docked, shown, np.nan)
        a2.annotate(
            f"docked at {docked:.2f} s: V = 0\n(the goal, to round-off)",
            (docked, 0.5),
            xycoords=("data", "axes fraction"),
            xytext=(6, 0),
            textcoords="offset points",
            fontsize=8,
            color="0.3",
            va="center",
        )
    a2.semilogy(t, shown, color="tab:purple")
    a2.set_ylim(low, high)
    a2.set_ylabel("Lyapunov V (eq. 15):\n−ln V = |x| / (x² + y²)", fontsize=9)
    a3 = fig.add_subplot(grid[2, 1], sharex=a1)
    beta = result.joint_angles
    for i in range(beta.shape[1]):
        a3.plot(t, beta[:, i], lw=1.0, label=f"beta_{i + 1}")
    limits = {float(b) for b in np.atleast_1d(cfg["beta_max"]).tolist()}  # JSON: "inf"
    for j, b in enumerate(sorted(b for b in limits if np.isfinite(b))):
        a3.axhline(b, color="crimson", lw=0.8, ls=":")
        a3.axhline(-b, color="crimson", lw=0.8, ls=":", label="beta_max" if j == 0 else None)
    a3.set_ylabel("joint angle (rad)")
    a3.set_xlabel("t (s)")
    if beta.shape[1]:
        a3.legend(fontsize=8, ncol=2)
    panels = [a1, a2, a3]
    if in_yard:
        from .yardplot import clearance_panel

        a4 = fig.add_subplot(grid[3, 1], sharex=a1)
        clearance_panel(a4, result)
        a3.set_xlabel("")
        a4.set_xlabel("t (s)")
        panels.append(a4)
    for a in panels:
        a.grid(True, alpha=0.3)
        draw_phases(a, result, on_path=False, names=a is a1)
        draw_faults(a, result, legend=a is a1)
    return fig


def draw_faults(ax: Axes, result: Result, legend: bool = False) -> None:
    """Injected sensor faults on a time axis (issue 24).

    The dropouts shaded grey, the controlled stops hatched red, each rejected sample a
    red tick at the top.
    """
    f = result.summary.get("faults")
    if not f:
        return
    for i, (t0, t1) in enumerate(f["dropouts_injected"]):
        ax.axvspan(
            t0, t1, color="0.6", alpha=0.3, lw=0, label="dropout" if legend and i == 0 else None
        )
    for i, s in enumerate(f["stops"]):
        end = s["resumed"] if s["resumed"] is not None else float(result.t[-1])
        ax.axvspan(
            s["t"],
            end,
            facecolor="none",
            edgecolor="crimson",
            hatch="//",
            lw=0,
            label="controlled stop" if legend and i == 0 else None,
        )
    if f["rejected_times"]:
        ax.plot(
            f["rejected_times"],
            [0.97] * len(f["rejected_times"]),
            "v",
            color="crimson",
            ms=5,
            transform=ax.get_xaxis_transform(),
            label="rejected sample" if legend else None,
        )
    if legend:
        ax.legend(fontsize=8)


def plot_run(result: Result, path: str | Path, snapshots: int = 5) -> None:
    """Deprecated: ``save_figure(run_figure(result, snapshots), path)``; removed in 0.2."""
    warnings.warn(
        "ntrailer.viz.plot.plot_run is deprecated and will be removed in 0.2; "
        "use save_figure(run_figure(result), path)",
        DeprecationWarning,
        stacklevel=2,
    )
    save_figure(run_figure(result, snapshots), path)

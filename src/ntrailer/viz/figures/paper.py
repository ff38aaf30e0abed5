"""The paper's Figs 3-10, as ``ntrailer reproduce`` draws them from its runs.

Each function takes ``(label, Result)`` pairs (or the slip runs grouped by scenario)
and returns a ``Figure``; :func:`gallery` yields all eight, named ``fig3.png`` ...
``fig10.png``, one at a time, for the caller to save. The runs are described by any
objects with the attributes of :class:`ScenarioRun` (``ntrailer.study.reproduce.Job`` has
them); this module does not import :mod:`ntrailer.study.reproduce`.
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping, Sequence
from typing import TYPE_CHECKING, Protocol

import numpy as np

from ...io.result import Result
from ..plot import draw_goal, draw_vehicle, new_figure, phase_color, run_colors

if TYPE_CHECKING:
    from matplotlib.figure import Figure

__all__ = [
    "FIGURES",
    "ScenarioRun",
    "error_figure",
    "gallery",
    "inputs_figure",
    "lyapunov_figure",
    "paths_figure",
    "slip_errors_figure",
    "slip_paths_figure",
]

FIGURES = tuple(f"fig{i}.png" for i in range(3, 11))


class ScenarioRun(Protocol):
    """What the gallery reads of each run's description (``reproduce.Job`` has it).

    Attributes
    ----------
    label : str
        Unique name of the run, shown in legends.
    scenario : str
        The start it belongs to.
    set : str
        ``positions`` (Figs 3-7), ``orientations`` (Fig 8) or ``slip`` (Figs 9-10).
    variant : str
        ``nominal`` (no slip), or the estimator of a slip run.
    """

    @property
    def label(self) -> str: ...  # noqa: D102

    @property
    def scenario(self) -> str: ...  # noqa: D102

    @property
    def set(self) -> str: ...  # noqa: D102

    @property
    def variant(self) -> str: ...  # noqa: D102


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
    """Paths of several runs (last trailer solid, tractor dashed), the vehicle at start and end.

    Figs 3 and 8 (10 x 8.5 in). Where a run's strategy switches phase, a diamond in the
    colour of the phase it begins (:func:`ntrailer.viz.plot.phase_color`).

    Parameters
    ----------
    items : sequence of (str, Result)
        A label and a run, one line (and colour) each.
    title : str

    Returns
    -------
    matplotlib.figure.Figure
    """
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
        for p in r.phases[1:]:  # where the strategy switches, in the new phase's colour
            k = min(int(round(p["t"] / float(r.config["dt"]))), len(r.t) - 1)
            ax.plot(
                [r.state[k, 0]],
                [r.state[k, 1]],
                marker="D",
                ms=5,
                mec="black",
                mew=0.6,
                mfc=phase_color(p["name"]),
                ls="none",
                zorder=7,
            )
    if items:
        draw_goal(ax, items[0][1].goal, 0.25)
    ax.plot([], [], color="0.3", lw=1.6, label="last trailer (controlled) P_n")
    ax.plot([], [], color="0.3", lw=0.8, ls="--", label="tractor P_0")
    switched = dict.fromkeys(str(p["name"]) for _, r in items for p in r.phases[1:])
    for name in switched:
        ax.plot(
            [],
            [],
            marker="D",
            ms=5,
            mec="black",
            mew=0.6,
            mfc=phase_color(name),
            ls="none",
            label=f"{name} begins",
        )
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title(title)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8, loc="center left", bbox_to_anchor=(1.01, 0.5))
    return fig


def error_figure(items: Sequence[tuple[str, Result]], column: int, name: str, title: str) -> Figure:
    """One error of the last trailer against time: the start (linear) and all of it (log-log).

    Figs 4 and 5 (12 x 5 in), with the ``1 / (α_u t)`` decay for reference.

    Parameters
    ----------
    items : sequence of (str, Result)
        A label and a run, one line (and colour) each.
    column : int
        0 for the ``x`` error, 1 for ``y`` (columns of :attr:`Result.errors`).
    name : str
        The error's name in the axis labels.
    title : str

    Returns
    -------
    matplotlib.figure.Figure
    """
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
    """The tractor's inputs ``u_0`` and ``ω_0`` against time (Fig 6, 11 x 7 in).

    Parameters
    ----------
    items : sequence of (str, Result)
        A label and a run, one line (and colour) each.
    title : str
    t_max : float
        The time shown (s).

    Returns
    -------
    matplotlib.figure.Figure
    """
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
    """``V`` of eq. (15) against time: the first seconds (linear) and the whole run (log).

    Fig 7 (12 x 5.5 in).

    Parameters
    ----------
    items : sequence of (str, Result)
        A label and a run, one line (and colour) each.
    title : str
    t_zoom : float
        The time shown on the linear panel (s).

    Returns
    -------
    matplotlib.figure.Figure
    """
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


def _by_scenario(
    runs: Sequence[ScenarioRun], results: Sequence[Result]
) -> dict[str, dict[str, Result]]:
    """The slip runs grouped by start, then by variant (``nominal``, estimators)."""
    groups: dict[str, dict[str, Result]] = {}
    for j, r in zip(runs, results):
        if j.set == "slip":
            groups.setdefault(j.scenario, {})[j.variant] = r
    return groups


def slip_paths_figure(groups: Mapping[str, Mapping[str, Result]], t_zoom: float = 0.8) -> Figure:
    """Paths with and without slip and estimators: whole runs (top) and the pulse (bottom).

    Fig 9: one column of 6 x 11 in per start.

    Parameters
    ----------
    groups : mapping of str to mapping of str to Result
        Start name -> variant (``nominal``, ``none``, ``paper``, ``model``) -> run.
    t_zoom : float
        The time shown on the bottom row (s).

    Returns
    -------
    matplotlib.figure.Figure
    """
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
    """Deviation from the slip-free run, and slip estimates against the true slip.

    Fig 10: one column of 6 x 11 in per start.

    Parameters
    ----------
    groups : mapping of str to mapping of str to Result
        Start name -> variant (``nominal``, ``none``, ``paper``, ``model``) -> run.
    t_max : float
        The time shown for the deviation (s).

    Returns
    -------
    matplotlib.figure.Figure
    """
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


def gallery(runs: Sequence[ScenarioRun], results: Sequence[Result]) -> Iterator[tuple[str, Figure]]:
    """Figs 3-10 of the paper: ``(file name, Figure)`` in the order of :data:`FIGURES`.

    Each figure is built only when the iteration reaches it, so a caller that saves
    and drops each one holds one figure at a time.

    Parameters
    ----------
    runs : sequence of ScenarioRun
        What each result is (``reproduce.Job`` objects).
    results : sequence of Result
        One per run, in the same order.

    Yields
    ------
    (str, Figure)
        ``"fig3.png"`` ... ``"fig10.png"`` and the figure to save under that name.
    """
    pos = [(j.label, r) for j, r in zip(runs, results) if j.set == "positions"]
    ori = [(j.label, r) for j, r in zip(runs, results) if j.set == "orientations"]
    groups = _by_scenario(runs, results)
    yield (
        "fig3.png",
        paths_figure(
            pos,
            "Fig. 3: 3-trailer vehicle from different initial "
            "positions (train straight, heading 0)",
        ),
    )
    yield "fig4.png", error_figure(pos, 0, "x", "Fig. 4: x error of the last trailer")
    yield "fig5.png", error_figure(pos, 1, "y", "Fig. 5: y error of the last trailer")
    yield "fig6.png", inputs_figure(pos, "Fig. 6: tractor inputs")
    yield (
        "fig7.png",
        lyapunov_figure(pos, "Fig. 7: Lyapunov function V (eq. 15) along the runs of Fig. 3"),
    )
    yield "fig8.png", paths_figure(ori, "Fig. 8: different initial positions and orientations")
    yield "fig9.png", slip_paths_figure(groups)
    yield "fig10.png", slip_errors_figure(groups)

"""The region-of-attraction figure of ``ntrailer sweep``: starts coloured by outcome.

:func:`roa_figure` reads the sweep's table (one entry per column of ``runs.csv``) and
the sweep's plan through the attributes of :class:`SweepPlan` (``ntrailer.study.sweep.Sweep``
has them); this module does not import :mod:`ntrailer.study.sweep`.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING, Protocol

import numpy as np
from numpy.typing import NDArray

from ..plot import draw_goal, new_figure

if TYPE_CHECKING:
    from matplotlib.figure import Figure

    from ...config.run import RunConfig

__all__ = ["SweepPlan", "roa_figure"]

FloatArray = NDArray[np.float64]


class SweepPlan(Protocol):
    """What the figure reads of a sweep (``ntrailer.study.sweep.Sweep`` has it).

    Attributes
    ----------
    columns : sequence of str
        The varied start variables and parameters, as in the table.
    base : RunConfig
        The base run (its ``goal`` and ``duration`` are drawn).
    """

    @property
    def columns(self) -> Sequence[str]: ...  # noqa: D102

    @property
    def base(self) -> RunConfig: ...  # noqa: D102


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
    """An axis label with the unit of a start variable or parameter."""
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


_SETTLING_LEGEND = (
    ("clean: settled, no jackknife", "s", None),
    ("settled, but a joint passed beta_max", "s", "tab:orange"),
    ("not settled within the run (1 cm, 1°)", "x", "tab:gray"),
    ("failed: the state stopped being finite", "x", "tab:red"),
)
_DOCKED_LEGEND = (
    ("docked: 1 cm, 1°, every |β_i| ≤ 1°, stopped; no jackknife", "s", None),
    ("not docked within the run, no jackknife", "s", "tab:gray"),
    ("a joint passed beta_max (folded)", "s", "tab:orange"),
    ("failed: the state stopped being finite", "x", "tab:red"),
)


def _outcomes(
    table: Mapping[str, np.ndarray], sel: NDArray[np.bool_], color_by: str
) -> tuple[NDArray[np.bool_], FloatArray, list[NDArray[np.bool_]], list[str]]:
    """The coloured runs, their times and the other outcomes (masks and title words)."""
    runs = int(sel.sum())
    failed = (table["status"][sel] == "failed") if "status" in table else np.zeros(runs, bool)
    if color_by == "settling":  # the words of summary.json's counts
        clean = table["clean"][sel] & ~failed
        folded = table["converged"][sel] & ~clean & ~failed
        unsettled = ~table["converged"][sel] & ~failed
        return (
            clean,
            table["settling_time"][sel],
            [folded, unsettled, failed],
            ["folded", "not settled", "failed"],
        )
    jack = table["jackknife"][sel] if "jackknife" in table else np.zeros(runs, bool)
    folded = jack & ~failed
    docked = table["docked"][sel] & ~folded & ~failed
    not_docked = ~docked & ~folded & ~failed
    return (
        docked,
        table["dock_time"][sel],
        [not_docked, folded, failed],
        ["not docked", "folded", "failed"],
    )


def roa_figure(
    sweep: SweepPlan,
    table: Mapping[str, np.ndarray],
    max_panels: int = 12,
    color_by: str = "settling",
) -> Figure:
    """Start positions coloured by outcome: settling (or dock) time, else by failure.

    With ``color_by="settling"``, clean runs are coloured by their settling time;
    converged-but-folded runs (some ``|β_i|`` past its limit), runs not settled within
    the duration and failed ones (the state stopped being finite: ``status`` failed)
    each have their own colour, with the words and counts of ``summary.json``. With
    ``color_by="docked"``, docked runs without a jackknife are coloured by their dock
    time, and runs not docked within the duration, folded ones (a jackknife, docked or
    not) and failed ones (the state stopped being finite) each have their own colour.
    One panel per combination of the varied columns other than the two plotted
    (``x`` and ``y`` when they vary).

    Parameters
    ----------
    sweep : SweepPlan
        The plan (``ntrailer.study.sweep.Sweep``).
    table : mapping of str to ndarray
        The columns of ``runs.csv``: ``run``, the varied columns, ``converged``,
        ``clean`` (bool) and ``settling_time`` (s, NaN if not settled) at least; with
        ``color_by="docked"`` also ``docked`` (bool) and ``dock_time`` (s, NaN if not
        docked), and ``jackknife`` (bool) and ``status`` (``"ok"``/``"failed"``) if
        known.
    max_panels : int
        At most this many panels are drawn (the title says how many were left out).
    color_by : {"settling", "docked"}
        What colours the starts.

    Returns
    -------
    matplotlib.figure.Figure

    Raises
    ------
    ValueError
        ``color_by`` is neither ``"settling"`` nor ``"docked"``.
    """
    from matplotlib import colormaps
    from matplotlib.colors import Normalize
    from matplotlib.lines import Line2D

    if color_by not in ("settling", "docked"):
        raise ValueError(f"color_by {color_by!r}: use 'settling' or 'docked'")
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
    legend = _SETTLING_LEGEND if color_by == "settling" else _DOCKED_LEGEND
    times = table["settling_time" if color_by == "settling" else "dock_time"]
    norm = Normalize(vmin=0.0, vmax=float(np.nanmax(times)) if np.isfinite(times).any() else 1.0)
    cmap = colormaps["viridis"]
    runs = len(table["run"])
    mappable = None
    for ax, combo in zip(axes, shown):
        sel = np.array([k == combo for k in keys])
        X = table[ax_cols[0]][sel] if ax_cols else np.zeros(sel.sum())
        Y = table[ax_cols[1]][sel] if len(ax_cols) > 1 else np.zeros(sel.sum())
        size = _marker_size(X, Y, fig.get_figwidth() / ncol)
        good, t_good, others, words = _outcomes(table, sel, color_by)
        mappable = ax.scatter(
            X[good],
            Y[good],
            c=t_good[good],
            cmap=cmap,
            norm=norm,
            s=size,
            marker="s",
            linewidths=0,
        )
        for mask, (_, marker, color) in zip(others, legend[1:]):
            if marker == "x":
                ax.scatter(X[mask], Y[mask], color=color, s=size, marker="x", linewidths=1.0)
            else:
                ax.scatter(X[mask], Y[mask], color=color, s=size, marker="s", linewidths=0)
        if ax_cols[:2] == ["x", "y"]:
            draw_goal(ax, sweep.base.goal, 0.04 * (np.ptp(X) + np.ptp(Y) + 0.1))
            ax.set_aspect("equal", adjustable="datalim")
        if ax_cols:
            ax.set_xlabel(_axis_label(ax_cols[0]))
        if len(ax_cols) > 1:
            ax.set_ylabel(_axis_label(ax_cols[1]))
        n_sel = int(sel.sum())
        label = ", ".join(f"{c} = {v:g}" for c, v in zip(rest, combo))
        shares = [f"{'clean' if color_by == 'settling' else 'docked'} {good.sum() / n_sel:.1%}"]
        shares += [f"{w} {m.sum() / n_sel:.1%}" for w, m in zip(words, others)]
        ax.set_title(f"{label + ': ' if label else ''}{', '.join(shares)}", fontsize=9)
        ax.grid(True, alpha=0.3)
    for ax in axes[len(shown) :]:
        ax.set_visible(False)
    if mappable is not None:
        what = "settling time, clean runs" if color_by == "settling" else "dock time, docked runs"
        fig.colorbar(mappable, ax=list(axes[: len(shown)]), label=f"{what} (s)")
    handles = [
        Line2D(
            [],
            [],
            marker=marker,
            ls="none",
            color=cmap(0.5) if color is None else color,
            label=text,
        )
        for text, marker, color in legend
    ]
    fig.legend(
        handles=handles,
        loc="lower center",
        ncol=len(handles),
        fontsize=9 if len(handles) <= 3 else 8,
        bbox_to_anchor=(0.5, 0.0),
    )
    more = f" (first {max_panels} of {len(combos)} panels)" if len(combos) > max_panels else ""
    fig.suptitle(f"Region of attraction: {runs} runs of {sweep.base.duration:g} s{more}")
    engine = fig.get_layout_engine()
    if engine is not None:
        engine.set(rect=(0, 0.05, 1, 0.95))  # type: ignore[call-arg]
    return fig

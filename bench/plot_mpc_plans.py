"""The receding horizon's predicted plans over time: docs/mpc-plans.png.

Run: python bench/plot_mpc_plans.py [--replan-every S] [--out PATH]

fatrop's truck task (``--preset truck --planner mpc``) under the slip pulse of
(0.1 rad/s, 0.05 m/s) for 1 s at 5 s, the ``model`` estimator: the last trailer's
path as driven, and its path as predicted by the plan found at each replan (every
tenth drawn, coloured by the time it was found).
"""

from __future__ import annotations

import argparse

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from ntrailer.config.run import RunConfig, load_preset  # noqa: E402
from ntrailer.engine.simulate import plant_loop  # noqa: E402
from ntrailer.plants.kinematic import KinematicPlant  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--replan-every", type=float, default=0.1)
    ap.add_argument("--out", default="docs/mpc-plans.png")
    args = ap.parse_args()
    cfg = RunConfig.from_mapping(load_preset("truck")).replace(
        planner="mpc",
        slip="pulse:5,6,0.1,0.05",
        estimator="model",
        replan_every=args.replan_every,
    )
    run = plant_loop(cfg, KinematicPlant(cfg.vehicle, cfg.substeps))
    h, s = run["horizon"], run["summary"]
    fig, (ax, bx) = plt.subplots(1, 2, figsize=(12, 4.8), gridspec_kw={"width_ratios": [1, 1.3]})
    cmap = plt.get_cmap("viridis")
    t_end = max(t for t, _ in h.history) or 1.0
    q = run["states"]
    # the driven path underneath, wide and light, so that the plans drawn on it show
    ax.plot(q[:, 0], q[:, 1], color="0.75", lw=5.0, solid_capstyle="round", zorder=1,
            label="last trailer, driven")  # fmt: skip
    for i, (t, plan) in enumerate(h.history):
        if i % 10 and i != len(h.history) - 1:
            continue
        ax.plot(plan[:, 0], plan[:, 1], color=cmap(t / t_end), lw=1.0, zorder=2)
    ax.plot([], [], color=cmap(0.5), lw=1.0, label="predicted (every 10th plan)")
    ax.plot(*q[0, :2], "ko", ms=6, zorder=3, label="start")
    ax.plot(*cfg.goal[:2], "r*", ms=12, zorder=3, label="goal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_aspect("equal", adjustable="datalim")  # x widened to the panel: room for the legend
    ax.set_title("the last trailer's path", fontsize=10)
    ax.legend(loc="center right", fontsize=8)
    sm = plt.cm.ScalarMappable(cmap=cmap, norm=plt.Normalize(0.0, t_end))
    fig.colorbar(sm, ax=ax, label="plan found at t (s)")
    ts = np.array([t for t, _ in h.history])
    T = np.array(h.durations)
    bx.plot(ts, T, ".-", ms=3, label="time to go T")
    bx.plot(ts, ts + T, ".", ms=3, label="predicted arrival t + T")
    bx.axvspan(5.0, 6.0, color="orange", alpha=0.3, label="slip pulse")
    if s["docked"]:
        bx.axvspan(ts[-1], s["dock_time"], color="0.85", label="last plan kept to its end")
        bx.axvline(s["dock_time"], color="k", ls=":", lw=1.2, label="docked")
    bx.set_xlabel("t (s)")
    bx.set_ylabel("time (s)")
    bx.set_ylim(bottom=0.0)
    bx.set_title("per replan: the time to go and the predicted arrival", fontsize=10)
    bx.legend(loc="center left", fontsize=8)
    docked = f"docked at {s['dock_time']:.2f} s" if s["docked"] else "not docked"
    fig.suptitle(
        f"--preset truck --planner mpc, slip pulse (0.1 rad/s, 0.05 m/s) at 5-6 s, estimator "
        f"model; replan every {args.replan_every:g} s: {h.replans} replans, {h.failures} late "
        f"or failed; {docked}",
        fontsize=10,
    )
    fig.tight_layout()
    fig.savefig(args.out, dpi=110)
    arrival = ts + T
    before, during, after = arrival[ts < 5.0], arrival[(ts >= 5.0) & (ts < 6.5)], arrival[ts >= 6.5]
    print(args.out, docked, h.replans, h.failures)
    print(
        f"predicted arrival (s): before the pulse {before.min():.2f}-{before.max():.2f}, "
        f"5-6.5 s {during.min():.2f}-{during.max():.2f}, after 6.5 s "
        f"{after.min():.2f}-{after.max():.2f}; last plan at {ts[-1]:.2f} s"
    )


if __name__ == "__main__":
    main()

"""The comparison figure of docs/strategy.md: the paper's law against --strategy safe.

Runs the same 41 x 41 grid of straight starts over [-2, 2]^2 at headings 0 and pi/2
(30 s at 1 kHz, n = 3, the paper's geometry and gains) with both strategies and draws
docs/strategy-comparison.png. About 45 s on two cores.

Run: python examples/strategy_comparison.py [OUT.png]
"""

import sys
import tempfile

import numpy as np

import ntrailer as nt
from ntrailer.study.sweep import plan_sweep, run_sweep
from ntrailer.viz.plot import draw_goal, new_figure, save_figure


def main(out="docs/strategy-comparison.png"):
    grid = {
        "x": np.linspace(-2, 2, 41).tolist(),
        "y": np.linspace(-2, 2, 41).tolist(),
        "theta": [0.0, 1.5708],
    }  # as the CLI's theta=0|1.5708
    fig = new_figure(11.0, 10.5)
    axes = fig.subplots(2, 2)
    with tempfile.TemporaryDirectory() as tmp:
        for row, strategy in enumerate(("paper", "safe")):
            sweep = plan_sweep(nt.RunConfig(duration=30.0, strategy=strategy), grid=grid)
            summary = run_sweep(sweep, f"{tmp}/{strategy}", progress=True)
            import csv

            with open(f"{tmp}/{strategy}/runs.csv") as f:
                rows = list(csv.DictReader(f))
            print(
                strategy,
                "clean_share",
                summary["clean_share"],
                "converged_share",
                summary["converged_share"],
            )
            for col, theta in enumerate(grid["theta"]):
                ax = axes[row, col]
                sel = [r for r in rows if abs(float(r["theta"]) - theta) < 1e-9]
                X = np.array([float(r["x"]) for r in sel])
                Y = np.array([float(r["y"]) for r in sel])
                clean = np.array([r["clean"] == "true" for r in sel])
                conv = np.array([r["converged"] == "true" for r in sel])
                folded = conv & ~clean
                failed = ~conv
                kw = {"s": 30, "marker": "s", "linewidths": 0}
                ax.scatter(X[clean], Y[clean], color="tab:green", label="clean", **kw)
                ax.scatter(
                    X[folded],
                    Y[folded],
                    color="tab:orange",
                    label="converged, a joint passed 90°",
                    **kw,
                )
                ax.scatter(X[failed], Y[failed], color="tab:red", label="not settled", **kw)
                draw_goal(ax, (0.0, 0.0, 0.0), 0.3)
                ax.set_aspect("equal")
                ax.set_xlabel("x (m)")
                ax.set_ylabel("y (m)")
                ax.set_title(
                    f"{'paper law' if strategy == 'paper' else 'strategy safe'}, "
                    f"heading {theta:.2f} rad: clean {clean.mean():.1%}",
                    fontsize=10,
                )
        axes[0, 0].legend(fontsize=8, loc="lower left")
    fig.suptitle("Starts of the last trailer (train straight), n = 3, paper geometry, 30 s")
    save_figure(fig, out)


if __name__ == "__main__":
    main(*sys.argv[1:])

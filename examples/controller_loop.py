"""The controller in a plain loop, driving a plant that its model does not match.

`ntrailer.Controller` is the whole control stack (law, slip estimator, limits) as one
component for a user's own loop: each sample, give it the measured state and what
the tractor applied; it returns the next command. Here it drives, at 100 Hz, the
tug with two carts of the `agv` preset (0.8 m/s and 1.2 rad/s limits) while the
plant differs from the controller's model:

- the carts' lengths are 10 % longer than the model's (`--scale 1.1`);
- the tug's drive follows its commands with a first-order lag (`--lag 0.1` s);
- the carts slip: (delta_w, delta_u) = (0.05 rad/s, 0.05 m/s), all the time.

The tug reports what it applied (its odometry) as `applied`, so the `model`
estimator predicts the motion that really happened; what it reads as slip is what
the model gets wrong, the slip and the geometry's error together (its delta_w
settles at 0.055 rad/s, not 0.05), and the law compensates it: 2.7 mm from the goal
after 40 s, where `--estimator none` ends 7 cm off. With `--ignore-applied` the
estimator takes the lag for slip too; the tug's limits keep that harmless here, but
not on the paper's unlimited 1 kHz system (docs/controller.md).

Run:  python examples/controller_loop.py [loop.png] [--duration 40] [--lag 0.1]
"""

from __future__ import annotations

import argparse
import math

import numpy as np

import ntrailer as nt
from ntrailer.config.run import load_preset
from ntrailer.plants.kinematic import KinematicPlant

SLIP = (0.05, 0.05)  # (delta_w rad/s, delta_u m/s) of the last cart


def run(duration=40.0, lag=0.1, scale=1.1, estimator="model", ignore_applied=False):
    """The loop. Returns (config, t, states, commands, applied, slip estimates)."""
    preset = {k: v for k, v in load_preset("agv").items() if k != "description"}
    config = nt.RunConfig.from_mapping({**preset, "estimator": estimator, "duration": duration})
    model = config.vehicle
    plant = KinematicPlant(
        nt.Vehicle.uniform(model.n, [scale * v for v in model.L], [scale * v for v in model.Lh])
    )
    slip = nt.SlipProfile("constant", SLIP)  # the plant's, unknown to the controller
    ctrl = nt.Controller(config)
    plant.reset(config.initial)
    ctrl.reset(config.initial)
    dt = config.dt
    follow = 1.0 - math.exp(-dt / lag) if lag > 0 else 1.0  # the drive's lag, per sample
    held = np.zeros(2)  # what the drive applies: the tug starts at rest
    t = np.arange(config.samples + 1) * dt
    states = [plant.state()]
    commands, applied, estimates = [], [], []
    for k in range(config.samples):
        q = states[-1]  # a perfect pose sensor; add noise here to try one
        command = ctrl.step(t[k], q, applied=None if ignore_applied else tuple(held))
        held = held + follow * (np.array(command) - held)
        commands.append(command)
        applied.append(held.copy())
        estimates.append(ctrl.slip_estimate)
        states.append(plant.advance(t[k], tuple(held), dt, slip))
    return config, t, np.array(states), np.array(commands), np.array(applied), np.array(estimates)


def figure(t, states, commands, applied, estimates):
    """Path, inputs and slip estimate, on an Agg canvas (no pyplot)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(11, 7.5), layout="constrained")
    FigureCanvasAgg(fig)
    path, speed, turn, slip = fig.subplots(2, 2).ravel()
    path.plot(states[:, 0], states[:, 1], label="last cart's axle")
    path.plot(0.0, 0.0, "k+", markersize=12, label="goal")
    path.set(xlabel="x_n (m)", ylabel="y_n (m)", title="path of the last cart")
    path.set_aspect("equal", adjustable="datalim")
    path.legend()
    for ax, col, name, unit in ((speed, 1, "u_0", "m/s"), (turn, 0, "omega_0", "rad/s")):
        ax.plot(t[:-1], commands[:, col], label="commanded")
        ax.plot(t[:-1], applied[:, col], "--", label="applied (lagged drive)")
        ax.set(xlabel="t (s)", ylabel=f"{name} ({unit})", title=f"tug input {name}")
        ax.legend()
    for col, name, unit in ((0, "delta_w", "rad/s"), (1, "delta_u", "m/s")):
        line = slip.plot(t[:-1], estimates[:, col], label=f"estimated {name} ({unit})")
        slip.axhline(SLIP[col], color=line[0].get_color(), ls=":", label=f"true {name}")
    slip.set(xlabel="t (s)", ylabel="slip (rad/s, m/s)", title="slip of the last cart")
    slip.legend()
    return fig


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "figure", nargs="?", help="the figure to write (.png); default none: the numbers only"
    )
    parser.add_argument("--duration", type=float, default=40.0, help="seconds (default 40)")
    parser.add_argument("--lag", type=float, default=0.1, help="drive lag, seconds (0.1)")
    parser.add_argument("--scale", type=float, default=1.1, help="true / model lengths (1.1)")
    parser.add_argument("--estimator", choices=["none", "paper", "model"], default="model")
    parser.add_argument(
        "--ignore-applied",
        action="store_true",
        help="do not tell the controller what the drive applied",
    )
    args = parser.parse_args(argv)
    config, t, states, commands, applied, estimates = run(
        args.duration, args.lag, args.scale, args.estimator, args.ignore_applied
    )
    q = states[-1]
    error = math.hypot(q[0] - config.goal[0], q[1] - config.goal[1])
    heading = nt.wrap_angle(q[-1] - config.goal[2])
    beta = np.abs(np.diff(states[:, 2:], axis=1)).max()
    print(
        f"plant: {config.vehicle.n} carts {args.scale:g} x the model's lengths, "
        f"drive lag {args.lag:g} s, slip {SLIP} (rad/s, m/s)"
    )
    print(
        f"controller: estimator {args.estimator}, {config.samples} steps at "
        f"{1 / config.dt:g} Hz, {'not ' if args.ignore_applied else ''}told what was applied"
    )
    print(
        f"final position error {error:.3e} m, heading error {math.degrees(heading):.3f} deg, "
        f"largest joint angle {beta:.3f} rad"
    )
    print(f"final slip estimate ({estimates[-1, 0]:.4f} rad/s, {estimates[-1, 1]:.4f} m/s)")
    if args.figure:
        figure(t, states, commands, applied, estimates).savefig(args.figure, dpi=100)
        print(f"figure: {args.figure}")


if __name__ == "__main__":
    main()

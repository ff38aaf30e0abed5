"""How far measurements fall from the gate's prediction in runs without faults (docs/faults.md).

The measurement gate (``gate_position``, ``gate_angle``) rejects a measurement further
than the gate from the model's one-sample prediction. Its defaults must pass every
honest measurement: this script drives the controller with the kinematic plant (the
loop of docs/controller.md, delayed and noisy measurements as ``simulate`` makes them)
and reports the largest innovation of each run (``info["innovation"]``: the position
fix's distance from the prediction, the worst heading's), with the gates open.

    python examples/gate_innovations.py
"""

from __future__ import annotations

import numpy as np

import ntrailer as nt
from ntrailer.config.run import load_preset
from ntrailer.plants.kinematic import KinematicPlant

DOCK = dict(strategy="dock", u_max=1.0, w_max=4.0, du_max=2.0, dw_max=20.0)
RUNS = {
    "paper defaults": dict(duration=20.0),
    "slip pulse, model estimator": dict(duration=20.0, slip="paper", estimator="model"),
    "slip pulse, no estimator": dict(duration=20.0, slip="paper"),
    "dock, paper geometry, limits": dict(duration=20.0, **DOCK),
    "dock, limits, constant slip (0.1, 0.1)": dict(
        duration=20.0, slip="constant:0.1,0.1", estimator="model", **DOCK
    ),
    "agv preset, dock": "agv",
    "delay 4, slip pulse, model estimator": dict(
        duration=10.0, delay=4, slip="paper", estimator="model"
    ),
    "noise 0.5 mm, 5 mrad, slip pulse, model": dict(
        duration=20.0, noise=(0.0005, 0.005), slip="paper", estimator="model"
    ),
    "noise 1 mm, 10 mrad, dock, limits": dict(duration=20.0, noise=(0.001, 0.01), **DOCK),
}


def config_of(spec: object) -> nt.RunConfig:
    """The run's configuration, with the gates open."""
    if spec == "agv":
        m = load_preset("agv")
        m.update(strategy="dock", duration=60.0)
        c = nt.RunConfig.from_mapping(m)
    else:
        assert isinstance(spec, dict)
        c = nt.RunConfig(**spec)
    return c.replace(gate_position=float("inf"), gate_angle=float("inf"))


def innovations(config: nt.RunConfig) -> tuple[float, float]:
    """The largest position (m) and heading (rad) innovation along the run."""
    params = nt.control.controller.params(config)
    plant = KinematicPlant(config.vehicle, config.substeps)
    q0 = np.array(config.initial)
    S = nt.control.controller.init(params, q0)
    plant.reset(q0)
    n, D = config.vehicle.n, config.delay
    noise = np.zeros((config.samples, n + 3))
    if config.noise != (0.0, 0.0):
        sp, sa = config.noise
        sigma = np.array([sp, sp] + [sa] * (n + 1))
        noise = np.random.default_rng(config.seed).standard_normal(noise.shape) * sigma
    states = [plant.state()]
    worst = np.zeros(2)
    for k in range(config.samples):
        qm = (states[k - D] if k >= D else states[0]) + noise[k]
        command, S, info = nt.control.controller.step(params, S, k * config.dt, qm)
        worst = np.maximum(worst, info["innovation"])
        states.append(plant.advance(k * config.dt, command, config.dt, config.slip))
    return float(worst[0]), float(worst[1])


def main() -> None:
    """Print the table of docs/faults.md."""
    print("| run | largest position innovation (m) | largest heading innovation (rad) |")
    print("|---|---|---|")
    for name, spec in RUNS.items():
        p, a = innovations(config_of(spec))
        print(f"| {name} | {p:.3g} | {a:.3g} |")


if __name__ == "__main__":
    main()

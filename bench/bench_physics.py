"""The physics plant's speed: one run of the ``agv`` preset on MuJoCo, against real time.

Run: python bench/bench_physics.py [--repeats N]

- ``simulate``: ``nt.simulate(agv, plant="mujoco")``, paper law, 40 s simulated at
  dt = 10 ms with the physics at 1 ms (40 000 MuJoCo steps), one core; the figure is
  simulated seconds per wall second (the real-time factor), best of N.
- ``mj_step only``: the same number of ``mujoco.mj_step`` calls on the same model
  with the wheels held at a constant speed: what the physics itself costs, without
  the controller, the slip measurement and the Python loop around it.
- ``kinematic``: the same run on the kinematic plant (the compiled engine).

The 9 x 9 dock sweep on the physics plant is timed by the command of docs/physics.md.
"""

from __future__ import annotations

import argparse

import mujoco
import numpy as np

import ntrailer as nt
from _common import best_of, machine
from ntrailer.config.run import RunConfig, load_preset
from ntrailer.plants.mujoco import MujocoPlant


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()
    cfg = RunConfig.from_mapping(load_preset("agv")).replace(plant="mujoco")
    nt.simulate(cfg.replace(duration=0.1))  # warm: imports, compiled controller
    nt.simulate(cfg.replace(duration=0.1, plant="kinematic"))
    t_sim = best_of(lambda: nt.simulate(cfg), args.repeats)
    t_kin = best_of(lambda: nt.simulate(cfg.replace(plant="kinematic")), args.repeats)
    plant = MujocoPlant.from_config(cfg)
    steps = int(round(cfg.duration / plant.params.timestep))

    def raw() -> None:
        plant.reset(np.asarray(cfg.initial))
        plant.data.ctrl[:] = 5.0
        for _ in range(steps):
            mujoco.mj_step(plant.model, plant.data)

    t_raw = best_of(raw, args.repeats)
    print(machine())
    print(f"agv, {cfg.duration:g} s simulated, physics step {plant.params.timestep:g} s:")
    print(f"  simulate (mujoco)  {t_sim:.3f} s wall: {cfg.duration / t_sim:.1f}x real time")
    print(f"  mj_step only       {t_raw:.3f} s wall: {steps / t_raw / 1e3:.0f} k steps/s")
    print(f"  kinematic engine   {t_kin:.3f} s wall: {cfg.duration / t_kin:.0f}x real time")


if __name__ == "__main__":
    main()

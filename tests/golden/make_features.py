"""Write the feature goldens: bit-exact results of runs that cover every feature of main.

Run from the repository root, only on purpose (the goldens pin the behaviour):

    python tests/golden/make_features.py

``tests/golden/make_golden.py`` pins the paper's features to 1e-12 against the old
pure-Python simulator. These pin, **bit for bit**, what came after it and what a
refactor of the engine can break: the dock (staging, car-like LQ reverse, planned by
the OCP), the follower, the presets, the physics plant, the lane engine's strategies
beside the scalar engine, the Gym env and :class:`ntrailer.Controller` in a user's
loop. :mod:`tests.test_features` holds every later version to them.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

import ntrailer as nt
from ntrailer.config.run import load_preset
from ntrailer.engine.batch import simulate_batch

HERE = Path(__file__).resolve().parent
PATHS = HERE.parent.parent / "examples" / "paths"

ARRAYS = ("t", "state", "tractor_input", "trailer_command", "slip_estimate", "tractor_command")

LIMITS = dict(u_max=1.0, w_max=4.0, du_max=2.0, dw_max=20.0)

CASES: dict[str, dict] = {
    "dock_limits": dict(
        strategy="dock", initial=(1.0, 1.0, 0.5, 0.5, 0.5, 0.5), duration=25.0, **LIMITS
    ),
    "dock_behind": dict(
        strategy="dock", initial=(-1.5, 0.5, 0.0, 0.0, 0.0, 0.0), duration=30.0, **LIMITS
    ),
    "dock_car": dict(
        strategy="dock",
        wheelbase=0.4,
        steer_max=0.5,
        steer_rate_max=0.6,
        initial=(1.0, -1.0, 0.0, 0.0, 0.0, 0.0),
        duration=40.0,
        u_max=0.5,
        du_max=1.0,
    ),
    "safe_slip": dict(
        strategy="safe",
        initial=(-1.0, 1.0, 0.0, 0.0, 0.0, 0.0),
        slip="pulse:2,3,0.1,0.05",
        estimator="model",
        duration=20.0,
    ),
    "follow_cusp": dict(strategy="follow", path=str(PATHS / "cusp.csv"), duration=30.0, **LIMITS),
    "agv": dict(load_preset("agv"), duration=15.0),
    "truck_ocp": dict(load_preset("truck")),
    "mujoco": dict(plant="mujoco", duration=1.0, patch=((0.0, 0.5, -1.0, 1.0, 0.1),)),
}

LANE_STARTS = [(x, y, th) for x in (-1.5, 0.0, 1.5) for y in (-1.0, 1.0) for th in (0.0, 0.8)]
LANE_CASES = {
    strategy: [
        dict(strategy=strategy, initial=(x, y, th, th, th, th), duration=8.0, **LIMITS)
        for x, y, th in LANE_STARTS
    ]
    for strategy in ("paper", "safe", "dock")
}


STRIDE = 20  # every 20th sample and the last: pins a trajectory at a twentieth of its size


def thin(a: object) -> np.ndarray:
    """Rows ``0, STRIDE, 2 STRIDE, ...`` and the last row of a trajectory."""
    a = np.asarray(a)
    idx = np.unique(np.r_[np.arange(0, len(a), STRIDE), len(a) - 1])
    return a[idx]


def run_cases() -> tuple[dict[str, np.ndarray], dict]:
    arrays: dict[str, np.ndarray] = {}
    meta: dict = {}
    for name, kwargs in CASES.items():
        r = nt.simulate(nt.RunConfig.from_mapping(kwargs))
        for key in ARRAYS:
            value = getattr(r, key)
            if value is not None:
                arrays[f"{name}/{key}"] = thin(value)
        meta[name] = {"summary": r.summary, "phases": list(r.phases)}
    for strategy, cases in LANE_CASES.items():
        configs = [nt.RunConfig(**c) for c in cases]
        for engine in ("lanes", "scalar"):
            b = simulate_batch(configs, engine=engine)
            arrays[f"batch_{strategy}_{engine}/metrics"] = b.metrics
            arrays[f"batch_{strategy}_{engine}/final_state"] = b.final_state
    # the Gym env and the expert, seeded
    try:
        import gymnasium  # noqa: F401

        from ntrailer.envs import ExpertPolicy, ParkingEnv

        env = ParkingEnv()
        expert = ExpertPolicy(env)
        obs, _ = env.reset(seed=3)
        rows = []
        for _ in range(300):
            obs, reward, term, trunc, _ = env.step(expert(obs))
            rows.append(np.r_[obs["observation"], reward, term, trunc])
            if term or trunc:
                break
        arrays["gym/rows"] = np.array(rows)
    except ImportError:
        pass
    # Controller in a user's loop, driving the kinematic plant
    from ntrailer.plants.kinematic import KinematicPlant

    config = nt.RunConfig(strategy="dock", **LIMITS)
    ctrl = nt.Controller(config)
    plant = KinematicPlant(config.vehicle)
    plant.reset(config.initial)
    q = plant.state()
    commands = []
    for k in range(3000):
        v0 = ctrl.step(k * config.dt, q)
        commands.append(v0)
        q = plant.advance(k * config.dt, v0, config.dt)
    arrays["controller/commands"] = np.asarray(commands)
    arrays["controller/final"] = np.asarray(q)
    return arrays, meta


def main() -> None:
    arrays, meta = run_cases()
    np.savez_compressed(HERE / "features.npz", **arrays)
    (HERE / "features.json").write_text(
        json.dumps(meta, indent=1, sort_keys=True, default=str) + "\n"
    )
    print(f"{len(arrays)} arrays, {len(meta)} runs")


if __name__ == "__main__":
    main()

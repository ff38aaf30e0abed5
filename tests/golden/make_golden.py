"""Write the golden results that ``tests/test_golden.py`` holds every later version to.

Run from the repository root, only on purpose (the goldens pin the behaviour):

    python tests/golden/make_golden.py

Each case covers a feature; together they cover every feature of a run: the paper's
defaults, both estimators with the paper's pulse, per-joint lengths with a hitch in
front of an axle, an on-axle open loop, a callable open loop and a callable slip, a
goal away from the origin, the normalized law under clipped limits, rate limits, noise
with a seed and the k_z filter, delay, the safe strategy, sub-steps with a smooth slip,
stop-on-jackknife and drive outputs; and a batch of runs through the batch engine.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

import ntrailer as nt
from ntrailer.engine.batch import simulate_batch

HERE = Path(__file__).resolve().parent


def ramp_slip(t: float) -> tuple[float, float]:
    return 0.0, 0.1 * t


def wiggle_input(t: float) -> tuple[float, float]:
    return 0.3 * math.sin(t), 0.2


CASES: dict[str, dict] = {
    "defaults": dict(duration=20.0),
    "pulse_model": dict(duration=5.0, slip="paper", estimator="model"),
    "pulse_paper": dict(duration=5.0, slip="paper", estimator="paper"),
    "per_joint": dict(
        vehicle=nt.Vehicle.uniform(2, L=[0.4, 0.6], Lh=[0.3, -0.2]),
        initial=(1.0, 1.0, 0.0, 0.0, 0.0),
        duration=5.0,
    ),
    "open_loop_on_axle": dict(
        vehicle=nt.Vehicle.uniform(1, L=0.3, Lh=0.0),
        initial=(0.0, 0.0, 0.0, 0.0),
        open_loop=(0.2, 0.5),
        duration=3.0,
    ),
    "callables": dict(
        vehicle=nt.Vehicle.uniform(2, L=0.4, Lh=0.2),
        initial=(1.0, 1.0, 0.0, 0.0, 0.0),
        slip=ramp_slip,
        duration=3.0,
    ),
    "callable_open_loop": dict(open_loop=wiggle_input, duration=3.0),
    "goal_normalized_clip": dict(
        goal=(2.0, -1.0, 1.0),
        initial=(0.0, 0.0, 0.0, 0.0, 0.0, 0.0),
        law="normalized",
        u_max=0.5,
        w_max=2.0,
        saturation="clip",
        duration=8.0,
    ),
    "rate_limits": dict(u_max=1.0, w_max=3.0, du_max=2.0, dw_max=8.0, duration=8.0),
    "noise_filter": dict(
        slip="paper", estimator="model", noise=(0.0005, 0.005), seed=1, kz=30.0, duration=4.0
    ),
    "delay": dict(delay=3, estimator="model", slip="paper", duration=4.0),
    "safe": dict(initial=(-1.0, 1.0, 0.0, 0.0, 0.0, 0.0), strategy="safe", duration=20.0),
    "safe_limits": dict(
        initial=(0.5, 1.5, 0.0, 0.0, 0.0, 0.0),
        strategy="safe",
        u_max=0.5,
        w_max=2.0,
        duration=20.0,
    ),
    "substeps_sine": dict(substeps=4, slip="sine:0.5,0.2,1", estimator="model", duration=4.0),
    "stop_jackknife": dict(
        initial=(-1.0, 1.0, 0.0, 0.0, 0.0, 0.0),
        beta_max=1.2,
        stop_on_jackknife=True,
        duration=10.0,
    ),
    "drive": dict(track=0.3, wheel_radius=0.05, wheelbase=0.4, steer_max=0.6, duration=3.0),
}

ARRAYS = (
    "t",
    "state",
    "tractor_input",
    "trailer_command",
    "slip",
    "slip_estimate",
    "slip_estimate_raw",
    "tractor_command",
)

BATCH = [
    dict(initial=(x, y, th, th, th, th), duration=6.0, **extra)
    for (x, y, th), extra in [
        ((1.0, 0.5, 0.0), {}),
        ((-1.0, 1.0, 0.0), {}),
        ((1.5, -0.5, 1.0), {"slip": "paper", "estimator": "model"}),
        ((1.5, -0.5, 1.0), {"slip": "paper", "estimator": "paper"}),
        ((-1.0, 1.0, 0.0), {"strategy": "safe"}),
        ((0.7, 0.7, 0.3), {"law": "normalized", "u_max": 0.5, "w_max": 2.0}),
        ((0.7, -0.7, 0.0), {"du_max": 2.0, "dw_max": 8.0, "u_max": 1.0}),
        ((-1.0, 1.0, 0.0), {"beta_max": 1.2, "stop_on_jackknife": True}),
        ((0.0, 0.0, 0.0), {"open_loop": (0.2, 0.5)}),
        ((1.0, 1.0, 0.0), {"goal": (0.5, 0.5, 0.5), "slip": "sine:0.5,0.2,1"}),
    ]
]


STRIDE = 10  # every 10th sample and the last one: enough to pin a trajectory, 10x smaller


def thin(a: np.ndarray) -> np.ndarray:
    """Rows ``0, STRIDE, 2 STRIDE, ...`` and the last row of a trajectory."""
    a = np.asarray(a)
    if a.ndim == 0 or len(a) == 0:
        return a
    idx = np.unique(np.r_[np.arange(0, len(a), STRIDE), len(a) - 1])
    return a[idx]


def main() -> None:
    arrays: dict[str, np.ndarray] = {}
    meta: dict[str, dict] = {}
    for name, kwargs in CASES.items():
        r = nt.simulate(**kwargs)
        for key in ARRAYS:
            arrays[f"{name}/{key}"] = thin(getattr(r, key))
        if r.measured_state is not None:
            arrays[f"{name}/measured_state"] = thin(r.measured_state)
        meta[name] = {"summary": r.summary, "phases": list(r.phases)}
        print(f"{name}: {r.state.shape}, {r.summary['final_position_error']:.3e} m")
    configs = [nt.RunConfig(**c) for c in BATCH]
    b = simulate_batch(configs, record=True)
    arrays["batch/metrics"] = b.metrics
    arrays["batch/max_joint_angles"] = b.max_joint_angles
    arrays["batch/final_state"] = b.final_state
    arrays["batch/states"] = b.states[:, ::STRIDE]
    arrays["batch/inputs"] = b.inputs[:, ::STRIDE]
    meta["batch"] = {"summaries": [b.summary(i) for i in range(len(configs))]}
    np.savez_compressed(HERE / "golden.npz", **arrays)
    (HERE / "golden.json").write_text(json.dumps(meta, indent=1, sort_keys=True) + "\n")


if __name__ == "__main__":
    main()

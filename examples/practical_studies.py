"""The studies behind docs/practical.md (issue 4): limits, laws, and noise against k_z.

Run: python examples/practical_studies.py   (about a minute on two cores)
Prints Markdown tables.
"""

import math

import numpy as np

from ntrailer.study.reproduce import Job, load_scenarios, run_jobs


def scenario_jobs(sets, **changes):
    return [
        Job(j.label, j.scenario, j.set, j.variant, {**j.mapping, **changes})
        for j in load_scenarios().jobs
        if j.set in sets and j.variant == "nominal"
    ]


def fmt(x, spec=".2f"):
    return "–" if x is None else format(x, spec)


def laws_and_limits():
    sets = ("positions", "orientations")
    base = scenario_jobs(sets)
    variants = {
        "paper law": {},
        "normalized law": {"law": "normalized"},
        "paper law, |u_0| ≤ 0.5, |ω_0| ≤ 2": {"u_max": 0.5, "w_max": 2.0, "duration": 60.0},
        "normalized, |u_0| ≤ 0.5, |ω_0| ≤ 2": {
            "law": "normalized",
            "u_max": 0.5,
            "w_max": 2.0,
            "duration": 60.0,
        },
        "paper law, clip 0.5, 2": {
            "u_max": 0.5,
            "w_max": 2.0,
            "saturation": "clip",
            "duration": 60.0,
        },
    }
    jobs = [
        Job(j.label, j.scenario, j.set, name, {**j.mapping, **ch})
        for name, ch in variants.items()
        for j in base
    ]
    results = run_jobs(jobs, workers=None, progress=True)
    table = {}
    for job, r in zip(jobs, results):
        V = r.lyapunov
        rise = float(np.max(np.diff(V) / np.maximum(V[:-1], 1e-300)))
        table.setdefault(job.label, {})[job.variant] = (r.summary, rise)
    names = list(variants)
    print("\n### Settling time (s; 1 cm and 1°) per start\n")
    print("| start | " + " | ".join(names) + " |")
    print("|---" * (len(names) + 1) + "|")
    for label, row in table.items():
        print(f"| {label} | " + " | ".join(fmt(row[n][0]["settling_time"]) for n in names) + " |")
    print("\n### Per variant, over the 16 starts\n")
    print(
        "| variant | settling median (s) | settling max (s) | not settled | max abs u_0 (m/s) "
        "| max abs ω_0 (rad/s) | max abs β (rad) | largest relative rise of V in a sample |"
    )
    print("|---|---|---|---|---|---|---|---|")
    for n in names:
        s = [row[n][0] for row in table.values()]
        ts = [x["settling_time"] for x in s if x["settling_time"] is not None]
        print(
            f"| {n} | {np.median(ts):.2f} | {max(ts):.2f} | {len(s) - len(ts)} | "
            f"{max(x['max_abs_u0'] for x in s):.3g} | {max(x['max_abs_w0'] for x in s):.3g} | "
            f"{max(x['max_joint_angle'] for x in s):.2f} | "
            f"{max(row[n][1] for row in table.values()):.1e} |"
        )


def noise_study():
    start = [1.0, 0.5, 0.0, 0.0, 0.0, 0.0]
    levels = [(0.0, 0.0), (1e-4, 1e-3), (5e-4, 5e-3), (2e-3, 2e-2)]
    kzs = [3.0, 10.0, 30.0, 100.0, math.inf]
    common = {"initial": start, "duration": 20.0, "slip": "paper", "seed": 1}
    jobs = [Job("reference", "ref", "noise", "ref", {"initial": start, "duration": 20.0})]
    for sp, sa in levels:
        jobs.append(Job(f"{sp},{sa}", "none", "noise", "none", {**common, "noise": [sp, sa]}))
        for kz in kzs:
            jobs.append(
                Job(
                    f"{sp},{sa}",
                    str(kz),
                    "noise",
                    "model",
                    {**common, "noise": [sp, sa], "estimator": "model", "kz": kz},
                )
            )
    results = run_jobs(jobs, workers=None, progress=True)
    ref = results[0]
    print("\n### Noise × k_z: slip pulse of eq. 26 from (1, 0.5), model estimator, 20 s\n")
    print(
        "Deviation: largest distance of the last trailer from the noise-free, slip-free run. "
        "Jitter: RMS of the slip estimate for t > 1 s, where there is no slip.\n"
    )
    print(
        "| σ_pos (m), σ_ang (rad) | k_z (rad/s) | final error (m) | max deviation (m) | "
        "jitter δ̂_ω (rad/s) | jitter δ̂_u (m/s) | max abs u_0 (m/s) |"
    )
    print("|---|---|---|---|---|---|---|")
    for job, r in zip(jobs[1:], results[1:]):
        dev = float(np.linalg.norm(r.state[:, :2] - ref.state[:, :2], axis=-1).max())
        late = r.t[:-1] > 1.0
        jit = np.sqrt(np.mean(r.slip_estimate[late] ** 2, axis=0))
        kz = (
            "no estimator"
            if job.variant == "none"
            else ("∞ (no filter)" if job.scenario == "inf" else job.scenario)
        )
        print(
            f"| {job.label} | {kz} | {r.summary['final_position_error']:.2e} | {dev:.2e} | "
            f"{jit[0]:.2e} | {jit[1]:.2e} | {r.summary['max_abs_u0']:.3g} |"
        )


if __name__ == "__main__":
    laws_and_limits()
    noise_study()

"""The physics study of docs/physics.md: every number and figure in it.

The ``agv`` preset on the MuJoCo plant (``ntrailer.physics``), three strategies
(``paper``, ``safe``, ``dock``) times three estimators (``none``, ``paper``,
``model``) on three grounds:

* ``dry``: μ = 0.9 everywhere;
* ``ice``: an icy strip μ = 0.1 across the path, 1 <= x <= 2 (``--patch 1,2,-5,5,0.1``);
* ``goal-ice``: ice around the goal, -1 <= x <= 0.6 (``--patch -1,0.6,-5,5,0.1``), where
  the last trailer ends (the tractor ends 1.45 m ahead of it, on dry ground);
* ``trailer``: dry ground, but the last trailer's tyres have μ = 0.1 (Python only:
  ``PhysicsParams(wheel_friction=(0.9, 0.9, 0.1))``).

Usage::

    python examples/physics_study.py --out study     # ~1 min on one core

writes ``study/physics-study.json`` (every number), the figures
``physics-paths.png``, ``physics-angles.png``, ``physics-slip.png``, and prints the
tables of ``docs/physics.md``.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

import ntrailer as nt
from ntrailer.config.run import RunConfig, load_preset
from ntrailer.plants.mujoco import MujocoPlant, PhysicsParams

ICE = (1.0, 2.0, -5.0, 5.0, 0.1)
GOAL_ICE = (-1.0, 0.6, -5.0, 5.0, 0.1)
GROUNDS = ("dry", "ice", "goal-ice", "trailer")
STRATEGIES = ("paper", "safe", "dock")
ESTIMATORS = ("none", "paper", "model")


def base() -> RunConfig:
    return RunConfig.from_mapping(load_preset("agv")).replace(plant="mujoco")


def config(ground: str, strategy: str, estimator: str) -> RunConfig:
    cfg = base().replace(strategy=strategy, estimator=estimator)
    if ground == "ice":
        return cfg.replace(patch=(ICE,))
    if ground == "goal-ice":
        return cfg.replace(patch=(GOAL_ICE,))
    return cfg


def plant(ground: str, cfg: RunConfig) -> MujocoPlant:
    if ground == "trailer":
        n = cfg.vehicle.n
        params = PhysicsParams(friction=cfg.friction, wheel_friction=(0.9,) * n + (0.1,))
        return MujocoPlant.from_config(cfg, params)
    return MujocoPlant.from_config(cfg)


def path_deviation(p: np.ndarray, ref: np.ndarray) -> float:
    """Largest distance (m) from the points ``p`` to the polyline ``ref`` (both (K, 2))."""
    a, b = ref[:-1], ref[1:]
    ab = b - a
    L2 = np.maximum((ab * ab).sum(1), 1e-18)
    worst = 0.0
    for q in p:
        s = np.clip(((q - a) * ab).sum(1) / L2, 0.0, 1.0)
        worst = max(worst, float(np.hypot(*(a + s[:, None] * ab - q).T).min()))
    return worst


def slip_stats(r: nt.Result) -> dict[str, float]:
    """True slip and how well the estimate (one sample late) follows it."""
    true = np.asarray(r.slip[:-1])
    est = np.asarray(r.slip_estimate[1:])
    err = est - true
    return {
        "max_true_w": float(np.abs(true[:, 0]).max()),
        "max_true_u": float(np.abs(true[:, 1]).max()),
        "rms_true_w": float(np.sqrt((true[:, 0] ** 2).mean())),
        "rms_true_u": float(np.sqrt((true[:, 1] ** 2).mean())),
        "rms_err_w": float(np.sqrt((err[:, 0] ** 2).mean())),
        "rms_err_u": float(np.sqrt((err[:, 1] ** 2).mean())),
    }


def slip_split(r: nt.Result) -> dict[str, float]:
    """Split the true slip of eq. (3) into the tractor's part and the trailers' part (RMS).

    ``δ = v_n - J(β) v_0,cmd`` (what :meth:`MujocoPlant.true_slip` records) is
    ``[J(β) v_0,actual - J(β) v_0,cmd]`` (the tractor does not do what it is told: its
    wheels spin or skid) plus ``[v_n - J(β) v_0,actual]`` (the trailers skid). The
    tractor's actual ``(ω_0, u_0)`` comes from the recorded states, per sample.
    """
    q = np.asarray(r.state)
    dt = float(r.config["dt"])
    mid = 0.5 * (q[1:] + q[:-1])
    P0 = np.asarray(r.axles)[:, 0]
    th = mid[:, 2]
    w0 = np.diff(q[:, 2]) / dt
    u0 = ((P0[1:] - P0[:-1]) * np.stack([np.cos(th), np.sin(th)], -1)).sum(-1) / dt
    actual = nt.forward_chain(mid, np.stack([w0, u0], -1), r.vehicle)[:, -1]
    cmd = nt.forward_chain(mid, np.asarray(r.tractor_input), r.vehicle)[:, -1]
    tractor = actual - cmd
    trailers = np.asarray(r.slip) - tractor

    def rms(a: np.ndarray) -> float:
        return float(np.sqrt((a**2).mean()))

    return {
        "rms_tractor_part_w": rms(tractor[:, 0]),
        "rms_tractor_part_u": rms(tractor[:, 1]),
        "rms_trailer_part_w": rms(trailers[:, 0]),
        "rms_trailer_part_u": rms(trailers[:, 1]),
    }


def summary(r: nt.Result) -> dict[str, object]:
    s = r.summary
    return {
        "final_position_error": s["final_position_error"],
        "final_heading_error": s["final_heading_error"],
        "settling_time": s["settling_time"],
        "max_joint_angle": s["max_joint_angle"],
        "jackknife": bool(s.get("jackknife")),
        "docked": s.get("docked"),
        **slip_stats(r),
        **slip_split(r),
    }


def fidelity() -> dict[str, float]:
    """The agv preset, paper law, dry ground: physics against kinematics."""
    cfg = base()
    t0 = time.perf_counter()
    phy = nt.simulate(cfg)
    wall = time.perf_counter() - t0
    kin = nt.simulate(cfg.replace(plant="kinematic"))
    d = np.hypot(*(kin.state[:, :2] - phy.state[:, :2]).T)
    k1 = int(round(1.0 / cfg.dt))
    return {
        "final_error_kinematic": kin.summary["final_position_error"],
        "final_error_physics": phy.summary["final_position_error"],
        "final_error_difference": abs(
            kin.summary["final_position_error"] - phy.summary["final_position_error"]
        ),
        "path_deviation": path_deviation(phy.state[:, :2], kin.state[:, :2]),
        "same_time_deviation": float(d.max()),
        "same_time_deviation_after_1s": float(d[k1:].max()),
        "same_time_deviation_at": float(phy.t[int(np.argmax(d))]),
        "wall_s": wall,
        "real_time_factor": cfg.duration / wall,
    }


CHOICES = {
    "default": {},
    "noslip_iterations = 5": {"noslip_iterations": 5},
    "impratio = 1": {"impratio": 1.0},
    "solref = (0.02, 1), MuJoCo's default": {"solref": (0.02, 1.0)},
}


def steady_angles(vehicle: nt.Vehicle, radius: float) -> np.ndarray:
    """Kinematic steady-state joint angles on a circle of tractor radius ``radius`` (eq. 4)."""
    out, r = [], radius
    for L, Lh in zip(vehicle.L, vehicle.Lh):
        b = np.arcsin(L / np.hypot(r, Lh)) + np.arctan2(Lh, r)
        out.append(b)
        r = Lh * np.sin(b) + r * np.cos(b)
    return np.array(out)


def choices() -> dict[str, dict[str, float]]:
    """Solver choices on a steady circle: tractor radius 1 m at 0.2 m/s, 30 s, mu = 0.9."""
    cfg = base()
    want = np.degrees(steady_angles(cfg.vehicle, 1.0))
    out = {"kinematic steady state (closed form)": {"beta_1": want[0], "beta_2": want[1]}}
    for name, kw in CHOICES.items():
        p = MujocoPlant(cfg.vehicle, PhysicsParams(**kw), beta_max=1.75, track=0.45,
                        wheel_radius=0.08)  # fmt: skip
        p.reset(np.zeros(5))
        t0 = time.perf_counter()
        for k in range(3000):
            q = p.advance(0.01 * k, (0.2, 0.2), 0.01)
        wall = time.perf_counter() - t0
        beta = np.degrees(q[2:-1] - q[3:])
        out[name] = {"beta_1": beta[0], "beta_2": beta[1], "wall_s": wall}
    return {k: {a: float(b) for a, b in v.items()} for k, v in out.items()}


def skid() -> list[dict[str, float]]:
    """Steady circles of tractor radius 1.5 m (open loop): slip against mu g (last 5 s)."""
    out = []
    for mu in (0.1, 0.9):
        for u in (0.3, 0.6, 1.0, 1.5):
            cfg = base().replace(
                initial=(0.0,) * 5, open_loop=(u / 1.5, u), duration=20.0, friction=mu,
                u_max=None, w_max=None,
            )  # fmt: skip
            r = nt.simulate(cfg)
            mean = np.abs(np.asarray(r.slip)[-500:]).mean(axis=0)
            out.append({"mu": mu, "u0": u, "lateral": u * u / 1.5, "mu_g": 9.81 * mu,
                        "mean_abs_dw": float(mean[0]), "mean_abs_du": float(mean[1])})  # fmt: skip
    return out


def figures(out: Path, runs: dict[tuple[str, str, str], nt.Result]) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Rectangle

    show = [("dry", "none"), ("ice", "none"), ("ice", "model"), ("goal-ice", "none"),
            ("goal-ice", "model"), ("trailer", "model")]  # fmt: skip
    colors = dict(
        zip(show, ("black", "tab:red", "tab:blue", "tab:orange", "tab:green", "tab:purple"))
    )
    fig, axes = plt.subplots(3, 1, figsize=(10, 9), layout="constrained")
    for ax, strategy in zip(axes, STRATEGIES):
        for (x0, x1, y0, y1, _), c, g in (
            (ICE, "#a6cee3", "ice"),
            (GOAL_ICE, "#fdbf6f", "goal-ice"),
        ):
            ax.add_patch(Rectangle((x0, y0), x1 - x0, y1 - y0, color=c, alpha=0.4,
                                   label=f"μ = 0.1 of ground {g}"))  # fmt: skip
        for g, e in show:
            r = runs[(g, strategy, e)]
            ax.plot(r.state[:, 0], r.state[:, 1], color=colors[(g, e)], lw=1.2,
                    label=f"{g}, estimator {e}")  # fmt: skip
        ax.plot(0, 0, "x", color="crimson", ms=9)
        ax.set_title(f"strategy {strategy}: last trailer's path")
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")
        ax.set_aspect("equal", adjustable="box")
        ax.set_xlim(-1.0, 8.0)
        ax.set_ylim(-1.5, 1.5)
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=7, loc="lower right")
    fig.savefig(out / "physics-paths.png", dpi=90)
    plt.close(fig)

    fig, axes = plt.subplots(1, 3, figsize=(15, 4.2), layout="constrained", sharey=True)
    for ax, strategy in zip(axes, STRATEGIES):
        for g, e in show:
            r = runs[(g, strategy, e)]
            beta = r.state[:, 2:-1] - r.state[:, 3:]
            for j in range(beta.shape[1]):
                ax.plot(r.t, beta[:, j], color=colors[(g, e)], lw=1.0, ls=("-", "--")[j % 2],
                        label=f"{g}, {e}" if j == 0 else None)  # fmt: skip
        ax.axhline(1.75, color="crimson", ls=":", lw=0.8)
        ax.axhline(-1.75, color="crimson", ls=":", lw=0.8)
        ax.set_title(f"strategy {strategy}: β_1 (solid), β_2 (dashed)")
        ax.set_xlabel("t (s)")
        ax.set_xlim(0, 40)
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("joint angle (rad)")
    axes[0].legend(fontsize=7)
    fig.savefig(out / "physics-angles.png", dpi=90)
    plt.close(fig)

    fig, axes = plt.subplots(2, 2, figsize=(13, 6.5), layout="constrained", sharex=True)
    # the model estimator's slip against the true slip, on the two icy grounds
    for col, g in enumerate(("ice", "goal-ice")):
        r = runs[(g, "paper", "model")]
        t = r.t[:-1]
        for row, name in enumerate(("δ_ω (rad/s)", "δ_u (m/s)")):
            ax = axes[row, col]
            ax.plot(t, r.slip[:, row], color="black", lw=1.0, label="true (physics)")
            ax.plot(t, r.slip_estimate[:, row], color="tab:blue", lw=1.0, ls="--",
                    label="model estimate")  # fmt: skip
            ax.set_ylabel(name)
            ax.grid(alpha=0.3)
            ax.set_xlim(0, 40)
        axes[0, col].set_title(f"ground {g}, strategy paper, estimator model")
        axes[1, col].set_xlabel("t (s)")
    axes[0, 0].legend(fontsize=8)
    fig.savefig(out / "physics-slip.png", dpi=90)
    plt.close(fig)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", default="study", help="output folder")
    args = ap.parse_args()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    runs: dict[tuple[str, str, str], nt.Result] = {}
    t0 = time.perf_counter()
    for g in GROUNDS:
        for s in STRATEGIES:
            for e in ESTIMATORS:
                cfg = config(g, s, e)
                runs[(g, s, e)] = nt.simulate(cfg, plant=plant(g, cfg))
    kin = {
        (s, e): nt.simulate(config("dry", s, e).replace(plant="kinematic"))
        for s in STRATEGIES
        for e in ESTIMATORS
    }
    table = []
    for (g, s, e), r in runs.items():
        row = {"ground": g, "strategy": s, "estimator": e, **summary(r)}
        dry = runs[("dry", s, e)]
        row["deviation_from_dry"] = path_deviation(r.state[:, :2], dry.state[:, :2])
        row["deviation_from_kinematic"] = path_deviation(r.state[:, :2], kin[(s, e)].state[:, :2])
        table.append(row)
    fid = fidelity()
    cho = choices()
    sk = skid()
    result = {
        "fidelity": fid,
        "choices": cho,
        "skid": sk,
        "runs": table,
        "elapsed_s": time.perf_counter() - t0,
    }
    (out / "physics-study.json").write_text(json.dumps(result, indent=1))
    figures(out, runs)
    print("fidelity (agv, paper law, mu = 0.9):")
    for k, v in fid.items():
        print(f"  {k}: {v:.6g}")
    print("\nsteady circle, tractor radius 1 m, 0.2 m/s, 30 s (deg):")
    for k, v in cho.items():
        print(f"  {k}: " + ", ".join(f"{a} {b:.3f}" for a, b in v.items()))
    print("\nsteady circles, tractor radius 1.5 m, slip over the last 5 s:")
    for row in sk:
        print(f"  mu {row['mu']:g}, u0 {row['u0']:g} m/s, u0^2/R {row['lateral']:.2f} m/s^2 "
              f"(mu g {row['mu_g']:.2f}): mean |dw| {row['mean_abs_dw']:.4f} rad/s, "
              f"mean |du| {row['mean_abs_du']:.4f} m/s")  # fmt: skip
    print()
    print("| ground | strategy | estimator | final error (m) | max \\|β\\| (rad) | jackknife "
          "| dev. from dry (m) | max true δ_ω, δ_u | rms estimate error δ_ω, δ_u "
          "| rms δ_ω: tractor's part, trailers' part |")  # fmt: skip
    print("|---|---|---|---|---|---|---|---|---|---|")
    for row in table:
        print(
            f"| {row['ground']} | {row['strategy']} | {row['estimator']} "
            f"| {row['final_position_error']:.4f} | {row['max_joint_angle']:.3f} "
            f"| {'yes' if row['jackknife'] else 'no'} | {row['deviation_from_dry']:.4f} "
            f"| {row['max_true_w']:.3f}, {row['max_true_u']:.3f} "
            f"| {row['rms_err_w']:.4f}, {row['rms_err_u']:.4f} "
            f"| {row['rms_tractor_part_w']:.4f}, {row['rms_trailer_part_w']:.4f} |"
        )
    print(f"\n{len(runs) + len(kin) + 2} runs in {result['elapsed_s']:.1f} s; wrote {out}")


if __name__ == "__main__":
    main()

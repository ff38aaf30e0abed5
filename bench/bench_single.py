"""One run: ``nt.simulate`` against python-control's ``input_output_response`` on the same loop.

Run: python bench/bench_single.py [--repeats N] [--old SRC]

The run is issue 9's: n = 3 (the default vehicle), 20 s, start (x_n, y_n) = (1, 1)
with every heading 0, goal at the origin, the paper's law, no slip, no limits.

- ``ntrailer``: ``nt.simulate(duration=20, initial=...)``, the compiled engine (a batch
  of one that records everything a Result holds), after its first call.
- ``python-control, continuous``: a ``control.nlsys`` whose update function is the
  closed loop written inline in Python (the law of eq. 16 in the goal frame, the
  inverse chain of eq. 9, the kinematics of eqs. 1-4), no input, integrated by
  ``input_output_response`` with RK45, rtol 1e-8, output at the 20 001 sample times.
- ``python-control, ZOH``: the sampled loop ntrailer simulates (the command computed
  at each sample and held, one RK4 step of the plant per 1 ms sample) as a
  discrete-time ``control.nlsys`` with dt = 1 ms, stepped by ``input_output_response``.
- ``scipy solve_ivp``: the continuous closed loop's right-hand side given to
  ``scipy.integrate.solve_ivp`` directly (RK45, rtol 1e-8, the same output times):
  what the integration itself costs, without python-control around it.

Every time is the best of N repeats, the four taken in turn within one process
(the machine is shared and noisy; the ratios are the figures to quote).
"""

from __future__ import annotations

import argparse
import math
import statistics
import time

import numpy as np

import ntrailer as nt
from _common import SRC, add_old_argument, best_of, machine, old_src, run_child, table

Q0 = (1.0, 1.0, 0.0, 0.0, 0.0, 0.0)
DURATION, DT = 20.0, 1e-3
TWO_PI = 2.0 * math.pi


def closed_loop(vehicle: nt.Vehicle, gains: tuple[float, float] = (10.0, 3.0)):
    """The continuous closed loop ``q' = f(q)`` and the sampled command, in plain Python."""
    n = vehicle.n
    L, Lh = vehicle.L, vehicle.Lh
    alpha_u, alpha_w = gains

    def wrap(a: float) -> float:
        if -math.pi < a <= math.pi:
            return a
        b = math.pi - a
        return math.pi - (b - TWO_PI * math.floor(b / TWO_PI))

    def command(q) -> tuple[float, float]:
        """The tractor input (ω_0, u_0): the law at the last trailer, the inverse chain."""
        x, y, th = q[0], q[1], q[n + 2]
        c, s = math.cos(th), math.sin(th)
        sg = 1.0 if x >= 0.0 else -1.0
        u = alpha_u * sg * ((y * y - x * x) * c - 2.0 * x * y * s)
        w = alpha_w * wrap(math.atan2(2.0 * x * y, x * x - y * y) - th)
        for i in range(n - 1, -1, -1):
            b = q[2 + i] - q[3 + i]
            ci, si = math.cos(b), math.sin(b)
            w, u = -(L[i] / Lh[i]) * ci * w + (si / Lh[i]) * u, L[i] * si * w + ci * u
        return w, u

    def plant(q, w: float, u: float) -> list[float]:
        """The kinematics under a tractor input: the forward chain, eqs. (1)-(4)."""
        dq = [0.0] * (n + 3)
        for i in range(n):
            dq[2 + i] = w
            b = q[2 + i] - q[3 + i]
            ci, si = math.cos(b), math.sin(b)
            w, u = -(Lh[i] / L[i]) * ci * w + (si / L[i]) * u, Lh[i] * si * w + ci * u
        dq[n + 2] = w
        th = q[n + 2]
        dq[0] = u * math.cos(th)
        dq[1] = u * math.sin(th)
        return dq

    def update(t, q, u, params):
        """python-control's update function of the continuous loop (state q, no input)."""
        return np.array(plant(q, *command(q)))

    def zoh_update(t, q, u, params):
        """The sampled loop: the command held over one sample, one RK4 step of the plant."""
        h = DT
        w0, u0 = command(q)
        k1 = plant(q, w0, u0)
        k2 = plant([a + 0.5 * h * b for a, b in zip(q, k1)], w0, u0)
        k3 = plant([a + 0.5 * h * b for a, b in zip(q, k2)], w0, u0)
        k4 = plant([a + h * b for a, b in zip(q, k3)], w0, u0)
        h6 = h / 6.0
        return np.array(
            [a + h6 * (b + 2.0 * (c + d) + e) for a, b, c, d, e in zip(q, k1, k2, k3, k4)]
        )

    return update, zoh_update


# a child process's measurement: best of N simulate() calls after a first one
SIMULATE = """
import json, time
import ntrailer as nt
q0 = {q0!r}
nt.simulate(duration=0.01, initial=q0)
best = float("inf")
for _ in range({repeats}):
    t0 = time.perf_counter()
    r = nt.simulate(duration={duration}, initial=q0)
    best = min(best, time.perf_counter() - t0)
print(json.dumps([best, r.state[-1].tolist()]))
"""


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeats", type=int, default=7, help="repeats per figure (best of N)")
    add_old_argument(ap)
    args = ap.parse_args()
    old = old_src(args.old)
    import control
    import scipy
    from scipy.integrate import solve_ivp

    vehicle = nt.Vehicle()
    n, m = vehicle.n, vehicle.n + 3
    update, zoh_update = closed_loop(vehicle)
    cont = control.nlsys(update, None, inputs=0, outputs=m, states=m, name="ntrailer")
    zoh = control.nlsys(zoh_update, None, inputs=0, outputs=m, states=m, dt=DT, name="zoh")
    T = np.arange(round(DURATION / DT) + 1) * DT
    q0 = np.array(Q0)
    rhs_calls = [0]

    def rhs(t, q):
        rhs_calls[0] += 1
        return update(t, q, None, None)

    out: dict[str, object] = {}
    runs = {
        "ntrailer": lambda: out.__setitem__("nt", nt.simulate(duration=DURATION, initial=Q0)),
        "python-control, continuous (RK45, rtol 1e-8)": lambda: out.__setitem__(
            "pc",
            control.input_output_response(
                cont, T, 0, q0, solve_ivp_method="RK45", solve_ivp_kwargs={"rtol": 1e-8}
            ),
        ),
        "python-control, ZOH (discrete nlsys, RK4 at 1 ms)": lambda: out.__setitem__(
            "zoh", control.input_output_response(zoh, T, 0, q0)
        ),
        "scipy solve_ivp, continuous (RK45, rtol 1e-8)": lambda: out.__setitem__(
            "ivp", solve_ivp(rhs, (0.0, DURATION), q0, method="RK45", rtol=1e-8, t_eval=T)
        ),
    }
    nt.simulate(duration=0.01, initial=Q0)  # the engine's first call (cache load)
    for f in runs.values():
        f()
    best = {name: float("inf") for name in runs}
    for _ in range(args.repeats):  # in turn, so that a busy spell hits them alike
        for name, f in runs.items():
            best[name] = min(best[name], best_of(f, 1))
    r = out["nt"]
    pc, zr, ivp = out["pc"], out["zoh"], out["ivp"]
    nfev = ivp.nfev

    print(machine())
    print(
        f"python-control {control.__version__}, scipy {scipy.__version__}; "
        f"best of {args.repeats}, taken in turn\n"
    )
    print(f"n = {n}, {DURATION:g} s, start {Q0}, goal (0, 0, 0), the paper's law, no slip\n")
    t_nt = best["ntrailer"]
    rows = [
        [name, f"{t * 1e3:.1f}", f"{t / t_nt:.1f}"]
        for name, t in sorted(best.items(), key=lambda kv: kv[1])
    ]
    print(table(["run", "ms", "time / ntrailer's"], rows))

    # agreement
    fin = r.state[-1]
    d_cont = np.abs(fin - pc.states[:, -1])
    d_zoh = np.abs(r.state - zr.states.T).max()
    d_ivp = np.abs(pc.states - ivp.y).max()
    pose = [0, 1, m - 1]
    r_fine = nt.simulate(duration=DURATION, initial=Q0, dt=DT / 10)
    d_fine = np.abs(r_fine.state[-1] - pc.states[:, -1])
    print(
        "\nagreement (final state; the continuous loop is the limit of the sampled one):\n"
        f"- ntrailer vs python-control ZOH: {d_zoh:.1e} over the whole trajectory "
        "(the same arithmetic; tolerance 1e-10)\n"
        f"- ntrailer vs python-control continuous: last trailer's pose (x_n, y_n, theta_n) "
        f"{d_cont[pose].max():.1e} (tolerance 1e-4 m, rad); every entry {d_cont.max():.1e} "
        "(tolerance 0.05 rad: the joint headings feel the 1 ms hold most)\n"
        f"- the same at dt = 0.1 ms (ntrailer): pose {d_fine[pose].max():.1e}, every entry "
        f"{d_fine.max():.1e}: the difference is the zero-order hold's, first order in dt\n"
        f"- python-control continuous vs scipy solve_ivp: {d_ivp:.1e} (the same integration)"
    )
    assert d_zoh < 1e-10, d_zoh
    assert d_cont[pose].max() < 1e-4 and d_cont.max() < 0.05, d_cont
    assert d_fine.max() < d_cont.max() / 5, (d_fine, d_cont)
    t_ivp = best["scipy solve_ivp, continuous (RK45, rtol 1e-8)"]
    t_pc = best["python-control, continuous (RK45, rtol 1e-8)"]
    print(
        f"\nRK45 takes {nfev} right-hand-side evaluations for these 20 s "
        f"(the loop is smooth enough for long steps); python-control spends "
        f"{t_pc - t_ivp:.3f} s of its {t_pc:.3f} s around the integration (it evaluates its "
        f"input and output functions at each of the {len(T)} output times and each "
        "evaluation)."
    )

    # where ntrailer's time goes
    from ntrailer.engine.batch import run_engine

    cfg = nt.RunConfig(duration=DURATION, initial=Q0)
    t_cfg = best_of(lambda: nt.RunConfig(duration=DURATION, initial=Q0), args.repeats)
    t_eng = best_of(lambda: run_engine([cfg], record=True), args.repeats)
    steps = len(T) - 1
    print(
        f"\nntrailer's {t_nt * 1e3:.1f} ms: the config {t_cfg * 1e3:.2f} ms, the engine "
        f"(parameters, arrays, the compiled loop: {steps} samples) {t_eng * 1e3:.1f} ms "
        f"({t_eng / steps * 1e9:.0f} ns a sample), the summary and the Result "
        f"{(t_nt - t_cfg - t_eng) * 1e3:.1f} ms"
    )

    if old is not None:
        code = SIMULATE.format(q0=Q0, repeats=args.repeats, duration=DURATION)
        news, olds = [], []
        for _ in range(3):
            olds.append(run_child(code, old))
            news.append(run_child(code, SRC))
        b_old = min(x[0] for x in olds)
        b_new = min(x[0] for x in news)
        same = np.abs(np.array(olds[0][1]) - np.array(news[0][1])).max()
        med = statistics.median(x[0] for x in olds) / statistics.median(x[0] for x in news)
        print(
            "\nagainst the previous release (child processes, alternately, 3 rounds of best "
            f"of {args.repeats}): simulate(duration=20) {b_old * 1e3:.1f} ms before, "
            f"{b_new * 1e3:.1f} ms now: {b_old / b_new:.1f}x faster (median of rounds "
            f"{med:.1f}x); final states differ by {same:.1e}"
        )


if __name__ == "__main__":
    t0 = time.perf_counter()
    main()
    print(f"\n(bench_single took {time.perf_counter() - t0:.0f} s)")

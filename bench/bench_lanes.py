"""The lane engine against the scalar engine and a numpy reference (docs/performance.md).

Run: python bench/bench_lanes.py [--quick] [--asm] [--parts] [--strategies] [--against OLD_SRC]

Vehicle-step as in bench_batch.py (n = 3 unless said, the paper's law, estimator none,
no limits, batch of starts in [0.5, 2]^2). Each figure is the best of several repeats,
the engines measured in turn so that a busy spell hits them alike; quote the ratios.
``--asm`` compiles the lane kernels afresh (a temporary numba cache) and counts the
SIMD registers in their machine code: ymm (AVX2, 4 lanes of float64), zmm (AVX-512).
``--against OLD_SRC`` runs the issue's case (n = 3, batch 10 000, 1 000 samples, the
set-up included, 1 and 2 threads) and the numpy reference in child processes of this
tree and of another checkout's ``src`` folder, alternately, two rounds.
``--parts`` times where a step of the paper's law goes: the kernels of
``_lanes.run_law_block`` called in its order on one block, each left out in turn.
``--strategies`` runs what a user certifies with a sweep: strategies ``paper``, ``safe``
and ``dock`` (n = 3, estimator none, default limits) from the starts of the issue's
sweep grid thinned to 45 x 45 (x, y in [-2, 2], θ = 0: 2 025 runs of 20 s), on the lanes
with 1 and 2 threads in turn, the scalar engine on every fifth start (2 threads), and the
numpy reference of the paper's law, in one run; ``--quick`` repeats each figure twice
instead of three times.
"""

import argparse
import os
import re
import sys
import tempfile
import time

import numpy as np


def rates(cfgs, threads, engines, repeats):
    from ntrailer.engine.batch import simulate_batch

    steps = len(cfgs) * cfgs[0].samples
    best = dict.fromkeys(engines, np.inf)
    for _ in range(repeats):
        for e in engines:
            t0 = time.perf_counter()
            simulate_batch(cfgs, threads=threads, engine=e)
            best[e] = min(best[e], time.perf_counter() - t0)
    return {e: steps / best[e] for e in engines}


def numpy_reference(cfgs):
    """The same step vectorised over the batch in numpy (paper law, estimator none)."""
    from ntrailer.model.vehicle import Vehicle

    veh: Vehicle = cfgs[0].vehicle
    n = veh.n
    L, Lh = np.array(veh.L), np.array(veh.Lh)
    q = np.array([c.initial for c in cfgs], dtype=float)
    au, aw = cfgs[0].gains.alpha_u, cfgs[0].gains.alpha_w
    dt, K = cfgs[0].dt, cfgs[0].samples

    def rate(q, w0, u0):
        out = np.empty_like(q)
        out[:, 2] = w0
        w, u = w0, u0
        for i in range(n):
            b = q[:, 2 + i] - q[:, 3 + i]
            c, s = np.cos(b), np.sin(b)
            w, u = -Lh[i] / L[i] * c * w + s / L[i] * u, Lh[i] * s * w + c * u
            out[:, 3 + i] = w
        th = q[:, n + 2]
        out[:, 0], out[:, 1] = u * np.cos(th), u * np.sin(th)
        return out

    t0 = time.perf_counter()
    for _ in range(K):
        x, y, th = q[:, 0], q[:, 1], q[:, n + 2]
        eth = np.mod(th + np.pi, 2 * np.pi) - np.pi
        sign = np.where(x >= 0, 1.0, -1.0)
        un = au * sign * ((y * y - x * x) * np.cos(eth) - 2 * x * y * np.sin(eth))
        e = np.arctan2(2 * x * y, x * x - y * y) - eth
        wn = aw * (np.mod(e + np.pi, 2 * np.pi) - np.pi)
        w, u = wn, un
        for i in range(n - 1, -1, -1):
            b = q[:, 2 + i] - q[:, 3 + i]
            c, s = np.cos(b), np.sin(b)
            w, u = -L[i] / Lh[i] * c * w + s / Lh[i] * u, L[i] * s * w + c * u
        k1 = rate(q, w, u)
        k2 = rate(q + 0.5 * dt * k1, w, u)
        k3 = rate(q + 0.5 * dt * k2, w, u)
        k4 = rate(q + dt * k3, w, u)
        q = q + dt / 6 * (k1 + 2 * (k2 + k3) + k4)
        bad = ~(np.abs(q) <= 1e9).all(axis=1)  # the check_state of the engines
        d = np.hypot(x, y)
        _ = bad.any(), (d <= 0.01).sum(), np.abs(w).max(), np.abs(u).max()
    return len(cfgs) * K / (time.perf_counter() - t0)


def asm_report():
    import numba

    from ntrailer.engine import lanes as _lanes
    from ntrailer.engine import metrics as mt

    m, nl, n = 6, 64, 3
    X, GT = np.random.rand(m, nl), np.random.rand(n, 8, nl)
    v = np.random.rand(nl)
    kind, p = np.zeros(nl, dtype=np.int64), np.zeros(4 * nl)
    D = np.zeros((3, nl))
    ks = [np.empty((m, nl)) for _ in range(5)]
    w, u = v.copy(), v.copy()
    T = np.empty((2 * n, nl))
    _lanes.tractor_lanes(X, v, v, GT, 0, v.copy(), v.copy(), nl, T)
    _lanes.advance_lanes(
        X, 0.0, v, v, GT, 0, kind, p, 1, 1e-3, D, D.copy(), *ks, w, u, nl, False, T, True
    )
    E = np.empty((3, nl))
    _lanes.law_lanes(X, np.random.rand(_lanes.PL_ROWS, nl), E, v.copy(), v.copy(), nl)
    A = np.zeros((mt.ACCUMULATOR, nl))
    B = np.random.rand(n, nl)
    _lanes.account_lanes(A, B.copy(), B.copy(), X, 1, 0.1, np.random.rand(5, nl), B.copy(), nl)
    mode = np.ones(nl)  # every lane through the inverse chain, limited
    cw, cu, aw, au = v.copy(), v.copy(), v.copy(), v.copy()
    _lanes.command_lanes(mode, w, u, cw, cu, aw, au, np.ones((7, nl)), 1e-3, nl)
    print(f"numba {numba.__version__}; SIMD registers in the lane kernels' machine code:")
    kernels = (
        _lanes.rate_lanes,
        _lanes.advance_lanes,
        _lanes.inverse_joint,
        _lanes.law_lanes,
        _lanes.account_lanes,
        _lanes.command_lanes,
    )
    for f in kernels:
        for a in f.inspect_asm().values():
            counts = {r: len(re.findall(rf"%{r}\d+", a)) for r in ("xmm", "ymm", "zmm")}
            print(f"  {f.__name__}: {counts}")


def parts(nl=128, K=2000, repeats=3):
    """ns per vehicle-step of each kernel of a step, in place (n = 3, one block, 1 thread)."""
    import numba

    from bench_batch import configs
    from ntrailer.control.controller import params
    from ntrailer.engine import lanes as _lanes
    from ntrailer.engine import metrics as mt
    from ntrailer.engine.batch import simulate_batch

    cf = configs(3, nl, K)
    P = np.stack([params(c).P for c in cf])
    G = np.stack([params(c).G for c in cf])
    GT = np.ascontiguousarray(G.transpose(1, 2, 0))
    X0 = np.array([c.initial for c in cf]).T.copy()
    PL = np.stack([P[:, j] for j in (3, 4, 5, 6, 7, 10, 8, 9)])  # controller.P_XD, ...
    GL = np.zeros((5, nl))
    GL[3] = 1.0

    @numba.njit
    def loop(X, PL, GT, GL, K, on):
        m, nl = X.shape
        n = m - 3
        A = np.zeros((mt.ACCUMULATOR, nl))
        A[1] = np.nan  # the jackknife time
        MB, OFF, BM = np.zeros((n, nl)), np.zeros((n, nl)), np.full((n, nl), 1.5)
        XP, XS = np.empty((m, nl)), np.empty((m, nl))
        K1, K2, K3, K4 = np.empty((m, nl)), np.empty((m, nl)), np.empty((m, nl)), np.empty((m, nl))
        DW, DU, T = np.zeros((3, nl)), np.zeros((3, nl)), np.empty((2 * n, nl))
        kind, p = np.zeros(nl, dtype=np.int64), np.zeros(4 * nl)
        wl, ul, bad, aw, au = np.zeros(nl), np.zeros(nl), np.zeros(nl), np.zeros(nl), np.zeros(nl)
        E = np.empty((3, nl))
        alive = np.ones(nl, dtype=np.bool_)
        for k in range(K):
            t = k * 1e-3
            if on[0]:
                _lanes.account_lanes(A, MB, OFF, X, k, t, GL, BM, nl)
            if on[1]:
                _lanes.law_lanes(X, PL, E, wl, ul, nl)
            if on[2]:
                _lanes.tractor_lanes(X, wl, ul, GT, 0, aw, au, nl, T)
            if on[3]:
                _lanes.applied_and_copy(A, aw, au, X, XP, nl)
            if on[4]:
                args = (DW, DU, K1, K2, K3, K4, XS, wl, ul, nl, False, T, on[2])
                _lanes.advance_lanes(X, t, aw, au, GT, 0, kind, p, 1, 1e-3, *args)
            if on[5]:
                _lanes.any_bad(X, bad, alive, nl)

    def ns(on):
        best = np.inf
        for _ in range(repeats):
            t0 = time.perf_counter()
            loop(X0.copy(), PL, GT, GL, K, on)
            best = min(best, time.perf_counter() - t0)
        return best / K / nl * 1e9

    every = np.ones(6, dtype=np.bool_)
    loop(X0.copy(), PL, GT, GL, 10, every)
    simulate_batch(cf[:8], threads=1, engine="lanes")
    t_run = np.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        simulate_batch(cf, threads=1, engine="lanes")
        t_run = min(t_run, time.perf_counter() - t0)
    whole = ns(every)
    print(f"n = 3, one block of {nl} lanes, {K} samples, best of {repeats}, ns a vehicle-step:")
    print(f"  simulate_batch (the block, with its Python set-up): {t_run / (K + 1) / nl * 1e9:.1f}")
    print(f"  the kernels in turn: {whole:.1f}; each left out in turn saves:")
    names = ("accounting", "law", "inverse chain", "applied + copy", "RK4 plant", "state check")
    for i, name in enumerate(names):
        on = every.copy()
        on[i] = False
        print(f"    {name}: {whole - ns(on):.1f}")


def issue_case():
    """One child's line: the lanes at n = 3, batch 10 000, on 1 and 2 threads; numpy."""
    import ntrailer
    from bench_batch import configs
    from ntrailer.engine.batch import simulate_batch

    cf = configs(3, 10_000, 1000)
    for th in (1, 2):
        simulate_batch(cf[:300], threads=th, engine="lanes")
    r = {th: rates(cf, th, ("lanes",), 2)["lanes"] for th in (1, 2)}
    t_np = max(numpy_reference(configs(3, 1000, 100)) for _ in range(2))
    print(
        f"{os.path.dirname(ntrailer.__file__)}: {r[1] / 1e6:.2f} M/s on 1 thread, "
        f"{r[2] / 1e6:.2f} on 2; numpy {t_np / 1e6:.2f} M/s, 1 thread / numpy "
        f"{r[1] / t_np:.1f}; load {os.getloadavg()[0]:.2f}",
        flush=True,
    )


def against(old_src):
    import subprocess

    here = os.path.dirname(os.path.abspath(__file__))
    new_src = os.path.join(os.path.dirname(here), "src")
    code = f"import sys; sys.path.insert(0, {here!r}); import bench_lanes; bench_lanes.issue_case()"
    for _ in range(2):
        for src in (new_src, old_src):
            env = dict(os.environ, PYTHONPATH=src)
            subprocess.run([sys.executable, "-c", code], env=env, check=True)


def strategies(repeats):
    """The lanes and the scalar engine on the strategies a sweep certifies (``--strategies``)."""
    import ntrailer as nt
    from _common import effective_cores, machine
    from bench_batch import configs
    from ntrailer.engine.batch import simulate_batch

    xs = np.linspace(-2.0, 2.0, 45)
    grid = [(x, y, 0.0, 0.0, 0.0, 0.0) for x in xs for y in xs]
    print(machine())
    print(f"best of {repeats}, engines in turn; effective cores now {effective_cores():.2f}")
    print(f"\n{len(grid)} starts of the sweep grid, 20 s at 1 kHz, n = 3, M vehicle-steps/s:")
    head = ("strategy", "lanes, 1 thread", "lanes, 2", "2 / 1", "scalar, 2", "lanes / scalar (2)")
    print("| " + " | ".join(head) + " |")
    print("|---|---|---|---|---|---|")
    for strategy in ("paper", "safe", "dock"):
        cfgs = [nt.RunConfig(strategy=strategy, initial=q, duration=20.0) for q in grid]
        few = cfgs[::5]
        for th in (1, 2):
            simulate_batch(cfgs[:8], threads=th, engine="lanes")
        simulate_batch(few[:8], threads=2, engine="scalar")
        steps, best = len(cfgs) * cfgs[0].samples, {}
        for _ in range(repeats):
            for key, cs, th, engine in (
                ("1", cfgs, 1, "lanes"),
                ("2", cfgs, 2, "lanes"),
                ("s", few, 2, "scalar"),
            ):
                t0 = time.perf_counter()
                simulate_batch(cs, threads=th, engine=engine)
                rate = len(cs) * cs[0].samples / (time.perf_counter() - t0)
                best[key] = max(best.get(key, 0.0), rate)
        assert steps == len(cfgs) * cfgs[0].samples
        r1, r2, rs = best["1"] / 1e6, best["2"] / 1e6, best["s"] / 1e6
        print(
            f"| {strategy} | {r1:.2f} | {r2:.2f} | {r2 / r1:.2f} | {rs:.2f} | {r2 / rs:.2f} |",
            flush=True,
        )
    t_np = max(numpy_reference(configs(3, 2000, 100)) for _ in range(repeats))
    print(f"\nnumpy reference of the paper's law (batch 2000, 1 thread): {t_np / 1e6:.2f} M/s")
    print(f"load average now {os.getloadavg()[0]:.2f}")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true", help="fewer steps and repeats")
    ap.add_argument("--asm", action="store_true", help="only count SIMD registers")
    ap.add_argument("--parts", action="store_true", help="only time the parts of a step")
    ap.add_argument("--against", metavar="OLD_SRC", help="this tree and OLD_SRC in turn")
    ap.add_argument("--strategies", action="store_true", help="only paper, safe and dock")
    args = ap.parse_args()
    if args.strategies:
        sys.path.insert(0, os.path.dirname(__file__))
        strategies(2 if args.quick else 3)
        return
    if args.against:
        against(args.against)
        return
    if args.parts:
        sys.path.insert(0, os.path.dirname(__file__))
        parts()
        return
    if args.asm:
        os.environ["NUMBA_CACHE_DIR"] = tempfile.mkdtemp()  # cached code cannot be inspected
        asm_report()
        return
    sys.path.insert(0, os.path.dirname(__file__))
    from _common import effective_cores, machine
    from bench_batch import configs
    from ntrailer.engine import lanes as _lanes
    from ntrailer.engine.batch import simulate_batch

    repeats = 2 if args.quick else 3
    work = 3e6 if args.quick else 1e7  # vehicle-steps per figure at n = 3
    for th in (1, 2):
        simulate_batch(configs(3, 2, 10), threads=th, engine="lanes")
        simulate_batch(configs(3, 2, 10), threads=th, engine="scalar")
    print(machine())
    print(f"best of {repeats}, engines in turn; effective cores now {effective_cores():.2f}")
    batch = 2_000 if args.quick else 10_000
    print("\n| n | threads | scalar M/s | lanes M/s | lanes / scalar | lanes ns/step (1 thread) |")
    print("|---|---|---|---|---|---|")
    for n in (1, 3, 10, 30):
        steps = int(max(100, work * 3 / max(n, 1) / batch))
        cfgs = configs(n, batch, steps)
        for th in (1, 2):
            r = rates(cfgs, th, ("scalar", "lanes"), repeats)
            ns = f"{1e9 / r['lanes']:.0f}" if th == 1 else ""
            print(
                f"| {n} | {th} | {r['scalar'] / 1e6:.2f} | {r['lanes'] / 1e6:.2f} | "
                f"{r['lanes'] / r['scalar']:.2f} | {ns} |"
            )
    cfgs = configs(3, batch, int(work / batch))
    print("\nblock size (n = 3, 1 thread), M vehicle-steps/s: ", end="")
    best = {}
    keep = _lanes.LANES
    for _ in range(repeats):
        for lanes in (8, 16, 32, 64, 128, 256):
            _lanes.LANES = lanes
            t0 = time.perf_counter()
            simulate_batch(cfgs, threads=1, engine="lanes")
            best[lanes] = min(best.get(lanes, np.inf), time.perf_counter() - t0)
    _lanes.LANES = keep
    steps = len(cfgs) * cfgs[0].samples
    print(", ".join(f"{k} {steps / v / 1e6:.2f}" for k, v in best.items()))
    small = configs(3, 1000 if args.quick else 2000, 100)
    t_np = max(numpy_reference(small) for _ in range(repeats))
    r = rates(cfgs, 1, ("lanes",), repeats)["lanes"]
    print(
        f"\nnumpy vectorised reference of the same step (n = 3, batch {len(small)}, 1 thread "
        f"of numpy): {t_np / 1e6:.2f} M/s; lanes {r / 1e6:.2f} M/s, {r / t_np:.1f} times"
    )
    print("\nestimators and strategies (n = 3, 2 threads), M vehicle-steps/s:")
    print("| case | scalar | lanes | lanes / scalar |")
    print("|---|---|---|---|")
    few = configs(3, batch // 5, int(work / batch))
    cases = {
        "estimator paper, slip pulse": dict(estimator="paper", slip="paper"),
        "estimator model, slip pulse": dict(estimator="model", slip="paper"),
        "strategy safe": dict(strategy="safe"),
        "strategy dock": dict(strategy="dock"),
        "limits u 0.5, w 2": dict(u_max=0.5, w_max=2.0),
    }
    for name, kw in cases.items():
        cs = [c.replace(**kw) for c in few]
        r = rates(cs, 2, ("scalar", "lanes"), repeats)
        print(
            f"| {name} | {r['scalar'] / 1e6:.2f} | {r['lanes'] / 1e6:.2f} | "
            f"{r['lanes'] / r['scalar']:.2f} |"
        )


if __name__ == "__main__":
    main()

"""``ntrailer.Controller.step`` from Python: microseconds a call, by estimator, law and n.

Run: python bench/bench_controller.py [--number N] [--repeats R] [--old SRC]

Each figure is the best of R repeats of N calls (timeit), the repeats of all the
figures taken in turn; the measured state is a list of floats (a numpy array where
said), the states of a simulated run of the same configuration at t = k dt (the
paper's slip pulse, start (1, 0.5)), so the estimators see what they would in a real
loop. With ``--old SRC`` (or ``$NTRAILER_OLD_SRC``), the previous release's
``controller_step`` (the law and the inverse chain only: no estimator, strategy or
limits) is timed in child processes, alternately with this tree's
``Controller.step`` with estimator ``none``.
"""

from __future__ import annotations

import argparse
import statistics
import timeit

import numpy as np

import ntrailer as nt
from _common import SRC, add_old_argument, machine, old_src, run_child, table
from ntrailer.control import controller as ctl

DT = 1e-3


def states(n: int, count: int = 64) -> list[list[float]]:
    """``count`` measured states along a slow circle (every heading near 0.1 rad)."""
    out = []
    for k in range(count):
        a = 0.01 * k
        out.append([1.0 + 0.1 * np.cos(a), 0.5 + 0.1 * np.sin(a)] + [0.1 + 0.01 * a] * (n + 1))
    return out


def stepper(*, n: int = 3, as_array: bool = False, **changes: object):
    """A function that makes one ``Controller.step`` call, at the next sample each time.

    The measurements are the states of a simulated second of the same configuration
    (cycled through), so the controller sees what it would in a real loop.
    """
    cfg = nt.RunConfig(
        vehicle=nt.Vehicle.uniform(n, 0.05, 0.17),
        initial=(1.0, 0.5) + (0.0,) * (n + 1),
        duration=1.0,
        **changes,
    )
    qs = nt.simulate(cfg).state[:-1]
    qs = list(qs) if as_array else qs.tolist()
    ctrl = nt.Controller(cfg)
    ctrl.reset()
    size = len(qs)
    k = [0]

    def one() -> None:
        i = k[0]
        k[0] = i + 1
        ctrl.step(i * DT, qs[i % size])

    one()
    return one


def interleaved(funcs: dict, number: int, repeats: int) -> dict:
    """Best microseconds a call of each function, the repeats taken in turn.

    Interleaving the repeats (each function once per round) spreads a busy spell
    of the shared machine over all the figures instead of spoiling one of them.
    """
    best = dict.fromkeys(funcs, float("inf"))
    for _ in range(repeats):
        for key, f in funcs.items():
            best[key] = min(best[key], timeit.timeit(f, number=number) / number * 1e6)
    return best


def parts(number: int, repeats: int) -> list[list[str]]:
    """Where a call goes (n = 3, model estimator): checks, the compiled call, the rest."""
    ctrl = nt.Controller(initial=(1.0, 0.5, 0.1, 0.1, 0.1, 0.1), estimator="model", slip="paper")
    ctrl.reset()
    q = states(3)[1]
    qa = np.array(q)
    p = ctrl.params
    S = ctrl.state
    W = np.empty(ctl.work_size(3))
    ctl.step_into(p.P, p.G, S, W, 0.0, qa, 0.0, 0.0, 0.0, 0.0, p.T)

    import numba

    @numba.njit
    def nothing(P, G, S, W, t, q, aw, au, olw, olu, T):  # the same arguments, no work
        return 0.0, 0.0, False

    nothing(p.P, p.G, S, W, 0.0, qa, 0.0, 0.0, 0.0, 0.0, p.T)
    best = interleaved(
        {
            "whole": lambda: ctrl.step(0.0, q),
            "check": lambda: ctl._measurement(p, q, S),
            "compiled": lambda: ctl.step_into(p.P, p.G, S, W, 0.0, qa, 0.0, 0.0, 0.0, 0.0, p.T),
            "dispatch": lambda: nothing(p.P, p.G, S, W, 0.0, qa, 0.0, 0.0, 0.0, 0.0, p.T),
            "empty": lambda: None,
        },
        number,
        repeats,
    )
    rest = best["whole"] - best["check"] - best["compiled"]
    rows = [
        ("the whole Controller.step(t, list)", best["whole"]),
        ("checking and unwrapping the measurement (_measurement)", best["check"]),
        ("the compiled step_into called from Python", best["compiled"]),
        ("  of which numba's dispatch (a no-op with the same 11 arguments)", best["dispatch"]),
        ("  of which the step itself", best["compiled"] - best["dispatch"]),
        ("the rest (attribute reads, the applied input, the method call)", rest),
        ("(an empty lambda: timeit's own cost)", best["empty"]),
    ]
    return [[name, f"{us:.2f}"] for name, us in rows]


OLD_STEP = """
import json, timeit
import numpy as np
import ntrailer as nt
n = {n}
veh = nt.Vehicle.uniform(n, 0.05, 0.17)
qs = [[1.0 + 0.1 * np.cos(0.01 * k), 0.5 + 0.1 * np.sin(0.01 * k)] + [0.1 + 1e-4 * k] * (n + 1)
      for k in range(64)]
if hasattr(nt, "Controller"):
    ctrl = nt.Controller(vehicle=veh, initial=tuple(qs[0]))
    ctrl.reset()
    box = [0]
    def one():
        i = box[0]
        box[0] = i + 1
        ctrl.step(i * 1e-3, qs[i % 64])
else:
    from ntrailer.control.law import controller_step
    box = [0]
    def one():
        i = box[0]
        box[0] = i + 1
        controller_step(qs[i % 64], veh)
one()
print(json.dumps(min(timeit.repeat(one, number={number}, repeat={repeats})) / {number} * 1e6))
"""


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--number", type=int, default=20_000, help="calls per repeat")
    ap.add_argument("--repeats", type=int, default=7, help="repeats (best of)")
    add_old_argument(ap)
    args = ap.parse_args()
    old = old_src(args.old)
    N, R = args.number, args.repeats
    stepper(estimator="model")  # load the compiled step
    print(machine())
    print(f"best of {R} repeats of {N} calls; us per call\n")
    cases = [(3, e, "paper", "paper", {"estimator": e}) for e in ("model", "paper", "none")]
    cases += [
        (3, "model", "normalized", "safe", {"law": "normalized", "strategy": "safe"}),
        (3, "model", "paper", "paper, limits", {"u_max": 1.0, "w_max": 2.0, "du_max": 5.0}),
    ]
    cases += [
        (n, e, "paper", "paper", {"estimator": e}) for n in (10, 30) for e in ("model", "none")
    ]
    funcs = {}
    for i, (n, estimator, _law, _strategy, changes) in enumerate(cases):
        changes = {"estimator": estimator, "slip": "paper", **changes}
        for as_array in (False, True):
            funcs[i, as_array] = stepper(n=n, as_array=as_array, **changes)
    best = interleaved(funcs, N, R)
    rows = [
        [*case[:4], f"{best[i, False]:.2f}", f"{best[i, True]:.2f}"] for i, case in enumerate(cases)
    ]
    print(
        table(
            ["n", "estimator", "law", "strategy", "us, list", "us, numpy array"],
            rows,
        )
    )
    print("\nwhere one call goes (n = 3, model estimator), us:\n")
    print(table(["part", "us"], parts(N, R)))
    # the pure core, which copies the state and builds the info dict
    params = ctl.params(nt.RunConfig(estimator="model", slip="paper"))
    S = ctl.init(params, params.q0)
    q = states(3)[1]
    pure = interleaved({"pure": lambda: ctl.step(params, S, 0.0, q)}, N // 4, R)["pure"]
    print(
        f"\nthe pure nt.control.controller.step(params, state, t, q) (a new state and info dict "
        f"each call): {pure:.2f} us"
    )
    if old is not None:
        print(
            "\nagainst the previous release (child processes, alternately, 3 rounds): its "
            "controller_step (law + inverse chain, no estimator, strategy or limits) and "
            "this tree's Controller.step (estimator none, the paper strategy, no limits)\n"
        )
        rows = []
        for n in (3, 10, 30):
            code = OLD_STEP.format(n=n, number=N, repeats=R)
            news, olds = [], []
            for _ in range(3):
                olds.append(run_child(code, old))
                news.append(run_child(code, SRC))
            rows.append(
                [
                    n,
                    f"{min(olds):.2f}",
                    f"{min(news):.2f}",
                    f"{min(news) / min(olds):.2f}",
                    f"{statistics.median(news) / statistics.median(olds):.2f}",
                ]
            )
        print(
            table(
                ["n", "previous, us", "this tree, us", "this / previous", "(median of rounds)"],
                rows,
            )
        )


if __name__ == "__main__":
    main()

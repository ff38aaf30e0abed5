r"""Sensor faults injected into a run: dropouts, outliers, a jittering clock, late samples.

A run's ``faults`` key (``--faults SPEC``, repeatable) lists what goes wrong with the
controller's measurements (``docs/faults.md``):

* ``dropout:T0,T1``: no measurement at the samples from ``T0`` to ``T1`` s (NaN, the
  controller's dropout);
* ``outlier:T,INDEX,DQ``: ``DQ`` (m or rad) added to entry ``INDEX`` of the measured
  ``q = (x_n, y_n, θ_0, …, θ_n)`` at the sample nearest ``T`` s;
* ``jitter:SIGMA_S``: each sample's time off its schedule ``k dt`` by a Gaussian of
  ``σ`` s (below ``dt``);
* ``late:P,S``: a share ``P`` of the samples ``S`` s late.

The sample times are drawn from ``seed`` (a stream of their own, apart from the
noise's). A sample whose time does not follow the last stepped one (a late sample
overtaken by the next) is refused by the controller, as :meth:`Controller.step
<ntrailer.control.controller.Controller.step>` refuses it, and the command is held. The plant
holds each command from its sample's time to the next one's
(:data:`ntrailer.engine.scalar.run_faulted`); the summary's times stay on the ``k dt`` grid.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..errors import InputError

__all__ = [
    "COLUMNS",
    "FAULT_KINDS",
    "Fault",
    "columns",
    "parse_fault",
    "report",
    "schedule",
    "schedule_on",
]

FloatArray = NDArray[np.float64]

FAULT_KINDS = {
    "dropout": ("T0", "T1"),
    "outlier": ("T", "INDEX", "DQ"),
    "jitter": ("SIGMA_S",),
    "late": ("P", "S"),
}
"""Each fault's values, in the order of its spec."""

SPEC_HELP = "dropout:T0,T1, outlier:T,INDEX,DQ, jitter:SIGMA_S or late:P,S"

MAX_STOPS = 64  # controlled stops recorded per run (more are counted, not detailed)
STREAM = 24  # the faults' random stream: default_rng([seed, STREAM])


@dataclass(frozen=True)
class Fault:
    """One parsed fault: its ``kind`` (:data:`FAULT_KINDS`) and its values (s, m, rad)."""

    kind: str
    values: tuple[float, ...]

    @property
    def spec(self) -> str:
        """The spec text, normalized (``repr`` of each value: it reads back exactly)."""
        texts = [
            str(int(v)) if self.kind == "outlier" and i == 1 else repr(v)
            for i, v in enumerate(self.values)
        ]
        return f"{self.kind}:{','.join(texts)}"


def parse_fault(text: Any, n: int) -> Fault:
    """The :class:`Fault` of a spec such as ``"dropout:2.0,2.4"``; InputError naming it.

    Parameters
    ----------
    text : str
    n : int
        Trailers (an outlier's ``INDEX`` is below ``n + 3``).
    """
    if not isinstance(text, str):
        raise InputError(f"faults: {text!r} must be a text spec ({SPEC_HELP})")
    kind, sep, rest = text.strip().partition(":")
    if kind not in FAULT_KINDS or not sep:
        raise InputError(f"faults: {text!r} is not a fault spec; one of {SPEC_HELP}")
    names = FAULT_KINDS[kind]
    items = [s.strip() for s in rest.split(",")]
    if len(items) != len(names):
        raise InputError(
            f"faults: {text!r}: {kind} takes {len(names)} value(s), {kind}:{','.join(names)}"
        )
    values = []
    for name, item in zip(names, items):
        try:
            v = float(item)
        except ValueError:
            raise InputError(f"faults: {text!r}: {name} = {item!r} is not a number") from None
        if not math.isfinite(v):
            raise InputError(f"faults: {text!r}: {name} = {item} must be finite")
        values.append(v)
    bad = _check(kind, values, n)
    if bad:
        raise InputError(f"faults: {text!r}: {bad}")
    return Fault(kind, tuple(values))


def _check(kind: str, v: list[float], n: int) -> str:
    """Why the values of a fault are wrong ('' if they are not)."""
    if kind == "dropout" and not 0.0 <= v[0] < v[1]:
        return f"T0 = {v[0]:g} s and T1 = {v[1]:g} s must be 0 <= T0 < T1"
    if kind == "outlier":
        if v[0] < 0.0:
            return f"T = {v[0]:g} s must be >= 0"
        if v[1] != int(v[1]) or not 0 <= v[1] < n + 3:
            return f"INDEX = {v[1]:g} must be an integer 0 … {n + 2} (x_n, y_n, θ_0..θ_{n})"
    if kind == "jitter" and v[0] < 0.0:
        return f"SIGMA_S = {v[0]:g} s must be >= 0"
    if kind == "late" and not (0.0 <= v[0] <= 1.0 and v[1] >= 0.0):
        return f"P = {v[0]:g} must be in [0, 1] and S = {v[1]:g} s >= 0"
    return ""


def check_run(faults: tuple[str, ...], dt: float, duration: float, n: int) -> None:
    """The rules that join the faults with the run (each spec alone is checked).

    A fault after the run's end is allowed (it never happens): a sweep checks its
    configuration on a short run.
    """
    for text in faults:
        f = parse_fault(text, n)
        if f.kind == "jitter" and f.values[0] >= dt:
            raise InputError(
                f"faults: {text!r}: SIGMA_S = {f.values[0]:g} s must be below dt = {dt:g} s"
            )


def schedule(config: Any) -> dict[str, Any]:
    """The injected faults of a run, sample by sample (seeded by ``config.seed``).

    Returns
    -------
    dict
        ``tau`` (K,): each sample's time (s); ``add`` (K, n + 3): what is added to the
        measurement (NaN: missing); ``dropouts``: the ``(T0, T1)`` intervals;
        ``outliers``: ``(t, index, dq)`` of each outlier at its sample.
    """
    return schedule_on(config.faults, config.vehicle.n, config.dt, config.samples, config.seed)


def schedule_on(
    faults: tuple[str, ...], n: int, dt: float, samples: int, seed: int
) -> dict[str, Any]:
    """:func:`schedule` on a grid of its own: ``samples`` samples ``dt`` s apart.

    The Gymnasium env's steps (``control_period`` samples each) are such a grid.
    """
    K, m = samples, n + 3
    parsed = [parse_fault(t, n) for t in faults]
    rng = np.random.default_rng([seed, STREAM])
    tau = np.arange(K) * dt
    add = np.zeros((K, m))
    for f in parsed:
        if f.kind == "jitter" and f.values[0] > 0.0:
            tau = tau + rng.standard_normal(K) * f.values[0]
        elif f.kind == "late" and f.values[0] > 0.0:
            tau = tau + np.where(rng.random(K) < f.values[0], f.values[1], 0.0)
    tau[0] = 0.0  # the run starts with a sample
    tau = np.maximum(tau, 0.0)
    dropouts, outliers = [], []
    for f in parsed:
        if f.kind == "dropout":
            t0, t1 = f.values
            add[(tau >= t0) & (tau <= t1)] = np.nan
            dropouts.append((t0, t1))
        elif f.kind == "outlier":
            k = int(round(f.values[0] / dt))
            if k >= K:  # after the run's end: it never happens
                continue
            add[k, int(f.values[1])] += f.values[2]
            outliers.append((float(tau[k]), int(f.values[1]), f.values[2]))
    return {"tau": tau, "add": add, "dropouts": dropouts, "outliers": outliers}


# the compiled loop's outputs (ntrailer.engine.scalar.run_faulted): the per-run vector FOUT
(F_REFUSED, F_DW, F_DU, F_RATIO, F_OUTSIDE, F_STEPS, F_WMAX, F_UMAX, F_NSTOPS) = range(9)
(F_NPRED, F_TPRED, F_NREJ, F_NDROP, F_NSTOP) = range(9, 14)
FOUT = 14
# per recorded stop: start, standstill, resumed (s; NaN if not), distance (m), speed (m/s)
STOP_COLUMNS = 5
# per recorded row: measurement status of the last step, rejected entries, refused samples
(FREC_MODE, FREC_REJECTED, FREC_REFUSED) = range(3)
FREC = 3


COLUMNS = (
    "dropouts",
    "predicted_time",
    "rejected_samples",
    "refused_samples",
    "controlled_stops",
    "stop_distance_max",
    "worst_rate_ratio",
    "commands_outside_limits",
)
"""What a sweep with faults adds to ``runs.csv`` for each run (:func:`columns`)."""


def columns(fout: FloatArray, stops: FloatArray) -> FloatArray:
    """A run's :data:`COLUMNS` from its compiled loop's outputs, as :func:`report` reads them.

    Dropouts, the time driven on the prediction (s), rejected and refused samples,
    controlled stops, the longest distance a recorded stop took (m; NaN without a stop),
    the worst command step as a share of its rate limit (:func:`report`'s
    ``worst_command_step["rate_ratio"]``), and the steps whose command left the limits.
    """
    nst = int(min(fout[F_NSTOPS], MAX_STOPS))
    distance = float(np.max(stops[:nst, 3])) if nst else math.nan
    return np.array(
        [
            fout[F_NDROP],
            fout[F_TPRED],
            fout[F_NREJ],
            fout[F_REFUSED],
            fout[F_NSTOP],
            distance,
            fout[F_RATIO],
            fout[F_OUTSIDE],
        ]
    )


def report(
    sched: dict[str, Any], fout: FloatArray, stops: FloatArray, frec: FloatArray, t: FloatArray
) -> dict[str, Any]:
    """The ``summary["faults"]`` of a run with faults (``docs/result-schema.md``).

    Parameters
    ----------
    sched : dict
        :func:`schedule`.
    fout, stops, frec : ndarray
        The compiled loop's outputs (:data:`FOUT`, ``(MAX_STOPS, STOP_COLUMNS)``,
        ``(rows, FREC)``).
    t : ndarray
        The recorded rows' times (s).
    """
    nst = int(min(fout[F_NSTOPS], MAX_STOPS))

    def opt(x: float) -> float | None:
        return None if math.isnan(x) else float(x)

    rows = min(len(t), frec.shape[0])
    rejected = t[:rows][frec[:rows, 1] > 0]
    return {
        "dropouts_injected": [list(d) for d in sched["dropouts"]],
        "outliers_injected": [list(o) for o in sched["outliers"]],
        "dropouts": int(fout[F_NDROP]),
        "predicted_samples": int(fout[F_NPRED]),
        "predicted_time": float(fout[F_TPRED]),
        "rejected_samples": int(fout[F_NREJ]),
        "rejected_times": [float(x) for x in rejected],
        "refused_samples": int(fout[F_REFUSED]),
        "controlled_stops": int(fout[F_NSTOP]),
        "stops": [
            {
                "t": float(s[0]),
                "standstill": opt(s[1]),
                "resumed": opt(s[2]),
                "distance": float(s[3]),
                "speed": float(s[4]),
            }
            for s in stops[:nst]
        ],
        "worst_command_step": {
            "w0": float(fout[F_DW]),
            "u0": float(fout[F_DU]),
            "rate_ratio": float(fout[F_RATIO]),
        },
        "commands_outside_limits": int(fout[F_OUTSIDE]),
        "steps": int(fout[F_STEPS]),
    }

r"""The packed vectors of the compiled step, each declared once: name, size, unit, meaning.

The compiled step (:mod:`ntrailer.control.controller`), the engines (:mod:`ntrailer.engine.scalar`,
:mod:`ntrailer.engine.lanes`) and the metrics (:mod:`ntrailer.engine.metrics`) pass their data as
flat
float vectors, because numba compiles loops over flat arrays best. What each slot holds
is declared here, once, as a :class:`Layout` of :class:`Field`\ s; everything else follows
from the declarations:

- the offsets the kernels index with (``P_DT``, ``S_PHASE``, ``ACC_MAX_W``, ...), and the
  codes of phases, strategies, estimators, laws, slip kinds and run status
  (``PHASE_REVERSE``, ``STRATEGY_DOCK``, ...), written as plain integer constants to
  :mod:`ntrailer.control._offsets` by ``python -m ntrailer.control.layout`` (numba folds them into
  the
  compiled code; ``tests/test_layout.py`` checks that the file is current);
- named access from Python, over the same memory (drake's ``namedview``)::

      >>> import numpy as np
      >>> from ntrailer.control.layout import STATE
      >>> S = np.zeros(STATE.size(n=1, delay=0))
      >>> view = STATE.view(S, n=1, delay=0)
      >>> view.phase = 2.0
      >>> S[STATE.offset("phase")], view.qprev.shape
      (np.float64(2.0), (4,))

- the tables of ``docs/controller.md`` (:meth:`Layout.markdown`).

A layout has fixed fields first, then a *tail* of fields whose sizes depend on the
vehicle (``n`` trailers, ``m = n + 3`` state entries) or on the measurement delay ``D``;
the tail's offsets are computed at run time by the kernels from those sizes.
"""

from __future__ import annotations

import functools
import sys
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

__all__ = [
    "ACCUMULATOR",
    "CODES",
    "DOCK",
    "Field",
    "Layout",
    "METRIC_ROW",
    "PARAMETERS_FIXED",
    "RECORD",
    "SAFE",
    "STATE",
    "generate",
    "layouts",
    "parameters",
]

Size = int | Callable[[Mapping[str, int]], int]


@dataclass(frozen=True)
class Field:
    """One field of a packed vector.

    Parameters
    ----------
    name : str
        Its name (a Python identifier); the kernels' constant is the layout's prefix
        and the name in capitals.
    size : int or callable
        Number of slots: an int for a fixed field, or ``f(sizes) -> int`` of the run's
        sizes (``n``, ``m``, ``delay``) for a tail field.
    unit : str
        SI unit of its values (``""``: none, a count or a code).
    doc : str
        What it holds.
    size_doc : str
        The size in words, for a tail field (``"n + 3"``).
    """

    name: str
    size: Size = 1
    unit: str = ""
    doc: str = ""
    size_doc: str = ""

    def length(self, sizes: Mapping[str, int] | None = None) -> int:
        """Its number of slots for the run's ``sizes`` (``n``, ``m``, ``delay``).

        A fixed field needs no sizes.
        """
        if isinstance(self.size, int):
            return self.size
        if sizes is None:
            raise ValueError(f"{self.name}: a tail field's size needs the run's sizes")
        return int(self.size(sizes))


@dataclass(frozen=True)
class Layout:
    """A packed vector's fields, in order: fixed fields, then a tail of run-sized ones.

    Parameters
    ----------
    name : str
        What the vector is (``"parameters"``).
    prefix : str
        The kernels' constants' prefix (``"P_"``).
    fields : tuple of Field
        The fixed fields, in order from slot 0.
    tail : tuple of Field
        Fields after the fixed ones whose sizes depend on the run.
    symbol : str
        The vector's name in the kernels and the docs (``"P"``).
    """

    name: str
    prefix: str
    fields: tuple[Field, ...]
    tail: tuple[Field, ...] = ()
    symbol: str = ""

    def __post_init__(self) -> None:
        names = [f.name for f in (*self.fields, *self.tail)]
        if len(set(names)) != len(names):
            raise ValueError(f"{self.name}: a field name is declared twice")
        for f in self.fields:
            if not isinstance(f.size, int) or f.size < 1:
                raise ValueError(f"{self.name}.{f.name}: a fixed field needs an int size >= 1")

    @property
    def names(self) -> tuple[str, ...]:
        """The fixed fields' names, in order."""
        return tuple(f.name for f in self.fields)

    @property
    def fixed_size(self) -> int:
        """Slots of the fixed fields (where the tail begins)."""
        return sum(f.length() for f in self.fields)

    def _sizes(self, **sizes: int) -> dict[str, int]:
        out = dict(sizes)
        if "n" in out:
            out.setdefault("m", out["n"] + 3)
        return out

    def spans(self, **sizes: int) -> Iterator[tuple[Field, int, int]]:
        """Each field with its first slot and its length, tail included for ``sizes``."""
        at = 0
        resolved = self._sizes(**sizes)
        for f in (*self.fields, *(self.tail if sizes else ())):
            length = f.length(resolved)
            yield f, at, length
            at += length

    def offset(self, name: str, **sizes: int) -> int:
        """The first slot of field ``name`` (a tail field needs the run's sizes)."""
        for f, at, _ in self.spans(**sizes):
            if f.name == name:
                return at
        raise KeyError(f"{self.name} has no field {name!r}")

    def size(self, **sizes: int) -> int:
        """Total slots for the run's sizes (``n``, ``delay``); the fixed part without them."""
        if not sizes:
            return self.fixed_size
        return sum(length for _, _, length in self.spans(**sizes))

    def constants(self) -> dict[str, int]:
        """The kernels' constants: ``PREFIX_NAME`` -> first slot.

        One for each fixed field and for the first tail field, and ``PREFIX_SIZE``,
        the fixed part's size.
        """
        out: dict[str, int] = {}
        at = 0
        for f in self.fields:
            out[self.prefix + f.name.upper()] = at
            at += f.length()
        if self.tail:
            out[self.prefix + self.tail[0].name.upper()] = at
        out[self.prefix + "SIZE"] = at
        return out

    def view(self, array: NDArray[np.float64], **sizes: int) -> NamedView:
        """Named access to ``array`` with this layout, over its memory (no copy)."""
        return NamedView(self, array, self._sizes(**sizes) if sizes else {})

    def markdown(self) -> str:
        """The layout as a Markdown table: slots, field, what it holds, unit."""
        rows = [
            f"| slots ({self.symbol or self.prefix[:-1]}) | field | holds | unit |",
            "|---|---|---|---|",
        ]
        at = 0
        for f in self.fields:
            size = f.length()
            slots = str(at) if size == 1 else f"{at} … {at + size - 1}"
            rows.append(f"| {slots} | `{f.name}` | {f.doc} | {f.unit or '—'} |")
            at += size
        for f in self.tail:
            rows.append(f"| then {f.size_doc} | `{f.name}` | {f.doc} | {f.unit or '—'} |")
        return "\n".join(rows)


class NamedView:
    """Fields of a packed vector read and written by name (see :meth:`Layout.view`).

    A field of one slot reads as a float; a longer field as a NumPy view of its slots,
    so writing into it writes the vector.
    """

    __slots__ = ("_array", "_layout", "_spans")

    def __init__(self, layout: Layout, array: NDArray[np.float64], sizes: dict[str, int]):
        spans = {f.name: (at, length, f) for f, at, length in layout.spans(**sizes)}
        end = max((at + length for at, length, _ in spans.values()), default=0)
        if array.shape[-1] < end:
            raise ValueError(
                f"{layout.name}: the vector has {array.shape[-1]} slots, its layout {end}"
            )
        object.__setattr__(self, "_layout", layout)
        object.__setattr__(self, "_array", array)
        object.__setattr__(self, "_spans", spans)

    def __getattr__(self, name: str) -> Any:
        try:
            at, length, f = self._spans[name]
        except KeyError:
            raise AttributeError(f"{self._layout.name} has no field {name!r}") from None
        if length == 1 and isinstance(f.size, int):
            return float(self._array[..., at]) if self._array.ndim == 1 else self._array[..., at]
        return self._array[..., at : at + length]

    def __setattr__(self, name: str, value: Any) -> None:
        try:
            at, length, f = self._spans[name]
        except KeyError:
            raise AttributeError(f"{self._layout.name} has no field {name!r}") from None
        if length == 1 and isinstance(f.size, int):
            self._array[..., at] = value
        else:
            self._array[..., at : at + length] = value

    def __dir__(self) -> list[str]:
        return list(self._spans)

    def asdict(self) -> dict[str, Any]:
        """Every field by name: floats, and copies of the longer fields."""
        out: dict[str, Any] = {}
        for name in self._spans:
            value = getattr(self, name)
            out[name] = value.copy() if isinstance(value, np.ndarray) else value
        return out

    def __repr__(self) -> str:
        return f"<{self._layout.name}: {', '.join(self._spans)}>"


def _fields(*rows: tuple[str, int, str, str]) -> tuple[Field, ...]:
    return tuple(Field(name, size, unit, doc) for name, size, unit, doc in rows)


# --- the strategies' parameter blocks ----------------------------------------------------
SAFE = Layout(
    "the approach's parameters (SafeStrategy)",
    "SAFE_",
    _fields(
        ("speed", 1, "m/s", "the approach's cruise speed"),
        ("radius", 1, "m", "the approach's turn radius"),
        ("lookahead", 1, "m", "the pure-pursuit lookahead"),
        ("x_stage", 1, "m", "the staging pose's distance out on the goal's axis"),
        ("park_u_max", 1, "m/s", "the bound on u while parking"),
        ("park_w_max", 1, "rad/s", "the bound on ω while parking"),
        ("train_radius", 1, "m", "the tightest circle the train follows"),
        ("accel", 1, "m/s²", "the approach's acceleration"),
        ("steer_rate", 1, "rad/s", "the approach's steering rate"),
        ("stage_heading", 1, "rad", "staged: heading within this of the goal's"),
        ("stage_lateral", 1, "m", "staged: within this of the goal's axis"),
        ("loose_direct", 1, "", "1: park directly from loosely aligned starts"),
    ),
    symbol="sp",
)
""":meth:`ntrailer.control.strategy.SafeStrategy.as_array`: the approach of ``safe``, ``dock`` and
``follow``'s forward sections."""

DOCK = Layout(
    "the dock's parameters (DockStrategy)",
    "DOCKING_",
    _fields(
        ("x_stage", 1, "m", "the staging pose's distance out on the goal's axis"),
        ("lateral", 1, "m", "staged: within this of the goal's axis"),
        ("heading", 1, "rad", "staged: heading within this of the goal's"),
        ("beta", 1, "rad", "staged: every joint within this of straight"),
        ("speed", 1, "m/s", "the reverse's speed"),
        ("decel", 1, "m/s²", "the reverse's deceleration to a stop at the goal"),
        ("accel", 1, "m/s²", "the reverse's acceleration (a standing train: |u_n| ≤ accel·Δt)"),
        ("k_heading", 1, "1/m", "the reverse's heading gain"),
        ("k_lateral", 1, "1/m²", "the reverse's lateral gain"),
        ("x_direct", 1, "m", "a start staged this far out reverses directly"),
    ),
    symbol="dp",
)
""":meth:`ntrailer.control.strategy.DockStrategy.as_array`."""

# --- the controller's parameters P -------------------------------------------------------
PARAMETERS_FIXED = Layout(
    "parameters",
    "P_",
    (
        *_fields(
            ("n", 1, "", "number of trailers n"),
            ("dt", 1, "s", "sample time Δt"),
            ("sub", 1, "", "RK4 substeps of the `model` estimator's prediction"),
            ("xd", 1, "m", "goal x_d"),
            ("yd", 1, "m", "goal y_d"),
            ("thd", 1, "rad", "goal heading θ_d"),
            ("cg", 1, "", "cos θ_d"),
            ("sg", 1, "", "sin θ_d"),
            ("au", 1, "1/(m·s)", "α_u of eq. 16"),
            ("aw", 1, "1/s", "α_ω of eq. 16"),
            ("law", 1, "", "law code (LAW_PAPER, LAW_NORMALIZED)"),
            ("est", 1, "", "estimator code (ESTIMATOR_NONE, _PAPER, _MODEL)"),
            ("kzg", 1, "", "the filter's gain 1 − e^{−k_z Δt} (1: no filter)"),
            ("strat", 1, "", "strategy code (STRATEGY_PAPER, _SAFE, _DOCK, _FOLLOW)"),
            ("open", 1, "", "1: open loop"),
            ("wmax", 1, "rad/s", "bound on |ω_0| (inf: none)"),
            ("umax", 1, "m/s", "bound on |u_0| (inf: none)"),
            ("dwmax", 1, "rad/s²", "bound on |dω_0/dt| (inf: none)"),
            ("dumax", 1, "m/s²", "bound on |du_0/dt| (inf: none)"),
            ("scale", 1, "", "saturation: 1 scale, 0 clip"),
            ("delay", 1, "samples", "measurement delay D"),
            ("pkw", 1, "rad/s", "bound on |ω_0| while parking (strategy safe)"),
            ("pku", 1, "m/s", "bound on |u_0| while parking (strategy safe)"),
            ("olw", 1, "rad/s", "a constant open-loop ω_0"),
            ("olu", 1, "m/s", "a constant open-loop u_0"),
        ),
        Field(
            "safe",
            SAFE.fixed_size,
            "m, rad, m/s…",
            "the approach of safe and dock (`SAFE_` fields)",
        ),
        Field("dock", DOCK.fixed_size, "m, rad, m/s…", "the dock's parameters (`DOCKING_` fields)"),
        *_fields(
            ("car", 1, "", "1: a car-like tractor's constraints are enforced"),
            ("ell", 1, "m", "its wheelbase ℓ"),
            ("phimax", 1, "rad", "its steering limit φ_max"),
            ("phirate", 1, "rad/s", "its steering-rate limit (inf: none)"),
        ),
        Field(
            "track",
            SAFE.fixed_size,
            "m, rad, m/s…",
            "the approach's parameters for follow's forward sections (`SAFE_` fields)",
        ),
        *_fields(
            ("rev", 1, "", "1: the dock reverses by the LQ steering feedback (car-like)"),
            ("plan", 1, "", "1: the dock tracks a planned manoeuvre (table T)"),
            ("planh", 1, "s", "the plan's reference step h"),
            ("plank", 1, "", "the reference's last row K (a batch pads the tables)"),
            ("kz", 1, "rad/s", "k_z (inf: no filter), for the filter gain of an irregular sample"),
            ("stopdu", 1, "m/s²", "the controlled stop's deceleration of |u_0| (docs/faults.md)"),
            ("stopdw", 1, "rad/s²", "the controlled stop's deceleration of |ω_0|"),
        ),
    ),
    tail=(
        Field(
            "gains",
            lambda s: s["n"] + 3,
            "1/m², 1/m, 1",
            "the LQ reverse's gains K on (y_n, θ_0 − θ_d … θ_n − θ_d, κ); zeros if unused",
            "n + 3",
        ),
    ),
    symbol="P",
)
"""The controller's parameters declared here; :func:`parameters` adds the run keys'."""


@functools.cache
def parameters() -> Layout:
    """The controller's parameters (:func:`ntrailer.control.controller.params`), read-only in a run.

    The fields of :data:`PARAMETERS_FIXED`, then one slot for each run key that reaches
    the controller as it is (:attr:`ntrailer.config.run.Key.controller`, named after the
    key), then the tail. The table is read when first asked (``ntrailer.config.run``
    imports modules that import this one).
    """
    from ..config.run import CONTROLLER_KEYS

    keyed = tuple(Field(k.name, 1, k.unit, k.meaning) for k in CONTROLLER_KEYS)
    fixed = PARAMETERS_FIXED
    return Layout(fixed.name, fixed.prefix, fixed.fields + keyed, fixed.tail, fixed.symbol)


# --- the controller's state S ------------------------------------------------------------
STATE = Layout(
    "controller state",
    "S_",
    _fields(
        ("k", 1, "", "samples stepped, k"),
        ("phase", 1, "", "phase code (PHASE_UNDECIDED = −1, PHASE_APPROACH … PHASE_PLAN)"),
        ("dw", 1, "rad/s", "filtered slip estimate δ̂_ω"),
        ("du", 1, "m/s", "filtered slip estimate δ̂_u"),
        ("raww", 1, "rad/s", "raw slip estimate δ_ω"),
        ("rawu", 1, "m/s", "raw slip estimate δ_u"),
        ("outw", 1, "rad/s", "last command ω_0, after the limits"),
        ("outu", 1, "m/s", "last command u_0, after the limits"),
        ("wn", 1, "rad/s", "last trailer's command ω_n = law − δ̂"),
        ("un", 1, "m/s", "last trailer's command u_n = law − δ̂"),
        ("wantw", 1, "rad/s", "tractor command ω_0 before the limits"),
        ("wantu", 1, "m/s", "tractor command u_0 before the limits"),
        (
            "ptime",
            1,
            "s",
            "time the final manoeuvre began (park, reverse, plan; NaN until then; 0: paper)",
        ),
        ("phi", 1, "rad", "a car-like tractor's steering angle φ"),
        # the measurement gate (controller.gate_into; docs/faults.md)
        ("kgate", 1, "", "the sample count k at which the gate last ran (−1: never)"),
        ("tlast", 1, "s", "time of the last step"),
        ("tmeas", 1, "s", "time of the last fully measured sample"),
        ("meas", 1, "", "the last step's measurement status (controller.MEASUREMENT)"),
        ("age", 1, "s", "its age: time since the last fully measured sample"),
        ("nconf", 1, "", "consecutive rejected samples consistent with each other"),
        ("npred", 1, "", "samples controlled on a (partial) prediction"),
        ("tpred", 1, "s", "time controlled on a (partial) prediction"),
        ("nrej", 1, "", "rejected samples"),
        ("ndrop", 1, "", "dropouts"),
        ("nstop", 1, "", "controlled stops"),
        ("rej", 1, "", "entries rejected in the last step"),
        ("step", 1, "s", "the last step's real elapsed time"),
        (
            "innovp",
            1,
            "m",
            "the last step's innovation in position (a bound on it where "
            "the gate did not predict: controller.within_gate)",
        ),
        ("innova", 1, "rad", "the last step's worst innovation in a heading (or a bound)"),
        (
            "short",
            1,
            "s",
            "how long the stopped dock has measured the last trailer short of "
            "the goal's line (strategy.stop_resumes)",
        ),
    ),
    tail=(
        Field(
            "qprev",
            lambda s: s["m"],
            "m, m, rad…",
            "previous measurement q(k−1), unwrapped",
            "n + 3",
        ),
        Field(
            "joint_offsets",
            lambda s: s["n"],
            "rad",
            "the multiple of 2π that puts β_i(0) in (−π, π]",
            "n",
        ),
        Field(
            "ring",
            lambda s: 4 * (s["delay"] + 1),
            "rad/s, m/s",
            "the estimators' ring, a slot per sample k mod (D + 1): applied (ω_0, u_0), "
            "commanded (ω_n, u_n)",
            "4 (D + 1)",
        ),
        Field(
            "gate_estimate",
            lambda s: s["m"],
            "m, m, rad…",
            "the gate's estimate q̂ (controller.gate_offset)",
            "n + 3",
        ),
        Field("gate_raw", lambda s: s["m"], "m, m, rad…", "the last raw measurement", "n + 3"),
        Field("segment", 1, "", "strategy follow: the last trailer's path segment", "1"),
    ),
    symbol="S",
)
"""The controller's state (:func:`ntrailer.control.controller.init`), changed by every step."""

# --- the metrics: the accumulator and the row --------------------------------------------
ACCUMULATOR = Layout(
    "metrics accumulator",
    "ACC_",
    _fields(
        ("last_out", 1, "", "the last sample outside the settling tolerance (−1: none)"),
        ("jk_t", 1, "s", "time of the first jackknife (NaN: none)"),
        ("jk_j", 1, "", "its joint, 1 … n"),
        ("jk_a", 1, "rad", "its angle"),
        ("max_w", 1, "rad/s", "largest |ω_0| applied"),
        ("max_u", 1, "m/s", "largest |u_0| applied"),
        ("status", 1, "", "status code (STATUS_OK …)"),
        ("fail_t", 1, "s", "time the run failed (NaN: it did not)"),
        ("steps", 1, "", "samples applied"),
        ("posed", 1, "", "1: the last sample was at the goal, the train straight"),
        ("last_undocked", 1, "", "the last sample not docked (−1: none)"),
        ("last_w", 1, "rad/s", "the last ω_0 applied"),
        ("last_u", 1, "m/s", "the last u_0 applied"),
        ("track_sum", 1, "m²", "strategy follow: sum of the squared tracking errors"),
        ("track_max", 1, "m", "its largest tracking error"),
        ("track_n", 1, "", "its samples tracked"),
        ("track_end", 1, "m", "its distance from the path's end"),
    ),
    symbol="acc",
)
"""What :func:`~ntrailer.engine.metrics.sample` and :func:`~.metrics.applied` accumulate."""

METRIC_ROW = Layout(
    "metrics row",
    "M_",
    _fields(
        ("final_position_error", 1, "m", "last trailer's distance from the goal at the end"),
        ("final_heading_error", 1, "rad", "its heading error at the end, wrapped"),
        ("settling_time", 1, "s", "time from which it stays within 1 cm and 1° (NaN: never)"),
        ("max_abs_w0", 1, "rad/s", "largest |ω_0| applied"),
        ("max_abs_u0", 1, "m/s", "largest |u_0| applied"),
        ("jackknife_time", 1, "s", "first jackknife (NaN: none)"),
        ("jackknife_joint", 1, "", "its joint"),
        ("jackknife_angle", 1, "rad", "its angle"),
        ("stopped_on_jackknife", 1, "", "1: the run ended at it"),
        ("samples", 1, "", "samples applied"),
        ("park_time", 1, "s", "time the final manoeuvre began"),
        ("status", 1, "", "status code (STATUS_OK …)"),
        ("failure_time", 1, "s", "time the run failed (NaN: it did not)"),
        ("docked", 1, "", "1: docked (1 cm, 1°, joints within 1°, stopped)"),
        ("dock_time", 1, "s", "time from which it stayed docked"),
        ("tracking_error_rms", 1, "m", "strategy follow: RMS distance from the path"),
        ("tracking_error_max", 1, "m", "its largest distance"),
        ("end_error", 1, "m", "its distance from the path's end at the end"),
    ),
    symbol="row",
)
""":func:`~ntrailer.engine.metrics.finish`'s row, one per run (:data:`~.metrics.METRICS`)."""

RECORD = Layout(
    "record",
    "REC_",
    _fields(
        ("w0", 1, "rad/s", "tractor input ω_0 applied over the sample"),
        ("u0", 1, "m/s", "tractor input u_0 applied over the sample"),
        ("w0_wanted", 1, "rad/s", "ω_0 before the limits"),
        ("u0_wanted", 1, "m/s", "u_0 before the limits"),
        ("wn", 1, "rad/s", "last trailer's command ω_n"),
        ("un", 1, "m/s", "last trailer's command u_n"),
        ("slip_w", 1, "rad/s", "true slip δ_ω"),
        ("slip_u", 1, "m/s", "true slip δ_u"),
        ("raw_w", 1, "rad/s", "raw slip estimate"),
        ("raw_u", 1, "m/s", "raw slip estimate"),
        ("est_w", 1, "rad/s", "filtered slip estimate δ̂_ω"),
        ("est_u", 1, "m/s", "filtered slip estimate δ̂_u"),
        ("phase", 1, "", "phase code"),
    ),
    symbol="rec",
)
"""The per-sample record's columns (:data:`ntrailer.engine.scalar.RECORD`)."""

# --- the lane engine's per-lane rows (ntrailer.engine.lanes: one column per lane) --------------
LANE_PARAMETERS = Layout(
    "a lane's law parameters",
    "LP_",
    _fields(
        ("xd", 1, "m", "goal x_d"),
        ("yd", 1, "m", "goal y_d"),
        ("thd", 1, "rad", "goal heading θ_d"),
        ("cg", 1, "", "cos θ_d"),
        ("sg", 1, "", "sin θ_d"),
        ("law", 1, "", "law code"),
        ("au", 1, "1/(m·s)", "α_u of eq. 16"),
        ("aw", 1, "1/s", "α_ω of eq. 16"),
    ),
    symbol="PL",
)
"""The rows of ``PL`` (a block's lane parameters), copied from the fields of :data:`PARAMETERS`
of the same names."""

LANE_LIMITS = Layout(
    "a lane's limits",
    "LL_",
    _fields(
        ("wmax", 1, "rad/s", "bound on |ω_0|"),
        ("umax", 1, "m/s", "bound on |u_0|"),
        ("dwmax", 1, "rad/s²", "bound on |dω_0/dt|"),
        ("dumax", 1, "m/s²", "bound on |du_0/dt|"),
        ("scale", 1, "", "saturation: 1 scale, 0 clip"),
        ("park_wmax", 1, "rad/s", "bound on |ω_0| of the law's command (the safe park's)"),
        ("park_umax", 1, "m/s", "bound on |u_0| of the law's command (the safe park's)"),
    ),
    symbol="LIM",
)
"""The rows of ``LIM`` (a block's lane limits)."""

GOAL = Layout(
    "goal",
    "GOAL_",
    _fields(
        ("x", 1, "m", "x_d"),
        ("y", 1, "m", "y_d"),
        ("theta", 1, "rad", "θ_d"),
        ("cos", 1, "", "cos θ_d"),
        ("sin", 1, "", "sin θ_d"),
    ),
    symbol="goal",
)
"""The goal as the metrics read it (:func:`ntrailer.engine.metrics.sample`)."""

GOAL_FRAME = Layout(
    "the last trailer in the goal frame",
    "GF_",
    _fields(
        ("x", 1, "m", "x along the goal's heading"),
        ("y", 1, "m", "y across it"),
        ("theta", 1, "rad", "heading less the goal's, wrapped"),
    ),
    symbol="E",
)
"""The rows of the lanes' ``E`` (:func:`ntrailer.engine.lanes.law_lanes`)."""

ENV = Layout(
    "env parameters",
    "E_",
    _fields(
        ("wmax", 1, "rad/s", "the action's scale and bound on |ω_0|"),
        ("umax", 1, "m/s", "the action's scale and bound on |u_0|"),
        ("dwmax", 1, "rad/s²", "bound on |dω_0/dt| (inf: none)"),
        ("dumax", 1, "m/s²", "bound on |du_0/dt| (inf: none)"),
        ("scale", 1, "", "saturation: 1 scale, 0 clip"),
        ("dt", 1, "s", "the engine's sample time"),
        ("sub", 1, "", "RK4 substeps per sample"),
        ("period", 1, "", "engine samples per env step"),
        ("xd", 1, "m", "goal x_d"),
        ("yd", 1, "m", "goal y_d"),
        ("thd", 1, "rad", "goal heading θ_d"),
        ("cg", 1, "", "cos θ_d"),
        ("sg", 1, "", "sin θ_d"),
        ("pos_scale", 1, "m", "the observation's position scale"),
        ("docked", 1, "", "1: success needs the train straight too (docked)"),
        ("tol_pos", 1, "m", "success: within this of the goal"),
        ("tol_head", 1, "rad", "success: heading within this of the goal's"),
    ),
    symbol="E",
)
"""The Gymnasium env's compiled parameters (:mod:`ntrailer.envs._gym`)."""

FIXED_LAYOUTS: tuple[Layout, ...] = (
    STATE,
    SAFE,
    DOCK,
    ACCUMULATOR,
    METRIC_ROW,
    RECORD,
    LANE_PARAMETERS,
    LANE_LIMITS,
    GOAL,
    GOAL_FRAME,
    ENV,
)


SEARCH = Layout(
    "the search's settings",
    "SR_",
    _fields(
        ("step", 1, "m", "RK4 step along the primitive's leading unit (m)"),
        ("len", 1, "m", "primitive length (m)"),
        ("k0", 1, "1/m", "tractor curvature limit κ_0max (1/m)"),
        ("kn", 1, "1/m", "last trailer's curvature targets span [-κ_nmax, κ_nmax] (1/m)"),
        ("rate0", 1, "1/m²", "the forward command's rate (1/m per m)"),
        ("raten", 1, "1/m²", "the reverse command's rate (1/m per m)"),
        ("res", 1, "m", "cell size of the last trailer's position (m)"),
        ("resth", 1, "rad", "cell of its heading (rad)"),
        ("resb", 1, "rad", "cell of each joint angle (rad)"),
        ("clear", 1, "m", "the clearance every footprint keeps (m)"),
        ("wrev", 1, "", "cost factor of reverse travel"),
        ("cusp", 1, "m", "cost of a cusp (m)"),
        ("eps", 1, "", "heuristic weight (>= 1)"),
        ("maxn", 1, "", "nodes at most"),
        ("ky", 1, "1/m", "connector: lateral gain k_y (1/m)"),
        ("kth", 1, "1/m", "connector: heading gain k_θ (1/m)"),
        ("xlo", 1, "m", "connector: tried from goal-frame x in [x_lo, x_hi] (m)"),
        ("xhi", 1, "m", "connector: the upper end of that range (m)"),
        ("tol", 1, "m, rad", "connector: the end within this of the goal (m, rad) and every joint"),
        ("ncmd", 1, "", "curvature targets per direction (odd)"),
        ("conb", 1, "rad", "connector: tried where every joint is within this (rad)"),
        (
            "cony",
            1,
            "rad",
            "connector: and the lateral offset within this times x, the heading this (rad)",
        ),
    ),
    symbol="S",
)
"""The settings of the motion-primitive search (:func:`ntrailer.planning.searchplan.settings`)."""
FIXED_LAYOUTS = (*FIXED_LAYOUTS, SEARCH)


def layouts() -> tuple[Layout, ...]:
    """Every packed vector's layout, the controller's parameters first."""
    return (parameters(), *FIXED_LAYOUTS)


# --- codes ---------------------------------------------------------------------------------
CODES: dict[str, dict[str, int]] = {
    "PHASE_": {
        "undecided": -1,
        "approach": 0,
        "park": 1,
        "reverse": 2,
        "stop": 3,
        "forward": 4,
        "plan": 5,
    },
    "STRATEGY_": {"paper": 0, "safe": 1, "dock": 2, "follow": 3},
    "ESTIMATOR_": {"none": 0, "paper": 1, "model": 2},
    "LAW_": {"paper": 0, "normalized": 1},
    "SLIP_": {
        "none": 0,
        "paper": 1,
        "constant": 2,
        "step": 3,
        "pulse": 4,
        "sine": 5,
        "table_step": 6,
        "table_stage": 7,
    },
    "STATUS_": {
        "ok": 0,
        "stopped_on_jackknife": 1,
        "non_finite": 2,
        "diverged": 3,
        "unstable": 4,
        "no_plan": 5,
    },
    "LANE_": {"step_into": 0, "chain": 1, "stop": 2, "approach": 3},
}
"""Named codes, by the prefix of their constants; the names are the user-facing ones."""


def names_of(prefix: str) -> tuple[str, ...]:
    """The names of the codes of ``prefix`` in code order, the negative ones left out."""
    codes = CODES[prefix]
    return tuple(sorted((c for c in codes if codes[c] >= 0), key=codes.__getitem__))


def generate() -> str:
    """The text of :mod:`ntrailer.control._offsets`: every layout's offsets and every code."""
    lines = [
        '"""Offsets into the packed vectors and codes, from :mod:`ntrailer.control.layout`.',
        "",
        "Do not edit: ``python -m ntrailer.control.layout`` writes it from the declarations, and",
        "``tests/test_layout.py`` checks that it is current.",
        '"""',
        "",
        "# ruff: noqa: E501",
    ]
    for layout in layouts():
        lines += ["", f"# {layout.name} ({layout.symbol})"]
        for name, value in layout.constants().items():
            lines.append(f"{name} = {value}")
    for prefix, codes in CODES.items():
        lines += ["", f"# {prefix[:-1].lower()} codes"]
        for name, value in codes.items():
            lines.append(f"{prefix}{name.upper()} = {value}")
    return "\n".join(lines) + "\n"


OFFSETS_FILE = Path(__file__).with_name("_offsets.py")


def main(argv: list[str] | None = None) -> int:
    """Write :mod:`ntrailer.control._offsets` (``--check``: only say whether it is current)."""
    args = sys.argv[1:] if argv is None else argv
    text = generate()
    if "--check" in args:
        current = OFFSETS_FILE.exists() and OFFSETS_FILE.read_text() == text
        stale = f"{OFFSETS_FILE.name} is stale: python -m ntrailer.control.layout"
        print("current" if current else stale)
        return 0 if current else 1
    OFFSETS_FILE.write_text(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

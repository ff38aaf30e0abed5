"""One validated, frozen description of a run: from TOML, from flags, from JSON or from Python.

A run is described by flat keys, declared once in :data:`TABLE`: each :class:`Key`
gives its type, allowed values, unit, default, help text and command-line group. From
that table come the checks of :class:`RunConfig` and its sub-configs, the reading of
TOML files (:func:`load_toml`) and JSON results (:meth:`RunConfig.from_mapping`), the
JSON form (:meth:`RunConfig.to_dict`), the ``--key`` flags of the CLI
(``ntrailer.cli.add_run_arguments``), the README's flag table (:func:`markdown_table`),
the template ``examples/run.toml`` (:func:`toml_template`), the table below and the
parameters of :class:`RunConfig`.

{keys}

Every number is finite and within the range shown (at most ``1e6`` in magnitude, in
SI units, unless its row says otherwise), so that an absurd value is refused as bad
input rather than failing inside a run. ``inf`` is allowed only where the row says so.
In JSON, which has no infinity, it is written as the string ``"inf"``. Unset limits
(``u_max`` and the others) mean no limit. The keys ``track`` and ``wheel_radius`` go
together; ``steer_max`` needs ``wheelbase``. ``description`` (free text) is allowed
and ignored, so that a preset file serves as a ``--config`` file too.

Every check lives here or in the dataclass it builds (:class:`~ntrailer.model.vehicle.Vehicle`,
:class:`~ntrailer.control.law.Gains`, :class:`~ntrailer.model.slip.SlipProfile`, :class:`Sensing`,
:class:`Estimation`, :class:`Drive`), and each raises :class:`~ntrailer.errors.InputError`
(a ``ValueError``) with a one-line message naming the key and the bad value.

Why one module, over 800 lines: the key table is one declaration (every key's kind,
bounds, unit, help and group) and RunConfig its checks; the kinds of value live in
:mod:`ntrailer.config.kinds`.
"""

from __future__ import annotations

import dataclasses
import functools
import json
import math
import re
import textwrap
import tomllib
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ..control.law import Gains
from ..control.strategy import STRATEGIES, DockStrategy, SafeStrategy
from ..errors import InputError
from ..model.limits import Limits
from ..model.slip import ESTIMATORS, SlipProfile, parse_slip
from ..model.vehicle import Vehicle
from .kinds import (
    ANY,
    CAP,
    MAX_SAMPLES,
    MAX_SEED,
    MAX_SIGMA_POS,
    MAX_SUBSTEPS,
    MAX_TRAILERS,
    POSITIVE,
    Choice,
    FaultSpecs,
    GainsPair,
    Integer,
    Kind,
    Obstacles,
    Patches,
    PathFile,
    Range,
    Real,
    Reals,
    SlipSpec,
    Switch,
    _ascii,
    _num,
)

__all__ = [
    "KEYS",
    "TABLE",
    "Drive",
    "Estimation",
    "Key",
    "Option",
    "Range",
    "RunConfig",
    "Sensing",
    "recorded_rows",
    "recorded_samples",
    "list_presets",
    "load_preset",
    "load_toml",
    "markdown_table",
    "toml_template",
]

GATE_POSITION = 0.2  # m: the measurement gate's default (docs/faults.md: how it was chosen)
GATE_ANGLE = 0.2  # rad

KZ_NOISY = 10.0
"""The paper's ``k_z`` (rad/s): the filter bandwidth used when the measurements are noisy."""
LAWS = ("paper", "normalized")
PLANNERS = ("none", "ocp", "mpc", "search")
SATURATIONS = ("scale", "clip")
LIMIT_KEYS = ("u_max", "w_max", "du_max", "dw_max")
VEHICLE_KEYS = ("trailers", "L", "Lh")
IGNORED_KEYS = ("description",)
"""Keys a configuration file may hold that do not change the run."""

InputFunction = Callable[[float], tuple[float, float]]
"""An open-loop tractor input: time (s) -> ``(ω_0, u_0)`` (rad/s, m/s)."""

# -- the table -----------------------------------------------------------------------


def recorded_samples(steps: int, record_stride: int) -> np.ndarray:
    """The samples a run of ``steps`` samples records: ``0, R, 2R, ... < steps``, then ``steps``.

    The one formula of the record (key ``record_stride``, ``R``): the record rows (the
    inputs, the slip, the phase, the measurement) are those of the samples before
    ``steps``, ``ceil(steps / R)`` of them (:func:`recorded_rows`), and the states have
    one row more, the final state.

    Parameters
    ----------
    steps : int
        Samples the run took (``K``, or fewer after a stop).
    record_stride : int
        ``R >= 1``.

    Returns
    -------
    ndarray of int, ``ceil(steps / R) + 1`` entries

    Examples
    --------
    >>> recorded_samples(7, 3).tolist()
    [0, 3, 6, 7]
    """
    return np.r_[np.arange(0, int(steps), int(record_stride)), int(steps)]


def recorded_rows(steps: int, record_stride: int) -> int:
    """How many record rows :func:`recorded_samples` gives: ``ceil(steps / R)``.

    >>> recorded_rows(7, 3), recorded_rows(6, 3)
    (3, 2)
    """
    return len(range(0, int(steps), int(record_stride)))


GROUPS = {
    "run": "run (flags override --config)",
    "limits": "actuator and joint limits",
    "sensing": "sensing and estimation",
    "drive": "drive outputs (extra columns in the JSON result)",
    "yard": "yard: footprints, obstacles, walls and clearance (docs/yards.md)",
    "physics": "physics plant (needs pip install 'ntrailer[physics]')",
    "record": "recording",
}
"""The command line's argument groups of run keys: id -> title."""


@dataclass(frozen=True)
class Key:
    """One run key: everything the checks, the files, the flags and the docs need.

    Parameters
    ----------
    name : str
        The key in TOML and JSON, the field of :class:`RunConfig` (except ``trailers``,
        ``L`` and ``Lh``, which make its ``vehicle``) and, with dashes, the flag.
    kind : Kind
        Its type and allowed values.
    meaning : str
        What it is, in a few words (Markdown; the help text spells symbols out).
    default : object
        The value used when it is not given (``None``: unset).
    unit : str
        Its SI unit(s), if any.
    metavar : str
        The flag's placeholder (default: the kind's).
    group : str
        The flag's argument group, a key of :data:`GROUPS`.
    default_text : str
        How the docs state the default, when the value alone does not say it.
    allowed_text : str
        How the docs state the allowed values, when the kind alone does not say it.
    hint : str
        Appended to its error messages.
    example : object
        A value for the template when the default is unset.
    py_type : str
        Its Python type in the docs (default: the kind's).
    controller : bool
        Whether it reaches the compiled controller as it is: then the parameter vector
        ``P`` has a slot for it, ``P_<NAME>`` (:func:`ntrailer.control.layout.parameters`), which
        :func:`ntrailer.control.controller.params` fills with :meth:`packed` of its value. A
        new controller parameter is then this entry, the code that reads ``P_<NAME>``,
        and a test.
    """

    name: str
    kind: Kind
    meaning: str
    default: Any
    unit: str = ""
    metavar: str = ""
    group: str = "run"
    default_text: str = ""
    allowed_text: str = ""
    hint: str = ""
    example: Any = None
    py_type: str = ""
    controller: bool = False

    def __post_init__(self) -> None:
        if self.controller and not isinstance(self.kind, (Real, Integer, Choice, Switch)):
            raise TypeError(f"key {self.name}: only a single number, choice or switch packs")

    def packed(self, value: Any) -> float:
        """Its value as the controller's parameter vector holds it (a float).

        A number as it is (unset: ``inf``, "no bound"), a choice by its index, a switch
        as 1 or 0.
        """
        if isinstance(self.kind, Choice):
            return float(self.kind.options.index(value))
        if isinstance(self.kind, Switch):
            return 1.0 if value else 0.0
        return math.inf if value is None else float(value)

    @property
    def flag(self) -> str:
        """The command-line flag, ``--`` and the name with dashes for underscores."""
        return "--" + self.name.replace("_", "-")

    @property
    def placeholder(self) -> str:
        """The flag's placeholder (empty for a switch)."""
        return self.metavar or self.kind.metavar()

    def check(self, value: Any, n: int) -> Any:
        """The checked value (see :meth:`Kind.check`)."""
        return self.kind.check(self, value, n)

    def parse(self, text: str) -> Any:
        """The TOML-like value of a flag's text (see :meth:`Kind.parse`)."""
        return self.kind.parse(self, text)

    def default_doc(self) -> str:
        """The default as the docs state it."""
        if self.default_text:
            return self.default_text
        d = self.default
        if isinstance(d, bool):
            return "on" if d else "off"
        if isinstance(d, (tuple, list)):
            return ", ".join(_num(x) for x in d)
        if isinstance(d, (int, float)):
            return _num(d)
        return "none" if d is None else str(d)

    def allowed(self) -> str:
        """The allowed values as the docs state them."""
        return self.allowed_text or self.kind.allowed()

    def meaning_doc(self) -> str:
        """The meaning with the unit, as the docs state it."""
        return self.meaning + (f" ({self.unit})" if self.unit else "")

    def help(self) -> str:
        """The flag's ``--help`` text: meaning, unit, default and allowed values."""
        text = f"{self.meaning_doc()}; default {self.default_doc()}"
        if not isinstance(self.kind, (Choice, Switch)):  # their metavar or flag says it
            text += f"; {self.allowed()}"
        return _ascii(text)


_LIMIT = Real(POSITIVE, optional=True, inf_is_none=True)
_LENGTH = Real(POSITIVE, optional=True)
_JOINTS = "; one value for every joint or n values"

TABLE: tuple[Key, ...] = (
    Key(
        name="trailers",
        kind=Integer(Range(0, MAX_TRAILERS, integer=True)),
        meaning="number of trailers n",
        default=3,
        metavar="N",
    ),
    Key(
        name="L",
        kind=Reals("joints", (POSITIVE,)),
        meaning="L_i, from the hitch of joint i back to the axle of unit i" + _JOINTS,
        default=0.05,
        unit="m",
        metavar="A[,B,...]",
    ),
    Key(
        name="Lh",
        kind=Reals("joints", (ANY,)),
        meaning="Lh_i, from the axle of unit i−1 back to the hitch of joint i (< 0: in front "
        "of the axle; 0: on it, open loop only)" + _JOINTS,
        default=0.17,
        unit="m",
        metavar="A[,B,...]",
    ),
    Key(
        name="initial",
        kind=Reals("state", (ANY,), optional=True),
        meaning="the start q(0) = (x_n, y_n, θ_0, …, θ_n)",
        default=None,
        unit="m, m, rad…",
        metavar="X,Y,TH0,...,THN",
        default_text="1, 0.5, 0, …, 0",
        allowed_text="n + 3 values, each in " + ANY.text(),
        example=(1.0, 0.5, 0.0, 0.0, 0.0, 0.0),
    ),
    Key(
        name="goal",
        kind=Reals(3, (ANY,), ("x_d", "y_d", "θ_d"), ("m", "m", "rad")),
        meaning="goal pose (x_d, y_d, θ_d) of the last trailer (strategy `follow`: its path's end)",
        default=(0.0, 0.0, 0.0),
        unit="m, m, rad",
        metavar="X,Y,TH",
    ),
    Key(
        name="duration",
        kind=Real(POSITIVE),
        meaning="simulated time; the run has ceil(duration / dt) samples",
        default=20.0,
        unit="s",
        metavar="T",
    ),
    Key(
        name="dt",
        kind=Real(POSITIVE),
        meaning="sample time of the controller and the estimator",
        default=1e-3,
        unit="s",
        metavar="DT",
        allowed_text="(0, duration], at most " + f"{MAX_SAMPLES:,}".replace(",", " ") + " samples",
    ),
    Key(
        name="substeps",
        kind=Integer(Range(1, MAX_SUBSTEPS, integer=True)),
        meaning="fixed RK4 steps per sample",
        default=1,
        metavar="K",
    ),
    Key(
        name="record_stride",
        kind=Integer(Range(1, MAX_SAMPLES, integer=True)),
        meaning="record every K-th sample (`k = 0, K, 2K, …`) and the final state: K times "
        "less memory and file; the summary is still accounted from every sample",
        default=1,
        metavar="K",
        group="record",
        allowed_text="an integer ≥ 1",
    ),
    Key(
        name="gains",
        kind=GainsPair(),
        meaning="(α_u, α_ω) of eq. 16",
        default=(10.0, 3.0),
        unit="1/(m·s), 1/s",
        metavar="AU,AW",
    ),
    Key(
        name="slip",
        kind=SlipSpec(),
        meaning="slip (δ_ω, δ_u) of the last trailer: `none`, `paper` (δ = (1, 1) for "
        "0.05 ≤ t ≤ 0.2 s, eq. 26), `constant:DW,DU`, `step:T0,DW,DU`, `pulse:T0,T1,DW,DU`, "
        "`sine:AW,AU,FREQ_HZ[,PHASE]`",
        default="none",
        unit="rad/s, m/s",
        metavar="SPEC",
    ),
    Key(
        name="estimator",
        kind=Choice(ESTIMATORS),
        meaning="slip estimator feeding eq. 21: `paper` (eqs. 17–19) or `model` (a one-sample "
        "prediction of the slip-free model)",
        default="none",
    ),
    Key(
        name="open_loop",
        kind=Reals(2, (ANY,), ("ω_0", "u_0"), ("rad/s", "m/s"), True, callables=True),
        meaning="constant tractor input (ω_0, u_0) instead of the law",
        default=None,
        unit="rad/s, m/s",
        metavar="W0,U0",
        default_text="unset: closed loop",
        example=(0.2, 0.5),
        py_type="(float, float), callable or None",
    ),
    Key(
        name="law",
        kind=Choice(LAWS),
        meaning="the last trailer's law: `paper` (eq. 16) or `normalized` (u_n / √r: settles "
        "1.75–3.3× sooner, V still non-increasing)",
        default="paper",
    ),
    Key(
        name="strategy",
        kind=Choice(STRATEGIES),
        meaning="`paper`: the law alone; `safe`: where the law would pull the last trailer "
        "forward, first drive tractor-led to a staging pose, then reverse in without folding; "
        "`dock`: approach, reverse along the goal's axis and stop, the whole train straight; "
        "`follow`: the last trailer along `--path`, stopping at cusps and at the end",
        default="paper",
    ),
    Key(
        name="path",
        kind=PathFile(),
        meaning="strategy `follow`: CSV file of the last trailer's path, header `x,y` and an "
        "optional `direction` column (+1 forward, -1 reverse)",
        default=None,
        unit="m",
        metavar="FILE",
        example="examples/paths/s_curve.csv",
    ),
    Key(
        name="direction",
        kind=Integer(Range(-1, 1, integer=True)),
        meaning="strategy `follow`: direction along a path file without a `direction` column, "
        "-1 reverse or +1 forward",
        default=-1,
        metavar="D",
    ),
    Key(
        name="planner",
        kind=Choice(PLANNERS),
        meaning="strategy `dock`: `none` stages on the goal's axis, then reverses along it; "
        "`ocp` plans the time-optimal manoeuvre to the goal (cusps allowed, the train straight "
        "and stopped at the end; CasADi and IPOPT, extra `planner`) and tracks it by "
        "time-varying LQ, then stages if it did not dock; `mpc` replans it from the measured "
        "state every `replan_every` s (a receding horizon, the slip estimate in its model); "
        "`search` plans around the yard's obstacles by a compiled hybrid A* over motion "
        "primitives (every footprint kept clear) and tracks it the same way, planning again "
        "from where the train stands when it leaves the plan (docs/yards-planner.md); no plan "
        "fails the run",
        default="none",
    ),
    Key(
        name="solver",
        kind=Choice(("fatrop", "ipopt")),
        meaning="planner `ocp`/`mpc`: the NLP solver of the stage-wise transcription "
        "(`fatrop` exploits its stages, `ipopt` is the fallback when fatrop fails)",
        default="fatrop",
    ),
    Key(
        name="plan_time_max",
        kind=Real(POSITIVE, optional=True),
        meaning="planner `ocp`, `mpc` or `search`: wall-time budget of planning (the OCP: "
        "over all initial guesses, each iteration capped; the search: after its first "
        "compile); a plan not found within it is no plan, the run fails (exit 1); unset: "
        "10 s for `search`, 60 s for `ocp`/`mpc` (a cold OCP compiles its C code within it)",
        default=None,
        example=10.0,
        unit="s",
        metavar="S",
    ),
    Key(
        name="replan_every",
        kind=Real(POSITIVE),
        meaning="planner `mpc`: the receding horizon's replanning period; a solve over it "
        "keeps the previous plan (counted in the summary)",
        default=0.1,
        unit="s",
        metavar="S",
    ),
    Key(
        name="u_max",
        kind=_LIMIT,
        meaning="limit on |u_0|",
        default=None,
        unit="m/s",
        metavar="U",
        group="limits",
        example=0.8,
    ),
    Key(
        name="w_max",
        kind=_LIMIT,
        meaning="limit on |ω_0|",
        default=None,
        unit="rad/s",
        metavar="W",
        group="limits",
        example=1.2,
    ),
    Key(
        name="du_max",
        kind=_LIMIT,
        meaning="limit on |du_0/dt|",
        default=None,
        unit="m/s²",
        metavar="A",
        group="limits",
        example=0.5,
    ),
    Key(
        name="dw_max",
        kind=_LIMIT,
        meaning="limit on |dω_0/dt|",
        default=None,
        unit="rad/s²",
        metavar="B",
        group="limits",
        example=1.5,
    ),
    Key(
        name="saturation",
        kind=Choice(SATURATIONS),
        meaning="`scale`: one factor for (ω_0, u_0), keeps the last trailer's direction and V "
        "non-increasing; `clip`: each component",
        default="scale",
        group="limits",
    ),
    Key(
        name="beta_max",
        kind=Reals("joints", (Range(0.0, CAP, lo_open=True, inf=True),)),
        meaning="joint limit: beyond it, |β_i| is a jackknife" + _JOINTS,
        default=math.pi / 2,
        unit="rad",
        metavar="RAD[,RAD...]",
        group="limits",
        default_text="π/2",
        allowed_text="each in (0, 1e6] or inf (no limit)",
        hint=" (inf: no limit)",
        py_type="float or tuple of float",
    ),
    Key(
        name="stop_on_jackknife",
        kind=Switch(),
        meaning="end the run at the first jackknife",
        default=False,
        group="limits",
    ),
    Key(
        name="noise",
        kind=Reals(
            2,
            (Range(0.0, MAX_SIGMA_POS), Range(0.0, math.pi, hi_name="π")),
            ("σ_pos", "σ_ang"),
            ("m", "rad"),
        ),
        meaning="standard deviations (σ_pos, σ_ang) of the Gaussian noise on the measured "
        "positions and headings",
        default=(0.0, 0.0),
        unit="m, rad",
        metavar="SIGMA_POS,SIGMA_ANG",
        group="sensing",
        example=(0.0005, 0.005),
    ),
    Key(
        name="seed",
        kind=Integer(Range(0, MAX_SEED, integer=True, hi_name="2⁶³ − 1")),
        meaning="seed of the measurement noise and of the injected faults' sample times",
        default=0,
        metavar="S",
        group="sensing",
    ),
    Key(
        name="delay",
        kind=Integer(Range(0, MAX_SAMPLES, integer=True)),
        meaning="measurement delay: the controller sees the state of `delay` samples ago",
        default=0,
        unit="samples",
        metavar="N",
        group="sensing",
        allowed_text="0 … samples − 1",
    ),
    Key(
        name="kz",
        kind=Real(Range(0.0, CAP, lo_open=True, inf=True), optional=True, null=math.inf),
        meaning="bandwidth of the `model` estimator's first-order filter",
        default=None,
        unit="rad/s",
        metavar="RAD_S",
        group="sensing",
        default_text="10 with noise or delay, else inf (no filter)",
        allowed_text="(0, 1e6] or inf (no filter)",
        hint=" (inf: no filter)",
        example=30.0,
    ),
    Key(
        name="dropout_max",
        kind=Real(POSITIVE),
        meaning="the longest the controller drives on its prediction when measurements are "
        "missing or rejected; past it, a controlled stop (`docs/faults.md`)",
        default=0.3,
        unit="s",
        metavar="S",
        group="sensing",
        controller=True,
    ),
    Key(
        name="stop_deceleration",
        kind=_LENGTH,
        meaning="how hard the controlled stop brakes |u_0| (`docs/faults.md`); at most du_max",
        default=None,
        unit="m/s²",
        metavar="A",
        group="sensing",
        default_text="du_max, or 1 m/s² without it",
        example=0.5,
    ),
    Key(
        name="gate_position",
        kind=Real(Range(0.0, CAP, lo_open=True, inf=True)),
        meaning="the measurement gate: a position fix further than this from the model's "
        "prediction is rejected (`docs/faults.md`)",
        default=GATE_POSITION,
        unit="m",
        metavar="M",
        group="sensing",
        controller=True,
        hint=" (inf: no gate)",
    ),
    Key(
        name="gate_angle",
        kind=Real(Range(0.0, CAP, lo_open=True, inf=True)),
        meaning="the measurement gate: a heading further than this from the model's "
        "prediction is rejected",
        default=GATE_ANGLE,
        unit="rad",
        metavar="RAD",
        group="sensing",
        controller=True,
        hint=" (inf: no gate)",
    ),
    Key(
        name="faults",
        kind=FaultSpecs(),
        meaning="sensor faults injected into the run, seeded by `seed` (`docs/faults.md`)",
        default=(),
        group="sensing",
        default_text="none",
        example=["dropout:2.0,2.5", "outlier:3.0,2,1.0"],
        py_type="sequence of str",
    ),
    Key(
        name="track",
        kind=_LENGTH,
        meaning="differential-drive tractor: wheel track (with wheel_radius); adds wheel "
        "speeds to the result",
        default=None,
        unit="m",
        metavar="M",
        group="drive",
        example=0.45,
    ),
    Key(
        name="wheel_radius",
        kind=_LENGTH,
        meaning="differential-drive tractor: wheel radius (with track)",
        default=None,
        unit="m",
        metavar="M",
        group="drive",
        example=0.08,
    ),
    Key(
        name="wheelbase",
        kind=_LENGTH,
        meaning="car-like tractor: wheelbase; adds the steering angle to the result",
        default=None,
        unit="m",
        metavar="M",
        group="drive",
        example=0.4,
    ),
    Key(
        name="steer_max",
        kind=Real(Range(0.0, math.pi / 2, True, True, hi_name="π/2"), optional=True),
        meaning="car-like tractor: steering limit (needs wheelbase); the dock strategy keeps "
        "|ω_0| <= |u_0| tan(steer_max) / wheelbase, other strategies report how far they pass it",
        default=None,
        unit="rad",
        metavar="RAD",
        group="drive",
        example=0.6,
    ),
    Key(
        name="steer_rate_max",
        kind=_LIMIT,
        meaning="car-like tractor: limit on the steering rate |dφ/dt| (needs steer_max), "
        "kept by the dock strategy",
        default=None,
        unit="rad/s",
        metavar="RAD_S",
        group="drive",
        example=0.3,
    ),
    Key(
        name="plant",
        kind=Choice(("kinematic", "mujoco")),
        meaning="what the controller drives: the kinematic model of eqs. (1)-(4), or rigid "
        "bodies on wheels and friction in MuJoCo (`docs/physics.md`)",
        default="kinematic",
        group="physics",
    ),
    Key(
        name="friction",
        kind=Real(Range(0.0, 100.0, lo_open=True)),
        meaning="physics plant: the ground's wheel friction coefficient μ (0.9: dry; read only "
        "by plant mujoco)",
        default=0.9,
        metavar="MU",
        group="physics",
    ),
    Key(
        name="patch",
        kind=Patches(),
        meaning="physics plant: an axis-aligned patch of ground x0..x1, y0..y1 with friction "
        "μ (ice: 0.1; read only by plant mujoco)",
        default=(),
        unit="m",
        group="physics",
        default_text="none",
        example=[[1.0, 2.0, -5.0, 5.0, 0.1]],
        py_type="sequence of (x0, x1, y0, y1, mu)",
    ),
    Key(
        name="footprint_width",
        kind=Reals("units", (POSITIVE,), optional=True),
        meaning="width of each unit's rectangle, across its heading around its axle midpoint "
        "P_i; one value for every unit or n + 1 values (tractor first)",
        default=None,
        unit="m",
        metavar="W[,W...]",
        group="yard",
        default_text="0.8 times the mean axle spacing L_i + Lh_i (docs/yards.md)",
        example=0.15,
        py_type="tuple of float or None",
    ),
    Key(
        name="footprint_front",
        kind=Reals("units", (ANY,), optional=True),
        meaning="how far each unit's rectangle reaches ahead of its axle midpoint; one value "
        "for every unit or n + 1 values",
        default=None,
        unit="m",
        metavar="F[,F...]",
        group="yard",
        default_text="half the axle spacing to the unit ahead (docs/yards.md)",
        allowed_text="each in [-1e6, 1e6], front + rear > 0",
        example=0.11,
        py_type="tuple of float or None",
    ),
    Key(
        name="footprint_rear",
        kind=Reals("units", (ANY,), optional=True),
        meaning="how far each unit's rectangle reaches behind its axle midpoint; one value "
        "for every unit or n + 1 values",
        default=None,
        unit="m",
        metavar="R[,R...]",
        group="yard",
        default_text="half the axle spacing to the unit behind (docs/yards.md)",
        allowed_text="each in [-1e6, 1e6], front + rear > 0",
        example=0.11,
        py_type="tuple of float or None",
    ),
    Key(
        name="obstacles",
        kind=Obstacles(),
        meaning="the yard's obstacles, each `{ polygon = [[x, y], ...] }` or "
        "`{ circle = [x, y, r] }`, numbered from 0 in their order",
        default=(),
        unit="m",
        group="yard",
        default_text="none",
        example=[{"circle": [3.0, 2.0, 0.3]}],
    ),
    Key(
        name="bounds",
        kind=Reals(4, (ANY,), ("x0", "x1", "y0", "y1"), ("m",) * 4, optional=True),
        meaning="the yard's outer wall [x0, x1] × [y0, y1]: every unit stays inside",
        default=None,
        unit="m",
        metavar="X0,X1,Y0,Y1",
        group="yard",
        allowed_text="x0 < x1, y0 < y1, each in [-1e6, 1e6]",
        example=(-5.0, 5.0, -5.0, 5.0),
        py_type="(float, float, float, float) or None",
    ),
    Key(
        name="clearance",
        kind=Real(Range(0.0, CAP)),
        meaning="the least distance every unit's footprint keeps from every obstacle and the "
        "wall; a start or goal closer than it is refused",
        default=0.0,
        unit="m",
        metavar="M",
        group="yard",
    ),
)
"""Every run key, in the order of the docs and of :meth:`RunConfig.to_dict`."""

KEY: dict[str, Key] = {k.name: k for k in TABLE}
"""The keys of :data:`TABLE` by name."""
KEYS: tuple[str, ...] = tuple(KEY)
"""The keys a configuration mapping may hold (besides the ignored ``description``)."""
DEFAULTS: dict[str, Any] = {k.name: k.default for k in TABLE}
"""Every key's default value (``None``: unset)."""
FIELD_KEYS: tuple[Key, ...] = tuple(k for k in TABLE if k.name not in VEHICLE_KEYS)
"""The keys that are fields of :class:`RunConfig` (the others make its vehicle)."""
DRIVE_KEYS: tuple[str, ...] = tuple(k.name for k in TABLE if k.group == "drive")
"""The keys of the tractor's drive (:class:`Drive`): the table's group ``drive``."""
YARD_KEYS: tuple[str, ...] = tuple(k.name for k in TABLE if k.group == "yard")
"""The keys of the yard and the footprints: the table's group ``yard``."""
CONTROLLER_KEYS: tuple[Key, ...] = tuple(k for k in TABLE if k.controller)
"""The keys packed into the controller's parameters as they are (:attr:`Key.controller`)."""

_FACTORIES: dict[str, Callable[[], Any]] = {
    "gains": lambda: Gains(*DEFAULTS["gains"]),
    "slip": lambda: parse_slip(DEFAULTS["slip"]),
}
"""Keys whose field holds an object made from the default, not the default itself."""


def _keys_as_fields(keys: Sequence[Key]) -> Callable[[type], type]:
    """A class decorator: the run keys ``keys`` as fields, in the table's order.

    Applied under ``@dataclass``, it declares each key once, from :data:`TABLE`: its name,
    and its default (or :data:`_FACTORIES`' object made from it). The class's own fields
    come first. A key added to the table is a field of :class:`RunConfig` at once.
    """

    def declare(cls: type) -> type:
        annotations = dict(cls.__dict__.get("__annotations__", {}))
        for key in keys:
            annotations[key.name] = "Any"
            factory = _FACTORIES.get(key.name)
            setattr(cls, key.name, field(default_factory=factory) if factory else key.default)
        cls.__annotations__ = annotations
        return cls

    return declare


@dataclass(frozen=True)
class Option:
    """A flag that is not a run key: where the keys come from, or what a command writes.

    Parameters
    ----------
    flags : tuple of str
        Its option strings, e.g. ``("-q", "--quiet")``.
    metavar : str
        Its placeholder (empty for a switch).
    help : str
        What it does.
    """

    flags: tuple[str, ...]
    metavar: str
    help: str

    def help_text(self) -> str:
        """The ``--help`` text, symbols spelled out."""
        return _ascii(self.help)


SOURCES = (
    Option(("--preset",), "NAME", "start from a shipped preset (`ntrailer presets` lists them)"),
    Option(
        ("--config",),
        "FILE",
        "TOML file of run keys, named like the flags with underscores for dashes (template: "
        "`examples/run.toml`); read after the preset, before the flags",
    ),
)
"""The flags that read run keys from a preset or a file."""


def _check_fields(obj: object, names: Sequence[str], n: int = 0) -> None:
    for name in names:
        object.__setattr__(obj, name, KEY[name].check(getattr(obj, name), n))


# -- sub-configs ---------------------------------------------------------------------


@dataclass(frozen=True)
class Sensing:
    """What the controller measures: the state, with seeded Gaussian noise, some samples late.

    Parameters
    ----------
    {parameters}
    """

    noise: tuple[float, float] = DEFAULTS["noise"]
    seed: int = DEFAULTS["seed"]
    delay: int = DEFAULTS["delay"]

    def __post_init__(self) -> None:
        _check_fields(self, ("noise", "seed", "delay"))

    @property
    def noisy(self) -> bool:
        """True when the measurements are noisy or delayed."""
        return self.noise != (0.0, 0.0) or self.delay > 0


@dataclass(frozen=True)
class Estimation:
    """The slip estimator and the bandwidth of its filter.

    Parameters
    ----------
    {parameters}
    """

    estimator: str = DEFAULTS["estimator"]
    kz: float = math.inf

    def __post_init__(self) -> None:
        if self.kz is None:
            raise InputError("kz = None: an Estimation needs the resolved bandwidth (inf: none)")
        _check_fields(self, ("estimator", "kz"))

    @property
    def filtered(self) -> bool:
        """True when the ``model`` estimate goes through a filter (``kz`` finite)."""
        return math.isfinite(self.kz)


@dataclass(frozen=True)
@_keys_as_fields([KEY[name] for name in DRIVE_KEYS])
class Drive:
    """What the tractor's actuators take: wheel speeds, a steering angle, or neither.

    Its fields are the keys of the table's group ``drive`` (:data:`DRIVE_KEYS`).

    Parameters
    ----------
    {parameters}
    """

    if TYPE_CHECKING:  # the fields come from the table (_keys_as_fields)

        def __init__(self, *values: Any, **keys: Any) -> None: ...
        def __getattr__(self, name: str) -> Any: ...

    def __post_init__(self) -> None:
        _check_fields(self, DRIVE_KEYS)
        if (self.track is None) != (self.wheel_radius is None):
            raise InputError("track and wheel_radius go together: give both or neither")
        if self.steer_max is not None and self.wheelbase is None:
            raise InputError("steer_max needs wheelbase (a car-like tractor)")
        if self.steer_rate_max is not None and self.steer_max is None:
            raise InputError("steer_rate_max needs steer_max and wheelbase (a car-like tractor)")

    @property
    def differential(self) -> bool:
        """True for a differential-drive tractor (``track`` and ``wheel_radius`` set)."""
        return self.track is not None

    @property
    def car_like(self) -> bool:
        """True for a car-like tractor (``wheelbase`` set)."""
        return self.wheelbase is not None


@functools.lru_cache(maxsize=64)
def _yard_of(obstacles: tuple[Any, ...], bounds: Any, clearance: float) -> Any:
    """The :class:`~ntrailer.model.geometry.Yard` of checked keys, built once (runs share it)."""
    from ..model.geometry import Yard

    entries = [{kind: data} for kind, data in obstacles]
    return Yard.from_obstacles(entries, bounds, clearance)


def _default_vehicle() -> Vehicle:
    return Vehicle.uniform(DEFAULTS["trailers"], DEFAULTS["L"], DEFAULTS["Lh"])


@dataclass(frozen=True)
@_keys_as_fields(FIELD_KEYS)
class RunConfig:
    """Everything that defines one simulation; validated on construction.

    The fields are the keys of :data:`TABLE`, except that ``trailers``, ``L`` and
    ``Lh`` make ``vehicle``. :attr:`sensing`, :attr:`estimation`, :attr:`drive`,
    :attr:`limits`, :attr:`gains` and :attr:`vehicle` group them.

    Parameters
    ----------
    vehicle : Vehicle
        Geometry: the keys ``trailers``, ``L`` and ``Lh``; default the paper's
        (``n = 3``, ``L_i = 0.05`` m, ``Lh_i = 0.17`` m).
    {parameters}
    """

    vehicle: Vehicle = field(default_factory=_default_vehicle)
    # then every other key of TABLE, in its order (_keys_as_fields)

    if TYPE_CHECKING:  # the fields come from the table (_keys_as_fields)

        def __init__(self, vehicle: Vehicle = ..., **keys: Any) -> None: ...
        def __getattr__(self, name: str) -> Any: ...

    def __post_init__(self) -> None:
        if not isinstance(self.vehicle, Vehicle):
            raise InputError(f"vehicle = {self.vehicle!r} must be a Vehicle")
        n = self.vehicle.n
        for name, value in zip(VEHICLE_KEYS, (n, self.vehicle.L, self.vehicle.Lh)):
            KEY[name].check(value, n)
        _check_fields(self, [k.name for k in FIELD_KEYS], n)
        self._check_together()

    def _check_together(self) -> None:
        """The rules that join keys (each key alone is checked by the table)."""
        if self.dt > self.duration:
            raise InputError(f"dt = {self.dt:g} s is longer than duration = {self.duration:g} s")
        if self.samples > MAX_SAMPLES:
            raise InputError(
                f"duration / dt = {self.duration:g} / {self.dt:g} gives {self.samples} samples; "
                f"at most {MAX_SAMPLES} are allowed"
            )
        if self.delay >= self.samples:
            raise InputError(
                f"delay = {self.delay} samples must be < the run's {self.samples} samples "
                "(duration / dt)"
            )
        if self.kz is None:
            object.__setattr__(self, "kz", self._auto_kz())
        self.drive  # noqa: B018  (track with wheel_radius, steer_max with wheelbase)
        if self.open_loop is None:
            self.vehicle.require_invertible()
        elif self.strategy != "paper":
            raise InputError(f"strategy {self.strategy!r} needs closed loop (no open_loop)")
        if self.direction == 0:
            raise InputError("direction = 0 must be -1 (reverse) or +1 (forward)")
        if self.plant == "mujoco" and not (
            isinstance(self.slip, SlipProfile) and self.slip.kind == "none"
        ):
            raise InputError(
                f"slip = {KEY['slip'].kind.encode(self.slip)!r} acts on the kinematic plant only: "
                "the physics plant's slip comes from the ground (friction, patch); "
                "drop slip or use plant = 'kinematic'"
            )
        if self.strategy in ("dock", "follow"):
            DockStrategy.for_vehicle(self.vehicle)  # refuses hitches that make it unstable
        if self.planner != "none":
            self._check_planner()
        if self.faults:
            self._check_faults()
        if self.stop_deceleration is not None and self.stop_deceleration > self.limits.du_max:
            raise InputError(
                f"stop_deceleration = {self.stop_deceleration:g} m/s² is above du_max = "
                f"{self.limits.du_max:g} m/s²: the rate limit bounds every command, the stop's "
                "too; give at most du_max"
            )
        if self.strategy == "follow" and self.path is None:
            raise InputError("strategy 'follow' needs a path (--path FILE)")
        if self.strategy == "follow":
            from ..model.path import follow_path_for

            object.__setattr__(self, "_follow_path", follow_path_for(self))
            from ..model.path import check_reach

            check_reach(self.follow_path, self.initial, self.u_max, self.duration)
        if self.yard is not None:
            self._check_yard()
        if self.strategy in ("safe", "dock", "follow"):
            SafeStrategy.for_vehicle(self.vehicle)  # refuses hitches that make it unstable
            need = 2.0 * SafeStrategy.STAGE_BETA
            for i, b in enumerate(self.beta_max, start=1):
                if b <= need:
                    raise InputError(
                        f"beta_max_{i} = {b:g} rad is too small for strategy "
                        f"{self.strategy!r}: its "
                        f"staging pose allows joints up to {SafeStrategy.STAGE_BETA:g} rad, so "
                        f"give beta_max > {need:g} rad"
                    )
            q0 = tuple(self.initial or ())  # set by now (the default start)
            for i, b in enumerate(self.beta_max, start=1):
                beta = q0[1 + i] - q0[2 + i]
                beta = (beta + math.pi) % (2.0 * math.pi) - math.pi
                if abs(beta) > b:
                    raise InputError(
                        f"initial beta_{i} = {beta:.4g} rad is past beta_max_{i} = {b:.4g} rad: "
                        f"strategy {self.strategy!r} starts from a train that is not folded "
                        "(unfold it, or raise beta_max)"
                    )

    @property
    def footprint(self) -> Any:
        """Every unit's rectangle, a :class:`ntrailer.model.geometry.Footprint`.

        The keys ``footprint_width``, ``footprint_front``, ``footprint_rear``; an unset
        one takes its default from the joint lengths (:meth:`Footprint.default`).
        """
        from ..model.geometry import Footprint

        v = self.vehicle
        return Footprint.build(
            v.L, v.Lh, self.footprint_width, self.footprint_front, self.footprint_rear
        )

    @property
    def yard(self) -> Any:
        """The run's :class:`ntrailer.model.geometry.Yard`, or None for a run on an empty plane.

        A yard exists when ``obstacles`` or ``bounds`` is set, or any ``footprint_*``
        key (then only the train's own units are checked against each other). Runs
        with a yard account for their clearance at every sample.
        """
        footprint = (self.footprint_width, self.footprint_front, self.footprint_rear)
        if not self.obstacles and self.bounds is None and footprint == (None, None, None):
            return None
        cached = vars(self).get("_yard")
        if cached is None:
            cached = _yard_of(self.obstacles, self.bounds, self.clearance)
            object.__setattr__(self, "_yard", cached)
        return cached

    def _check_yard(self) -> None:
        """Refuse a start or a goal whose footprint breaks the yard (naming unit and obstacle)."""
        from ..model.geometry import NOTHING, WALL, clearance, describe_obstacle

        yard = self.yard
        footprint = self.footprint
        x, y, th = self.target
        n = self.vehicle.n
        poses = (("initial", tuple(self.initial or ())), ("goal", (x, y) + (th,) * (n + 2)))
        for name, q in poses:
            d, unit, code = clearance(yard, q, self.vehicle.L, self.vehicle.Lh, footprint)
            if code == NOTHING or (d >= yard.clearance and d > 0.0):
                continue
            what = "the start" if name == "initial" else "the goal (the train straight)"
            if code < WALL:
                raise InputError(
                    f"{name}: unit {unit} overlaps {describe_obstacle(code)} at {what}: "
                    "the train is folded onto itself"
                )
            if code == WALL and d <= 0.0:
                raise InputError(
                    f"{name}: unit {unit}'s footprint reaches outside bounds = "
                    f"{list(yard.bounds)} m at {what}"
                )
            if d <= 0.0:
                raise InputError(
                    f"{name}: unit {unit}'s footprint overlaps {describe_obstacle(code)} at {what}"
                )
            raise InputError(
                f"{name}: unit {unit}'s footprint is {d:.6g} m from {describe_obstacle(code)} "
                f"at {what}, closer than clearance = {yard.clearance:g} m"
            )

    def _check_faults(self) -> None:
        """Injected faults: on the kinematic engine, without delay or callables (issue 24)."""
        from ..control.faults import check_run

        check_run(self.faults, self.dt, self.duration, self.vehicle.n)
        why = ""
        if self.delay > 0:
            why = "a measurement delay"
        elif not isinstance(self.slip, SlipProfile):
            why = "a slip callable"
        elif callable(self.open_loop):
            why = "an open-loop callable"
        elif self.plant != "kinematic":
            why = f"plant {self.plant!r}"
        elif self.yard is not None:
            why = "a yard (its clearance is accounted by the fault-free loop only)"
        if why:
            raise InputError(f"faults are injected on the kinematic engine, not with {why}")

    def _check_planner(self) -> None:
        """A planned dock: strategy ``dock``, bounded limits, the ``planner`` extra."""
        import importlib.util

        from ..planning import planner

        if self.strategy != "dock":
            raise InputError(
                f"planner = {self.planner!r} plans the dock: it needs strategy 'dock', "
                f"not {self.strategy!r}"
            )
        if self.planner == "search":
            lim = self.limits
            if not math.isfinite(lim.u_max) or not math.isfinite(lim.du_max):
                raise InputError(
                    f"planner 'search' needs finite u_max and du_max (here {lim.u_max:g} m/s "
                    f"and {lim.du_max:g} m/s^2): the plan's speed profile keeps them"
                )
        else:
            planner.bounds(self, 1.0)
        if importlib.util.find_spec("casadi") is None:
            raise InputError(planner.EXTRA)
        if self.initial is not None and self.planner != "search":
            planner.check_reachable(self)  # the OCP's degenerate limits, a goal beyond the run

    @property
    def dock_plan(self) -> Any:
        """The planned manoeuvre of ``planner = 'ocp'`` or ``'search'``, computed once.

        A :class:`ntrailer.planning.planner.Plan` with its reference table
        (:func:`ntrailer.planning.planner.reference_table`) as ``(plan, table, h)``. None too when
        no manoeuvre was found (:attr:`plan_failure` says why): the dock then stages.
        """
        # none, or mpc (ntrailer.planning.mpc plans in its loop)
        if self.planner not in ("ocp", "search"):
            return None
        cached = getattr(self, "_dock_plan", None)
        if cached is None:
            from ..planning.planner import dock_plan_for

            cached = dock_plan_for(self)
            object.__setattr__(self, "_dock_plan", cached)
        return None if isinstance(cached, str) else cached

    @property
    def plan_failure(self) -> str | None:
        """Why the planner found no manoeuvre (None if it did, or has no plan of its own)."""
        if self.planner not in ("ocp", "search") or self.dock_plan is not None:
            return None
        return str(vars(self)["_dock_plan"])

    @property
    def follow_path(self) -> Any:
        """The checked :class:`ntrailer.model.path.Path` of strategy ``follow`` (None otherwise)."""
        return getattr(self, "_follow_path", None)

    @property
    def target(self) -> tuple[float, float, float]:
        """The pose a run is judged against (m, m, rad): settling, docking, final error.

        :attr:`goal`, except for strategy ``follow``, which ends at its path's end:
        the last point, with the last trailer's heading there
        (:attr:`ntrailer.model.path.Path.trailer_heading`).
        """
        path = self.follow_path
        if path is None:
            return self.goal
        x, y = path.points[-1]
        return (float(x), float(y), float(path.trailer_heading[-1]))

    def _auto_kz(self) -> float:
        """The default ``kz``: the paper's 10 rad/s with noise or delay, else no filter.

        The filter is there to reject measurement noise; on an exact estimate it only
        adds a lag.
        """
        return KZ_NOISY if self.noisy else math.inf

    @property
    def samples(self) -> int:
        """Number of samples ``K = ceil(duration / dt)`` (a hair of round-off forgiven)."""
        return max(1, math.ceil(self.duration / self.dt - 1e-9))

    @property
    def limits(self) -> Limits:
        """The actuator limits as a :class:`~ntrailer.model.limits.Limits` (``inf``: none)."""

        def get(v: float | None) -> float:
            return math.inf if v is None else v

        return Limits(
            get(self.w_max), get(self.u_max), get(self.dw_max), get(self.du_max), self.saturation
        )

    @property
    def sensing(self) -> Sensing:
        """The measurement noise and delay as a :class:`Sensing`."""
        return Sensing(self.noise, self.seed, self.delay)

    @property
    def estimation(self) -> Estimation:
        """The estimator and its resolved filter bandwidth as an :class:`Estimation`."""
        assert self.kz is not None
        return Estimation(self.estimator, self.kz)

    @property
    def drive(self) -> Drive:
        """The tractor's drive geometry as a :class:`Drive`."""
        return Drive(**{name: getattr(self, name) for name in DRIVE_KEYS})

    @property
    def noisy(self) -> bool:
        """True when the controller sees a noisy or delayed state."""
        return self.noise != (0.0, 0.0) or self.delay > 0

    @property
    def closed_loop(self) -> bool:
        """True when the paper's law drives the tractor."""
        return self.open_loop is None

    def replace(self, **changes: Any) -> RunConfig:
        """A copy with some fields changed (and validated again).

        A ``kz`` at its automatic value (:attr:`kz` default) follows changes of
        ``noise`` and ``delay``; pass ``kz`` to pin it.
        """
        if "kz" not in changes and {"noise", "delay"} & set(changes):
            if self.kz == self._auto_kz():
                changes["kz"] = None
        return dataclasses.replace(self, **changes)

    @classmethod
    def from_mapping(cls, mapping: Mapping[str, Any], source: str = "config") -> RunConfig:
        """Build a config from the flat keys of :data:`TABLE` (TOML, JSON or flags).

        Missing keys take their defaults. ``"inf"`` reads as infinity where a key
        allows it, and ``null`` as unset (for ``kz``: infinity, as earlier versions
        wrote it). ``description`` is allowed and ignored.

        Raises
        ------
        InputError
            For an unknown key (named), a value of the wrong type, or a bad value.
        """
        _check_names(mapping, source)
        m = {k: KEY[k].kind.decode(KEY[k], v) for k, v in mapping.items() if k in KEY}
        n = KEY["trailers"].check(m.get("trailers", DEFAULTS["trailers"]), 0)
        lengths = []
        for k in ("L", "Lh"):
            kind = KEY[k].kind
            assert isinstance(kind, Reals)
            lengths.append(kind.numbers(KEY[k], m.get(k, DEFAULTS[k])))  # Vehicle counts them
        vehicle = Vehicle.uniform(n, *lengths)
        kwargs = {k: v for k, v in m.items() if k not in VEHICLE_KEYS}
        return cls(vehicle=vehicle, **kwargs)

    def to_dict(self) -> dict[str, Any]:
        """The flat, JSON-ready form of this config, every key resolved.

        :meth:`from_mapping` reads it back to an equal config. Infinity is written as
        ``"inf"``, so ``json.dumps(..., allow_nan=False)`` takes it. A callable slip
        profile or open-loop input cannot be serialized; it is recorded as
        ``"callable:<name>"`` and such a config is not rerunnable.
        """
        out = {}
        veh = self.vehicle
        for key in TABLE:
            value = {"trailers": veh.n, "L": veh.L, "Lh": veh.Lh}.get(key.name)
            if value is None:
                value = getattr(self, key.name)
            out[key.name] = key.kind.encode(value)
        return out


def _check_names(mapping: Mapping[str, Any], source: str) -> None:
    unknown = [k for k in mapping if k not in KEY and k not in IGNORED_KEYS]
    if unknown:
        from ..errors import nearest_name

        close = nearest_name(str(unknown[0]), KEYS)
        hint = f" (did you mean {close!r}?)" if close else ""
        raise InputError(
            f"{source}: unknown key {unknown[0]!r}{hint}; known keys: {', '.join(KEYS)}"
        )
    text = mapping.get("description", "")
    if not isinstance(text, str):
        raise InputError(f"{source}: description = {text!r} must be a string")


# -- files ---------------------------------------------------------------------------


def load_toml(path: str | Path) -> dict[str, Any]:
    """Read a TOML file of configuration keys.

    Raises
    ------
    InputError
        If the file is missing, does not parse (with the parser's line and column),
        or has a key that is not in :data:`KEYS` (named).
    """
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8-sig")  # a byte-order mark is read, not refused
    except FileNotFoundError:
        raise InputError(f"config file {str(path)!r} does not exist") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f"config file {str(path)!r} cannot be read: {exc}") from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise InputError(f"config file {str(path)!r} does not parse: {exc}") from None
    _check_names(data, f"config file {str(path)!r}")
    return data


def _preset_files() -> dict[str, Path]:
    from importlib import resources

    folder = Path(str(resources.files("ntrailer") / "data" / "presets"))
    return {p.stem: p for p in sorted(folder.glob("*.toml"))}


def list_presets() -> dict[str, str]:
    """The presets shipped with the package: name -> one-line description."""
    out = {}
    for name, path in _preset_files().items():
        data = tomllib.loads(path.read_text(encoding="utf-8"))
        out[name] = str(data.get("description", ""))
    return out


def load_preset(name: str) -> dict[str, Any]:
    """The run keys of a shipped preset or yard (``ntrailer presets``, ``ntrailer yards``).

    Raises
    ------
    InputError
        For an unknown name (the known ones are listed).
    """
    files = _preset_files()
    if name not in files:  # a shipped yard is a preset too (ntrailer yards lists them)
        from importlib import resources

        folder = Path(str(resources.files("ntrailer") / "data" / "yards"))
        yards = {p.stem: p for p in sorted(folder.glob("*.toml"))}
        if name not in yards:
            known = ", ".join([*files, *yards])
            raise InputError(f"unknown preset {name!r}; use one of: {known}")
        files = yards
    data = tomllib.loads(files[name].read_text(encoding="utf-8"))
    data.pop("description", None)
    return data


# -- docs ----------------------------------------------------------------------------


def _cell(text: str) -> str:
    return text.replace("|", "\\|")


def _flag_cell(flags: Sequence[str], metavar: str) -> str:
    return (
        ", ".join(f"`{f}`" for f in flags[:-1])
        + (", " if flags[1:] else "")
        + (f"`{flags[-1]} {metavar}`" if metavar else f"`{flags[-1]}`")
    )


def markdown_table(extra: Sequence[Option] = ()) -> str:
    """The README's flag table: one row per run key, then ``--preset``, ``--config``, ``extra``.

    Parameters
    ----------
    extra : sequence of Option
        Further flags of a command (``simulate``'s outputs), in rows of their own.

    Returns
    -------
    str
        A Markdown table with the columns flag, meaning (units), default and allowed values.
    """
    lines = ["| flag | meaning (units) | default | allowed |", "|---|---|---|---|"]
    for k in TABLE:
        cells = (_flag_cell([k.flag], k.placeholder), k.meaning_doc(), k.default_doc(), k.allowed())
        lines.append("| " + " | ".join(_cell(c) for c in cells) + " |")
    for opt in (*SOURCES, *extra):
        lines.append(f"| {_flag_cell(opt.flags, opt.metavar)} | {_cell(opt.help)} | | |")
    return "\n".join(lines) + "\n"


def _toml_value(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return json.dumps(value, ensure_ascii=False)
    if isinstance(value, (tuple, list)):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    if isinstance(value, Mapping):
        return "{ " + ", ".join(f"{k} = {_toml_value(v)}" for k, v in value.items()) + " }"
    if isinstance(value, float):
        return "inf" if value == math.inf else repr(value)
    return str(value)


def toml_template() -> str:
    """The text of ``examples/run.toml``: every key, commented out, with its default.

    Keys whose default is unset show an example value. Uncommented as they stand,
    the lines make a valid configuration.
    """
    lines = [
        "# A run of `ntrailer simulate --config run.toml`: every run key, commented out.",
        "# Uncomment and change what you need; flags given on the command line override",
        "# this file. Units: m, rad, s. Numbers are finite and at most 1e6 in magnitude",
        "# unless a key says otherwise; `inf` is allowed where it says so.",
        "# (Generated by ntrailer.config.run.toml_template(); the tests keep it current.)",
        "",
        "# Free text, ignored: a preset file's description works here too.",
        'description = "the paper\'s defaults"',
    ]
    for k in TABLE:
        value = k.default if k.default is not None else k.example
        text = f"{k.meaning_doc()}. Default {k.default_doc()}; allowed: {k.allowed()}."
        text = re.sub(r"([\[(]-?[\w.]+), ", "\\1,\xa0", text)  # keep intervals on one line
        lines += [
            "",
            *textwrap.wrap(
                text[0].upper() + text[1:],
                88,
                initial_indent="# ",
                subsequent_indent="# ",
                break_on_hyphens=False,
            ),
        ]
        lines.append(f"# {k.name} = {_toml_value(value)}")
    return "\n".join(lines).replace("\xa0", " ") + "\n"


def _rst(text: str) -> str:
    return re.sub(r"`([^`]+)`", r"``\1``", text).replace("|", "\\|")


def _rst_table() -> str:
    head = [("key", "allowed", "default", "meaning (units)")]
    rows = [
        tuple(_rst(c) for c in row)
        for row in head + [(k.name, k.allowed(), k.default_doc(), k.meaning_doc()) for k in TABLE]
    ]
    widths = [max(len(r[i]) for r in rows) for i in range(3)] + [len(rows[0][3])]
    rule = "  ".join("=" * w for w in widths)
    body = ["  ".join(c.ljust(w) for c, w in zip(r, widths)).rstrip() for r in rows]
    return "\n".join([rule, body[0], rule, *body[1:], rule])


def _parameters(cls: type, resolved: Mapping[str, tuple[str, str]] = {}) -> str:  # noqa: B006
    """The numpydoc parameters of ``cls``'s fields that are run keys, from the table.

    ``resolved`` maps a field to its own ``(type, default)`` where they differ from the key's.
    """
    out: list[str] = []
    indent = "    "
    for f in dataclasses.fields(cls):
        if f.name not in KEY:
            continue
        k = KEY[f.name]
        py_type, default = resolved.get(f.name, (k.py_type or k.kind.py_type, k.default_doc()))
        text = f"{_rst(k.meaning_doc())}. Default: {_rst(default)}. Allowed: {_rst(k.allowed())}."
        out.append(("" if not out else indent) + f"{f.name} : {py_type}")
        out.append(indent + "    " + text[0].upper() + text[1:])
    return "\n".join(out)


__doc__ = __doc__.replace("{keys}", _rst_table())
for _cls, _resolved in (
    (RunConfig, {}),
    (Sensing, {}),
    (Estimation, {"kz": ("float", "inf (no filter); RunConfig resolves its own")}),
    (Drive, {}),
):
    assert _cls.__doc__ is not None
    _cls.__doc__ = _cls.__doc__.replace("{parameters}", _parameters(_cls, _resolved))

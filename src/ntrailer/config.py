"""One validated, frozen description of a run: from TOML, from flags, or from Python.

A run is described by the flat keys below; the same keys are used by the TOML
files of ``ntrailer simulate --config``, by the ``"config"`` entry of a JSON
result (so that a result can be rerun) and, as ``--key`` flags, by the CLI.

============  ==========================  =================================================
key           type                        meaning (units)
============  ==========================  =================================================
trailers      int >= 0                    number of trailers ``n``
L             float or list of n floats   ``L_i`` (m), hitch to the axle of unit ``i``, > 0
Lh            float or list of n floats   ``Lh_i`` (m), axle of unit ``i-1`` back to the hitch
initial       list of n+3 floats          ``q(0) = (x_n, y_n, θ_0..θ_n)`` (m, m, rad...)
goal          list of 3 floats            goal pose ``(x_d, y_d, θ_d)`` of the last trailer
duration      float > 0                   simulated time (s)
dt            float > 0                   sample time of controller and estimator (s)
substeps      int >= 1                    RK4 steps per sample
gains         list of 2 floats            ``(α_u, α_ω)`` of eq. (16)
slip          str                         slip profile spec (:mod:`ntrailer.slip`)
estimator     str                         ``none``, ``paper`` or ``model``
open_loop     list of 2 floats            constant tractor input ``(ω_0, u_0)``; no law
law           str                         ``paper`` (eq. 16) or ``normalized``
strategy      str                         ``paper`` (the law alone) or ``safe``
kz            float > 0 or inf            model estimator's filter bandwidth (rad/s); default
                                          10 with noise or delay, else inf (no filter)
u_max, w_max  float > 0                   limits on ``|u_0|`` (m/s), ``|ω_0|`` (rad/s)
du_max        float > 0                   limit on ``|du_0/dt|`` (m/s²)
dw_max        float > 0                   limit on ``|dω_0/dt|`` (rad/s²)
saturation    str                         ``scale`` (keeps the direction) or ``clip``
beta_max      float or list of n floats   joint limit: ``|β_i| >`` it is a jackknife (rad)
stop_on_jackknife  bool                   end the run at the first jackknife
noise         list of 2 floats >= 0       σ of measured positions (m) and angles (rad)
seed          int                         seed of the measurement noise
delay         int >= 0                    measurement delay (samples)
track         float > 0                   differential-drive tractor: wheel track (m)
wheel_radius  float > 0                   differential-drive tractor: wheel radius (m)
wheelbase     float > 0                   car-like tractor: wheelbase (m)
steer_max     float in (0, π/2)           car-like tractor: steering limit (rad)
============  ==========================  =================================================

Unset limits (``u_max`` and the others) mean no limit. The keys ``track`` and
``wheel_radius`` go together; ``steer_max`` needs ``wheelbase``.

Every check lives here or in the dataclass it builds (:class:`~ntrailer.vehicle.Vehicle`,
:class:`~ntrailer.control.Gains`, :class:`~ntrailer.slip.SlipProfile`), and each
raises ``ValueError`` with a one-line message naming the bad value.
"""

from __future__ import annotations

import dataclasses
import math
import tomllib
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from .control import Gains, Limits, SafeStrategy
from .errors import InputError
from .slip import ESTIMATORS, SlipFunction, SlipProfile, parse_slip
from .vehicle import Vehicle

__all__ = ["KEYS", "RunConfig", "list_presets", "load_preset", "load_toml"]

KEYS = (
    "trailers",
    "L",
    "Lh",
    "initial",
    "goal",
    "duration",
    "dt",
    "substeps",
    "gains",
    "slip",
    "estimator",
    "open_loop",
    "law",
    "strategy",
    "kz",
    "u_max",
    "w_max",
    "du_max",
    "dw_max",
    "saturation",
    "beta_max",
    "stop_on_jackknife",
    "noise",
    "seed",
    "delay",
    "track",
    "wheel_radius",
    "wheelbase",
    "steer_max",
)
"""The keys a configuration mapping may hold."""

MAX_SAMPLES = 50_000_000
LAWS = ("paper", "normalized")
STRATEGIES = ("paper", "safe")
SATURATIONS = ("scale", "clip")
LIMIT_KEYS = ("u_max", "w_max", "du_max", "dw_max")
DRIVE_KEYS = ("track", "wheel_radius", "wheelbase", "steer_max")

InputFunction = Callable[[float], tuple[float, float]]
"""An open-loop tractor input: time (s) -> ``(ω_0, u_0)`` (rad/s, m/s)."""


def _number(key: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise InputError(f"{key} = {value!r} must be a number, not {type(value).__name__}")
    return float(value)


def _finite(key: str, value: Any) -> float:
    x = _number(key, value)
    if not math.isfinite(x):
        raise InputError(f"{key} = {x} is not a finite number")
    return x


def _integer(key: str, value: Any) -> int:
    if isinstance(value, bool) or not isinstance(value, int):
        raise InputError(f"{key} = {value!r} must be an integer, not {type(value).__name__}")
    return int(value)


def _numbers(key: str, value: Any, count: int | None = None) -> tuple[float, ...]:
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        value = [value]
    if isinstance(value, (str, bytes)) or not isinstance(value, Sequence):
        raise InputError(f"{key} = {value!r} must be a list of numbers")
    items = tuple(_finite(key, v) for v in value)
    if count is not None and len(items) != count:
        raise InputError(f"{key} has {len(items)} values; it needs {count}")
    return items


def default_initial(n: int) -> tuple[float, ...]:
    """The default start ``(1, 0.5, 0, ..., 0)``: 1 m ahead of and 0.5 m beside the goal.

    The paper gives no initial conditions (``docs/paper-notes.md``); this one is a
    start in the goal's first quadrant with the whole train straight.
    """
    return (1.0, 0.5) + (0.0,) * (n + 1)


@dataclass(frozen=True)
class RunConfig:
    """Everything that defines one simulation; validated on construction.

    Parameters
    ----------
    vehicle : Vehicle
        Geometry (the paper's: ``n = 3``, ``L_i = 0.05`` m, ``Lh_i = 0.17`` m).
    initial : tuple of float, length n + 3, optional
        ``q(0) = (x_n, y_n, θ_0..θ_n)`` (m, m, rad...); default :func:`default_initial`.
    goal : tuple of float, length 3
        Goal pose ``(x_d, y_d, θ_d)`` (m, m, rad) of the last trailer.
    duration : float
        Simulated time (s); the run has ``ceil(duration / dt)`` samples.
    dt : float
        Sample time (s) of the controller and estimator.
    substeps : int
        Fixed RK4 steps per sample.
    gains : Gains or (α_u, α_ω)
    slip : str, SlipProfile or callable
        Slip of the last trailer (:mod:`ntrailer.slip`).
    estimator : {"none", "paper", "model"}
    open_loop : (ω_0, u_0), callable or None
        If given, no controller runs: the tractor input is this constant (rad/s, m/s)
        or this function of time.
    law : {"paper", "normalized"}
        The last trailer's law (:mod:`ntrailer.control`).
    strategy : {"paper", "safe"}
        ``paper``: the law alone. ``safe``: where the law would pull the last trailer
        forward, first drive tractor-led to a staging pose on the goal's +x side, then
        reverse in with the law under a speed bound (:class:`~ntrailer.control.SafeStrategy`).
    kz : float, optional
        Bandwidth (rad/s) of the first-order filter on the ``model`` estimate; ``inf``
        turns the filter off. Default: the paper's ``k_z = 10`` when the measurements
        are noisy or delayed, none (``inf``) when they are exact, since the filter is
        there to reject measurement noise and only delays an exact estimate.
    u_max, w_max, du_max, dw_max : float or None
        Actuator limits on the tractor input and its rate (m/s, rad/s, m/s², rad/s²).
    saturation : {"scale", "clip"}
        ``scale`` divides ``(ω_0, u_0)`` by one common factor (the last trailer keeps
        its direction of motion); ``clip`` clips each component.
    beta_max : float or tuple of float
        Joint limits (rad), one for all joints or one per joint.
    stop_on_jackknife : bool
        End the run at the first sample where some ``|β_i| > beta_max_i``.
    noise : (σ_pos, σ_ang)
        Standard deviations of the Gaussian measurement noise (m, rad).
    seed : int
        Seed of the noise generator.
    delay : int
        The controller sees the state of ``delay`` samples ago.
    track, wheel_radius : float or None
        Differential-drive tractor (m): adds wheel speeds to the result.
    wheelbase, steer_max : float or None
        Car-like tractor (m, rad): adds the steering angle to the result.
    """

    vehicle: Vehicle = field(default_factory=Vehicle)
    initial: tuple[float, ...] | None = None
    goal: tuple[float, float, float] = (0.0, 0.0, 0.0)
    duration: float = 20.0  # s
    dt: float = 1e-3  # s
    substeps: int = 1
    gains: Gains = field(default_factory=Gains)
    slip: SlipProfile | SlipFunction = field(default_factory=SlipProfile)
    estimator: str = "none"
    open_loop: tuple[float, float] | InputFunction | None = None
    law: str = "paper"
    strategy: str = "paper"
    kz: float | None = None  # rad/s; None: 10 (the paper's k_z) if noisy, else inf
    u_max: float | None = None  # m/s
    w_max: float | None = None  # rad/s
    du_max: float | None = None  # m/s^2
    dw_max: float | None = None  # rad/s^2
    saturation: str = "scale"
    beta_max: float | tuple[float, ...] = math.pi / 2  # rad
    stop_on_jackknife: bool = False
    noise: tuple[float, float] = (0.0, 0.0)  # m, rad
    seed: int = 0
    delay: int = 0  # samples
    track: float | None = None  # m
    wheel_radius: float | None = None  # m
    wheelbase: float | None = None  # m
    steer_max: float | None = None  # rad

    def __post_init__(self) -> None:
        put = lambda name, value: object.__setattr__(self, name, value)  # noqa: E731
        if not isinstance(self.vehicle, Vehicle):
            raise InputError(f"vehicle = {self.vehicle!r} must be a Vehicle")
        n = self.vehicle.n
        if self.initial is None:
            put("initial", default_initial(n))
        else:
            initial = _numbers("initial", self.initial)
            if len(initial) != n + 3:
                raise InputError(
                    f"initial has {len(initial)} values; with {n} trailer(s) it needs "
                    f"n + 3 = {n + 3}: x_n, y_n, theta_0..theta_{n}"
                )
            put("initial", initial)
        put("goal", _numbers("goal", self.goal, 3))
        for key in ("duration", "dt"):
            value = _finite(key, getattr(self, key))
            if value <= 0.0:
                raise InputError(f"{key} = {value:g} must be > 0")
            put(key, value)
        beta = _numbers("beta_max", self.beta_max)
        if len(beta) == 1:
            beta = beta * n
        elif len(beta) != n:
            raise InputError(
                f"beta_max has {len(beta)} values; give 1 (for every joint) or n = {n}"
            )
        for i, b in enumerate(beta, start=1):
            if b <= 0.0:
                raise InputError(f"beta_max_{i} = {b:g} rad must be > 0")
        put("beta_max", beta)
        for key in (*LIMIT_KEYS, "track", "wheel_radius", "wheelbase", "steer_max"):
            value = getattr(self, key)
            if value is not None:
                x = _finite(key, value)
                if x <= 0.0:
                    raise InputError(f"{key} = {x:g} must be > 0")
                put(key, x)
        if (self.track is None) != (self.wheel_radius is None):
            raise InputError("track and wheel_radius go together: give both or neither")
        if self.steer_max is not None:
            if self.wheelbase is None:
                raise InputError("steer_max needs wheelbase (a car-like tractor)")
            if not self.steer_max < math.pi / 2:
                raise InputError(f"steer_max = {self.steer_max:g} rad must be < pi/2")
        for key, choices in (("law", LAWS), ("saturation", SATURATIONS), ("strategy", STRATEGIES)):
            if getattr(self, key) not in choices:
                raise InputError(
                    f"unknown {key} {getattr(self, key)!r}; use one of: {', '.join(choices)}"
                )
        noise = _numbers("noise", self.noise, 2)
        if self.kz is None:
            noisy = noise != (0.0, 0.0) or (isinstance(self.delay, int) and self.delay > 0)
            put("kz", 10.0 if noisy else math.inf)
        kz = _number("kz", self.kz)
        if math.isnan(kz) or kz <= 0.0:
            raise InputError(f"kz = {kz:g} rad/s must be > 0 (inf: no filter)")
        put("kz", kz)
        noise = _numbers("noise", self.noise, 2)
        for name, x in zip(("sigma_pos", "sigma_ang"), noise):
            if x < 0.0:
                raise InputError(f"noise: {name} = {x:g} must be >= 0")
        put("noise", noise)
        put("seed", _integer("seed", self.seed))
        delay = _integer("delay", self.delay)
        if delay < 0:
            raise InputError(f"delay = {delay} samples must be >= 0")
        put("delay", delay)
        if not isinstance(self.stop_on_jackknife, bool):
            raise InputError(
                f"stop_on_jackknife = {self.stop_on_jackknife!r} must be true or false"
            )
        if self.dt > self.duration:
            raise InputError(f"dt = {self.dt:g} s is longer than duration = {self.duration:g} s")
        if self.samples > MAX_SAMPLES:
            raise InputError(
                f"duration / dt = {self.duration:g} / {self.dt:g} gives {self.samples} samples; "
                f"at most {MAX_SAMPLES} are allowed"
            )
        substeps = _integer("substeps", self.substeps)
        if substeps < 1:
            raise InputError(f"substeps = {substeps} must be >= 1")
        put("substeps", substeps)
        if not isinstance(self.gains, Gains):
            alpha = _numbers("gains", self.gains, 2)
            put("gains", Gains(*alpha))
        if isinstance(self.slip, str):
            put("slip", parse_slip(self.slip))
        elif not callable(self.slip):
            raise InputError(f"slip = {self.slip!r} must be a spec or a callable of time")
        if self.estimator not in ESTIMATORS:
            raise InputError(
                f"unknown estimator {self.estimator!r}; use one of: {', '.join(ESTIMATORS)}"
            )
        if self.open_loop is not None and not callable(self.open_loop):
            put("open_loop", _numbers("open_loop", self.open_loop, 2))
        if self.open_loop is None:
            self.vehicle.require_invertible()
        elif self.strategy != "paper":
            raise InputError(f"strategy {self.strategy!r} needs closed loop (no open_loop)")
        if self.strategy == "safe":
            SafeStrategy.for_vehicle(self.vehicle)  # refuses hitches that make it unstable
            need = 2.0 * SafeStrategy.STAGE_BETA
            for i, b in enumerate(self.beta_max, start=1):  # type: ignore[arg-type]
                if b <= need:
                    raise InputError(
                        f"beta_max_{i} = {b:g} rad is too small for strategy 'safe': its "
                        f"staging pose allows joints up to {SafeStrategy.STAGE_BETA:g} rad, so "
                        f"give beta_max > {need:g} rad"
                    )

    @property
    def samples(self) -> int:
        """Number of samples ``K = ceil(duration / dt)`` (a hair of round-off forgiven)."""
        return max(1, math.ceil(self.duration / self.dt - 1e-9))

    @property
    def limits(self) -> Limits:
        """The actuator limits as a :class:`~ntrailer.control.Limits`."""

        def get(v: float | None) -> float:
            return math.inf if v is None else v

        return Limits(
            get(self.w_max), get(self.u_max), get(self.dw_max), get(self.du_max), self.saturation
        )

    @property
    def noisy(self) -> bool:
        """True when the controller sees a noisy or delayed state."""
        return self.noise != (0.0, 0.0) or self.delay > 0

    @property
    def closed_loop(self) -> bool:
        """True when the paper's law drives the tractor."""
        return self.open_loop is None

    def replace(self, **changes: Any) -> RunConfig:
        """A copy with some fields changed (and validated again)."""
        return dataclasses.replace(self, **changes)

    @classmethod
    def from_mapping(cls, mapping: Mapping[str, Any], source: str = "config") -> RunConfig:
        """Build a config from the flat keys of the module table (TOML, JSON or flags).

        Raises
        ------
        ValueError
            For an unknown key (named), a value of the wrong type, or a bad value.
        """
        unknown = [k for k in mapping if k not in KEYS]
        if unknown:
            raise InputError(f"{source}: unknown key {unknown[0]!r}; known keys: {', '.join(KEYS)}")
        m = dict(mapping)
        n = _integer("trailers", m.get("trailers", 3))
        vehicle = Vehicle.uniform(
            n, _numbers("L", m.get("L", 0.05)), _numbers("Lh", m.get("Lh", 0.17))
        )
        kwargs: dict[str, Any] = {"vehicle": vehicle}
        for key in ("initial", "goal", "gains", "open_loop", "noise", "beta_max"):
            if key in m and m[key] is not None:
                kwargs[key] = _numbers(key, m[key])
        for key in ("duration", "dt", "kz", *LIMIT_KEYS, *DRIVE_KEYS):
            if key in m and m[key] is not None:
                kwargs[key] = _number(key, m[key])
        if "kz" in m and m["kz"] is None:
            kwargs["kz"] = math.inf  # how to_dict writes an unfiltered estimator
        for key in ("substeps", "seed", "delay"):
            if key in m:
                kwargs[key] = _integer(key, m[key])
        for key in ("slip", "estimator", "law", "saturation", "strategy"):
            if key in m:
                if not isinstance(m[key], str):
                    raise InputError(f"{key} = {m[key]!r} must be a string")
                kwargs[key] = m[key]
        if "stop_on_jackknife" in m:
            kwargs["stop_on_jackknife"] = m["stop_on_jackknife"]
        return cls(**kwargs)

    def to_dict(self) -> dict[str, Any]:
        """The flat, JSON-ready form of this config (:meth:`from_mapping` reads it back).

        A callable slip profile or open-loop input cannot be serialized; it is
        recorded as ``"callable:<name>"`` and such a config is not rerunnable.
        """

        def describe(f: object) -> str:
            return "callable:" + getattr(f, "__qualname__", type(f).__name__)

        if isinstance(self.slip, SlipProfile):
            slip = self.slip.spec
        else:
            slip = describe(self.slip)
        if self.open_loop is None or not callable(self.open_loop):
            open_loop: Any = None if self.open_loop is None else list(self.open_loop)
        else:
            open_loop = describe(self.open_loop)
        assert self.initial is not None
        return {
            "trailers": self.vehicle.n,
            "L": list(self.vehicle.L),
            "Lh": list(self.vehicle.Lh),
            "initial": list(self.initial),
            "goal": list(self.goal),
            "duration": self.duration,
            "dt": self.dt,
            "substeps": self.substeps,
            "gains": [self.gains.alpha_u, self.gains.alpha_w],
            "slip": slip,
            "estimator": self.estimator,
            "open_loop": open_loop,
            "law": self.law,
            "strategy": self.strategy,
            "kz": None if self.kz is None or math.isinf(self.kz) else self.kz,  # null: inf
            "u_max": self.u_max,
            "w_max": self.w_max,
            "du_max": self.du_max,
            "dw_max": self.dw_max,
            "saturation": self.saturation,
            "beta_max": list(self.beta_max),  # type: ignore[arg-type]
            "stop_on_jackknife": self.stop_on_jackknife,
            "noise": list(self.noise),
            "seed": self.seed,
            "delay": self.delay,
            "track": self.track,
            "wheel_radius": self.wheel_radius,
            "wheelbase": self.wheelbase,
            "steer_max": self.steer_max,
        }


def load_toml(path: str | Path) -> dict[str, Any]:
    """Read a TOML file of configuration keys.

    Raises
    ------
    ValueError
        If the file is missing, does not parse (with the parser's line and column),
        or has a key that is not in :data:`KEYS` (named).
    """
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise InputError(f"config file {str(path)!r} does not exist") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f"config file {str(path)!r} cannot be read: {exc}") from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise InputError(f"config file {str(path)!r} does not parse: {exc}") from None
    unknown = [k for k in data if k not in KEYS]
    if unknown:
        raise InputError(
            f"config file {str(path)!r}: unknown key {unknown[0]!r}; known keys: {', '.join(KEYS)}"
        )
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
    """The run keys of a shipped preset (``ntrailer presets`` lists them).

    Raises
    ------
    ValueError
        For an unknown name (the known ones are listed).
    """
    files = _preset_files()
    if name not in files:
        raise InputError(f"unknown preset {name!r}; use one of: {', '.join(files)}")
    data = tomllib.loads(files[name].read_text(encoding="utf-8"))
    data.pop("description", None)
    return data

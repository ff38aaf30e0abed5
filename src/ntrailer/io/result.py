"""The immutable result of a run, read alike by plots, the JSON writer and the CLI.

The JSON form is versioned (``"schema": "ntrailer.io.result/1"``) and documented in
``docs/result-schema.md``. Files are written with :func:`ntrailer.io.files.atomic_write`
(re-exported here for one release, for code that imported it from this module).
"""

from __future__ import annotations

import gc
import json
import math
from collections.abc import Iterator, Mapping
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, NoReturn

import numpy as np
from numpy.typing import NDArray

from ..control.law import lyapunov
from ..engine.metrics import STATE_LIMIT
from ..errors import InputError
from ..model.vehicle import Vehicle, joint_angles, positions, state_labels
from .files import atomic_write

# atomic_write moved to ntrailer.io.files; re-exported here for one release (0.1.x), then dropped
__all__ = ["SCHEMA", "PhaseRecord", "Result", "atomic_write", "goal_errors"]

SCHEMA = "ntrailer.io.result/1"

FloatArray = NDArray[np.floating[Any]]


def wrap_angles(a: FloatArray) -> FloatArray:
    """Wrap angles (rad) to ``(-π, π]``, elementwise."""
    return math.pi - np.remainder(math.pi - np.asarray(a, dtype=float), 2 * math.pi)


def goal_errors(state: FloatArray, goal: tuple[float, float, float]) -> FloatArray:
    """The last trailer's pose in the goal frame, ``(x, y, θ)`` with ``θ`` wrapped.

    Parameters
    ----------
    state : ndarray, shape (..., n + 3)
    goal : (x_d, y_d, θ_d)

    Returns
    -------
    ndarray, shape (..., 3)
        ``x, y`` (m) and the heading error (rad) in ``(-π, π]``.
    """
    xd, yd, thd = goal
    c, s = math.cos(thd), math.sin(thd)
    dx, dy = state[..., 0] - xd, state[..., 1] - yd
    th = wrap_angles(state[..., -1] - thd)
    return np.stack([c * dx + s * dy, -s * dx + c * dy, th], axis=-1)


def tracked_joint_angles(state: FloatArray) -> FloatArray:
    """Joint angles along a run, continuous in time, starting from wrapped values.

    The state's headings are unwrapped, so ``β_i = θ_{i-1} - θ_i`` is continuous;
    the constant multiple of ``2π`` that makes ``β_i(0)`` lie in ``(-π, π]`` is removed.
    """
    beta = joint_angles(state)
    if beta.shape[-1] == 0:
        return beta
    b0 = beta[0]
    offset = b0 - wrap_angles(b0)
    return beta - offset


class PhaseRecord(dict[str, Any]):
    """One phase switch of a run, ``{"t": s, "name": str}``, read-only.

    A ``dict`` (so ``p["t"]``, JSON and ``dict(p)`` work as for any mapping) whose
    mutating methods raise ``TypeError``: a :class:`Result` is immutable, its phases
    too. ``dict(p)`` gives a mutable copy.

    Examples
    --------
    >>> p = PhaseRecord(t=1.25, name="park")
    >>> p["name"], dict(p)
    ('park', {'t': 1.25, 'name': 'park'})
    >>> p["t"] = 0.0
    Traceback (most recent call last):
    ...
    TypeError: a Result's phases are read-only; copy one with dict(phase)
    """

    __slots__ = ()

    def _read_only(self, *args: Any, **kwargs: Any) -> NoReturn:
        raise TypeError("a Result's phases are read-only; copy one with dict(phase)")

    __setitem__ = __delitem__ = _read_only
    clear = pop = popitem = setdefault = update = __ior__ = _read_only

    def __reduce__(self) -> tuple[type[PhaseRecord], tuple[dict[str, Any]]]:
        # pickle and copy rebuild it whole (they would otherwise call __setitem__)
        return (type(self), (dict(self),))


@contextmanager
def _collector_paused() -> Iterator[None]:
    """Pause Python's cyclic garbage collector while many small lists are made.

    ``tolist()`` of a result's arrays makes hundreds of thousands of lists and
    floats (none of them in a reference cycle); each few hundred allocations would
    trigger a collection that walks every list made so far. Paused, building the
    JSON form of the default run takes a quarter of the time, and reading it back
    about half (``docs/performance.md``). The collector is re-enabled afterwards
    if it was on.
    """
    enabled = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if enabled:
            gc.enable()


def _plain(key: str, value: Any) -> Any:
    """An entry of :meth:`Result._entries` in JSON-ready form (arrays as nested lists)."""
    if isinstance(value, np.ndarray):
        return value.tolist()
    if key == "drive":
        return {k: {**v, "values": v["values"].tolist()} for k, v in value.items()}
    return value


def _frozen(a: Any) -> FloatArray:
    arr = np.array(a, dtype=float)
    arr.setflags(write=False)
    return arr


@dataclass(frozen=True, eq=False)
class Result:
    """One simulated run. Arrays are read-only; rows are samples ``k = 0..K``.

    With a :attr:`record_stride` ``R > 1`` the rows are the recorded samples only,
    ``k = 0, R, 2R, ...`` and the last one: ``t`` steps by ``R·dt`` (its last step may
    be shorter), and an interval row holds the values at its recorded sample (held
    over that one sample, ``[t_k, t_k + dt)``, not over the ``R`` samples up to the
    next row). The summary is computed from every sample whatever ``R``. "K" below
    is then the number of recorded interval rows.

    Attributes
    ----------
    config : dict
        The resolved configuration (:meth:`RunConfig.to_dict`); enough to rerun it.
    t : ndarray, shape (K+1,)
        Sample times (s).
    state : ndarray, shape (K+1, n+3)
        ``q = (x_n, y_n, θ_0..θ_n)`` (m, m, rad...), world frame, angles unwrapped.
    tractor_input : ndarray, shape (K, 2)
        ``(ω_0, u_0)`` (rad/s, m/s) held over sample ``k``.
    trailer_command : ndarray, shape (K, 2)
        ``(ω_n, u_n)`` (rad/s, m/s) commanded at sample ``k`` after compensation
        (open loop: the last trailer's velocity that ``v_0`` gives at the sample).
    slip : ndarray, shape (K, 2)
        True slip ``(δ_ω, δ_u)`` over sample ``k``: the profile at ``t_k + dt/2``
        (for a piecewise-constant profile and one sub-step, exactly what acted).
    slip_estimate : ndarray, shape (K, 2)
        ``(δ̂_ω, δ̂_u)`` used at sample ``k``.
    summary : dict
        The run's summary, accumulated from every sample by :mod:`ntrailer.engine.metrics`
        (``docs/result-schema.md``).
    slip_estimate_raw : ndarray, shape (K, 2)
        The estimator's output before its filter (``kz``); equal to
        ``slip_estimate`` when there is no filter.
    tractor_command : ndarray, shape (K, 2)
        ``(ω_0, u_0)`` the law asked for, before the actuator limits.
    measured_state : ndarray, shape (K, n+3), or None
        What the controller saw at each sample, when noise or delay is on.
    phases : tuple of PhaseRecord
        ``{"t": s, "name": str}`` at every phase switch, in order: ``approach``
        (tractor-led, forward) and ``park`` (the law); a run of ``strategy =
        "paper"`` is one ``park`` phase from ``t = 0`` (the default). Any sequence
        of mappings is accepted; each result keeps read-only copies of its own.
        With a record stride, a switch is seen at the first recorded sample of its
        phase.
    record_stride : int
        Samples per recorded row (``simulate(record_stride=...)``); 1: every sample.
    reference_path : ndarray, shape (N, 3), or None
        Strategy ``follow``: the path the last trailer followed, ``x, y`` (m) and the
        direction of the segment from each point (+1 forward, -1 reverse), so that a
        result read back draws and checks its tracking without the path file.
    plant : str
        What the controller drove: ``"kinematic"`` (eqs. 1-4, the default), ``"mujoco"``
        (:class:`ntrailer.plants.mujoco.MujocoPlant`), or another plant's ``name`` attribute
        (its class name when it has none).
    """

    config: dict[str, Any]
    t: FloatArray
    state: FloatArray
    tractor_input: FloatArray
    trailer_command: FloatArray
    slip: FloatArray
    slip_estimate: FloatArray
    summary: dict[str, Any] = field(default_factory=dict)
    slip_estimate_raw: FloatArray | None = None
    tractor_command: FloatArray | None = None
    measured_state: FloatArray | None = None
    phases: tuple[dict[str, Any], ...] = (PhaseRecord(t=0.0, name="park"),)
    record_stride: int = 1
    reference_path: FloatArray | None = None
    plant: str = "kinematic"

    def __post_init__(self) -> None:
        if not isinstance(self.plant, str) or not self.plant:
            raise InputError(f"plant = {self.plant!r} must be a non-empty string")
        object.__setattr__(self, "record_stride", _check_stride(self.record_stride))
        object.__setattr__(self, "phases", tuple(PhaseRecord(p) for p in self.phases))
        for name in ("t", "state", "tractor_input", "trailer_command", "slip", "slip_estimate"):
            object.__setattr__(self, name, _frozen(getattr(self, name)))
        for name, default in (
            ("slip_estimate_raw", self.slip_estimate),
            ("tractor_command", self.tractor_input),
        ):
            value = getattr(self, name)
            object.__setattr__(self, name, default if value is None else _frozen(value))
        for name in ("measured_state", "reference_path"):
            if getattr(self, name) is not None:
                object.__setattr__(self, name, _frozen(getattr(self, name)))

    def thinned(self, stride: int) -> Result:
        """The run as recorded every ``stride``-th sample (what ``record_stride`` records).

        The rows of the samples ``k = 0, R, 2R, ... < K`` and the last one, the phase
        switches seen at those samples, and the same summary (from every sample): the
        result :func:`~ntrailer.simulate` returns with ``record_stride = R``, bit for
        bit (``tests/test_result.py``). ``ntrailer simulate --json`` writes a long run
        thinned so (``docs/result-schema.md``, "JSON rows").

        Parameters
        ----------
        stride : int
            ``R >= 1``; this result must have recorded every sample.

        Returns
        -------
        Result
        """
        if isinstance(stride, bool) or not isinstance(stride, int | np.integer) or stride < 1:
            raise InputError(f"stride = {stride!r} must be an integer >= 1")
        if stride == 1:
            return self
        if self.record_stride != 1:
            raise InputError(
                f"a result recorded every {self.record_stride} samples cannot be thinned again"
            )
        steps = len(self.t) - 1
        ks = np.r_[np.arange(0, steps, stride), steps]
        rows = ks[:-1]
        phases = self.phases[:1]
        if len(rows):  # the phase of each kept row, and where it changes
            starts = np.array([p["t"] for p in self.phases])
            at = np.searchsorted(starts, self.t[rows], side="right") - 1
            keep = np.r_[0, np.flatnonzero(np.diff(at)) + 1]
            phases = tuple(
                PhaseRecord(t=float(self.t[rows[j]]), name=self.phases[at[j]]["name"]) for j in keep
            )

        def pick(a: FloatArray | None, r: np.ndarray) -> FloatArray | None:
            return None if a is None else np.array(a[r])

        return Result(
            config={**self.config, "record_stride": int(stride)},
            t=np.array(self.t[ks]),
            state=np.array(self.state[ks]),
            tractor_input=np.array(self.tractor_input[rows]),
            trailer_command=np.array(self.trailer_command[rows]),
            slip=np.array(self.slip[rows]),
            slip_estimate=np.array(self.slip_estimate[rows]),
            summary=self.summary,
            slip_estimate_raw=pick(self.slip_estimate_raw, rows),
            tractor_command=pick(self.tractor_command, rows),
            measured_state=pick(self.measured_state, rows),
            phases=phases,
            record_stride=int(stride),
            reference_path=self.reference_path,
            plant=self.plant,
        )

    @property
    def vehicle(self) -> Vehicle:
        """The vehicle of the run, rebuilt from the config."""
        return Vehicle(tuple(self.config["L"]), tuple(self.config["Lh"]))

    @property
    def yard(self) -> Any:
        """The run's :class:`~ntrailer.model.geometry.Yard`, from the config; None without one.

        A run has a yard when its config sets ``obstacles``, ``bounds`` or a
        ``footprint_*`` key (:attr:`RunConfig.yard <ntrailer.RunConfig.yard>`).
        """
        from ..model.geometry import Yard

        c = self.config
        keys = ("footprint_width", "footprint_front", "footprint_rear")
        if (
            not c.get("obstacles")
            and c.get("bounds") is None
            and all(c.get(k) is None for k in keys)
        ):
            return None
        return Yard.from_obstacles(
            c.get("obstacles") or [], c.get("bounds"), c.get("clearance", 0.0)
        )

    @property
    def footprint(self) -> Any:
        """Every unit's rectangle, a :class:`ntrailer.model.geometry.Footprint`, from the config."""
        from ..model.geometry import Footprint

        c, v = self.config, self.vehicle
        return Footprint.build(
            v.L, v.Lh, c.get("footprint_width"), c.get("footprint_front"), c.get("footprint_rear")
        )

    @property
    def clearances(self) -> FloatArray | None:
        """The clearance at every recorded sample, shape (K+1, 3); None without a yard.

        Columns: the least distance (m) from any unit's footprint to any obstacle or
        the wall (0: an overlap), its unit, and its obstacle code
        (:func:`ntrailer.model.geometry.train_clearance`). The summary's ``min_clearance``
        is the least over every sample, recorded or not.
        """
        yard = self.yard
        if yard is None:
            return None
        from ..model.geometry import states_clearance

        w, f, r = self.footprint.arrays()
        L, Lh = np.array(self.vehicle.L), np.array(self.vehicle.Lh)
        Q = np.array(self.state, dtype=float)  # a writable copy (one compiled version)
        return np.asarray(states_clearance(Q, L, Lh, w, f, r, yard.pack()))

    @property
    def goal(self) -> tuple[float, float, float]:
        """Goal pose ``(x_d, y_d, θ_d)`` (m, m, rad): what :attr:`errors` are measured from.

        The config's ``goal``, or for strategy ``follow`` the end of its
        :attr:`reference_path` (:attr:`RunConfig.target <ntrailer.RunConfig.target>`).
        """
        ref = self.reference_path
        if ref is not None:
            from ..model.path import Path

            heading = Path.from_arrays(ref[:, :2], ref[:-1, 2]).trailer_heading[-1]
            return (float(ref[-1, 0]), float(ref[-1, 1]), float(heading))
        g = self.config["goal"]
        return (float(g[0]), float(g[1]), float(g[2]))

    @property
    def labels(self) -> tuple[str, ...]:
        """Names of the columns of :attr:`state`."""
        return state_labels(self.vehicle.n)

    @property
    def axles(self) -> FloatArray:
        """Axle midpoints ``P_0..P_n`` (m), shape (K+1, n+1, 2)."""
        return positions(self.state, self.vehicle)[0]

    @property
    def hitches(self) -> FloatArray:
        """Hitch points ``H_1..H_n`` (m), shape (K+1, n, 2)."""
        return positions(self.state, self.vehicle)[1]

    @property
    def errors(self) -> FloatArray:
        """Last trailer's pose in the goal frame, shape (K+1, 3): ``x, y`` (m), ``θ`` (rad)."""
        return goal_errors(self.state, self.goal)

    @property
    def lyapunov(self) -> FloatArray:
        """``V`` of eq. (15) along the run, shape (K+1,)."""
        e = self.errors
        return lyapunov(e[:, 0], e[:, 1])

    @property
    def joint_angles(self) -> FloatArray:
        """Joint angles ``β_1..β_n`` (rad), continuous, shape (K+1, n)."""
        return tracked_joint_angles(self.state)

    @property
    def drive(self) -> dict[str, Any] | None:
        """Drive outputs for the tractor configured in ``config`` (or None).

        ``{"differential": {"columns": ["omega_left", "omega_right"], "units": "rad/s",
        "values": (K, 2)}, "car_like": {"columns": ["steering_angle", "u_0"],
        "units": ["rad", "m/s"], "values": (K, 2), "steer_max": ..., "over_limit": count,
        "first_over_limit": t or None}}``, each present only if configured.
        """
        from ..model.drive import car_like, differential_drive

        cfg = self.config
        out: dict[str, Any] = {}
        if cfg.get("track") is not None and cfg.get("wheel_radius") is not None:
            wheels = differential_drive(self.tractor_input, cfg["track"], cfg["wheel_radius"])
            out["differential"] = {
                "track": cfg["track"],
                "wheel_radius": cfg["wheel_radius"],
                "columns": ["omega_left", "omega_right"],
                "units": ["rad/s", "rad/s"],
                "values": wheels,
                "max_abs_wheel_speed": float(np.abs(wheels).max()) if wheels.size else 0.0,
            }
        if cfg.get("wheelbase") is not None:
            steer = car_like(self.tractor_input, cfg["wheelbase"])
            limit = cfg.get("steer_max")
            over = np.abs(steer[:, 0]) > limit if limit is not None else np.zeros(len(steer), bool)
            first = np.flatnonzero(over)
            out["car_like"] = {
                "wheelbase": cfg["wheelbase"],
                "steer_max": limit,
                "columns": ["steering_angle", "u_0"],
                "units": ["rad", "m/s"],
                "values": steer,
                "max_abs_steering_angle": float(np.abs(steer[:, 0]).max()) if steer.size else 0.0,
                "over_limit": int(over.sum()),
                "first_over_limit": float(self.t[first[0]]) if first.size else None,
            }
            # how fast the steering had to turn (an input held at u_0 = 0 keeps its angle)
            rate_limit = cfg.get("steer_rate_max")
            dt = float(cfg["dt"])
            at_rest = (self.tractor_input[:, 0] == 0.0) & (self.tractor_input[:, 1] == 0.0)
            held = np.maximum.accumulate(np.where(at_rest, 0, np.arange(len(steer))))
            angle = steer[held, 0]  # at rest the wheels keep the angle they had
            step = np.diff(self.t[: len(steer)]) if len(steer) > 1 else np.full(0, dt)
            rate = np.abs(np.diff(angle)) / step if len(steer) > 1 else np.zeros(0)
            out["car_like"]["steer_rate_max"] = rate_limit
            out["car_like"]["max_abs_steering_rate"] = float(rate.max()) if rate.size else 0.0
            if rate_limit is not None:
                out["car_like"]["over_rate_limit"] = int((rate > rate_limit * (1 + 1e-9)).sum())
        return out or None

    def _entries(self) -> list[tuple[str, Any]]:
        """The top-level entries of the JSON form, in order, with arrays still arrays."""
        entries: list[tuple[str, Any]] = [
            ("schema", SCHEMA),
            ("record_stride", self.record_stride),
            ("plant", self.plant),
            ("config", self.config),
            ("state_labels", list(self.labels)),
            ("velocity_labels", ["omega", "u"]),
            (
                "units",
                {
                    "t": "s",
                    "state": "m, m, rad...",
                    "axles": "m",
                    "tractor_input": "rad/s, m/s",
                    "trailer_command": "rad/s, m/s",
                    "slip": "rad/s, m/s",
                    "slip_estimate": "rad/s, m/s",
                    "lyapunov": "1",
                },
            ),
            ("t", self.t),
            ("state", self.state),
            ("axles", self.axles),
            ("tractor_input", self.tractor_input),
            ("trailer_command", self.trailer_command),
            ("slip", self.slip),
            ("slip_estimate", self.slip_estimate),
            ("lyapunov", self.lyapunov),
            ("phases", [dict(p) for p in self.phases]),
            ("summary", self.summary),
            ("slip_estimate_raw", self.slip_estimate_raw),
            ("tractor_command", self.tractor_command),
        ]
        if self.measured_state is not None:
            entries.append(("measured_state", self.measured_state))
        if self.reference_path is not None:
            entries.append(("reference_path", self.reference_path))
        drive = self.drive
        if drive is not None:
            entries.append(("drive", drive))
        return entries

    def to_dict(self) -> dict[str, Any]:
        """The JSON-ready form (schema ``ntrailer.io.result/1``)."""
        with _collector_paused():
            return {key: _plain(key, value) for key, value in self._entries()}

    def to_json(self, path: str | Path) -> None:
        """Write the result as JSON, atomically (a temporary file, then a rename).

        The bytes are those of ``json.dump(result.to_dict(), f, allow_nan=False)``,
        written faster and in less memory: each top-level entry is turned into
        lists and encoded on its own (``json.dumps``, the C encoder's one-shot
        path), then written in one call, so only one array's lists exist at a time
        and the file gets a few dozen writes instead of ``json.dump``'s hundreds of
        thousands of small chunks; and without the encoder's check for reference
        cycles, which keeps the id of every list (``docs/performance.md``).
        """
        entries = self._entries()

        def write(f: Any) -> None:
            sep = "{"
            for key, value in entries:
                with _collector_paused():
                    # fresh lists hold no cycle: skip the encoder's check for one
                    text = json.dumps(_plain(key, value), allow_nan=False, check_circular=False)
                f.write(f"{sep}{json.dumps(key)}: {text}")
                sep = ", "
            f.write("}")

        atomic_write(path, write)

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> Result:
        """Rebuild a result from :meth:`to_dict`'s form, checking it against the schema.

        The checks (``docs/result-schema.md``): the schema name; the arrays' shapes,
        number types and finiteness; and the config keys a result is read with
        (``trailers``, ``L``, ``Lh``, ``dt``, ``goal``, ``beta_max``, ``slip``,
        ``estimator``) agreeing with the arrays. Unknown keys are ignored, in the config
        too (a newer writer may add some); ``RunConfig.from_mapping(result.config)``
        checks the whole config when rerunning.

        Parameters
        ----------
        data : mapping
            The parsed JSON object (or the same keys with numpy arrays).

        Returns
        -------
        Result

        Raises
        ------
        InputError
            One line naming the first entry that is missing or wrong.
        """
        fields = _checked_fields(data)
        return cls(**fields)

    @classmethod
    def from_json(cls, path: str | Path) -> Result:
        """Read a result written by :meth:`to_json`, checked as by :meth:`from_dict`.

        Parameters
        ----------
        path : str or Path

        Returns
        -------
        Result

        Raises
        ------
        InputError
            A missing or unreadable file, bad JSON, or a result that fails the checks.
        """
        where = f"result file {str(path)!r}"
        try:
            with open(path, encoding="utf-8") as f, _collector_paused():
                data = json.load(f)
        except FileNotFoundError:
            raise InputError(f"{where} does not exist") from None
        except json.JSONDecodeError as exc:
            raise InputError(f"{where} is not valid JSON: {exc}") from None
        except (OSError, UnicodeDecodeError, RecursionError) as exc:
            reason = getattr(exc, "strerror", None) or str(exc) or type(exc).__name__
            raise InputError(f"{where} cannot be read: {reason}") from None
        try:
            return cls.from_dict(data)
        except InputError as exc:
            raise InputError(f"{where}: {exc}") from None


def _check_array(
    data: Mapping[str, Any], key: str, shape: tuple[int, ...], required: bool = True
) -> FloatArray | None:
    """``data[key]`` as a finite float array of ``shape`` (-1: any length)."""
    if key not in data or data[key] is None:
        if required:
            raise InputError(f"{key} is missing")
        return None
    value = data[key]
    try:
        arr = np.asarray(value)
    except (ValueError, TypeError):
        arr = None
    if arr is None or arr.dtype == object:
        raise InputError(f"{key} is not a regular array of numbers (rows of unequal length?)")
    if arr.dtype.kind not in "fiu" or arr.dtype == bool:
        raise InputError(f"{key} must hold numbers, not {arr.dtype.kind!r}-type values")
    if arr.ndim != len(shape) or any(s not in (-1, a) for s, a in zip(shape, arr.shape)):
        want = " x ".join("any" if s < 0 else str(s) for s in shape)
        raise InputError(f"{key} has shape {' x '.join(map(str, arr.shape))}; it needs {want}")
    arr = arr.astype(float)
    if not np.isfinite(arr).all():
        k = int(np.flatnonzero(~np.isfinite(arr.reshape(-1)))[0])
        raise InputError(f"{key} holds a value that is not finite ({arr.reshape(-1)[k]})")
    if arr.size and not np.abs(arr).max() <= STATE_LIMIT:  # no run reaches it (metrics)
        k = int(np.argmax(np.abs(arr).reshape(-1)))
        raise InputError(
            f"{key} holds {arr.reshape(-1)[k]:g}, past |value| <= {STATE_LIMIT:g}: no run "
            "writes that (a run past it fails)"
        )
    return arr


def _check_numbers(config: Mapping[str, Any], key: str, count: int | None) -> list[float]:
    value = config.get(key)
    items = value if isinstance(value, list | tuple) else [value]
    out: list[float] = []
    for v in items:
        if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
            raise InputError(f"config.{key} = {value!r} must be finite numbers")
        out.append(float(v))
    if count is not None and len(out) != count:
        raise InputError(f"config.{key} has {len(out)} values; it needs {count}")
    return out


def _check_stride(R: Any) -> int:
    """A result's ``record_stride`` checked as the run key is (an integer >= 1)."""
    if isinstance(R, bool) or not isinstance(R, int | np.integer):
        raise InputError(f"record_stride = {R!r} must be an integer >= 1")
    from ..config.run import KEY

    return int(KEY["record_stride"].check(int(R), 0))


def _check_config_keys(config: Mapping[str, Any], n: int) -> None:
    """Check each stored run key as a fresh one is checked (its type, range, names).

    Key by key (:data:`ntrailer.config.run.KEY`): the checks across keys (a planner, a
    follow path's file) belong to rerunning it, ``RunConfig.from_mapping``.
    """
    from ..config.run import KEY

    for key, value in config.items():
        spec = KEY.get(key)
        if spec is None or key in ("trailers", "L", "Lh", "path") or value is None:
            continue
        try:
            spec.check(spec.kind.decode(spec, value), n)
        except InputError as exc:
            raise InputError(f"config: {exc}") from None


def _checked_fields(data: Any) -> dict[str, Any]:
    """The keyword arguments of :class:`Result` from a result mapping, every entry checked."""
    if not isinstance(data, Mapping):
        raise InputError(
            f"not an ntrailer result: the top level is a {type(data).__name__}, not an object"
        )
    if data.get("schema") != SCHEMA:
        raise InputError(
            f"not an ntrailer result: schema = {data.get('schema')!r}, expected {SCHEMA!r}"
        )
    config = data.get("config")
    if not isinstance(config, Mapping):
        raise InputError("config is missing or not an object")
    n = config.get("trailers")
    if isinstance(n, bool) or not isinstance(n, int) or n < 0:
        raise InputError(f"config.trailers = {n!r} must be an integer >= 0")
    t = _check_array(data, "t", (-1,))
    assert t is not None
    K = len(t) - 1
    if K < 1:
        raise InputError(f"t has {len(t)} sample times; a run has at least 2")
    if t[0] != 0.0 or not (np.diff(t) > 0.0).all():
        raise InputError("t must start at 0 and increase")
    state = _check_array(data, "state", (-1, -1))
    assert state is not None
    if state.shape[1] != n + 3:
        raise InputError(
            f"state has {state.shape[1]} columns, but config.trailers = {n} needs n + 3 = {n + 3}"
        )
    if state.shape[0] != K + 1:
        raise InputError(f"state has {state.shape[0]} rows; t has {K + 1} sample times")
    L, Lh = _check_numbers(config, "L", n), _check_numbers(config, "Lh", n)
    try:
        Vehicle(tuple(L), tuple(Lh))
    except ValueError as exc:
        raise InputError(f"config: {exc}") from None
    (dt,) = _check_numbers(config, "dt", 1)
    if dt <= 0.0:
        raise InputError(f"config.dt = {dt!r} must be > 0")
    R = data.get("record_stride", 1)
    if isinstance(R, np.ndarray) and R.shape == () and R.dtype.kind in "iu":
        R = int(R)
    R = _check_stride(R)
    samples = t / dt  # the sample index of each row
    last = round(float(samples[-1]))
    want = np.r_[np.arange(K) * R, last]
    if not (K - 1) * R < last <= K * R or not np.allclose(t, want * dt, rtol=1e-6, atol=1e-9 * dt):
        if R == 1:
            raise InputError(f"t does not step by config.dt = {dt!r} s")
        raise InputError(
            f"t does not step by record_stride x config.dt = {R} x {dt!r} s "
            "(the last step may be shorter, by whole samples)"
        )
    _check_numbers(config, "goal", 3)
    beta = config.get("beta_max")
    limits = beta if isinstance(beta, list | tuple) else [beta]
    for b in limits:  # null: no limit
        if b is not None and (isinstance(b, bool) or not isinstance(b, int | float) or b <= 0):
            raise InputError(f"config.beta_max = {beta!r} must be numbers > 0 (or null)")
    if beta is not None and len(limits) not in (1, n):
        raise InputError(f"config.beta_max has {len(limits)} values; it needs 1 or n = {n}")
    for key in ("slip", "estimator"):
        if not isinstance(config.get(key), str):
            raise InputError(f"config.{key} = {config.get(key)!r} must be a string")
    _check_config_keys(config, n)
    fields: dict[str, Any] = {"config": dict(config), "t": t, "state": state}
    for key in ("tractor_input", "trailer_command", "slip", "slip_estimate"):
        fields[key] = _check_array(data, key, (K, 2))
    for key in ("slip_estimate_raw", "tractor_command"):
        fields[key] = _check_array(data, key, (K, 2), required=False)
    fields["measured_state"] = _check_array(data, "measured_state", (K, n + 3), required=False)
    ref = _check_array(data, "reference_path", (-1, 3), required=False)
    if ref is not None and (len(ref) < 2 or not np.isin(ref[:, 2], (-1.0, 1.0)).all()):
        raise InputError("reference_path needs >= 2 rows of x, y and a direction of +1 or -1")
    fields["reference_path"] = ref
    summary = data.get("summary")
    if not isinstance(summary, Mapping):
        raise InputError("summary is missing or not an object")
    fields["summary"] = dict(summary)
    phases = data.get("phases", [{"t": 0.0, "name": "park"}])
    if not isinstance(phases, list | tuple) or not phases:
        raise InputError(f"phases = {phases!r} must be a non-empty list")
    for p in phases:
        ok = isinstance(p, Mapping) and isinstance(p.get("name"), str)
        tp = p.get("t") if isinstance(p, Mapping) else None
        if not ok or isinstance(tp, bool) or not isinstance(tp, int | float):
            raise InputError(f"phases: {p!r} must be {{'t': seconds, 'name': text}}")
        if not math.isfinite(tp):
            raise InputError(f"phases: t = {tp!r} is not finite")
    fields["phases"] = tuple(dict(p) for p in phases)
    fields["record_stride"] = R
    plant = data.get("plant", "kinematic")
    if not isinstance(plant, str) or not plant:
        raise InputError(f"plant = {plant!r} must be a non-empty string")
    fields["plant"] = plant
    return fields

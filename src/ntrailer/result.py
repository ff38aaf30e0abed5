"""The immutable result of a run, read alike by plots, the JSON writer and the CLI.

The JSON form is versioned (``"schema": "ntrailer.result/1"``) and documented in
``docs/result-schema.md``. Files are written with :func:`ntrailer.files.atomic_write`
(re-exported here for one release, for code that imported it from this module).
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, NoReturn

import numpy as np
from numpy.typing import NDArray

from .control import lyapunov
from .errors import InputError
from .files import atomic_write
from .vehicle import Vehicle, joint_angles, positions, state_labels

# atomic_write moved to ntrailer.files; re-exported here for one release (0.1.x), then dropped
__all__ = ["SCHEMA", "PhaseRecord", "Result", "atomic_write", "goal_errors", "summarize"]

SCHEMA = "ntrailer.result/1"
SETTLE_POSITION = 0.01  # m
SETTLE_HEADING = math.radians(1.0)  # rad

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


def summarize(
    t: FloatArray,
    state: FloatArray,
    tractor_input: FloatArray,
    goal: tuple[float, float, float],
    beta_max: float | Sequence[float],
) -> dict[str, Any]:
    """The ``"summary"`` of a result (see ``docs/result-schema.md``)."""
    err = goal_errors(state, goal)
    dist = np.hypot(err[:, 0], err[:, 1])
    inside = (dist <= SETTLE_POSITION) & (np.abs(err[:, 2]) <= SETTLE_HEADING)
    settling: float | None = None
    if inside[-1]:
        outside = np.flatnonzero(~inside)
        settling = float(t[0] if outside.size == 0 else t[outside[-1] + 1])
    signed = tracked_joint_angles(state)
    beta = np.abs(signed)
    per_joint = beta.max(axis=0) if beta.shape[1] else np.zeros(0)
    jackknife = None
    limit = np.broadcast_to(np.asarray(beta_max, dtype=float), beta.shape[1:])
    over = beta > limit
    if over.any():
        k = int(np.flatnonzero(over.any(axis=1))[0])
        j = int(np.flatnonzero(over[k])[0])  # the first joint past its limit
        jackknife = {
            "time": float(t[k]),
            "joint": j + 1,
            "angle": float(signed[k, j]),
        }
    return {
        "final_position_error": float(dist[-1]),
        "final_heading_error": float(err[-1, 2]),
        "max_joint_angle": float(per_joint.max()) if per_joint.size else 0.0,
        "max_joint_angles": [float(b) for b in per_joint],
        "settling_time": settling,
        "jackknife": jackknife,
        "max_abs_w0": float(np.abs(tractor_input[:, 0]).max()),
        "max_abs_u0": float(np.abs(tractor_input[:, 1]).max()),
    }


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


def _frozen(a: Any) -> FloatArray:
    arr = np.array(a, dtype=float)
    arr.setflags(write=False)
    return arr


@dataclass(frozen=True, eq=False)
class Result:
    """One simulated run. Arrays are read-only; rows are samples ``k = 0..K``.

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
        See :func:`summarize`.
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

    def __post_init__(self) -> None:
        object.__setattr__(self, "phases", tuple(PhaseRecord(p) for p in self.phases))
        for name in ("t", "state", "tractor_input", "trailer_command", "slip", "slip_estimate"):
            object.__setattr__(self, name, _frozen(getattr(self, name)))
        for name, default in (
            ("slip_estimate_raw", self.slip_estimate),
            ("tractor_command", self.tractor_input),
        ):
            value = getattr(self, name)
            object.__setattr__(self, name, default if value is None else _frozen(value))
        if self.measured_state is not None:
            object.__setattr__(self, "measured_state", _frozen(self.measured_state))

    @property
    def vehicle(self) -> Vehicle:
        """The vehicle of the run, rebuilt from the config."""
        return Vehicle(tuple(self.config["L"]), tuple(self.config["Lh"]))

    @property
    def goal(self) -> tuple[float, float, float]:
        """Goal pose ``(x_d, y_d, θ_d)`` (m, m, rad)."""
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
        from .drive import car_like, differential_drive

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
        return out or None

    def to_dict(self) -> dict[str, Any]:
        """The JSON-ready form (schema ``ntrailer.result/1``)."""
        extra: dict[str, Any] = {
            "slip_estimate_raw": self.slip_estimate_raw.tolist(),  # type: ignore[union-attr]
            "tractor_command": self.tractor_command.tolist(),  # type: ignore[union-attr]
        }
        if self.measured_state is not None:
            extra["measured_state"] = self.measured_state.tolist()
        drive = self.drive
        if drive is not None:
            extra["drive"] = {k: {**v, "values": v["values"].tolist()} for k, v in drive.items()}
        return {
            "schema": SCHEMA,
            "config": self.config,
            "state_labels": list(self.labels),
            "velocity_labels": ["omega", "u"],
            "units": {
                "t": "s",
                "state": "m, m, rad...",
                "axles": "m",
                "tractor_input": "rad/s, m/s",
                "trailer_command": "rad/s, m/s",
                "slip": "rad/s, m/s",
                "slip_estimate": "rad/s, m/s",
                "lyapunov": "1",
            },
            "t": self.t.tolist(),
            "state": self.state.tolist(),
            "axles": self.axles.tolist(),
            "tractor_input": self.tractor_input.tolist(),
            "trailer_command": self.trailer_command.tolist(),
            "slip": self.slip.tolist(),
            "slip_estimate": self.slip_estimate.tolist(),
            "lyapunov": self.lyapunov.tolist(),
            "phases": [dict(p) for p in self.phases],
            "summary": self.summary,
            **extra,
        }

    def to_json(self, path: str | Path) -> None:
        """Write the result as JSON, atomically (a temporary file, then a rename)."""
        data = self.to_dict()
        atomic_write(path, lambda f: json.dump(data, f, allow_nan=False))

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> Result:
        """Rebuild a result from :meth:`to_dict`'s form, checking the schema.

        Unknown keys are ignored, in the config too (a newer writer may add some);
        ``RunConfig.from_mapping(result.config)`` checks them when rerunning.
        """
        if data.get("schema") != SCHEMA:
            raise InputError(
                f"not an ntrailer result: schema = {data.get('schema')!r}, expected {SCHEMA!r}"
            )
        return cls(
            config=dict(data["config"]),
            t=data["t"],
            state=data["state"],
            tractor_input=data["tractor_input"],
            trailer_command=data["trailer_command"],
            slip=data["slip"],
            slip_estimate=data["slip_estimate"],
            summary=dict(data["summary"]),
            slip_estimate_raw=data.get("slip_estimate_raw"),
            tractor_command=data.get("tractor_command"),
            measured_state=data.get("measured_state"),
            phases=tuple(data.get("phases", [{"t": 0.0, "name": "park"}])),
        )

    @classmethod
    def from_json(cls, path: str | Path) -> Result:
        """Read a result written by :meth:`to_json`."""
        try:
            with open(path, encoding="utf-8") as f:
                data = json.load(f)
        except FileNotFoundError:
            raise InputError(f"result file {str(path)!r} does not exist") from None
        except (OSError, json.JSONDecodeError) as exc:
            raise InputError(f"result file {str(path)!r} cannot be read: {exc}") from None
        try:
            return cls.from_dict(data)
        except (KeyError, TypeError) as exc:
            raise InputError(f"result file {str(path)!r} lacks a valid entry: {exc}") from None

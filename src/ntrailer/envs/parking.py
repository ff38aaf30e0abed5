r"""``ntrailer/Parking-v0``: park the last trailer at the goal, goal-conditioned (``docs/gym.md``).

The environment is the kinematic plant of eqs. (1)-(4) under the configured slip,
stepped by the engine's compiled RK4 step (:func:`ntrailer.plants.kinematic.advance`, through
:mod:`ntrailer.envs._gym`). Its options are the run keys of :data:`ntrailer.config.run.TABLE`
(the same validated :class:`~ntrailer.config.run.RunConfig` as :func:`ntrailer.simulate`)
and the env's own (:class:`EnvOptions`).

Spaces, in the form of highway-env's ``parking-v0``:

* **action** ``Box(-1, 1, (2,))``: ``(a_0, a_1)`` scaled to ``(ω_0, u_0) = (a_0 ω_max,
  a_1 u_max)``, held for ``control_period`` engine samples of ``dt``, after the rate
  limits ``du_max``, ``dw_max`` (over the env step, against the input applied over
  the previous step);
* **observation** ``Dict``: ``observation`` = ``(x/s, y/s, cos θ, sin θ, cos β_1,
  sin β_1, …, cos β_n, sin β_n, ω_0/ω_max, u_0/u_max)``: the last trailer's pose
  ``(x, y, θ)`` in the goal frame with the position over ``position_scale`` ``s``
  (m), every joint angle, the input applied over the last step as a fraction of the
  limits (``4 + 2n + 2`` entries); ``achieved_goal`` its first four entries;
  ``desired_goal`` the goal in the same form, ``(0, 0, 1, 0)``. With ``noise``, all
  of them come from the measured state (the true state plus the configured Gaussian
  noise, drawn from the env's seed);
* **reward** :func:`compute_reward` of the achieved and desired goals; at a
  jackknife, that times the steps left (``jackknife_reward``);
* **info**: ``is_success`` (the true last trailer within 1 cm and 1° of the goal, and
  with ``success="docked"`` every ``|β_i| <= 1°`` too), ``jackknife`` (some
  ``|β_i| > beta_max_i``), ``beta`` (rad), ``slip`` (the true ``(δ_ω, δ_u)``, its mean
  over the step, rad/s and m/s) and ``time`` (s);
* **end**: ``terminated`` at success or jackknife, ``truncated`` once ``duration``
  has passed.
"""

from __future__ import annotations

import math
import sys
from collections.abc import Mapping
from dataclasses import dataclass, fields
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from numpy.typing import NDArray

from ..config.run import DEFAULTS, KEYS, RunConfig
from ..control import _offsets
from ..engine.metrics import SETTLE_HEADING, SETTLE_POSITION, STATE_LIMIT
from ..errors import InputError
from ..model.slip import SlipProfile
from . import _gym
from .sensing import SensorFaults

__all__ = [
    "ENV_ID",
    "ENV_RUN_DEFAULTS",
    "EnvOptions",
    "ParkingEnv",
    "ResetNeeded",
    "compute_reward",
]

FloatArray = NDArray[np.float64]

ENV_ID = "ntrailer/Parking-v0"
ENV_RUN_DEFAULTS: dict[str, Any] = {
    "u_max": 1.0,
    "w_max": 4.0,
    "duration": 60.0,
    "strategy": "dock",
}
"""Run keys whose default differs in the env: the action needs finite limits, an
episode lasts 60 s, and the expert docks (``strategy`` only matters to the expert)."""

SUCCESS_MODES = ("pose", "docked")
START_MODES = ("random", "initial")
MAX_CONTROL_PERIOD = 100_000
RENDER_SIZE = 480  # pixels, square


@dataclass(frozen=True)
class EnvOptions:
    """The env's own options, besides the run keys (validated on construction).

    Parameters
    ----------
    start : {"random", "initial"}
        ``random``: every episode starts at a random pose (``start_half_width``,
        ``start_beta``); ``initial``: at the configured ``initial`` state. A reset's
        ``options={"initial": q0}`` overrides both for one episode.
    control_period : int
        Engine samples of ``dt`` per env step (the action is held over them); default
        10, so 10 ms with the default ``dt`` of 1 ms.
    start_half_width : float
        Random starts put the last trailer uniformly in the square ``[-w, w]²`` of the
        goal frame (m), its heading uniform in ``[-π, π)``; default 2 m.
    start_beta : float
        The joint angles of random starts are uniform in ``[-b, b]`` (rad); default 0:
        the train starts straight. Below every ``beta_max_i``.
    success : {"pose", "docked"}
        ``pose``: the last trailer within 1 cm and 1° of the goal; ``docked``: and every
        ``|β_i| <= 1°`` (the train in line with it).
    position_scale : float
        ``s`` (m): the observation's positions are ``x / s``, ``y / s``; default 1 m.
    reward_weights : tuple of 4 floats
        ``w`` of :func:`compute_reward` for ``(x/s, y/s, cos θ, sin θ)``; default
        ``(1, 1, 0.2, 0.2)``.
    reward_p : float
        ``p`` of :func:`compute_reward`; default 0.5 (highway-env's).
    jackknife_reward : "remaining" or float
        The reward of the step that jackknifes. ``remaining`` (the default): the goal
        reward of that step times the steps left to the time limit, counting it, as if
        the train stood there, folded, until the end; ending the episode then never
        pays. A number (≤ 0): the goal reward plus that fixed penalty (highway-env's
        ``collision_reward``), which makes folding the train early pay whenever it is
        smaller than the negative rewards it ends.
    """

    start: str = "random"
    control_period: int = 10
    start_half_width: float = 2.0
    start_beta: float = 0.0
    success: str = "pose"
    position_scale: float = 1.0
    reward_weights: tuple[float, float, float, float] = (1.0, 1.0, 0.2, 0.2)
    reward_p: float = 0.5
    jackknife_reward: float | str = "remaining"

    def __post_init__(self) -> None:
        if self.start not in START_MODES:
            raise InputError(f"start = {self.start!r} must be one of {', '.join(START_MODES)}")
        cp = self.control_period
        if isinstance(cp, bool) or not isinstance(cp, (int, np.integer)):
            raise InputError(f"control_period = {cp!r} must be an integer number of samples")
        if not 1 <= cp <= MAX_CONTROL_PERIOD:
            raise InputError(f"control_period = {cp} must be in [1, {MAX_CONTROL_PERIOD}] samples")
        object.__setattr__(self, "control_period", int(cp))
        _positive("start_half_width", self.start_half_width, "m")
        _real("start_beta", self.start_beta, "rad")
        if not 0.0 <= self.start_beta < math.pi / 2:
            raise InputError(f"start_beta = {self.start_beta!r} rad must be in [0, pi/2)")
        if self.success not in SUCCESS_MODES:
            raise InputError(
                f"success = {self.success!r} must be one of {', '.join(SUCCESS_MODES)}"
            )
        _positive("position_scale", self.position_scale, "m")
        given: Any = self.reward_weights
        try:
            w = tuple(float(_real(f"reward_weights[{i}]", v)) for i, v in enumerate(given))
        except TypeError:
            raise InputError(f"reward_weights = {given!r} must be 4 numbers") from None
        if len(w) != 4 or min(w) < 0.0 or max(w) == 0.0:
            raise InputError(
                f"reward_weights = {self.reward_weights!r} must be 4 numbers >= 0, not all 0"
            )
        object.__setattr__(self, "reward_weights", w)
        _positive("reward_p", self.reward_p)
        if self.jackknife_reward != "remaining":
            if isinstance(self.jackknife_reward, str):
                raise InputError(
                    f"jackknife_reward = {self.jackknife_reward!r} must be 'remaining' or a "
                    "number <= 0"
                )
            v = _real("jackknife_reward", self.jackknife_reward)
            if v > 0.0:
                raise InputError(f"jackknife_reward = {self.jackknife_reward!r} must be <= 0")
            object.__setattr__(self, "jackknife_reward", v)


OPTION_NAMES = tuple(f.name for f in fields(EnvOptions))


def _real(name: str, value: Any, unit: str = "") -> float:
    if isinstance(value, (bool, np.bool_)) or not isinstance(
        value, (int, float, np.integer, np.floating)
    ):
        raise InputError(f"{name} = {value!r} must be a number" + (f" ({unit})" if unit else ""))
    v = float(value)
    if not (math.isfinite(v) and abs(v) <= 1e6):
        raise InputError(f"{name} = {value!r} must be finite, at most 1e6 in magnitude")
    return v


def _positive(name: str, value: Any, unit: str = "") -> None:
    if not _real(name, value, unit) > 0.0:
        raise InputError(f"{name} = {value!r} must be > 0" + (f" {unit}" if unit else ""))


def build_config(
    config: RunConfig | Mapping[str, Any] | None, keys: Mapping[str, Any]
) -> RunConfig:
    """The env's run configuration, checked for what the env supports.

    ``config`` (a :class:`RunConfig`, used as it is, or a mapping of run keys) and
    ``keys`` (run keys, flat as in TOML) are merged over :data:`ENV_RUN_DEFAULTS`.
    """
    unknown = [k for k in keys if k not in KEYS]
    if unknown:
        raise InputError(
            f"{ENV_ID}: unknown option {unknown[0]!r}; env options: {', '.join(OPTION_NAMES)}; "
            f"run keys: {', '.join(KEYS)}"
        )
    if isinstance(config, RunConfig):
        _check_expert_drive({**config.to_dict(), **keys})
        cfg = RunConfig.from_mapping({**config.to_dict(), **keys}) if keys else config
    else:
        if config is not None and not isinstance(config, Mapping):
            raise InputError(f"config = {config!r} must be a RunConfig or a mapping of run keys")
        mapping = {**ENV_RUN_DEFAULTS, **(config or {}), **keys}
        mapping = {k: list(v) if isinstance(v, tuple) else v for k, v in mapping.items()}
        _check_expert_drive(mapping)  # before the config's own check of a planner's drive
        cfg = RunConfig.from_mapping(mapping, source=ENV_ID)
    for name in ("u_max", "w_max"):
        if getattr(cfg, name) is None:
            raise InputError(
                f"{name} is unset: the env scales its actions to the limits; give a finite {name}"
            )
    if cfg.open_loop is not None:
        raise InputError("open_loop is set: the env's actions drive the tractor; leave it unset")
    if cfg.delay:
        raise InputError(f"delay = {cfg.delay}: the env has no measurement delay; give 0")
    if not isinstance(cfg.slip, SlipProfile):
        raise InputError("slip is a callable: the env takes a named slip profile (e.g. 'paper')")
    if cfg.strategy == "follow":
        raise InputError("strategy 'follow' follows a path, not a goal; use paper, safe or dock")
    if cfg.plant != "kinematic":
        raise InputError(
            f"plant = {cfg.plant!r}: the env steps the kinematic plant only (its compiled "
            "step); run the physics plant with ntrailer.simulate(config, plant='mujoco')"
        )
    for name in ("friction", "patch"):
        if getattr(cfg, name) != DEFAULTS[name]:
            raise InputError(
                f"{name} = {getattr(cfg, name)!r} is read by the physics plant only, which "
                "the env does not run; leave it unset"
            )
    return cfg


PLANNED = ("ocp", "mpc")
"""The planners that plan for a car-like tractor: the expert's, with its steering."""


def _check_expert_drive(mapping: Mapping[str, Any]) -> None:
    """Refuse a car-like tractor's steering, and a planner that needs it, in the env's keys.

    The env's plant takes ``(ω_0, u_0)`` and does not model the steering; an expert that
    keeps it takes those keys (``ExpertPolicy(env, planner="mpc", steer_max=...)``).
    """
    given = [k for k in ("steer_max", "steer_rate_max") if mapping.get(k) is not None]
    planner = mapping.get("planner")
    if planner in PLANNED:
        given.append(f"planner = {planner!r}")
    if not given:
        return
    what, them = ("is", "it") if len(given) == 1 else ("are", "them")
    example = [f"planner={planner!r}"] if planner in PLANNED else []
    example += ["wheelbase=...", "steer_max=...", "steer_rate_max=..."]
    raise InputError(
        f"{', '.join(given)} {what} set: the env does not model a car-like tractor's "
        f"steering (its plant takes omega_0, u_0); give {them} to the expert, which keeps it: "
        f"ExpertPolicy(env, {', '.join(example)})"
    )


def compute_reward(
    achieved_goal: ArrayLikeF,
    desired_goal: ArrayLikeF,
    info: Any = None,
    weights: tuple[float, ...] = EnvOptions.reward_weights,
    p: float = EnvOptions.reward_p,
) -> FloatArray | float:
    r"""The goal reward, vectorized: :math:`r = -\big(\sum_j w_j |a_j - d_j|\big)^p`.

    The weighted p-norm form of highway-env's ``parking-v0``, which hindsight experience
    replay evaluates on relabelled goals.

    Parameters
    ----------
    achieved_goal, desired_goal : array_like, shape (..., 4)
        ``(x/s, y/s, cos θ, sin θ)`` in the goal frame.
    info : dict or array of dicts, optional
        Unused (the reward depends on the goals alone).
    weights : 4 floats
        ``w`` (default ``(1, 1, 0.2, 0.2)``).
    p : float
        Default 0.5.

    Returns
    -------
    ndarray of shape (...,), or a float for single goals.

    Examples
    --------
    >>> float(compute_reward([0.04, 0.0, 1.0, 0.0], [0.0, 0.0, 1.0, 0.0]))
    -0.2
    >>> compute_reward(np.zeros((5, 4)), np.zeros((5, 4))).shape
    (5,)
    """
    a = _goals("achieved_goal", achieved_goal)
    d = _goals("desired_goal", desired_goal)
    try:
        e = np.abs(a - d)
    except ValueError:
        raise InputError(
            f"achieved_goal of shape {a.shape} and desired_goal of shape {d.shape} do not "
            "broadcast; give goals of the same shape (..., 4)"
        ) from None
    w = weights
    # summed term by term: the same bits for one goal and for a batch (no BLAS)
    r = -np.power(w[0] * e[..., 0] + w[1] * e[..., 1] + w[2] * e[..., 2] + w[3] * e[..., 3], p)
    return float(r) if r.ndim == 0 else r


ArrayLikeF = Any


def _has_bool(raw: NDArray[Any], value: Any) -> bool:
    """Whether a sequence numpy read as numbers held booleans (``True`` read as 1)."""
    try:
        items = np.array(value, dtype=object).ravel()
    except (TypeError, ValueError):
        return False
    return any(isinstance(v, (bool, np.bool_)) for v in items)


def _goals(name: str, value: Any) -> FloatArray:
    """Goals as a float array whose last axis has 4 entries, or InputError."""
    raw = np.asarray(value)
    if raw.dtype.kind not in "iuf":
        raise InputError(f"{name} must be real numbers (x/s, y/s, cos, sin), got {value!r}"[:300])
    if raw.ndim == 0 or raw.shape[-1] != 4:
        raise InputError(
            f"{name} has shape {raw.shape}; a goal is 4 numbers (x/s, y/s, cos theta, "
            "sin theta), a batch has shape (..., 4)"
        )
    return raw.astype(float)


class Core:
    """What the single and the vector env share: config, options, spaces, arrays, starts."""

    def __init__(self, config: RunConfig, options: EnvOptions, count: int) -> None:
        self.config = config
        self.options = options
        veh = config.vehicle
        n = veh.n
        self.n = n
        m = n + 3
        self.m = m
        self.count = count
        for b in np.asarray(config.beta_max, dtype=float).reshape(n):
            if options.start_beta >= b:
                raise InputError(
                    f"start_beta = {options.start_beta:g} rad must be below beta_max = {b:g} rad "
                    "(a start would be a jackknife)"
                )
        self.step_time = options.control_period * config.dt
        if self.step_time > config.duration * (1.0 + 1e-12):
            raise InputError(
                f"control_period x dt = {self.step_time:g} s is longer than duration = "
                f"{config.duration:g} s"
            )
        self.max_steps = max(1, math.ceil(config.duration / self.step_time - 1e-9))
        lim = config.limits
        xd, yd, thd = config.goal
        E = np.zeros(_offsets.E_SIZE)
        E[_offsets.E_WMAX], E[_offsets.E_UMAX] = lim.w_max, lim.u_max
        E[_offsets.E_DWMAX], E[_offsets.E_DUMAX] = lim.dw_max, lim.du_max
        E[_offsets.E_SCALE] = 1.0 if lim.mode == "scale" else 0.0
        E[_offsets.E_DT], E[_offsets.E_SUB] = config.dt, config.substeps
        E[_offsets.E_PERIOD] = options.control_period
        E[_offsets.E_XD], E[_offsets.E_YD], E[_offsets.E_THD] = xd, yd, thd
        E[_offsets.E_CG], E[_offsets.E_SG] = math.cos(thd), math.sin(thd)
        E[_offsets.E_POS_SCALE] = options.position_scale
        E[_offsets.E_DOCKED] = 1.0 if options.success == "docked" else 0.0
        E[_offsets.E_TOL_POS], E[_offsets.E_TOL_HEAD] = SETTLE_POSITION, SETTLE_HEADING
        E.setflags(write=False)
        self.E = E
        self.G = veh.coefficients
        self.beta_max = np.array(config.beta_max, dtype=float).reshape(n)
        slip = config.slip
        assert isinstance(slip, SlipProfile)
        self.kind, self.p = slip.code, slip.array
        sp, sa = config.noise
        self.sigma = np.array([sp, sp] + [sa] * (n + 1))
        self.noisy = bool(self.sigma.any())
        # per-env arrays
        B = count
        self.arrays = _gym.EnvArrays.zeros(B, m)  # the compiled step's; also by name:
        a = self.arrays
        self.Q, self.QM, self.OFF, self.APP, self.STEPS = a.Q, a.QM, a.OFF, a.APP, a.STEPS
        self.NOISE, self.WORK, self.OBS, self.ACH = a.NOISE, a.WORK, a.OBS, a.ACH
        self.FLAGS, self.BETA, self.SLIP, self.D = a.FLAGS, a.BETA, a.SLIP, a.D
        self.desired = np.array([0.0, 0.0, 1.0, 0.0])
        self.initial = np.array(config.initial, dtype=float)
        self.episodes = np.zeros(B, dtype=np.int64)
        # injected sensor faults (issue 24), on the env's own grid of steps
        self.faults = SensorFaults.of(config, self) if config.faults else None

    # -- spaces ----------------------------------------------------------------------
    def observation_space(self) -> spaces.Dict:
        """The single env's observation space (bounds of every entry)."""
        size = self.OBS.shape[1]
        big = np.full(4, STATE_LIMIT / self.options.position_scale)  # the model's range
        lo = np.r_[-big[:2], -np.ones(size - 2)]
        hi = -lo
        g = spaces.Box(np.r_[-big[:2], -1.0, -1.0], np.r_[big[:2], 1.0, 1.0], dtype=np.float64)
        return spaces.Dict(
            {
                "observation": spaces.Box(lo, hi, dtype=np.float64),
                "achieved_goal": g,
                "desired_goal": g,
            }
        )

    @staticmethod
    def action_space() -> spaces.Box:
        """``Box(-1, 1, (2,))``."""
        return spaces.Box(-1.0, 1.0, (2,), dtype=np.float32)

    # -- episodes --------------------------------------------------------------------
    def draw(self, i: int, rng: np.random.Generator, initial: Any = None) -> bool:
        """Draw env ``i``'s next start (and its first noise); True if it comes from draws.

        A random start draws ``(x, y)`` uniform in ``[-w, w]²``, ``θ`` in ``[-π, π)``
        and, if ``start_beta`` is set, every ``β_i``; ``initial`` (or ``start="initial"``)
        puts the start in ``Q[i]`` instead. Then the noise of the first measurement.
        """
        drawn = initial is None and self.options.start != "initial"
        if initial is not None:
            self.Q[i] = _check_state(initial, self.m)
        elif not drawn:
            self.Q[i] = self.initial
        else:
            w, b = self.options.start_half_width, self.options.start_beta
            d = self.D[i]
            d[0:2] = rng.uniform(-w, w, size=2)
            d[2] = rng.uniform(-math.pi, math.pi)
            if b > 0.0:
                d[3:] = rng.uniform(-b, b, size=self.n)
        if self.noisy:
            self.NOISE[i] = rng.standard_normal(self.m) * self.sigma
        self.episodes[i] += 1
        return drawn

    def begin(self, starting: NDArray[np.bool_], drawn: NDArray[np.bool_]) -> None:
        """Start the episodes of the envs of ``starting`` (after :meth:`draw`), compiled."""
        _gym.begin_serial(self.E, self.beta_max, self.noisy, self.arrays, starting, drawn)
        if self.faults is not None:
            self.faults.sense(self, starting)

    def reset_env(self, i: int, rng: np.random.Generator, initial: Any = None) -> None:
        """Put env ``i`` at a start; its observation, goal and flags are then current."""
        starting = np.zeros(self.count, dtype=np.bool_)
        starting[i] = True
        drawn = np.zeros(self.count, dtype=np.bool_)
        drawn[i] = self.draw(i, rng, initial)
        self.begin(starting, drawn)

    def draw_noise(self, i: int, rng: np.random.Generator) -> None:
        """Draw the measurement noise of env ``i`` for its next step."""
        self.NOISE[i] = rng.standard_normal(self.m) * self.sigma

    def run(self, actions: FloatArray, active: NDArray[np.bool_], parallel: bool) -> None:
        """Step the active envs in one compiled call."""
        kernel = _gym.step_parallel if parallel else _gym.step_serial
        kernel(
            self.E,
            self.G,
            self.beta_max,
            self.kind,
            self.p,
            actions,
            self.noisy,
            self.arrays,
            active,
        )
        if self.faults is not None:
            self.faults.sense(self, active)

    def rewards(self) -> FloatArray:
        """Every env's reward for its current goals and flags."""
        o = self.options
        r = compute_reward(self.ACH, self.desired, None, o.reward_weights, o.reward_p)
        assert isinstance(r, np.ndarray)
        jack = self.FLAGS[:, 1]
        if o.jackknife_reward == "remaining":
            left = self.max_steps - self.STEPS + 1  # this step and the ones it ends
            return np.where(jack, r * np.maximum(left, 1), r)
        return r + np.where(jack, o.jackknife_reward, 0.0)

    def check_actions(
        self, actions: Any, shape: tuple[int, ...], shown: tuple[int, ...] | None = None
    ) -> FloatArray:
        """Actions as a float array of ``shape``, finite, or InputError.

        Real numbers only: complex numbers, booleans and text are refused (numpy would
        drop an imaginary part with a warning, take ``True`` as 1 and read ``"1"``).
        ``shown``: the shape the messages name (a single env's ``(2,)``).
        """
        want = shape if shown is None else shown
        try:
            raw = np.asarray(actions)
        except (TypeError, ValueError):
            raise InputError(
                f"the action must be real numbers of shape {want}, got {actions!r}"[:300]
            ) from None
        if raw.dtype.kind not in "iuf" or (
            not isinstance(actions, np.ndarray) and raw.ndim and _has_bool(raw, actions)
        ):
            raise InputError(
                f"the action must be real numbers of shape {want}, got {actions!r}"[:300]
            )
        a = raw.astype(float)
        if a.shape != shape:
            a = a.reshape(shape) if a.size == math.prod(shape) else a
        if a.shape != shape:
            raise InputError(f"the action must have shape {want}, got {np.shape(actions)}")
        if not np.isfinite(a).all():
            raise InputError(f"the action must be finite, got {a.tolist()}")
        return np.ascontiguousarray(a)

    # -- drawing -----------------------------------------------------------------------
    def frame(self, i: int) -> NDArray[np.uint8]:
        """An RGB picture of env ``i`` (the train from the existing drawing code)."""
        from ..viz.plot import draw_goal, draw_vehicle, length_scale, new_figure

        veh = self.config.vehicle
        px = RENDER_SIZE / 100.0
        fig = new_figure(px, px, layout=None)
        ax = fig.add_axes((0.0, 0.0, 1.0, 1.0))
        xd, yd, thd = self.config.goal
        w = self.options.start_half_width
        span = w + sum(veh.L) + sum(map(abs, veh.Lh)) + 2.0 * length_scale(veh)
        ax.set_xlim(xd - span, xd + span)
        ax.set_ylim(yd - span, yd + span)
        ax.set_aspect("equal")
        ax.set_axis_off()
        c, s = math.cos(thd), math.sin(thd)
        corners = np.array([(-w, -w), (w, -w), (w, w), (-w, w), (-w, -w)])
        ax.plot(
            xd + c * corners[:, 0] - s * corners[:, 1],
            yd + s * corners[:, 0] + c * corners[:, 1],
            ls="--",
            lw=0.8,
            color="0.7",
        )  # the square of random starts
        draw_goal(ax, self.config.goal, 0.5 * length_scale(veh) + 0.1)
        draw_vehicle(ax, self.Q[i], veh, color="C1" if self.FLAGS[i, 1] else "C0")
        fig.canvas.draw()
        rgba = np.asarray(fig.canvas.buffer_rgba())  # type: ignore[attr-defined]
        return np.ascontiguousarray(rgba[:, :, :3])


def _check_state(q: Any, m: int) -> FloatArray:
    try:
        arr = np.array(q, dtype=float)
    except (TypeError, ValueError):
        raise InputError(f"options['initial'] must be {m} numbers, got {q!r}") from None
    if arr.shape != (m,) or not np.isfinite(arr).all():
        raise InputError(
            f"options['initial'] must be {m} finite numbers (x_n, y_n, theta_0..theta_n), "
            f"got {np.asarray(q).tolist()}"
        )
    return arr


class ResetNeeded(InputError, gym.error.ResetNeeded):
    """``step`` before ``reset``: Gymnasium's error, and an :class:`InputError`."""


def _check_max_steps(value: Any, core: Core) -> int:
    """A ``max_episode_steps`` within the env's own (its duration), or InputError."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)):
        raise InputError(f"max_episode_steps = {value!r} must be an integer")
    own = core.max_steps
    if not 1 <= value <= own:
        need = value * core.step_time
        raise InputError(
            f"max_episode_steps = {value} must be in [1, {own}]: the env's episodes last "
            f"duration = {core.config.duration:g} s, {own} steps of {core.step_time:g} s; "
            f"for more, give duration = {need:g} (s)"
        )
    return int(value)


class ParkingEnv(gym.Env[dict[str, Any], Any]):
    """Park the last trailer at the goal: a goal-conditioned Gymnasium env (module docstring).

    Parameters
    ----------
    config : RunConfig or mapping, optional
        The run (only the keys that shape the plant and the episode matter: trailers,
        L, Lh, goal, duration, dt, substeps, slip, limits, saturation, beta_max, noise;
        the controller's keys configure :class:`~ntrailer.envs.ExpertPolicy`; ``faults``
        injects dropouts and outliers into the measurement, on the env's steps:
        :class:`~ntrailer.envs.sensing.SensorFaults`); a mapping holds run keys as in TOML, over
        :data:`ENV_RUN_DEFAULTS`.
    render_mode : {None, "rgb_array"}
    max_episode_steps : int, optional
        Truncate episodes after this many steps, at most the env's own
        ``ceil(duration / (control_period dt))`` (more is refused: give a longer
        ``duration``). ``gym.make(..., max_episode_steps=N)`` is checked the same way
        at the first reset.
    **options
        :class:`EnvOptions` fields and run keys (flat, as in TOML: ``trailers=1``).

    Raises
    ------
    InputError
        For a bad or unsupported option (open_loop, delay, a callable slip, strategy
        follow, a car-like tractor's steer_max and steer_rate_max and the planners that
        need them, ocp and mpc, which are the expert's, unset limits, the physics plant and
        its friction and patches, a clock's faults and a fault at t = 0), named in a
        one-line message.
        :meth:`step` before :meth:`reset` raises :class:`ResetNeeded`.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 10}

    def __init__(
        self,
        config: RunConfig | Mapping[str, Any] | None = None,
        render_mode: str | None = None,
        max_episode_steps: int | None = None,
        **options: Any,
    ) -> None:
        mine = {k: options.pop(k) for k in list(options) if k in OPTION_NAMES}
        self.config = build_config(config, options)
        self.options = EnvOptions(**mine)
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise InputError(f"render_mode = {render_mode!r} must be None or 'rgb_array'")
        self.render_mode = render_mode
        self._core = Core(self.config, self.options, 1)
        self.metadata = {**self.metadata, "render_fps": min(60.0, 1.0 / self._core.step_time)}
        if max_episode_steps is not None:
            self._core.max_steps = _check_max_steps(max_episode_steps, self._core)
        self.observation_space = self._core.observation_space()
        self.action_space = self._core.action_space()
        self._active = np.ones(1, dtype=np.bool_)
        self._started = False

    @property
    def max_episode_steps(self) -> int:
        """Steps before truncation: ``ceil(duration / (control_period dt))``."""
        return self._core.max_steps

    @property
    def true_state(self) -> FloatArray:
        """A copy of the true state ``(x_n, y_n, θ_0..θ_n)`` (m, m, rad; headings continuous)."""
        return self._core.Q[0].copy()

    @property
    def measured_state(self) -> FloatArray:
        """A copy of the measured state behind the last observation (the true one without noise)."""
        return self._core.QM[0].copy()

    @property
    def applied(self) -> tuple[float, float]:
        """The tractor input ``(ω_0, u_0)`` applied over the last step (rad/s, m/s)."""
        a = self._core.APP[0]
        return float(a[0]), float(a[1])

    @property
    def elapsed_steps(self) -> int:
        """Steps taken in this episode."""
        return int(self._core.STEPS[0])

    def _obs(self) -> dict[str, FloatArray]:
        c = self._core
        return {
            "observation": c.OBS[0].copy(),
            "achieved_goal": c.ACH[0].copy(),
            "desired_goal": c.desired.copy(),
        }

    def _info(self) -> dict[str, Any]:
        c = self._core
        return {
            "is_success": bool(c.FLAGS[0, 0]),
            "jackknife": bool(c.FLAGS[0, 1]),
            "beta": c.BETA[0].copy(),
            "slip": c.SLIP[0].copy(),
            "time": float(c.STEPS[0] * c.step_time),
            **(c.faults.info(0) if c.faults is not None else {}),
        }

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, FloatArray], dict[str, Any]]:
        """Start an episode: at ``options["initial"]`` if given, else a random start.

        ``seed`` reseeds the env's generator (starts and noise), as in Gymnasium.
        """
        super().reset(seed=seed)
        initial = None
        if options:
            unknown = [k for k in options if k != "initial"]
            if unknown:
                raise InputError(
                    f"reset option {unknown[0]!r} is unknown; the one option is 'initial'"
                )
            initial = options.get("initial")
        self._check_time_limit()
        self._core.reset_env(0, self.np_random, initial)
        self._started = True
        return self._obs(), self._info()

    def _check_time_limit(self) -> None:
        """Refuse a ``TimeLimit`` (``gym.make(..., max_episode_steps=N)``) past the env's own.

        The env truncates its episodes at :attr:`max_episode_steps` (its ``duration``);
        a longer limit would be silently cut short. Gymnasium does not tell an env the
        limit it is wrapped with, so the wrapper is found among the callers of reset.
        """
        from gymnasium.wrappers import TimeLimit

        frame: Any = sys._getframe(2)
        for _ in range(12):
            if frame is None:
                return
            wrapper = frame.f_locals.get("self")
            if isinstance(wrapper, TimeLimit) and wrapper.unwrapped is self:
                _check_max_steps(wrapper._max_episode_steps, self._core)
                return
            frame = frame.f_back

    def step(self, action: Any) -> tuple[dict[str, FloatArray], float, bool, bool, dict[str, Any]]:
        """Hold the action for one env step (``control_period`` engine samples)."""
        c = self._core
        if not self._started:
            raise ResetNeeded("ParkingEnv: call reset() before step()")
        a = c.check_actions(action, (1, 2), shown=(2,))
        if c.noisy:
            c.draw_noise(0, self.np_random)
        c.run(a, self._active, parallel=False)
        reward = float(c.rewards()[0])
        terminated = bool(c.FLAGS[0, 0] or c.FLAGS[0, 1])
        truncated = bool(c.STEPS[0] >= c.max_steps) and not terminated
        return self._obs(), reward, terminated, truncated, self._info()

    def compute_reward(
        self, achieved_goal: Any, desired_goal: Any, info: Any
    ) -> FloatArray | float:
        """:func:`compute_reward` with this env's weights and ``p`` (vectorized)."""
        o = self.options
        return compute_reward(achieved_goal, desired_goal, info, o.reward_weights, o.reward_p)

    def render(self) -> NDArray[np.uint8] | None:
        """With ``render_mode="rgb_array"``, a ``(480, 480, 3)`` picture of the train."""
        if self.render_mode is None:
            return None
        return self._core.frame(0)

"""``ExpertPolicy``: :class:`ntrailer.Controller` as a policy in the parking env's action space.

The controller (the paper's law, a strategy, the slip estimator, the limits) runs at
the env's step, ``control_period · dt``, with its model estimator predicting over the
same ``control_period · substeps`` RK4 steps as the plant. At each call it reads the
measured state behind the observation (the true state plus the configured noise,
with continuous headings) and the input the env applied, and returns its command
divided by the limits: exactly the action that makes the env apply that command.

A planned dock (``planner="mpc"``, the receding horizon, or ``"ocp"``) plans for a
car-like tractor, whose steering the env's plant does not model: the expert takes the
steering (``wheelbase``, ``steer_max``, ``steer_rate_max``) and keeps it, and at each new
episode its controller is reset at the episode's start, so it plans from there.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..config.run import MAX_SUBSTEPS
from ..control.controller import Controller
from ..errors import InputError

__all__ = ["ExpertPolicy"]


def _check_keys(changes: dict[str, Any]) -> None:
    """Refuse a keyword that is not a controller's field of RunConfig, by name."""
    from dataclasses import fields

    from ..config.run import RunConfig
    from ..errors import did_you_mean

    vehicle = ("vehicle", "trailers", "L", "Lh")
    names = [f.name for f in fields(RunConfig) if f.name not in vehicle]
    for name in changes:
        if name in vehicle:
            raise InputError(
                f"ExpertPolicy: {name} is the env's (the vehicle it drives); give it to the env"
            )
        if name not in names:
            raise InputError(
                f"ExpertPolicy: unknown key {name!r}{did_you_mean(name, names)} "
                "(run keys of the controller: gains, strategy, estimator, ...)"
            )


def _from(q: Any) -> str:
    """``start (x, y, θ_0, ...)``, 4 significant digits."""
    return "start (" + ", ".join(f"{float(v):.4g}" for v in q) + ")"


class ExpertPolicy:
    """The controller as a policy: ``action = expert(obs)`` (module docstring).

    Parameters
    ----------
    env : ParkingEnv or ParkingVectorEnv, possibly wrapped
        The env it acts in; it reads the env's measured state and applied input.
    **changes
        Run keys for the controller, over the env's configuration, e.g.
        ``strategy="safe"``, ``estimator="model"``, ``gains=(10, 3)``, or
        ``planner="mpc"`` with a car-like tractor's ``wheelbase``, ``steer_max`` and
        ``steer_rate_max`` (the receding horizon replans every ``replan_every`` s, on the
        env's steps; :attr:`ntrailer.Controller.horizon` holds its record).

    Raises
    ------
    InputError
        For a key that is not a controller's (the vehicle's are the env's), strategy
        ``follow``, a planner without the steering, or what the configuration refuses
        (e.g. a vehicle the planned dock cannot reverse); at a new episode, a start the
        planner refuses or finds no plan from within the run's ``duration`` (or within
        ``plan_time_max``), naming the env and the start.

    Examples
    --------
    >>> from ntrailer.envs import ExpertPolicy, ParkingEnv
    >>> env = ParkingEnv(trailers=1, L=0.5, Lh=0.2)
    >>> expert = ExpertPolicy(env)
    >>> obs, info = env.reset(seed=3)
    >>> done = False
    >>> while not done:
    ...     obs, reward, terminated, truncated, info = env.step(expert(obs))
    ...     done = terminated or truncated
    >>> info["is_success"], info["jackknife"]
    (True, False)
    """

    def __init__(self, env: Any, **changes: Any) -> None:
        base = getattr(env, "unwrapped", env)
        core = getattr(base, "_core", None)
        if core is None:
            raise InputError(
                f"ExpertPolicy needs a ParkingEnv or ParkingVectorEnv, got {type(env).__name__}"
            )
        _check_keys(changes)
        self.env = base
        self._core = core
        period = core.options.control_period
        cfg = core.config
        sub = min(MAX_SUBSTEPS, period * cfg.substeps)
        planner = changes.get("planner", cfg.planner)
        if planner in ("ocp", "mpc") and changes.get("steer_max", cfg.steer_max) is None:
            raise InputError(
                f"ExpertPolicy: planner {planner!r} plans for a car-like tractor: give the expert "
                f"its steering, ExpertPolicy(env, planner={planner!r}, wheelbase=..., "
                "steer_max=..., steer_rate_max=...) (the env's plant takes omega_0, u_0; the "
                "expert keeps the steering)"
            )
        self.config = cfg.replace(dt=core.step_time, substeps=sub, **changes)
        if self.config.strategy == "follow":
            raise InputError("ExpertPolicy parks at the goal: use strategy paper, safe or dock")
        # what a planned dock may raise at an episode's start: said in one line, naming it
        self._start_errors: tuple[type[Exception], ...] = (InputError,)
        if self.config.planner in ("ocp", "mpc"):
            from ..planning.planner import PlanBudgetError

            self._start_errors = (InputError, PlanBudgetError)
        try:  # a planned dock plans from the configured initial here, and again at each reset
            self._controllers = [Controller(self.config) for _ in range(core.count)]
        except self._start_errors as e:
            raise InputError(f"ExpertPolicy: {_from(self.config.initial)}: {e}") from None
        self._episodes = np.zeros(core.count, dtype=np.int64)
        lim = cfg.limits
        self._scale = np.array([lim.w_max, lim.u_max])

    @property
    def controllers(self) -> list[Controller]:
        """The controller of every env (one for a single env)."""
        return self._controllers

    def __call__(self, obs: Any = None) -> NDArray[np.float32]:
        """The action for the env's current state (``obs`` is not needed: the state is read).

        Returns ``(2,)`` for a single env and ``(num_envs, 2)`` for a vector env.
        """
        c = self._core
        out = np.empty((c.count, 2))
        for i, ctrl in enumerate(self._controllers):
            q = c.QM[i]
            k = int(c.STEPS[i])
            if k == 0 or c.episodes[i] != self._episodes[i]:  # a new episode
                try:  # a planned dock plans from this start (and may find none in the run)
                    ctrl.reset(q)
                except self._start_errors as e:
                    raise InputError(f"ExpertPolicy: env {i}'s {_from(q)}: {e}") from None
                self._episodes[i] = c.episodes[i]
                applied = (0.0, 0.0)
            else:
                applied = (float(c.APP[i, 0]), float(c.APP[i, 1]))
            out[i] = ctrl.step(k * c.step_time, q, applied)
        a = np.clip(out / self._scale, -1.0, 1.0).astype(np.float32)
        return a[0] if c.count == 1 and not hasattr(self.env, "num_envs") else a

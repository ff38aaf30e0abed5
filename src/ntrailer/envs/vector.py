"""``ParkingVectorEnv``: ``num_envs`` parking envs stepped in one compiled, threaded call.

A step of the vector env equals ``num_envs`` :class:`~ntrailer.envs.ParkingEnv` stepped
alike: env ``i`` of ``reset(seed=s)`` draws its starts and noise as a single env
reset with seed ``s + i`` (as :class:`gymnasium.vector.SyncVectorEnv` seeds them),
and every env runs the same compiled step (:func:`ntrailer.envs._gym.step_env`), so the
observations, rewards, flags and infos are the same bits.

Autoreset follows Gymnasium 1.x: with ``autoreset_mode=NEXT_STEP`` (the default) the
step after an env's episode ended resets it (its action is ignored, its reward is 0,
and neither flag is set); with ``DISABLED`` the caller resets ended envs with
``reset(options={"reset_mask": mask})``.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space
from numpy.typing import NDArray

from ..config.run import RunConfig
from ..errors import InputError
from ..study.budget import Budget
from .parking import (
    OPTION_NAMES,
    Core,
    EnvOptions,
    _check_max_steps,
    build_config,
    compute_reward,
)

__all__ = ["ParkingVectorEnv"]

FloatArray = NDArray[np.float64]
MAX_ENVS = 10_000_000
ENV_BYTES = 2000
ENV_UNIT_BYTES = 250
"""Memory of one env (bytes), ``ENV_BYTES + ENV_UNIT_BYTES (n + 1)``: its arrays, its
generator, a step's observations and infos; measured with tracemalloc (peak after a
step at 20 000 envs): 1 824 at n = 0, 2 412 at n = 3, 3 784 at n = 10."""


class ParkingVectorEnv(VectorEnv):
    """``num_envs`` parking envs in one compiled call, with autoreset (module docstring).

    Parameters
    ----------
    num_envs : int
        Number of envs.
    config : RunConfig or mapping, optional
        As for :class:`~ntrailer.envs.ParkingEnv`.
    autoreset_mode : AutoresetMode or str
        ``next_step`` (default) or ``disabled``.
    render_mode : {None, "rgb_array"}
        ``render()`` then gives one picture per env.
    threads : int, optional
        numba threads for the step (default: numba's, all cores); 1 steps the envs on
        the calling thread, which is faster on a machine whose cores are busy.
    max_episode_steps : int, optional
        As for the single env: at most the env's own, else refused.
    **options
        :class:`~ntrailer.envs.EnvOptions` fields and run keys, as for the single env.
    """

    def __init__(
        self,
        num_envs: int = 1,
        config: RunConfig | Mapping[str, Any] | None = None,
        autoreset_mode: AutoresetMode | str = AutoresetMode.NEXT_STEP,
        render_mode: str | None = None,
        threads: int | None = None,
        max_episode_steps: int | None = None,
        **options: Any,
    ) -> None:
        if threads is not None:
            import numba

            numba_config: Any = numba.config
            top = numba_config.NUMBA_NUM_THREADS
            if isinstance(threads, bool) or not isinstance(threads, (int, np.integer)):
                raise InputError(f"threads = {threads!r} must be an integer")
            if not 1 <= threads <= top:
                raise InputError(f"threads = {threads} must be in [1, {top}] (numba's threads)")
        self.threads = threads
        if isinstance(num_envs, bool) or not isinstance(num_envs, (int, np.integer)):
            raise InputError(f"num_envs = {num_envs!r} must be an integer")
        if not 1 <= num_envs <= MAX_ENVS:
            raise InputError(f"num_envs = {num_envs} must be in [1, {MAX_ENVS}]")
        modes = {m.value.lower(): m for m in AutoresetMode}
        key = autoreset_mode.value if isinstance(autoreset_mode, AutoresetMode) else autoreset_mode
        mode = modes.get(str(key).lower().replace("_", ""))
        if mode is None:
            raise InputError(
                f"autoreset_mode = {autoreset_mode!r} must be AutoresetMode.NEXT_STEP or "
                "DISABLED (or 'next_step', 'disabled')"
            )
        if mode == AutoresetMode.SAME_STEP:
            raise InputError("autoreset_mode same_step is not supported; use next_step or disabled")
        if render_mode not in (None, "rgb_array"):
            raise InputError(f"render_mode = {render_mode!r} must be None or 'rgb_array'")
        mine = {k: options.pop(k) for k in list(options) if k in OPTION_NAMES}
        self.config = build_config(config, options)
        self.options = EnvOptions(**mine)
        per_env = ENV_BYTES + ENV_UNIT_BYTES * (self.config.vehicle.n + 1)
        budget = Budget(f"ParkingVectorEnv({num_envs})")
        budget.add_memory(f"{num_envs:,} envs", num_envs * per_env, ["fewer num_envs"])
        budget.check()
        self.num_envs = int(num_envs)
        self.render_mode = render_mode
        self.autoreset_mode = mode
        self.metadata = {"autoreset_mode": mode, "render_modes": ["rgb_array"]}
        self._core = Core(self.config, self.options, self.num_envs)
        if max_episode_steps is not None:  # gym.make_vec passes the registered or given one
            self._core.max_steps = _check_max_steps(max_episode_steps, self._core)
        self.single_observation_space = self._core.observation_space()
        self.single_action_space = self._core.action_space()
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self._rngs: list[np.random.Generator] = []
        self._autoreset = np.zeros(self.num_envs, dtype=np.bool_)
        self._all = np.ones(self.num_envs, dtype=np.bool_)

    # -- what the expert and the tests read --------------------------------------------
    @property
    def max_episode_steps(self) -> int:
        """Steps before truncation: ``ceil(duration / (control_period dt))``."""
        return self._core.max_steps

    @property
    def true_state(self) -> FloatArray:
        """A copy of every env's true state, shape ``(num_envs, n + 3)``."""
        return self._core.Q.copy()

    @property
    def measured_state(self) -> FloatArray:
        """A copy of every env's measured state behind its last observation."""
        return self._core.QM.copy()

    @property
    def applied(self) -> FloatArray:
        """Every env's input applied over its last step, ``(num_envs, 2)`` (rad/s, m/s)."""
        return self._core.APP.copy()

    @property
    def elapsed_steps(self) -> NDArray[np.int64]:
        """Steps taken in every env's episode."""
        return self._core.STEPS.copy()

    # -- the API -----------------------------------------------------------------------
    def _obs(self) -> dict[str, FloatArray]:
        c = self._core
        return {
            "observation": c.OBS.copy(),
            "achieved_goal": c.ACH.copy(),
            "desired_goal": np.tile(c.desired, (self.num_envs, 1)),
        }

    def _info(self) -> dict[str, Any]:
        c = self._core
        info = {
            "is_success": c.FLAGS[:, 0].copy(),
            "jackknife": c.FLAGS[:, 1].copy(),
            "beta": c.BETA.copy(),
            "slip": c.SLIP.copy(),
            "time": c.STEPS * c.step_time,
            **(c.faults.info() if c.faults is not None else {}),
        }
        for key in list(info):
            info["_" + key] = self._all.copy()
        return info

    def reset(
        self,
        *,
        seed: int | Sequence[int | None] | None = None,
        options: dict[str, Any] | None = None,
    ) -> tuple[dict[str, FloatArray], dict[str, Any]]:
        """Reset every env (or those of ``options["reset_mask"]``).

        ``seed``: an int ``s`` seeds env ``i`` with ``s + i``; a list gives one seed per
        env; None keeps the generators (the first reset seeds them from the OS).
        """
        N = self.num_envs
        if seed is not None or not self._rngs:
            if seed is None or isinstance(seed, (int, np.integer)):
                seeds: list[int | None] = [
                    None if seed is None else int(seed) + i for i in range(N)
                ]
            else:
                seeds = list(seed)
                if len(seeds) != N:
                    raise InputError(f"seed has {len(seeds)} entries; give one per env ({N})")
            self._rngs = [seeding.np_random(s)[0] for s in seeds]
        mask = self._all
        if options:
            unknown = [k for k in options if k != "reset_mask"]
            if unknown:
                raise InputError(
                    f"reset option {unknown[0]!r} is unknown; the one option is 'reset_mask'"
                )
            mask = np.asarray(options["reset_mask"])
            if mask.shape != (N,) or mask.dtype != np.bool_:
                raise InputError(f"reset_mask must be {N} booleans")
        self._begin(mask)
        self._autoreset[mask] = False
        return self._obs(), self._info()

    def step(
        self, actions: Any
    ) -> tuple[
        dict[str, FloatArray], FloatArray, NDArray[np.bool_], NDArray[np.bool_], dict[str, Any]
    ]:
        """Step every env in one compiled call (NEXT_STEP: ended envs reset instead)."""
        if not self._rngs:
            raise InputError("call reset() before step()")
        c = self._core
        N = self.num_envs
        a = c.check_actions(actions, (N, 2))
        ended = self._autoreset
        if self.autoreset_mode == AutoresetMode.DISABLED and ended.any():
            raise InputError(
                f"env {int(np.flatnonzero(ended)[0])} has ended; reset it first "
                "(reset(options={'reset_mask': mask}))"
            )
        if ended.any():
            self._begin(ended)
        active = ~ended
        if c.noisy:
            for i in np.flatnonzero(active):
                c.draw_noise(int(i), self._rngs[i])
        self._run(a, active)
        rewards = np.where(active, c.rewards(), 0.0)
        terminated = (c.FLAGS[:, 0] | c.FLAGS[:, 1]) & active
        truncated = (c.STEPS >= c.max_steps) & ~terminated & active
        self._autoreset = terminated | truncated
        return self._obs(), rewards, terminated, truncated, self._info()

    def _begin(self, starting: NDArray[np.bool_]) -> None:
        """Draw the starts of the envs of ``starting`` from their generators; begin them."""
        c = self._core
        drawn = np.zeros(self.num_envs, dtype=np.bool_)
        for i in np.flatnonzero(starting):
            drawn[i] = c.draw(int(i), self._rngs[i])
        c.begin(starting, drawn)

    def _run(self, actions: FloatArray, active: NDArray[np.bool_]) -> None:
        if self.threads is None:
            self._core.run(actions, active, parallel=True)
        elif self.threads == 1:
            self._core.run(actions, active, parallel=False)
        else:
            import numba

            before = numba.get_num_threads()
            numba.set_num_threads(self.threads)
            try:
                self._core.run(actions, active, parallel=True)
            finally:
                numba.set_num_threads(before)

    def compute_reward(
        self, achieved_goal: Any, desired_goal: Any, info: Any
    ) -> FloatArray | float:
        """:func:`~ntrailer.envs.compute_reward` with this env's weights and ``p``."""
        o = self.options
        return compute_reward(achieved_goal, desired_goal, info, o.reward_weights, o.reward_p)

    def render(self) -> tuple[NDArray[np.uint8], ...] | None:
        """With ``render_mode="rgb_array"``, one ``(480, 480, 3)`` picture per env."""
        if self.render_mode is None:
            return None
        return tuple(self._core.frame(i) for i in range(self.num_envs))

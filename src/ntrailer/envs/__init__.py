"""Gymnasium environments: park the last trailer, with the controller as the expert.

Needs the extra ``gym`` (``pip install 'ntrailer[gym]'``, which installs gymnasium).
Importing this module registers ``ntrailer/Parking-v0``:

>>> import gymnasium
>>> import ntrailer.envs
>>> env = gymnasium.make("ntrailer/Parking-v0", trailers=1, L=0.5, Lh=0.2)
>>> obs, info = env.reset(seed=1)
>>> sorted(obs), obs["observation"].shape
(['achieved_goal', 'desired_goal', 'observation'], (8,))

Gymnasium 1.x does not load packages' ``gymnasium.envs`` entry points (its plugin
system was removed in 1.0), so an id is known once its module is imported; without
the import, ``gymnasium.make("ntrailer.envs:ntrailer/Parking-v0")`` imports it.

* :class:`ParkingEnv` (``docs/gym.md``): goal-conditioned, in the form of
  highway-env's ``parking-v0``, for hindsight experience replay;
* :class:`ParkingVectorEnv`: ``num_envs`` of them stepped in one compiled call;
* :class:`ExpertPolicy`: :class:`ntrailer.Controller` as a policy in the env's
  action space.
"""

from __future__ import annotations

NEEDS_GYM = "ntrailer.envs needs gymnasium: pip install 'ntrailer[gym]'"

try:
    import gymnasium as _gymnasium
except ImportError:  # pragma: no cover - the dev extra installs it
    from ..errors import MissingExtra

    MissingExtra.raise_(NEEDS_GYM)  # one line if nothing catches it

from .expert import ExpertPolicy as ExpertPolicy  # noqa: E402
from .parking import ENV_ID as ENV_ID  # noqa: E402
from .parking import EnvOptions as EnvOptions  # noqa: E402
from .parking import ParkingEnv as ParkingEnv  # noqa: E402
from .parking import compute_reward as compute_reward  # noqa: E402
from .vector import ParkingVectorEnv as ParkingVectorEnv  # noqa: E402

__all__ = [
    "ENV_ID",
    "EnvOptions",
    "ExpertPolicy",
    "ParkingEnv",
    "ParkingVectorEnv",
    "compute_reward",
    "register_envs",
]


def register_envs() -> None:
    """Register ``ntrailer/Parking-v0`` (with its vector entry point) with gymnasium.

    Done on import; calling it again does nothing.
    """
    if ENV_ID in _gymnasium.registry:
        return
    _gymnasium.register(
        id=ENV_ID,
        entry_point="ntrailer.envs.parking:ParkingEnv",
        vector_entry_point="ntrailer.envs.vector:ParkingVectorEnv",
    )


register_envs()

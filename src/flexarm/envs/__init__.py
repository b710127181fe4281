"""Gymnasium environments: the flexible arm with contact as a reinforcement-learning task
(optional extra ``flexarm[rl]``).

Importing this package registers ``flexarm/FlexibleArm-v0`` with Gymnasium (its
``entry_point`` :class:`~flexarm.envs.arm.FlexarmEnv`, its ``vector_entry_point``
:class:`~flexarm.envs.arm.FlexarmVectorEnv`)::

    import gymnasium as gym
    import flexarm.envs  # registers (or: gym.make("flexarm.envs:flexarm/FlexibleArm-v0"))

    env = gym.make("flexarm/FlexibleArm-v0", scenario="paper-08", control_period=0.01)
    venv = gym.make_vec("flexarm/FlexibleArm-v0", num_envs=16,
                        vectorization_mode="vector_entry_point", control_period=0.01)

Gymnasium ≥ 1.0 loads no ``gymnasium.envs`` entry points, so the import is what registers.
"""

try:
    import gymnasium as _gym
except ImportError as exc:  # pragma: no cover - the extra is missing
    raise ImportError("flexarm.envs needs Gymnasium: pip install 'flexarm[rl]'") from exc

from .arm import OBS_NAMES, FlexarmEnv, FlexarmVectorEnv

#: the registered id (``gymnasium.make(ENV_ID, scenario=..., ...)``)
ENV_ID = "flexarm/FlexibleArm-v0"

if ENV_ID not in _gym.registry:
    _gym.register(id=ENV_ID, entry_point="flexarm.envs.arm:FlexarmEnv",
                  vector_entry_point="flexarm.envs.arm:FlexarmVectorEnv")

__all__ = ["ENV_ID", "OBS_NAMES", "FlexarmEnv", "FlexarmVectorEnv"]

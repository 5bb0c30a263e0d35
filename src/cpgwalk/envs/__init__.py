"""Gymnasium environments (extra: ``gym``), registered on import: ``gymnasium.make("cpgwalk/FiveLink-v0",
preset="paper", control_hz=100)`` and ``gymnasium.make_vec("cpgwalk/FiveLink-v0", num_envs=64)``.
`CpgPolicy` drives them with an evolved network. docs/howto/gym.md."""

import gymnasium

from .five_link import OBSERVATION, CpgPolicy, FiveLinkEnv, FiveLinkVectorEnv

ENV_ID = "cpgwalk/FiveLink-v0"

if ENV_ID not in gymnasium.registry:
    gymnasium.register(id=ENV_ID, entry_point="cpgwalk.envs.five_link:FiveLinkEnv",
                       vector_entry_point="cpgwalk.envs.five_link:FiveLinkVectorEnv")

__all__ = ["ENV_ID", "OBSERVATION", "CpgPolicy", "FiveLinkEnv", "FiveLinkVectorEnv"]

"""Gymnasium environments (extra: ``gym``), registered on import: ``gymnasium.make("cpgwalk/FiveLink-v0",
preset="paper", control_hz=100)``, ``gymnasium.make_vec("cpgwalk/FiveLink-v0", num_envs=64)``, and the
CPG-RL walker ``gymnasium.make("cpgwalk/FiveLinkCPG-v0", network="runs/robust", vary="config")``, whose
action modulates an evolved CPG. `CpgPolicy` drives FiveLink-v0 with an evolved network. docs/howto/gym.md."""

import gymnasium

from .cpg_rl import CPG_ACTION, CPG_OBSERVATION, FiveLinkCpgEnv, FiveLinkCpgVectorEnv
from .five_link import OBSERVATION, CpgPolicy, FiveLinkEnv, FiveLinkVectorEnv

ENV_ID = "cpgwalk/FiveLink-v0"
CPG_ENV_ID = "cpgwalk/FiveLinkCPG-v0"

if ENV_ID not in gymnasium.registry:
    gymnasium.register(id=ENV_ID, entry_point="cpgwalk.envs.five_link:FiveLinkEnv",
                       vector_entry_point="cpgwalk.envs.five_link:FiveLinkVectorEnv")
if CPG_ENV_ID not in gymnasium.registry:
    gymnasium.register(id=CPG_ENV_ID, entry_point="cpgwalk.envs.cpg_rl:FiveLinkCpgEnv",
                       vector_entry_point="cpgwalk.envs.cpg_rl:FiveLinkCpgVectorEnv")

__all__ = ["CPG_ACTION", "CPG_ENV_ID", "CPG_OBSERVATION", "ENV_ID", "OBSERVATION", "CpgPolicy", "FiveLinkCpgEnv",
           "FiveLinkCpgVectorEnv", "FiveLinkEnv", "FiveLinkVectorEnv"]

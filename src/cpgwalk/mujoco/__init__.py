"""The walker in MuJoCo (extra: ``mujoco``): `to_mjcf` writes the configured body, servos and ground
as MJCF; `run` drives it with a genome's CPG in closed loop and returns `simulate`'s `Rollout`
channels. docs/howto/mujoco.md has the conventions, the contact mapping and the agreement measured."""

from .mjcf import Servo, contact_solref, link1_inertia, start_qpos, to_mjcf
from .replay import Engine, MujocoDiverged, load, momentum, run

__all__ = ["Engine", "MujocoDiverged", "Servo", "contact_solref", "link1_inertia", "load", "momentum", "run",
           "start_qpos", "to_mjcf"]

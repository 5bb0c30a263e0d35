"""The CPG-RL action: a policy's bounded modulation of the CPG, and what the policy observes.

Per unit (hip right, hip left, knee right, knee left) an action a in [-1, 1]^12 gives a tonic-drive
offset tonic_range * a added to both its neurons' u0 (eq. 5.1), a time-constant scale
2^(tau_range * a) on its tau and tau', and an offset speed_range * a on its output o (eq. 5.4) before
the joint takes it (eq. 1.5). A zero action is the CPG unchanged. The walker environment
(`cpgwalk.envs.cpg_rl`), the MuJoCo replay and the analysis all read it from here.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

UNITS = ("hip_right", "hip_left", "knee_right", "knee_left")
CPG_ACTION = (*(f"tonic_{u}" for u in UNITS), *(f"tau_{u}" for u in UNITS), *(f"speed_{u}" for u in UNITS))
CPG_OBSERVATION = ("theta1", "theta1_rate", "hip_right", "hip_left", "knee_right", "knee_left", "contact_right",
                   "contact_left", "forward_speed", *(f"u{i}" for i in range(8)), *(f"v{i}" for i in range(8)))


MAX_TAU_RANGE = 10.0  # log2 of the largest time-constant scale an action may ask for


@dataclass(frozen=True)
class Scales:
    """How far an action of +-1 modulates: the tonic offset (u0's units), log2 of the time-constant
    scale, the output offset (a fraction of omega_max)."""

    tonic_range: float = 0.5
    tau_range: float = 0.5
    speed_range: float = 0.25

    @classmethod
    def checked(cls, tonic_range: Any, tau_range: Any, speed_range: Any) -> Scales:
        from ..errors import ConfigError
        for name, value in (("tonic_range", tonic_range), ("tau_range", tau_range), ("speed_range", speed_range)):
            if isinstance(value, bool) or not (isinstance(value, (int, float)) and math.isfinite(value) and value >= 0):
                raise ConfigError(f"{name} = {value!r} is invalid: must be a finite number >= 0")
        if tau_range > MAX_TAU_RANGE:
            raise ConfigError(f"tau_range = {tau_range!r} is invalid: at most {MAX_TAU_RANGE} (time constants "
                              f"scaled by 2^+-{MAX_TAU_RANGE}, about 1000 times; beyond it the scale overflows)")
        return cls(float(tonic_range), float(tau_range), float(speed_range))


DEFAULT_SCALES = Scales()


def modulation_of(action: Any, scales: Scales, modulation: np.ndarray, tau_scale: np.ndarray) -> np.ndarray:
    """Write the kernels' modulation (8 values: tonic offsets, then output offsets) and the units'
    time-constant scales (4) for `action` (NaN read as 0, clipped to [-1, 1]); returns the action used."""
    a = np.clip(np.nan_to_num(np.asarray(action, dtype=np.float64).reshape(len(CPG_ACTION)), nan=0.0), -1.0, 1.0)
    modulation[0:4] = scales.tonic_range * a[0:4]
    tau_scale[:] = 2.0 ** (scales.tau_range * a[4:8])  # exactly 1 at a = 0
    modulation[4:8] = scales.speed_range * a[8:12]
    return a


def cpg_observation(theta1: float, theta1_rate: float, joints: Any, contact_r: float, contact_l: float,
                    forward_speed: float, u: Any, v: Any) -> np.ndarray:
    """The observation in `CPG_OBSERVATION` order (rad, rad/s, 0 / 1, m/s, the neurons' u and v)."""
    obs = np.empty(len(CPG_OBSERVATION))
    obs[0], obs[1] = theta1, theta1_rate
    obs[2:6] = joints
    obs[6], obs[7], obs[8] = contact_r, contact_l, forward_speed
    obs[9:17] = u
    obs[17:25] = v
    return obs

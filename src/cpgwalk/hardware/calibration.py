"""Joint angle -> servo pulse width, per joint, from a TOML calibration file or built in.

pulse (µs) = pulse_at_ref + direction * us_per_rad * (angle - ref_angle), clamped to
[min_pulse, max_pulse]; the angle (docs/model.md convention: hips pi = straight down, knees >= 0)
is first clamped to the joint's range.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

from ..errors import ConfigError
from ..files import read_toml

JOINTS = ("right_hip", "left_hip", "right_knee", "left_knee")  # the order of every frame
FIELDS = ("channel", "pulse_at_ref", "ref_angle", "us_per_rad", "direction", "min_pulse", "max_pulse")
ORIGINAL_US_PER_RAD = 1800.0 / math.pi  # the Basic Stamp board: 8 µs a byte, 225 bytes over pi


@dataclass(frozen=True)
class JointCalibration:
    channel: int
    pulse_at_ref: float
    ref_angle: float
    us_per_rad: float
    direction: int
    min_pulse: float
    max_pulse: float

    def pulse(self, angle: float) -> float:
        """Pulse width in µs for a joint angle in rad, clamped to the pulse limits."""
        p = self.pulse_at_ref + self.direction * self.us_per_rad * (angle - self.ref_angle)
        return min(max(p, self.min_pulse), self.max_pulse)


@dataclass(frozen=True)
class Calibration:
    joints: tuple[JointCalibration, ...]        # in JOINTS order
    neutral: tuple[float, float, float, float]  # the safe standing pose (rad), JOINTS order

    def pulses(self, angles) -> list[float]:
        return [j.pulse(a) for j, a in zip(self.joints, angles, strict=True)]


def original_calibration() -> Calibration:
    """The original implementation's mapping onto the Basic Stamp board (channels 0-3):
    right hip (θ−π/2)/π·225, left hip 225 − (θ−π/2)/π·225, right knee 112 − θ/π·225, left knee θ/π·225
    in bytes (θ the original's hip angle, 2π minus this package's), byte b = pulse (600 + 8 b) µs."""
    k = ORIGINAL_US_PER_RAD
    return Calibration(
        joints=(JointCalibration(0, 1500.0, math.pi, k, -1, 600.0, 2400.0),
                JointCalibration(1, 1500.0, math.pi, k, +1, 600.0, 2400.0),
                JointCalibration(2, 1496.0, 0.0, k, -1, 600.0, 2400.0),
                JointCalibration(3, 600.0, 0.0, k, +1, 600.0, 2400.0)),
        neutral=(math.pi, math.pi, 0.0, 0.0))


def load_calibration(path: str | Path) -> Calibration:
    """Read a calibration TOML: a [joint] table per joint with FIELDS, optional [neutral]."""
    p = Path(path)
    data = read_toml(p, "calibration")
    joints = []
    for name in JOINTS:
        table = data.get(name)
        if not isinstance(table, dict):
            raise ConfigError(f"calibration {p}: missing table [{name}] (joints: {', '.join(JOINTS)})")
        unknown = set(table) - set(FIELDS)
        if unknown:
            raise ConfigError(f"calibration {p}: unknown key '{name}.{sorted(unknown)[0]}' (keys: {', '.join(FIELDS)})")
        missing = [f for f in FIELDS if f not in table]
        if missing:
            raise ConfigError(f"calibration {p}: [{name}] lacks '{missing[0]}'")
        values = {f: table[f] for f in FIELDS}
        for f, v in values.items():
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise ConfigError(f"calibration {p}: {name}.{f} = {v!r} is invalid: must be a finite number")
        if int(values["channel"]) != values["channel"] or not 0 <= values["channel"] <= 31:
            raise ConfigError(f"calibration {p}: {name}.channel = {values['channel']!r} is invalid: 0..31")
        if values["direction"] not in (-1, 1):
            raise ConfigError(f"calibration {p}: {name}.direction = {values['direction']!r} is invalid: 1 or -1")
        if not 0 < values["min_pulse"] < values["max_pulse"] <= 3000:
            raise ConfigError(f"calibration {p}: {name}.min_pulse/max_pulse = {values['min_pulse']}/"
                              f"{values['max_pulse']} are invalid: need 0 < min < max <= 3000 µs")
        if values["us_per_rad"] <= 0:
            raise ConfigError(f"calibration {p}: {name}.us_per_rad = {values['us_per_rad']!r} is invalid: > 0")
        joints.append(JointCalibration(int(values["channel"]), float(values["pulse_at_ref"]),
                                       float(values["ref_angle"]), float(values["us_per_rad"]),
                                       int(values["direction"]), float(values["min_pulse"]),
                                       float(values["max_pulse"])))
    channels = [j.channel for j in joints]
    if len(set(channels)) != 4:
        raise ConfigError(f"calibration {p}: channels {channels} are invalid: each joint needs its own channel")
    neutral = data.get("neutral", {})
    pose = (float(neutral.get("hip", math.pi)),) * 2 + (float(neutral.get("knee", 0.0)),) * 2
    return Calibration(tuple(joints), pose)

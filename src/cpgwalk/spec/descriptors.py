"""The gait descriptors (docs/analysis.md, "Descriptors"), in the order every kernel writes them, and the
constants that define them: a foot's contact after at least MIN_SWING s in the air is a touchdown (shorter
spells are bounces); the slip per metre divides by at least SLIP_PROGRESS_FLOOR m of progress."""

from __future__ import annotations

DESCRIPTORS = ("hip_height", "tilt_max", "slip_per_m", "touchdowns", "duty_factor", "speed")
N_DESCRIPTORS = len(DESCRIPTORS)
MIN_SWING = 0.15           # s
SLIP_PROGRESS_FLOOR = 0.1  # m

"""The robust-walking target, written once (docs/howto/robust.md; the study, docs/study): what "upright",
"walked", "stepping" and the gait gate mean. The analysis, the selection of best.json, the repertoire, the
`robust` preset and the study's scripts read these names."""

from __future__ import annotations

UPRIGHT_HIP = 0.12          # m: the hip never lower than this above the ground ...
UPRIGHT_TILT = 0.6          # rad: ... and |theta1| never above this
WALKED = 0.5                # m of hip progress without a fall: a terrain or condition walked
DISTANCE = 1.0              # m in 10 s on flat ground: a walker
STEPPING_TOUCHDOWNS = 10    # alternating touchdowns (of at least spec.descriptors.MIN_SWING s in the air): steps
PLANTED_SLIP_PER_M = 0.2    # m slid per metre of progress: planted walkers slide < 0.15, sliders > 0.4
SLIP = 0.01                 # m: the median stance slip of the target
PUSH = 0.05                 # N s: the push, forward and backward, survived at every phase
SLOPES = tuple(float(s) for s in range(-5, 6))  # deg: every slope walked

# the gait gate of the target's battery (`evaluation.vary.GATE`): the kernels' descriptors of one walk on the
# configured conditions, each a bound the walker must meet
GATE = {"distance": DISTANCE, "touchdowns": STEPPING_TOUCHDOWNS, "tilt_max": UPRIGHT_TILT, "hip_height": UPRIGHT_HIP,
        "slip_per_m": PLANTED_SLIP_PER_M}

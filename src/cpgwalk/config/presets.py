"""The presets: each a table of the values it sets on top of the defaults (docs/model.md; the robust
preset: docs/howto/robust.md)."""

from __future__ import annotations

import math
from typing import Any

from ..spec.target import UPRIGHT_HIP, UPRIGHT_TILT

PRESETS = ("paper", "original", "robust")

# the touchdown's anchor at the crossing (eq. 4.1b): the time-step study's choice for the physical model (docs/model.md
# §10); the option's default, the first step below the ground (4.1a), is the original's rule and how a stored
# configuration from before the option reads back
CROSSING = {"touchdown": "crossing"}

PRESET_VALUES: dict[str, dict[str, dict[str, Any]]] = {
    "paper": {"ground": CROSSING},
    "original": {
        "body": {"dynamics": "simplified"},
        "ground": {"b_x": 0.0, "b_y": 0.0, "mu": math.inf, "clip_normal": False},
        "genome": {"layout": "original", "weight_range": (-2.0, 0.0)},
        "evaluation": {"fitness": "rearmost"},
        # the original's form starts the hips at 3.14 rad in its own convention (2 pi - hip angle here)
        "start": {"hip_angle": 2 * math.pi - 3.14},
        "ga": {"crossover": 0.75, "mutation": 0.32, "mutation_operator": "scale"},
    },
    # round three of the robust-walking study's best candidate (docs/howto/robust.md; the study's
    # qd5x+vary8x2+gated-target-validate-run@1e-4): the paper's body and physics, the tilt feedback a3, legs
    # apart at placing, posture constraints and survival scaling; searched at 1e-4 s and judged at 1e-5 s;
    # MAP-Elites on flat ground for 150 iterations (five times round two's), then 60 GA generations from its
    # walkers under eight condition sets a generation (the start's hold and height, and a slope range
    # widening from +-0.5 to +-5 deg over 40 generations); best.json chosen among every genome of the run
    # that passes the target's gait gate by the target's battery at the fine step. It does not reach the
    # study's target; see the docs for what it does reach.
    "robust": {
        "ground": CROSSING,
        "genome": {"layout": "tilt"},
        "start": {"hip_split": 0.4},
        "evaluation": {"dt": 1e-4},
        "objective": {"survival": True, "min_hip_height": UPRIGHT_HIP, "max_tilt": UPRIGHT_TILT},
        "ga": {"optimizer": "map-elites", "generations": 150},
        "incremental": {"generations": 60},
        "vary": {"conditions": 8, "hold": (0.1, 0.4), "hip_height": (0.2, 0.215), "slope": (-5.0, 5.0),
                 "widen_generations": 40, "widen_from": 0.1},
        "select": {"battery": "target", "candidates": "run", "gate": True},
    },
}

"""A stability answer where the multipliers give none (docs/analysis.md, "Stable"): what a long walk's section
states, and a twin walk started 1 nm higher, say about the orbit the walker is on.

The finite-difference multipliers (`floquet.floquet`) answer when their two steps agree, and the return map's
least-squares fit (`floquet.fit_return_map`) when its bootstrap interval lies on one side of 1. Where both
leave it open, a walk of ORBIT_DURATION s decides, its section states s_k at the right touchdowns taken to
within the section's resolution r (a touchdown is placed to within a time step: `floquet.section_walk`):

* it falls: no attracting orbit (stable no, "falls");
* its states settle onto a period-p orbit, p <= 3: every |s_{k+p} - s_k| of the walk's last half below
  max(ORBIT_SETTLED, RESOLVED r), the orbit the walk decayed onto attracts it (stable yes, "period-p orbit");
* the mismatch |s_{k+p} - s_k| of the best p still shrinks, its last quarter below SETTLING of its first:
  an attracting orbit the walk is still settling onto (stable yes, "settling orbit");
* else the multipliers answer where they decide (the finite differences converged, or the fit's interval
  on one side of 1: "unsettled, by the multipliers"), and where they do not, a twin walk started TWIN_OFFSET
  higher tells the motion's kind: the two drawing apart CHAOS_GROWTH
  times beyond max(their first separation, r) is sensitive dependence (stable no, "chaotic"); else the walk
  stays near a torus of orbits without settling onto one (stable no, "quasi-periodic").

The answer is a finite record's, and `OrbitAnswer` keeps what it read: the walk's length, the resolution, the
mismatch and the twins' separations.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ..config import Config

ORBIT_DURATION = 60.0   # s walked
ORBIT_PERIODS = (1, 2, 3)
ORBIT_SETTLED = 1e-3    # the largest |s_{k+p} - s_k| over the walk's last half of a settled orbit ...
RESOLVED = 4.0          # ... or this many times the section's resolution, if more
SETTLING = 0.1          # the mismatch's last quarter below this fraction of its first: still settling
TWIN_OFFSET = 1e-9      # m: the twin walk's start.hip_height above the configured one
CHAOS_GROWTH = 1e3      # the twins drawn apart this many times: sensitive dependence on the start


@dataclass
class OrbitAnswer:
    """What a long walk says of the walker's orbit: stable yes or no, and of which kind."""

    stable: bool
    # "period-p orbit", "settling orbit", "unsettled, by the multipliers", "quasi-periodic", "chaotic", "falls"
    kind: str
    duration: float                  # s walked (the time of the fall, if it fell)
    resolution: float = 0.0          # the section states' (a step's change)
    period: int | None = None        # p of a settled orbit, or of the best mismatch
    mismatch: float | None = None    # the best p's largest |s_{k+p} - s_k| over the last half
    separation: tuple[float, float] | None = None  # the twins' section-state separation, first and last


def mismatches(states: np.ndarray, p: int) -> np.ndarray:
    """|s_{k+p} - s_k| for every k of the section states (rows)."""
    states = np.asarray(states, dtype=float)
    return np.linalg.norm(states[p:] - states[:-p], axis=1)


def settled(states: np.ndarray, resolution: float = 0.0) -> tuple[int | None, int, float]:
    """(the smallest p of ORBIT_PERIODS whose every |s_{k+p} - s_k| over the last half of the section states
    (rows) lies below max(ORBIT_SETTLED, RESOLVED resolution), or None; the p of the smallest largest mismatch;
    that mismatch)."""
    tolerance = max(ORBIT_SETTLED, RESOLVED * resolution)
    half = np.asarray(states, dtype=float)[len(states) // 2:]
    best_p, best = ORBIT_PERIODS[0], np.inf
    for p in ORBIT_PERIODS:
        if len(half) <= p:
            break
        worst = float(mismatches(half, p).max())
        if worst < best:
            best_p, best = p, worst
        if worst < tolerance:
            return p, p, worst
    return None, best_p, best


def still_settling(states: np.ndarray, p: int) -> bool:
    """Whether the mismatch |s_{k+p} - s_k| shrinks along the walk: its last quarter's largest below SETTLING
    times its first quarter's."""
    m = mismatches(states, p)
    quarter = max(1, len(m) // 4)
    return bool(m[-quarter:].max() <= SETTLING * m[:quarter].max())


def twin_kind(states: np.ndarray, twin: np.ndarray, resolution: float = 0.0) -> tuple[str, tuple[float, float]]:
    """("chaotic" or "quasi-periodic", (first, last) separation) of two walks' section states (rows) that settle
    onto no orbit: drawn apart CHAOS_GROWTH times beyond max(their first separation, resolution), chaotic."""
    n = min(len(states), len(twin))
    separation = np.linalg.norm(np.asarray(states, dtype=float)[:n] - np.asarray(twin, dtype=float)[:n], axis=1)
    first, last = float(separation[:3].max()), float(separation[-3:].max())
    floor = max(first, resolution, 1e-300)
    return ("chaotic" if last >= CHAOS_GROWTH * floor else "quasi-periodic"), (first, last)


def orbit_answer(walk: Callable[[Config], tuple[bool, float, np.ndarray, float]], config: Config,
                 multipliers: bool | None = None, duration: float = ORBIT_DURATION) -> OrbitAnswer | None:
    """The rule of this module for the walker that `walk` runs: a configuration in, (fell, t_end, its section
    states, their resolution) out (`analyze.analyze` hands it `floquet.section_walk`, or a simulator's record).
    What the walk shows (a fall, a settled or settling orbit) comes first; where it shows neither,
    `multipliers` (the finite differences' or the fit's answer, None: neither decides) answers ("unsettled,
    by the multipliers"), and only without them the twin. None when the walk has fewer than eight section
    states (a gait that does not step has no orbit of touchdowns)."""
    cfg = config.replace(evaluation={"duration": duration})
    fell, t_end, states, resolution = walk(cfg)
    if fell:
        return OrbitAnswer(False, "falls", float(t_end))
    if len(states) < 8:
        return None
    period, best_p, mismatch = settled(states, resolution)
    if period is not None:
        return OrbitAnswer(True, f"period-{period} orbit", duration, resolution, period, mismatch)
    if still_settling(states, best_p):
        return OrbitAnswer(True, "settling orbit", duration, resolution, best_p, mismatch)
    if multipliers is not None:
        return OrbitAnswer(multipliers, "unsettled, by the multipliers", duration, resolution, best_p, mismatch)
    twin_fell, _, twin, _ = walk(cfg.replace(start={"hip_height": cfg.start.hip_height + TWIN_OFFSET}))
    if twin_fell:  # the twin falls where the walk does not: sensitive dependence at its largest
        return OrbitAnswer(False, "chaotic", duration, resolution, best_p, mismatch, (TWIN_OFFSET, float("inf")))
    kind, separation = twin_kind(states, twin, resolution)
    return OrbitAnswer(False, kind, duration, resolution, best_p, mismatch, separation)

"""The statistics the paper reports, computed from a run's history and its best gait."""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

from ..spec.target import WALKED

HUMAN_SCALE = 168.0 / 20.0  # the paper: average human height 168 cm over the walker's 20 cm
PLATEAU_FRACTION = 0.05     # the best "plateaus" once it is within 5 % of its final value


def first_walker_generation(history: Sequence[dict[str, float]], min_distance: float | None = None) -> int | None:
    """First generation with an individual that did not fall in the whole evaluation (the paper's
    "stable gait"); with `min_distance`, one whose best non-fallen fitness exceeds it."""
    for row in history:
        if min_distance is None and row["fraction_fallen"] < 1.0:
            return int(row["generation"])
        if min_distance is not None and row.get("best_walker", math.nan) > min_distance:
            return int(row["generation"])
    return None


def plateau_generation(history: Sequence[dict[str, float]], fraction: float = PLATEAU_FRACTION) -> int | None:
    """First generation whose best-so-far is within `fraction` of the final best-so-far."""
    if not history:
        return None
    final = history[-1]["best_so_far"]
    for row in history:
        if row["best_so_far"] >= final - fraction * abs(final):
            return int(row["generation"])
    return None


def run_statistics(history: Sequence[dict[str, float]]) -> dict[str, Any]:
    """Generation of the first 10 s walker (and of the first beyond 0.5 m), plateau generation,
    final fraction fallen, mean number of walkers with both feedback paths off per generation."""
    return {
        "first_walker_generation": first_walker_generation(history),
        "first_walker_beyond_0.5m_generation": first_walker_generation(history, 0.5),
        "plateau_generation": plateau_generation(history),
        "final_fraction_fallen": history[-1]["fraction_fallen"] if history else None,
        "mean_feedback_off_walkers": (sum(r["feedback_off_walkers"] for r in history) / len(history)
                                      if history else None),
        "generations": len(history),
    }


def gait_statistics(rollout) -> dict[str, float]:
    """Distance (hip, m), mean speed (m/s), step period (s), the speed scaled to human size."""
    return {"distance": rollout.distance, "speed": rollout.mean_speed, "step_period": rollout.step_period,
            "human_speed": rollout.mean_speed * HUMAN_SCALE, "fell": rollout.fell, "t_fall": rollout.t_fall,
            "fitness": rollout.fitness}


def walked(fell: bool, distance: float) -> bool:
    """A terrain is walked with no fall and at least WALKED m of hip progress in the evaluation."""
    return (not fell) and distance >= WALKED


def simulator_of(subject, simulator=None):
    """`simulator` (`gait.Simulator`: a configuration and a record interval in, a Rollout out), or
    `simulate` of `subject` when None."""
    if simulator is not None:
        return simulator
    from ..evaluation.simulate import simulate
    return lambda cfg, every: simulate(subject, cfg, record_every=every)


def terrain_sweep(subject, cfg, terrains: Sequence[dict[str, Any]], record_every: int | None = None,
                  simulator=None) -> list[Any]:
    """The Rollout of `subject` (Network or genes) on each terrain (`[terrain]` values replacing the
    configured ones), simulated in parallel on this machine's threads (a state recorded every
    record_every steps; None: every 0.01 s of body time). simulator: what evaluates in place of
    `simulate` (`gait.Simulator`)."""
    from ..evaluation.simulate import parallel_map, record_interval
    every = record_every or record_interval(cfg, 0.01)
    evaluate_under = simulator_of(subject, simulator)
    return parallel_map(lambda terrain: evaluate_under(cfg.replace(terrain=terrain), every), list(terrains))


def slope_sweep(subject, cfg, slopes: Sequence[float], record_every: int | None = None,
                simulator=None) -> list[dict[str, Any]]:
    """Distance (hip displacement, m), fitness, fall and whether it was `walked`, of `subject` (Network
    or genes) per slope (deg), by `terrain_sweep`."""
    runs = terrain_sweep(subject, cfg, [{"slope": float(slope)} for slope in slopes], record_every, simulator)
    return [{"slope": float(slope), "distance": r.distance, "fitness": r.fitness, "fell": r.fell,
             "t_fall": r.t_fall, "t_end": r.t_end, "walked": walked(r.fell, r.distance)}
            for slope, r in zip(slopes, runs, strict=True)]

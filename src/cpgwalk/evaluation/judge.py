"""Search coarse, judge fine (docs/model.md, "The time step"): a gait found at a coarse
`evaluation.dt` is judged at `evaluation.fine_dt`, because a search exploits the coarse step's
numerical error wherever it can.

`fine_config` is the configuration a gait is judged under; `task_config` and `judge_config` a repertoire's
task on one slope, searched and judged; `fine_record` is what best.json records
of a genome at the fine step; `same_outcome` is the time-step study's test of whether two
evaluations of a genome at two steps agree (study/dt_study.py uses it too)."""

from __future__ import annotations

from typing import Any

import numpy as np

from ..config import Config
from ..spec.target import UPRIGHT_HIP, UPRIGHT_TILT
from .simulate import simulate

# two evaluations agree when they fall or not alike and their distances are within the larger of
# these (relative, absolute in m): the time-step study's criterion
DISTANCE_TOLERANCE = (0.02, 0.01)


def fine_config(config: Config) -> Config:
    """`config` at its fine step: evaluation.dt = evaluation.fine_dt (the configuration itself when
    it already runs at that step)."""
    ev = config.evaluation
    if ev.dt == ev.fine_dt:
        return config
    return config.replace(evaluation={"dt": ev.fine_dt})


def task_config(cfg: Config, slope: float) -> Config:
    """The search's configuration on one task: the run's without [vary] and without a repertoire, on `slope` deg."""
    return cfg.without_vary().replace(terrain={"slope": float(slope)}, cpg={"repertoire": ""})


def judge_config(cfg: Config, slope: float) -> Config:
    """The fine-step check of an elite on its slope: the objective off, the target's posture as limits."""
    return fine_config(task_config(cfg, slope).without_objective().replace(
        objective={"min_hip_height": UPRIGHT_HIP, "max_tilt": UPRIGHT_TILT}))


def coarser(config: Config) -> bool:
    """Whether `config` searches at a step coarser than the one it is judged at."""
    return config.evaluation.dt > config.evaluation.fine_dt


def same_outcome(fell_a: bool, distance_a: float, fell_b: bool, distance_b: float) -> bool:
    """Two evaluations agree: the same fall or no fall, and distances within DISTANCE_TOLERANCE."""
    rel, floor = DISTANCE_TOLERANCE
    return bool(fell_a) == bool(fell_b) and abs(distance_a - distance_b) <= max(rel * abs(distance_b), floor)


def plain_config(config: Config) -> Config:
    """`config`'s body, ground, terrain and start with the objective and [vary] off and the fitness the
    hip's displacement from placing: the configuration a gait's distance is measured under."""
    return config.without_vary().without_objective().replace(
        evaluation={"fitness": "hip", "score_after": 0.0, "score_from_touchdown": 0})


def outcome(genes: np.ndarray, config: Config) -> dict[str, Any]:
    """A genome under `config`'s configured conditions ([vary] off): the fitness the search scores (its
    objective, `cpgwalk.evaluate`), whether it fell (on any terrain of the objective), and the hip's
    displacement on the configured terrain with the objective off (`cpgwalk.simulate`'s fitness
    under `plain_config`)."""
    from .evaluators import evaluate
    scored = evaluate(np.asarray(genes, dtype=np.float64)[None, :], config.without_vary())
    return {"fitness": float(scored.fitness[0]), "fell": bool(scored.fell[0]),
            "distance": float(simulate(genes, plain_config(config)).fitness)}


def fine_record(genes: np.ndarray, config: Config) -> dict[str, Any]:
    """best.json's "fine_dt": `outcome` at the fine step (dt, fitness, fell, distance), the same at the
    search's step (search_dt, search_fitness, search_fell, search_distance), and `same_as_search`:
    whether the two agree (`same_outcome`); false flags a genome that depends on the time step."""
    fine, search = outcome(genes, fine_config(config)), outcome(genes, config)
    return {"dt": config.evaluation.fine_dt, **fine, "search_dt": config.evaluation.dt,
            **{f"search_{k}": v for k, v in search.items()},
            "same_as_search": same_outcome(search["fell"], search["distance"], fine["fell"], fine["distance"])}

"""Scoring a genome on several terrains (`objective.slopes`) and under several pushes
(`objective.pushes`), each through the population kernel, and the survival scaling of a fall's
fitness (`objective.survival`).

The population is evaluated once per terrain and push (each a whole population's run in the SIMD
lanes), then each genome's results are combined: fitness by `objective.aggregate`, fell if it fell
on any terrain, t_end the shortest, hip_y_max the highest. With `objective.survival`, each terrain's
positive fitness is first multiplied by the fraction of the evaluation survived.
"""

from __future__ import annotations

import numpy as np

from ..config import Config
from ..cpg.genome import decode
from .protocol import Closing, EvaluationResult, Evaluator, Progress
from .simulate import warm_states

LEXICOGRAPHIC_WEIGHT = 1000.0  # m: one more terrain walked outweighs any distance difference


def terrain_configs(config: Config) -> list[Config]:
    """One configuration per terrain and push of the objective, the pushes within each slope (the
    configuration itself when it has neither)."""
    plain = {"slopes": (), "pushes": (), "survival": False}
    ob = config.objective
    terrains = [{"slope": float(s)} for s in ob.slopes] or [{}]
    # each push of objective.pushes with the objective's train (push_count); [0, t]: no push, no train
    pushes = [{"push_impulse": float(i), "push_time": float(t), **({} if i else {"push_count": 1})}
              for i, t in ob.pushes] or [{}]
    return [config.replace(terrain=terrain, objective={**plain, **push}) for terrain in terrains for push in pushes]


def survival_scaled(result: EvaluationResult, duration: float) -> EvaluationResult:
    """A fall's positive fitness times t_end / duration (the fraction of the evaluation survived)."""
    fraction = np.where(result.fell, np.minimum(result.t_end / duration, 1.0), 1.0)
    fitness = np.where(result.fitness > 0, result.fitness * fraction, result.fitness)
    return EvaluationResult(fitness, result.fell, result.t_end, result.hip_y_max, result.descriptors)


def aggregate(results: list[EvaluationResult], how: str) -> EvaluationResult:
    """Combine per-terrain results of the same population (see the module's docstring).

    min: the worst terrain's fitness; mean: the mean fitness; lexicographic: LEXICOGRAPHIC_WEIGHT x the
    number of terrains walked without a fall, plus the mean fitness. A non-finite fitness (a diverged
    state) on any terrain stays the worst (-inf). The gait descriptors are the terrains' mean."""
    fitness = np.stack([r.fitness for r in results])
    fell = np.stack([r.fell for r in results])
    if how == "min":
        combined = fitness.min(axis=0)
    elif how == "mean":
        combined = fitness.mean(axis=0)
    elif how == "lexicographic":
        combined = LEXICOGRAPHIC_WEIGHT * (~fell).sum(axis=0) + fitness.mean(axis=0)
    else:
        raise ValueError(how)
    return combined_result(results, combined)


def combined_result(results: list[EvaluationResult], fitness: np.ndarray) -> EvaluationResult:
    """One result per genome from its results of several evaluations and their combined `fitness`:
    -inf where any was not finite; fell if it fell in any; t_end the shortest; hip_y_max the
    highest; the descriptors their mean."""
    each = np.stack([r.fitness for r in results])
    fitness = np.where(np.isfinite(each).all(axis=0), fitness, -np.inf)
    descriptors = None
    if all(r.descriptors is not None for r in results):
        descriptors = np.stack([r.descriptors for r in results]).mean(axis=0)
    return EvaluationResult(fitness, np.stack([r.fell for r in results]).any(axis=0),
                            np.stack([r.t_end for r in results]).min(axis=0),
                            np.stack([r.hip_y_max for r in results]).max(axis=0), descriptors)


def evaluate_each(inners: list[Evaluator], genes: np.ndarray, config: Config, progress: Progress | None = None,
                  warm: np.ndarray | None = None, share_warm: bool = True) -> list[EvaluationResult]:
    """The population evaluated by each inner evaluator in turn (progress counted over all of them).
    With more than one and all of them taking precomputed warm-ups, the CPG warm-up under `config`
    runs once for all (`warm`, when given, is used as it is): callers pass inner evaluators whose
    configurations differ in nothing the warm-up depends on, or share_warm False (each its own)."""
    n, k = len(genes), len(inners)
    if share_warm and warm is None and k > 1 and all(getattr(inner, "accepts_warm", False) for inner in inners):
        warm = warm_states(decode(genes, config), config, getattr(inners[0], "threads", None))
    results = []
    for i, inner in enumerate(inners):
        step = None if progress is None else (lambda done, _total, i=i: progress(i * n + done, k * n))
        results.append(inner.evaluate(genes, step, warm=warm) if warm is not None else inner.evaluate(genes, step))
    return results


class ObjectiveEvaluator(Closing):
    """Evaluates on every terrain of the objective with one inner evaluator per terrain and combines.
    `owned`: what the inner evaluators share (a `ray.RaySession`), closed after them by `close()`."""

    def __init__(self, config: Config, inner_for, owned: Closing | None = None):
        self.config = config
        self.owned = owned
        self.inners: list[Evaluator] = [inner_for(c) for c in terrain_configs(config)]
        self.accepts_warm = all(getattr(inner, "accepts_warm", False) for inner in self.inners)
        self.threads = getattr(self.inners[0], "threads", None)

    def evaluate(self, genes: np.ndarray, progress: Progress | None = None,
                 warm: np.ndarray | None = None) -> EvaluationResult:
        """warm: the genomes' `simulate.warm_states` (None: computed here when more than one terrain)."""
        # one CPG warm-up for all terrains and pushes: it depends on neither (only the slope or the push differs)
        results = evaluate_each(self.inners, genes, self.config, progress, warm)
        if self.config.objective.survival:
            results = [survival_scaled(r, self.config.evaluation.duration) for r in results]
        if len(results) == 1:
            return results[0]
        return aggregate(results, self.config.objective.aggregate)

    def close(self) -> None:
        for inner in self.inners:
            inner.close()
        if self.owned is not None:
            self.owned.close()

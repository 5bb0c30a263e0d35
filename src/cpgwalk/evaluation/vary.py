"""Conditions that vary across generations (`[vary]`, docs/howto/robust.md).

Every `vary.every` generations, `vary.conditions` condition sets are drawn: each varied quantity
uniformly in its range (widened over the generations by `vary.widen_generations`), from a
generator seeded by (run seed, block of generations) alone, so a run's conditions are reproducible
and a resumed run draws the same ones. The sets are common to the whole population; each genome
is evaluated under each (one whole population's run per set, the CPG warm-up shared) and its
results combined by `vary.aggregate`.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np

from ..config import VARIED, VARY_PLACES, Config
from .objective import combined_result, evaluate_each
from .protocol import Closing, EvaluationResult, Evaluator, Progress

VARY_STREAM = 0x76617279  # "vary": the generator's third seed word, apart from every other stream
# the quantities drawn from the main stream, the first of VARIED; each one added later (dt) draws from a
# stream of its own, so that adding it left the draws of every earlier configuration as they were
MAIN_DRAWS = VARIED[:VARIED.index("dt")]
APART = {"dt": 1}  # quantity: its stream's fourth seed word


def conditions_change(config: Config, generation: int) -> bool:
    """Whether new conditions are drawn at this generation (after generation 0): the elite and any
    reused result must then be evaluated again."""
    return config.vary.conditions > 0 and generation > 0 and generation % config.vary.every == 0


def widen_fraction(config: Config, generation: int) -> float:
    """The fraction of each range in use at `generation`: vary.widen_from at 0 growing linearly to 1 at
    vary.widen_generations (1 throughout when that is 0). A range widens from the configured value
    (`nominal_conditions`, clipped into the range) towards its two ends."""
    v = config.vary
    if v.widen_generations == 0:
        return 1.0
    return v.widen_from + (1.0 - v.widen_from) * min(1.0, generation / v.widen_generations)


def nominal_conditions(config: Config) -> dict[str, float]:
    """The configured value of every quantity [vary] can vary (what a range widens from)."""
    nominal = {name: getattr(getattr(config, section), key) for name, (section, key) in VARY_PLACES.items()
               if name in VARIED}
    if not math.isfinite(nominal["mu"]):
        nominal["mu"] = 0.0
    return {**nominal, "mass_scale": 1.0, "rough": 0.0}


def draw_conditions(config: Config, seed: int, generation: int) -> list[dict[str, Any]]:
    """The condition sets in force at `generation`: a list of vary.conditions dicts {quantity: value}
    for the varied quantities (VARIED; `rough` also gives its harmonics' coefficients "fourier_a",
    "fourier_b"). Every quantity is drawn whether varied or not, so varying one more keeps the
    others' values."""
    v = config.vary
    block = generation // v.every
    return _draw(config, [int(seed), int(block), VARY_STREAM], v.conditions, widen_fraction(config, block * v.every))


def _draw(config: Config, words: list[int], count: int, fraction: float) -> list[dict[str, Any]]:
    """`count` condition sets from the generator seeded by `words` (APART's quantities from streams of their
    own), each range at `fraction` of its width about the configured value."""
    v = config.vary
    rng = np.random.Generator(np.random.PCG64(np.random.SeedSequence(words)))
    apart = {name: np.random.Generator(np.random.PCG64(np.random.SeedSequence([*words, word]))).random(count)
             for name, word in APART.items()}
    nominal = nominal_conditions(config)
    sets = []
    for i in range(count):
        uniform = [*rng.random(len(MAIN_DRAWS)), *(apart[name][i] for name in APART)]
        normal = rng.standard_normal(2 * v.rough_harmonics)
        drawn: dict[str, Any] = {}
        for name, u in zip(VARIED, uniform, strict=True):
            bounds = getattr(v, name)
            if bounds:
                lo, hi = bounds
                # widening: about the configured value (clipped into the range) towards both ends
                centre = min(max(nominal[name], lo), hi)
                lo, hi = centre - (centre - lo) * fraction, centre + (hi - centre) * fraction
                drawn[name] = float(lo + u * (hi - lo))
        if "rough" in drawn:
            # amplitudes |a_k| + |b_k| summing to the drawn roughness: the ground stays within +- rough
            total = np.abs(normal).sum()
            coeffs = normal * (drawn["rough"] / total if total > 0 else 0.0)
            drawn["fourier_a"] = tuple(float(c) for c in coeffs[:v.rough_harmonics])
            drawn["fourier_b"] = tuple(float(c) for c in coeffs[v.rough_harmonics:])
        sets.append(drawn)
    return sets


def condition_config(config: Config, drawn: dict[str, Any]) -> Config:
    """The configuration of one condition set: `config` with the drawn values in place and [vary] off
    (`Config.under_conditions`)."""
    return config.under_conditions(drawn)


def combine(results: list[EvaluationResult], how: str, quantile: float) -> EvaluationResult:
    """One result per genome from its results under each condition set: fitness by `how` (mean, min,
    or the lower value at `quantile`), -inf if any is not finite; fell if it fell under any; t_end the
    shortest; hip_y_max the highest; descriptors the mean."""
    fitness = np.stack([r.fitness for r in results])
    if how == "mean":
        combined = fitness.mean(axis=0)
    elif how == "min":
        combined = fitness.min(axis=0)
    elif how == "quantile":
        combined = np.quantile(fitness, quantile, axis=0, method="lower")
    else:
        raise ValueError(how)
    return combined_result(results, combined)


class VaryingEvaluator(Closing):
    """Evaluates under the condition sets in force (`at(seed, generation)`; seed 0, generation 0 until
    told) with one inner evaluator per set, `inner_for(condition configuration)`, and combines. `owned`: what
    the inner evaluators share (a `ray.RaySession`), closed after them by `close()`."""

    def __init__(self, config: Config, inner_for: Callable[[Config], Evaluator], owned: Closing | None = None):
        self.config = config
        self.inner_for = inner_for
        self.owned = owned
        self._key: tuple[int, int] | None = None
        self.conditions: list[dict[str, Any]] = []
        self.inners: list[Evaluator] = []
        self.at(0, 0)

    def at(self, seed: int, generation: int) -> None:
        """Put in force the conditions of `generation` of a run seeded `seed`."""
        key = (int(seed), generation // self.config.vary.every)
        if key == self._key:
            return
        self._close_inners()
        self.conditions = draw_conditions(self.config, seed, generation)
        self.inners = [self.inner_for(condition_config(self.config, c)) for c in self.conditions]
        self._key = key

    def evaluate(self, genes: np.ndarray, progress: Progress | None = None) -> EvaluationResult:
        # the CPG warm-up (before the body is placed) depends on no condition varied here but the step
        results = evaluate_each(self.inners, genes, self.config, progress, share_warm=not self.config.vary.dt)
        v = self.config.vary
        return combine(results, v.aggregate, v.quantile)

    def _close_inners(self) -> None:
        for inner in self.inners:
            inner.close()
        self.inners = []

    def close(self) -> None:
        self._close_inners()
        if self.owned is not None:
            self.owned.close()


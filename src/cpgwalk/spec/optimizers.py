"""The optimizer registry: name -> how to make it, what it needs, what kind it is (docs/architecture.md,
"How to add an optimizer"). The configuration's `ga.optimizer` and `incremental.optimizer` choices, the
command line's `--optimizer` and the missing-library message all read this one table."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any


@dataclass(frozen=True)
class OptimizerSpec:
    """One optimizer.

    factory: "module:Class" (imported only when the optimizer is chosen) or the class itself; the class
    follows `cpgwalk.evolution.optimizer.Optimizer` and has `create(config, seed, initial)` and
    `restore(config, seed, arrays)`. library / extra: the optional library it imports and the extra of
    pyproject.toml that installs it (None: none needed). quality_diversity: it keeps an archive of gaits
    (the [qd] section; told the gait descriptors). second_stage: it can run the second stage of
    [incremental] from given genomes."""

    name: str
    factory: str | Any
    doc: str
    library: str | None = None
    extra: str | None = None
    quality_diversity: bool = False
    second_stage: bool = True


OPTIMIZERS: dict[str, OptimizerSpec] = {}


def register_optimizer(spec: OptimizerSpec) -> OptimizerSpec:
    """Add (or replace) an optimizer by its name; it is a choice of ga.optimizer from then on."""
    OPTIMIZERS[spec.name] = spec
    return spec


for _spec in (
    OptimizerSpec("ga", "cpgwalk.evolution.ga:GeneticAlgorithm", "the genetic algorithm of docs/model.md §8"),
    OptimizerSpec("cmaes", "cpgwalk.evolution.cmaes:CmaEs", "CMA-ES (pycma), the same genome, bounds [0, 1]",
                  library="cma", extra="cmaes"),
    OptimizerSpec("map-elites", "cpgwalk.evolution.qd:QualityDiversity", "MAP-Elites (pyribs): an archive of "
                  "gaits over the [qd] descriptors, Gaussian emitters", library="ribs", extra="qd",
                  quality_diversity=True, second_stage=False),
    OptimizerSpec("cma-me", "cpgwalk.evolution.qd:QualityDiversity", "CMA-ME (pyribs): the archive with CMA-ES "
                  "emitters", library="ribs", extra="qd", quality_diversity=True, second_stage=False),
):
    register_optimizer(_spec)


def quality_diversity(name: str) -> bool:
    """Whether the optimizer `name` keeps an archive of gaits."""
    return name in OPTIMIZERS and OPTIMIZERS[name].quality_diversity

"""The optimizer protocol, and the registry's factories (`cpgwalk.spec.optimizers`).

Every optimizer is ask/tell over genomes in [0, 1]^n, fitness maximised, and follows `Optimizer`; the
loop of `cpgwalk.evolution.loop` knows nothing else of it. A new one is a class with that protocol and
`create(config, seed, initial)` / `restore(config, seed, arrays)`, and one `register_optimizer` record
(docs/architecture.md, "How to add an optimizer")."""

from __future__ import annotations

import importlib
from collections.abc import Callable
from pathlib import Path
from typing import Any, Protocol

import numpy as np

from ..config import Config
from ..errors import ConfigError
from ..evaluation.protocol import EvaluationResult
from ..extras import require
from ..spec.optimizers import OPTIMIZERS


class Optimizer(Protocol):
    """What the evolution loop asks of an optimizer."""

    name: str

    @property
    def generation(self) -> int:
        """Generations (iterations) told so far."""

    @property
    def best_genes(self) -> np.ndarray:
        """The best genome found so far (under the conditions in force)."""

    @property
    def best_fitness(self) -> float:
        """Its fitness (m; -inf before the first tell)."""

    def ask(self) -> np.ndarray:
        """The genomes to evaluate now, (N, n_genes) in [0, 1]; the same until told."""

    def tell(self, result: EvaluationResult) -> Any:
        """The evaluation of the asked genomes (fitness, and the gait descriptors a quality-diversity
        optimizer needs)."""

    def conditions_changed(self, evaluate: Callable[[np.ndarray], EvaluationResult]) -> int:
        """[vary] drew new conditions: what was measured under the old ones no longer counts; `evaluate`
        evaluates genomes under the new ones. Returns the evaluations it spent."""

    def stop(self) -> dict[str, bool]:
        """Reasons to stop (empty: go on)."""

    def state_arrays(self) -> dict[str, np.ndarray]:
        """Everything to continue the run, as plain arrays for the checkpoint (no pickle)."""

    def candidates(self, last_evaluated: np.ndarray) -> np.ndarray:
        """The genomes the end of a run judges among (`[select]`'s battery, the fine step), given the last
        evaluated population."""

    def history_columns(self) -> dict[str, float]:
        """Its own columns of the generation's history.csv row (those of `rundir.HISTORY_FIELDS`)."""

    def write_files(self, out: Path) -> None:
        """Its own files in the run directory after each generation (written atomically)."""


def optimizer_class(name: str) -> Any:
    """The class of the registered optimizer `name`, its library required first (one line if missing)."""
    if name not in OPTIMIZERS:
        raise ConfigError(f"ga.optimizer = {name!r} is invalid: allowed: {', '.join(OPTIMIZERS)}")
    spec = OPTIMIZERS[name]
    if spec.library:
        require(spec.library, f"--optimizer {name}")
    if not isinstance(spec.factory, str):
        return spec.factory
    module, _, attribute = spec.factory.partition(":")
    return getattr(importlib.import_module(module), attribute)


def require_optimizer_library(config: Config) -> None:
    """The one-line error of a missing optimizer library (pycma, pyribs), before a run directory is made."""
    optimizer_class(config.ga.optimizer)


def make_optimizer(config: Config, seed: int, arrays: dict[str, np.ndarray] | None = None,
                   initial: np.ndarray | None = None) -> Optimizer:
    """The configured optimizer (ga.optimizer), new (from `initial` genomes, if given) or restored from
    checkpoint arrays."""
    cls = optimizer_class(config.ga.optimizer)
    if arrays is None:
        return cls.create(config, seed, initial)
    return cls.restore(config, seed, arrays)

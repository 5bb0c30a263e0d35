"""What every evaluator returns and the protocol it follows."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Protocol

import numpy as np

Progress = Callable[[int, int], None]


@dataclass(frozen=True)
class EvaluationResult:
    """Per-individual results of an evaluation (arrays of length N).

    fitness: maximised (metres); -inf for a non-finite or diverging state.
    fell: True if the walker fell (or its state diverged); t_end: seconds of body time
    simulated (the fall time when it fell); hip_y_max: highest hip height reached (m).
    descriptors: (N, len(DESCRIPTORS)) gait descriptors (`cpgwalk.core.step.DESCRIPTORS`,
    docs/analysis.md), or None from an evaluator that does not compute them.
    """

    fitness: np.ndarray
    fell: np.ndarray
    t_end: np.ndarray
    hip_y_max: np.ndarray
    descriptors: np.ndarray | None = None


class Evaluator(Protocol):
    """Evaluates a population of genomes (N, n_genes) in [0, 1]; progress(done, total) while it runs."""

    def evaluate(self, genes: np.ndarray, progress: Progress | None = None) -> EvaluationResult: ...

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

    @classmethod
    def from_fitness(cls, fitness, descriptors=None) -> EvaluationResult:
        """A result that carries only fitness (and descriptors): to tell an optimizer about a toy
        problem's scores. fell is False, t_end and hip_y_max nan."""
        fitness = np.asarray(fitness, dtype=np.float64)
        nan = np.full(fitness.shape, np.nan)
        return cls(fitness, np.zeros(fitness.shape, dtype=bool), nan, nan.copy(),
                   None if descriptors is None else np.asarray(descriptors, dtype=np.float64))

    def subset(self, index: np.ndarray) -> EvaluationResult:
        """The results of the individuals at `index` (an integer array), in its order."""
        return EvaluationResult(self.fitness[index], self.fell[index], self.t_end[index], self.hip_y_max[index],
                                None if self.descriptors is None else self.descriptors[index])


class Evaluator(Protocol):
    """Evaluates a population of genomes (N, n_genes) in [0, 1]; progress(done, total) while it runs.
    `close()` gives back what it holds (a cluster's actors, inner evaluators); as a context manager it
    closes on leaving the block."""

    def evaluate(self, genes: np.ndarray, progress: Progress | None = None) -> EvaluationResult: ...

    def close(self) -> None: ...

    def __enter__(self) -> Evaluator: ...

    def __exit__(self, *exc: object) -> None: ...


class Closing:
    """The context-manager half of `Evaluator`: `with evaluator: ...` closes it at the end; `close` frees
    nothing unless the evaluator holds something."""

    def close(self) -> None:
        """Nothing to give back."""

    def __enter__(self):
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

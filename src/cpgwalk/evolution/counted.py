"""What the optimizers that run a fixed number of generations share: `stop`, `generation`, the best."""

from __future__ import annotations

import numpy as np


class Counted:
    """Mixin for an optimizer with `settings.generations`, `_generation` (tells so far) and the best
    genome found so far in `_best_genes` / `_best_fitness`."""

    settings: object
    _generation: int
    _best_genes: np.ndarray
    _best_fitness: float

    def stop(self) -> dict[str, bool]:
        return {"generations": True} if self._generation >= self.settings.generations else {}

    @property
    def generation(self) -> int:
        return self._generation

    @property
    def best_genes(self) -> np.ndarray:
        return self._best_genes

    @property
    def best_fitness(self) -> float:
        return self._best_fitness

"""CMA-ES (pycma) on the same genome as the GA, behind the same ask/tell protocol. Fitness is
MAXIMISED here (pycma minimises: it is told -fitness). Genes stay in [0, 1] through pycma's
bound handling. pycma samples through its `randn` option, given a generator of our own; any
other draw from NumPy's global generator runs on a state kept with the optimizer. So a seed
reproduces a run exactly.

The checkpoint holds no pickle: it records the fitness told in every generation, and a resume
rebuilds the optimizer from its seed and replays those asks and tells. pycma's update is
deterministic given its draws and the fitness values, so the replay ends in exactly the state
of the uninterrupted run (tested)."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import numpy as np

from ..config import Config, Ga
from ..errors import RunDirError
from ..evaluation.protocol import EvaluationResult
from ..extras import require
from .counted import Counted

WORST = 1e6  # what pycma is told for a non-finite fitness (it minimises -fitness)


class _Normal:
    """pycma's `randn` option: standard normal draws from a dedicated PCG64 generator."""

    def __init__(self, seed: int):
        self.rng = np.random.Generator(np.random.PCG64(seed))

    def __call__(self, *shape: int) -> np.ndarray:
        return self.rng.standard_normal(shape)


def _cma():
    return require("cma", "--optimizer cmaes")


class CmaEs(Counted):
    """ask/tell CMA-ES with population ga.population and ga.generations iterations."""

    name = "cmaes"

    def __init__(self, n_genes: int, settings: Ga, seed: int, initial: np.ndarray | None = None):
        """initial: genomes (k, n_genes); the search starts at the first instead of a random point."""
        cma = _cma()
        self.settings = settings
        self.n_genes = n_genes
        self.initial = None if initial is None else np.asarray(initial, dtype=np.float64)
        rng = np.random.Generator(np.random.PCG64(seed))
        x0 = rng.random(n_genes)
        if self.initial is not None:
            x0 = self.initial[0].copy()
        saved = np.random.get_state()
        options = {"bounds": [0.0, 1.0], "popsize": settings.population, "seed": int(seed) + 1,
                   "randn": _Normal(int(seed) + 1),
                   "verbose": -9, "maxiter": settings.generations, "tolfun": 0, "tolx": 0, "tolstagnation": 10**9,
                   "tolflatfitness": 10**9}
        self.es = cma.CMAEvolutionStrategy(x0, settings.cmaes_sigma, options)
        self.np_state = np.random.get_state()
        np.random.set_state(saved)
        self._generation = 0
        self._best_genes = np.empty(0)
        self._best_fitness = -np.inf
        self._asked: list[np.ndarray] | None = None
        self._told: list[np.ndarray] = []  # the fitness of every generation, for the checkpoint
        self._resets: list[int] = []  # generations whose conditions changed ([vary]), for the checkpoint

    def ask(self) -> np.ndarray:
        if self._asked is None:
            saved = np.random.get_state()
            np.random.set_state(self.np_state)
            self._asked = self.es.ask()
            self.np_state = np.random.get_state()
            np.random.set_state(saved)
        return np.clip(np.array(self._asked), 0.0, 1.0)

    @classmethod
    def create(cls, config: Config, seed: int, initial: np.ndarray | None = None) -> CmaEs:
        """The registry's factory (`cpgwalk.spec.optimizers`)."""
        return cls(config.n_genes, config.ga, seed, initial)

    @classmethod
    def restore(cls, config: Config, seed: int, z) -> CmaEs:
        return cls.from_state_arrays(config.n_genes, config.ga, seed, z)

    def tell(self, result: EvaluationResult) -> dict[str, float]:
        """The asked population's fitness."""
        return self._tell(result.fitness)

    def _tell(self, fitness: np.ndarray) -> dict[str, float]:
        fitness = np.asarray(fitness, dtype=np.float64)
        population = self.ask()
        self._told.append(fitness.copy())
        i_best = int(np.argmax(np.where(np.isnan(fitness), -np.inf, fitness)))
        if self._best_genes.size == 0 or fitness[i_best] > self._best_fitness:
            self._best_genes = population[i_best].copy()
            self._best_fitness = float(fitness[i_best])
        told = np.where(np.isfinite(fitness), -fitness, WORST)
        saved = np.random.get_state()
        np.random.set_state(self.np_state)
        self.es.tell(self._asked, told.tolist())
        self.np_state = np.random.get_state()
        np.random.set_state(saved)
        self._asked = None
        self._generation += 1
        return {"generation_best": float(fitness[i_best]), "best_so_far": self._best_fitness}

    def conditions_changed(self, evaluate: Callable[[np.ndarray], EvaluationResult] | None = None) -> int:
        """The evaluation's conditions changed ([vary]): the best so far was measured under other ones,
        so the next generation's best replaces it. Evaluates nothing (returns 0)."""
        self._best_fitness = -np.inf
        self._resets.append(self._generation)
        return 0

    def candidates(self, last_evaluated: np.ndarray) -> np.ndarray:
        """The genomes the end of a run judges among: the last evaluated population."""
        return last_evaluated

    def history_columns(self) -> dict[str, float]:
        return {}

    def write_files(self, out: Path) -> None:
        """Nothing beside the checkpoint."""

    def state_arrays(self) -> dict[str, np.ndarray]:
        """The fitness told in each generation so far, (generations, population) float64, and the
        generations whose conditions changed."""
        told = np.array(self._told, dtype=np.float64).reshape(len(self._told), self.settings.population)
        out = {"told": told, "resets": np.array(self._resets, dtype=np.int64)}
        if self.initial is not None:
            out["initial"] = self.initial
        return out

    @classmethod
    def from_state_arrays(cls, n_genes: int, settings: Ga, seed: int, z) -> CmaEs:
        """Rebuild from the seed and replay the recorded tells (no pickle is read)."""
        if "told" not in z:
            raise RunDirError("the checkpoint holds no CMA-ES record of tells (a checkpoint of cpgwalk 0.1 "
                              "stored a pickle, which is never loaded): start the run again")
        told = np.asarray(z["told"])
        if told.dtype != np.float64 or told.ndim != 2 or told.shape[1] != settings.population \
                or told.shape[0] > settings.generations:
            raise RunDirError(f"the checkpoint's CMA-ES record has shape {told.shape} and type {told.dtype}: "
                              f"expected float64 (generations <= {settings.generations}, {settings.population})")
        initial = np.asarray(z["initial"], dtype=np.float64) if "initial" in z else None
        es = cls(n_genes, settings, seed, initial)
        resets = set(int(g) for g in np.asarray(z["resets"])) if "resets" in z else set()
        for generation, fitness in enumerate(told):
            if generation in resets:
                es.conditions_changed()
            es._tell(fitness)  # tell() asks first: the replay draws exactly what the run drew
        return es

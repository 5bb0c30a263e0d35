"""CMA-ES (pycma) on the same genome as the GA, behind the same ask/tell protocol. Fitness is
MAXIMISED here (pycma minimises: it is told -fitness). Genes stay in [0, 1] through pycma's
bound handling. pycma samples through its `randn` option, given a generator of our own that is
pickled with the optimizer; any other draw from NumPy's global generator runs on a state kept
with the optimizer. So a seed reproduces a run and a resume continues it exactly."""

from __future__ import annotations

import pickle

import numpy as np

from ..config import Ga
from ..errors import CpgwalkError

WORST = 1e6  # what pycma is told for a non-finite fitness (it minimises -fitness)


class _Normal:
    """pycma's `randn` option: standard normal draws from a dedicated PCG64 generator. It is
    pickled with the optimizer, so a restored optimizer continues the very same stream."""

    def __init__(self, seed: int):
        self.rng = np.random.Generator(np.random.PCG64(seed))

    def __call__(self, *shape: int) -> np.ndarray:
        return self.rng.standard_normal(shape)


def _cma():
    try:
        import cma
    except ImportError:
        raise CpgwalkError("--optimizer cmaes needs pycma: pip install cma") from None
    return cma


class CmaEs:
    """ask/tell CMA-ES with population ga.population and ga.generations iterations."""

    name = "cmaes"

    def __init__(self, n_genes: int, settings: Ga, seed: int, restored: dict | None = None):
        cma = _cma()
        self.settings = settings
        self.n_genes = n_genes
        if restored is None:
            rng = np.random.Generator(np.random.PCG64(seed))
            x0 = rng.random(n_genes)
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
        else:
            self.__dict__.update(restored)

    def ask(self) -> np.ndarray:
        if self._asked is None:
            saved = np.random.get_state()
            np.random.set_state(self.np_state)
            self._asked = self.es.ask()
            self.np_state = np.random.get_state()
            np.random.set_state(saved)
        return np.clip(np.array(self._asked), 0.0, 1.0)

    def tell(self, fitness: np.ndarray) -> dict[str, float]:
        fitness = np.asarray(fitness, dtype=np.float64)
        population = self.ask()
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

    def state_arrays(self) -> dict[str, np.ndarray]:
        blob = pickle.dumps({k: v for k, v in self.__dict__.items() if k != "settings"})
        return {"pickle": np.frombuffer(blob, dtype=np.uint8)}

    @classmethod
    def from_state_arrays(cls, n_genes: int, settings: Ga, seed: int, z) -> CmaEs:
        restored = pickle.loads(np.asarray(z["pickle"]).tobytes())
        restored["settings"] = settings
        return cls(n_genes, settings, seed, restored)

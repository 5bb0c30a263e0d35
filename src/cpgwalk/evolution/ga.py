"""The genetic algorithm of docs/model.md §8 as an ask/tell optimizer. Fitness is MAXIMISED.

All random draws come from one `numpy.random.Generator` (PCG64) seeded once, so a seed
reproduces a run exactly whatever evaluates the individuals. The whole state
(`GAState`) is plain arrays and can be checkpointed and restored.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..config import Config, Ga
from ..evaluation.protocol import EvaluationResult


@dataclass
class GAState:
    """Everything needed to continue a run: the population to evaluate next and the generator."""

    generation: int               # index of the population in `population` (0 = initial)
    population: np.ndarray        # (N, n_genes) to be evaluated next
    best_genes: np.ndarray        # best individual found so far (n_genes,) or empty
    best_fitness: float
    rng_state: str                # JSON of the bit generator's state


def seeded_population(initial: np.ndarray, n: int, sigma: float, rng: np.random.Generator) -> np.ndarray:
    """n genomes from the given ones (k, n_genes): the first min(k, n) as they are, the rest mutants of
    them in turn, genes x (1 + sigma N(0, 1)) clipped to [0, 1] (incremental evolution, `--init`)."""
    initial = np.asarray(initial, dtype=np.float64)
    out = np.empty((n, initial.shape[1]))
    keep = min(n, initial.shape[0])
    out[:keep] = initial[:keep]
    for i in range(keep, n):
        parent = initial[(i - keep) % initial.shape[0]]
        out[i] = np.clip(parent * (1.0 + sigma * rng.standard_normal(parent.shape)), 0.0, 1.0)
    return out


def tournament(fitness: np.ndarray, size: int, probability: float, rng: np.random.Generator) -> int:
    """Index chosen by docs/model.md §8's tournament: start at random; size-1 challengers, each taken
    with `probability` when its fitness is >= the current one's."""
    n = fitness.shape[0]
    current = int(rng.integers(n))
    for _ in range(size - 1):
        challenger = int(rng.integers(n))
        if fitness[challenger] >= fitness[current] and rng.random() < probability:
            current = challenger
    return current


def two_point_crossover(a: np.ndarray, b: np.ndarray, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Cuts c1 uniform in [0, n), c2 uniform in [c1, n]; the middle segment [c1, c2) swaps."""
    n = a.shape[0]
    c1 = int(rng.integers(n))
    c2 = int(rng.integers(c1, n + 1))
    child_a, child_b = a.copy(), b.copy()
    child_a[c1:c2], child_b[c1:c2] = b[c1:c2], a[c1:c2]
    return child_a, child_b


def mutate(genes: np.ndarray, probability: float, operator: str, rng: np.random.Generator) -> np.ndarray:
    """'scale': each gene with `probability` times U[0.8, 1.2]; 'one-point': with `probability`,
    one random gene so. Clipped to [0, 1]. Returns a new array."""
    out = genes.copy()
    if operator == "scale":
        for j in range(out.shape[0]):
            if rng.random() < probability:
                out[j] *= 0.8 + 0.4 * rng.random()
    else:
        if rng.random() < probability:
            j = int(rng.integers(out.shape[0]))
            out[j] *= 0.8 + 0.4 * rng.random()
    np.clip(out, 0.0, 1.0, out=out)
    return out


class GeneticAlgorithm:
    """ask/tell GA. ``pop = ga.ask()``; evaluate; ``ga.tell(result)``; repeat until ``ga.stop()``."""

    def __init__(self, n_genes: int, settings: Ga, seed: int, state: GAState | None = None,
                 initial: np.ndarray | None = None):
        """initial: genomes (k, n_genes) to start from (with their mutants, `seeded_population`) instead
        of a uniform random population."""
        self.settings = settings
        self.n_genes = n_genes
        if state is None:
            rng = np.random.Generator(np.random.PCG64(seed))
            if initial is None:
                population = rng.random((settings.population, n_genes))
            else:
                population = seeded_population(initial, settings.population, settings.init_sigma, rng)
            state = GAState(0, population, np.empty(0), -np.inf, json.dumps(rng.bit_generator.state))
        self.state = state
        self.rng = np.random.Generator(np.random.PCG64())
        self.rng.bit_generator.state = json.loads(state.rng_state)

    def ask(self) -> np.ndarray:
        """The population to evaluate now (N, n_genes), genes in [0, 1]."""
        return self.state.population.copy()

    @classmethod
    def create(cls, config: Config, seed: int, initial: np.ndarray | None = None) -> GeneticAlgorithm:
        """The registry's factory (`cpgwalk.spec.optimizers`)."""
        return cls(config.n_genes, config.ga, seed, initial=initial)

    @classmethod
    def restore(cls, config: Config, seed: int, z) -> GeneticAlgorithm:
        return cls.from_state_arrays(config.n_genes, config.ga, seed, z)

    def tell(self, result: EvaluationResult) -> dict[str, float]:
        """Record the fitness of the asked population, breed the next one; returns metrics."""
        s, st = self.settings, self.state
        fitness = np.asarray(result.fitness, dtype=np.float64)
        if fitness.shape != (st.population.shape[0],):
            raise ValueError(f"fitness has shape {fitness.shape}, expected ({st.population.shape[0]},)")
        fitness = np.where(np.isnan(fitness), -np.inf, fitness)  # NaN is the worst score
        i_best = int(np.argmax(fitness))
        if st.best_genes.size == 0 or fitness[i_best] > st.best_fitness:
            st.best_genes = st.population[i_best].copy()
            st.best_fitness = float(fitness[i_best])
        n = st.population.shape[0]
        pairs = int(np.floor(n * s.crossover / 2))
        nxt = np.empty_like(st.population)
        pos = 0
        for _ in range(pairs):
            a = st.population[tournament(fitness, s.tournament_size, s.tournament_probability, self.rng)]
            b = st.population[tournament(fitness, s.tournament_size, s.tournament_probability, self.rng)]
            nxt[pos], nxt[pos + 1] = two_point_crossover(a, b, self.rng)
            pos += 2
        while pos < n:
            parent = st.population[tournament(fitness, s.tournament_size, s.tournament_probability, self.rng)]
            nxt[pos] = mutate(parent, s.mutation, s.mutation_operator, self.rng)
            pos += 1
        if s.elitism:
            nxt[0] = st.best_genes
        st.population = nxt
        st.generation += 1
        st.rng_state = json.dumps(self.rng.bit_generator.state)
        return {"generation_best": float(fitness[i_best]), "best_so_far": st.best_fitness}

    def stop(self) -> dict[str, bool]:
        """Reasons to stop (empty dict: keep going)."""
        return {"generations": True} if self.state.generation >= self.settings.generations else {}

    def conditions_changed(self, evaluate: Callable[[np.ndarray], EvaluationResult] | None = None) -> int:
        """The evaluation's conditions changed ([vary]): the best so far keeps its genes (the elite, slot 0,
        is evaluated again) but its fitness was measured under other conditions, so the next generation's
        best replaces it. Evaluates nothing (returns 0)."""
        self.state.best_fitness = -np.inf
        return 0

    def candidates(self, last_evaluated: np.ndarray) -> np.ndarray:
        """The genomes the end of a run judges among: the last evaluated population."""
        return last_evaluated

    def history_columns(self) -> dict[str, float]:
        return {}

    def write_files(self, out: Path) -> None:
        """Nothing beside the checkpoint."""

    # --- the rest of the optimizer protocol (cpgwalk.evolution.optimizer.Optimizer) ---
    name = "ga"

    @property
    def generation(self) -> int:
        return self.state.generation

    @property
    def best_genes(self) -> np.ndarray:
        return self.state.best_genes

    @property
    def best_fitness(self) -> float:
        return self.state.best_fitness

    def state_arrays(self) -> dict[str, np.ndarray]:
        """Everything to continue the run, as arrays for a checkpoint."""
        st = self.state
        return {"generation": np.array(st.generation), "population": st.population, "best_genes": st.best_genes,
                "best_fitness": np.array(st.best_fitness), "rng_state": np.array(st.rng_state)}

    @classmethod
    def from_state_arrays(cls, n_genes: int, settings: Ga, seed: int, z) -> GeneticAlgorithm:
        state = GAState(int(z["generation"]), np.array(z["population"]), np.array(z["best_genes"]),
                        float(z["best_fitness"]), str(z["rng_state"]))
        return cls(n_genes, settings, seed, state)

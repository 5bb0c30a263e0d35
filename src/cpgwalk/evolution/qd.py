"""Quality diversity: MAP-Elites and CMA-ME through pyribs, behind the optimizers' ask/tell protocol.

The archive is a pyribs `GridArchive` over 1-3 gait descriptors (`[qd]`; the descriptors come from
the compiled evaluator, `cpgwalk.core.step.DESCRIPTORS`); its objective is the evaluator's fitness
(every objective option applies). `map-elites`: Gaussian emitters (Mouret & Clune 2015; genes x +
N(0, sigma), clipped to [0, 1]; the first iteration: ga.population uniform genomes); `cma-me`: CMA-ES
emitters with improvement ranking (Fontaine et al. 2020), each started at a uniform genome, whose points
are clipped to [0, 1] to give the genome evaluated. Every emitter's and the archive's generator is
seeded from the run's seed, so a seed reproduces a run exactly.

A genome whose evaluation diverged (fitness -inf, descriptors nan) is told to pyribs as the
objective INVALID at the grid's lower corner, and such an elite is left out of every count and export.

The checkpoint holds no pickle: the objective and descriptors told in every iteration. A resume
rebuilds the scheduler from the seed and replays its asks and tells; pyribs' updates are
deterministic given its seeded generators, so the replay ends in exactly the uninterrupted run's
archive and emitter state (tested).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..config import Config
from ..errors import CpgwalkError, RunDirError
from ..evaluation.protocol import EvaluationResult
from ..extras import require
from ..files import atomic_write, read_npz
from ..spec.descriptors import DESCRIPTORS
from ..spec.optimizers import OPTIMIZERS
from .counted import Counted
from .ga import seeded_population

INVALID = -1e6  # m: what pyribs is told for a diverged evaluation (it needs finite values)
QD_OPTIMIZERS = tuple(name for name, spec in OPTIMIZERS.items() if spec.quality_diversity)


def ribs_library(feature: str = "--optimizer map-elites / cma-me"):
    """pyribs with the parts used here; a one-line error naming `feature` where it is missing."""
    for part in ("ribs.archives", "ribs.emitters", "ribs.schedulers"):
        require(part, feature)
    return require("ribs", feature)


@dataclass(frozen=True)
class Elites:
    """The archive's valid elites: genes (n, n_genes), fitness (n,), descriptors (n, len(names)) on the
    archive's axes, the flat cell index of each (n,), and all six gait descriptors (n, 6) when known."""

    genes: np.ndarray
    fitness: np.ndarray
    descriptors: np.ndarray
    cells: np.ndarray
    names: tuple[str, ...]
    all_descriptors: np.ndarray


class QualityDiversity(Counted):
    """ask/tell MAP-Elites or CMA-ME; `tell(fitness, descriptors)` takes the six gait descriptors."""

    def __init__(self, config: Config, seed: int, initial: np.ndarray | None = None):
        """initial: genomes (k, n_genes) to start from: MAP-Elites' first iteration is them and their
        mutants (`ga.seeded_population`), CMA-ME's emitters start at them in turn."""
        ribs = ribs_library()
        self.config = config
        self.settings = config.ga
        self.name = config.ga.optimizer
        self.n_genes = config.n_genes
        qd = config.qd
        self.columns = [DESCRIPTORS.index(name) for name in qd.descriptors]
        self.lower = np.array([lo for lo, _ in qd.ranges])
        streams = np.random.SeedSequence(int(seed)).spawn(qd.emitters + 2)

        def seed_of(i: int) -> int:
            return int(streams[i].generate_state(1, np.uint32)[0])

        self.archive = ribs.archives.GridArchive(
            solution_dim=self.n_genes, dims=list(qd.bins), ranges=[tuple(r) for r in qd.ranges],
            seed=seed_of(0), qd_score_offset=qd.score_offset,
            extra_fields={"gait": ((len(DESCRIPTORS),), np.float64)})
        batch = config.ga.population // qd.emitters
        self.initial = None if initial is None else np.asarray(initial, dtype=np.float64)
        rng = np.random.Generator(np.random.PCG64(seed_of(1)))
        if self.initial is None:
            initial = rng.random((config.ga.population, self.n_genes))
        elif self.name == "map-elites":
            initial = seeded_population(self.initial, config.ga.population, config.ga.init_sigma, rng)
        else:
            initial = self.initial[np.arange(qd.emitters) % len(self.initial)]
        bounds = [(0.0, 1.0)] * self.n_genes
        if self.name == "map-elites":
            emitters = [ribs.emitters.GaussianEmitter(self.archive, sigma=qd.sigma, bounds=bounds, batch_size=batch,
                                                      initial_solutions=initial[e * batch:(e + 1) * batch],
                                                      seed=seed_of(2 + e)) for e in range(qd.emitters)]
        else:
            # unbounded: pyribs' ES keeps bounds by resampling, which near a bound (where switch genes sit)
            # can take thousands of draws; the genome is the CMA-ES point clipped to [0, 1] instead
            emitters = [ribs.emitters.EvolutionStrategyEmitter(self.archive, x0=initial[e], sigma0=qd.sigma,
                                                               ranker="2imp", batch_size=batch,
                                                               seed=seed_of(2 + e)) for e in range(qd.emitters)]
        self.scheduler = ribs.schedulers.Scheduler(self.archive, emitters)
        self._asked: np.ndarray | None = None
        self._told: list[np.ndarray] = []  # per iteration: (population, 1 + 6) fitness and descriptors
        self._rebuilds: list[tuple[int, np.ndarray]] = []  # ([vary]) iteration, the elites' new (n, 1 + 6)
        self._generation = 0
        self._best_genes = np.empty(0)
        self._best_fitness = -np.inf

    def ask(self) -> np.ndarray:
        if self._asked is None:
            self._asked = np.clip(np.asarray(self.scheduler.ask(), dtype=np.float64), 0.0, 1.0)
        return self._asked.copy()

    @classmethod
    def create(cls, config: Config, seed: int, initial: np.ndarray | None = None) -> QualityDiversity:
        """The registry's factory (`cpgwalk.spec.optimizers`)."""
        return cls(config, seed, initial)

    def tell(self, result: EvaluationResult) -> dict[str, float]:
        """The asked population's fitness and gait descriptors, into the archive."""
        return self._tell(result.fitness, result.descriptors)

    def _tell(self, fitness: np.ndarray, descriptors: np.ndarray | None) -> dict[str, float]:
        if descriptors is None:
            raise CpgwalkError(f"--optimizer {self.name} needs an evaluator that returns the gait descriptors "
                               "(local, Ray or CUDA)")
        population = self.ask()
        fitness = np.asarray(fitness, dtype=np.float64)
        descriptors = np.asarray(descriptors, dtype=np.float64).reshape(len(fitness), len(DESCRIPTORS))
        self._told.append(np.column_stack([fitness, descriptors]))
        valid = np.isfinite(fitness) & np.isfinite(descriptors[:, self.columns]).all(axis=1)
        objective = np.where(valid, fitness, INVALID)
        measures = np.where(valid[:, None], descriptors[:, self.columns], self.lower)
        gait = np.where(valid[:, None], descriptors, np.nan)
        self.scheduler.tell(objective, measures, gait=gait)
        if valid.any():
            i_best = int(np.flatnonzero(valid)[np.argmax(fitness[valid])])
            if self._best_genes.size == 0 or fitness[i_best] > self._best_fitness:
                self._best_genes = population[i_best].copy()
                self._best_fitness = float(fitness[i_best])
        elif self._best_genes.size == 0:
            self._best_genes = population[0].copy()
        self._asked = None
        self._generation += 1
        return {"generation_best": float(np.max(objective)), "best_so_far": self._best_fitness}

    def conditions_changed(self, evaluate: Callable[[np.ndarray], EvaluationResult]) -> int:
        """The evaluation's conditions changed ([vary]): the elites are evaluated again under the new ones
        (`evaluate`) and the archive rebuilt from them (`_rebuild`). Returns the evaluations spent."""
        genes = self.elites().genes
        if len(genes):
            again = evaluate(genes)
            self._rebuild(again.fitness, again.descriptors)
        else:
            self._rebuild(np.empty(0), np.empty((0, len(DESCRIPTORS))))
        return len(genes)

    def _rebuild(self, fitness: np.ndarray, descriptors: np.ndarray) -> None:
        """The archive rebuilt from its elites (`elites()`, in cell order) with their fitness and descriptors
        under new conditions (an elite whose new evaluation diverged is dropped); the best so far is the
        best of them."""
        genes = self.elites().genes
        fitness = np.asarray(fitness, dtype=np.float64).reshape(len(genes))
        descriptors = np.asarray(descriptors, dtype=np.float64).reshape(len(genes), len(DESCRIPTORS))
        self._rebuilds.append((self._generation, np.column_stack([fitness, descriptors])))
        self.archive.clear()
        valid = np.isfinite(fitness) & np.isfinite(descriptors[:, self.columns]).all(axis=1)
        self._best_fitness = -np.inf
        if valid.any():
            self.archive.add(genes[valid], fitness[valid], descriptors[valid][:, self.columns],
                             gait=descriptors[valid])
            i_best = int(np.flatnonzero(valid)[np.argmax(fitness[valid])])
            self._best_genes, self._best_fitness = genes[i_best].copy(), float(fitness[i_best])

    def elites(self) -> Elites:
        """The archive's valid elites, in cell order (genes: the emitters' points clipped to [0, 1], the
        genomes that were evaluated)."""
        data = self.archive.data()
        keep = data["objective"] > INVALID
        order = np.argsort(data["index"][keep], kind="stable")

        def field(name: str) -> np.ndarray:
            return np.asarray(data[name])[keep][order]
        return Elites(np.clip(field("solution"), 0.0, 1.0), field("objective"), field("measures"), field("index"),
                      self.config.qd.descriptors, field("gait"))

    def candidates(self, last_evaluated: np.ndarray) -> np.ndarray:
        """The genomes the end of a run judges among: the archive's elites."""
        return self.elites().genes

    def history_columns(self) -> dict[str, float]:
        """The archive's columns of history.csv after this iteration (`archive_stats`)."""
        return self.archive_stats()

    def write_files(self, out: Path) -> None:
        """RUN/archive.npz after every iteration."""
        atomic_write(out / "archive.npz", lambda p: save_archive(p, self))

    def archive_stats(self) -> dict[str, float]:
        """Coverage (fraction of cells with a valid elite), QD score (sum of fitness - qd.score_offset
        over the valid elites) and the elites' count."""
        e = self.elites()
        cells = int(np.prod(self.config.qd.bins))
        return {"coverage": len(e.fitness) / cells, "qd_score": float(np.sum(e.fitness - self.config.qd.score_offset)),
                "elites": len(e.fitness)}

    def state_arrays(self) -> dict[str, np.ndarray]:
        """The fitness and descriptors told in each iteration so far, (iterations, population, 7) float64."""
        told = np.array(self._told, dtype=np.float64).reshape(len(self._told), self.settings.population,
                                                               1 + len(DESCRIPTORS))
        out = {"told": told}
        if self.initial is not None:
            out["initial"] = self.initial
        if self._rebuilds:  # [vary]: when the archive was rebuilt, and its elites' values then
            out["rebuild_at"] = np.array([g for g, _ in self._rebuilds], dtype=np.int64)
            out["rebuild_sizes"] = np.array([len(v) for _, v in self._rebuilds], dtype=np.int64)
            out["rebuild_told"] = np.concatenate([v for _, v in self._rebuilds]).reshape(-1, 1 + len(DESCRIPTORS))
        return out

    @classmethod
    def restore(cls, config: Config, seed: int, z) -> QualityDiversity:
        """Rebuild from the seed and replay the recorded tells (no pickle is read)."""
        if "told" not in z:
            raise RunDirError("the checkpoint holds no record of the quality-diversity tells: start the run again")
        told = np.asarray(z["told"])
        shape = (config.ga.population, 1 + len(DESCRIPTORS))
        if told.dtype != np.float64 or told.ndim != 3 or told.shape[1:] != shape \
                or told.shape[0] > config.ga.generations:
            raise RunDirError(f"the checkpoint's quality-diversity record has shape {told.shape} and type "
                              f"{told.dtype}: expected float64 (iterations <= {config.ga.generations}, {shape[0]}, "
                              f"{shape[1]})")
        qd = cls(config, seed, np.asarray(z["initial"], dtype=np.float64) if "initial" in z else None)
        rebuilds: dict[int, np.ndarray] = {}
        if "rebuild_at" in z:
            ends = np.cumsum(np.asarray(z["rebuild_sizes"], dtype=np.int64))
            values = np.asarray(z["rebuild_told"], dtype=np.float64)
            for g, end, size in zip(np.asarray(z["rebuild_at"]), ends, np.asarray(z["rebuild_sizes"]), strict=True):
                rebuilds[int(g)] = values[end - size:end]
        for generation, row in enumerate(told):
            if generation in rebuilds:
                qd._rebuild(rebuilds[generation][:, 0], rebuilds[generation][:, 1:])
            qd._tell(row[:, 0], row[:, 1:])  # tell() asks first: the replay draws exactly what the run drew
        return qd


def save_archive(path, optimizer: QualityDiversity) -> None:
    """archive.npz: every valid elite's genes, fitness, descriptors on the archive's axes, cell index and all
    six gait descriptors, with the axes' names, ranges and bins (plain arrays: no pickle)."""
    e = optimizer.elites()
    qd = optimizer.config.qd
    with open(path, "wb") as fh:
        np.savez(fh, genes=e.genes, fitness=e.fitness, descriptors=e.descriptors, cells=e.cells,
                 gait=e.all_descriptors, gait_names=np.array(DESCRIPTORS), names=np.array(qd.descriptors),
                 ranges=np.array(qd.ranges, dtype=np.float64), bins=np.array(qd.bins, dtype=np.int64))


ARCHIVE_KEYS = ("genes", "fitness", "descriptors", "cells", "gait", "gait_names", "names", "ranges", "bins")


def load_archive(path) -> dict[str, np.ndarray]:
    """archive.npz as a dict of arrays (no pickle is read), checked: one row per elite in every
    per-elite array, the axes' names, ranges and bins of one length, and every cell on the grid
    (RunDirError naming the array that disagrees otherwise)."""
    out = read_npz(path, "archive")
    missing = set(ARCHIVE_KEYS) - set(out)
    if missing:
        raise RunDirError(f"archive {path} lacks {', '.join(sorted(missing))}")
    _check_archive(path, out)
    return out


def _check_archive(path, a: dict[str, np.ndarray]) -> None:
    def bad(what: str) -> RunDirError:
        return RunDirError(f"archive {path} is inconsistent: {what}")

    for key in ("genes", "fitness", "descriptors", "gait", "ranges"):
        if a[key].dtype.kind != "f":
            raise bad(f"{key} has type {a[key].dtype}, expected floating point")
    for key in ("cells", "bins"):
        if a[key].dtype.kind not in "iu":
            raise bad(f"{key} has type {a[key].dtype}, expected whole numbers")
    for key in ("gait_names", "names"):
        if a[key].dtype.kind != "U" or a[key].ndim != 1:
            raise bad(f"{key} must be a list of names")
    axes = a["names"].shape[0]
    if not 1 <= axes <= 3 or a["bins"].shape != (axes,) or a["ranges"].shape != (axes, 2):
        raise bad(f"{axes} axes named but bins of shape {a['bins'].shape} and ranges of shape {a['ranges'].shape}")
    if a["genes"].ndim != 2:
        raise bad(f"genes has shape {a['genes'].shape}, expected (elites, genes)")
    n = a["genes"].shape[0]
    shapes = {"fitness": (n,), "cells": (n,), "descriptors": (n, axes), "gait": (n, a["gait_names"].shape[0])}
    for key, shape in shapes.items():
        if a[key].shape != shape:
            raise bad(f"{n} elites' genes but {key} of shape {a[key].shape} (expected {shape})")
    if (a["bins"] < 1).any():
        raise bad(f"bins {a['bins'].tolist()} must all be >= 1")
    if n and (a["cells"].min() < 0 or a["cells"].max() >= int(np.prod(a["bins"]))):
        raise bad(f"a cell index outside the grid of {int(np.prod(a['bins']))} cells")
    cells, counts = np.unique(a["cells"], return_counts=True)
    if (counts > 1).any():
        raise bad(f"cell {int(cells[counts > 1][0])} holds {int(counts[counts > 1][0])} elites (a cell holds one)")

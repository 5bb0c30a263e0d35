"""One stage of evolution: the ask/evaluate/tell loop over any optimizer of the registry, with the run
directory written after every generation, and the judging at its end.

A run killed at any moment loses at most the generation in progress; resuming continues it to exactly
the result of an uninterrupted run. `cpgwalk.evolution.run.evolve` is the public entry point (it also
runs the two stages of [incremental], `cpgwalk.evolution.stages`)."""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..config import Config
from ..cpg.genome import Network, check_genes, decode, save_genome
from ..errors import ConfigError
from ..evaluation.evaluators import ReusingEvaluator, evaluate, make_evaluator
from ..evaluation.judge import coarser, fine_config, fine_record
from ..evaluation.protocol import Evaluator, Progress
from ..evaluation.simulate import max_threads
from ..evaluation.vary import conditions_change
from ..files import atomic_write, read_npz, unlock_run_dir
from ..spec.optimizers import quality_diversity
from .budget import check_run_fits
from .optimizer import Optimizer, make_optimizer, require_optimizer_library
from .rundir import (
    generation_stats,
    load_checkpoint,
    prepare_run_dir,
    read_checkpoint,
    run_seed,
    save_checkpoint,
    write_history,
    write_run_start,
)
from .select import validated_choice


@dataclass
class EvolutionResult:
    """What `evolve` returns. Fitness is maximised (metres)."""

    out_dir: Path
    history: list[dict[str, float]]
    best_genes: np.ndarray
    best_fitness: float
    best_network: Network
    seed: int
    stop_reasons: dict[str, bool] = field(default_factory=dict)


def evolve_one(config: Config, seed: int, out: Path, resume: bool = False, force: bool = False,
               threads: int | None = None, evaluator: Evaluator | None = None, progress: Progress | None = None,
               on_generation: Callable[[dict[str, float]], None] | None = None,
               initial: np.ndarray | None = None, pool: np.ndarray | None = None) -> EvolutionResult:
    """One stage's run into `out` (its lock held until it returns); with `resume`, `config` is the run
    directory's stored one and `seed` is read back. pool: more candidates for [select]'s choice
    (select.candidates = run: the first stage's genomes). See `cpgwalk.evolution.run.evolve`."""
    try:
        return _evolve_one(config, seed, out, resume, force, threads, evaluator, progress, on_generation, initial,
                           pool)
    finally:
        unlock_run_dir(out)


def _evolve_one(config: Config, seed: int, out: Path, resume: bool, force: bool, threads: int | None,
                evaluator: Evaluator | None, progress: Progress | None,
                on_generation: Callable[[dict[str, float]], None] | None,
                initial: np.ndarray | None, pool: np.ndarray | None = None) -> EvolutionResult:
    check_run_fits(config, threads or max_threads())  # before anything is written
    if resume:
        out = prepare_run_dir(out, True, False)
        if (out / "checkpoint.npz").exists():
            optimizer, history, seed = load_checkpoint(out, config)
            # the files the checkpoint determines, written again (a truncated archive.npz or history.csv of a
            # run that had finished is mended, not left as it was)
            optimizer.write_files(out)
            write_history(out, history)
        else:  # killed before its first generation ended: it starts again from its seed (and --init genomes)
            seed = run_seed(out)
            initial = read_npz(out / "init.npz", "init")["genes"] if (out / "init.npz").exists() else None
            optimizer, history = make_optimizer(config, seed, initial=initial), []
        base = evaluator or make_evaluator("local", config, threads)
        _check_evaluator(config, base)
    else:
        require_optimizer_library(config)
        if initial is not None:
            initial = check_genes(initial, config)
        optimizer, history = make_optimizer(config, int(seed), initial=initial), []
        base = evaluator or make_evaluator("local", config, threads)
        _check_evaluator(config, base)
        out = prepare_run_dir(out, False, force)
        write_run_start(out, config, seed, initial)
    evaluator = ReusingEvaluator(base)
    evaluations = int(history[-1]["evaluations"]) if history else 0
    while not optimizer.stop():
        started = time.perf_counter()
        generation = optimizer.generation
        if config.vary.conditions:
            base.at(int(seed), generation)
            if conditions_change(config, generation):
                # new conditions: every result kept so far (the elite's, the best's, an archive's) is of other ones
                evaluator.forget()
                evaluations += optimizer.conditions_changed(evaluator.evaluate)
        population = optimizer.ask()
        result = evaluator.evaluate(population, progress)
        optimizer.tell(result)
        evaluations += population.shape[0]
        row = generation_stats(generation, result.fitness, result.fell, decode(population, config),
                               optimizer.best_fitness, evaluations, time.perf_counter() - started)
        row.update(optimizer.history_columns())
        optimizer.write_files(out)
        history.append(row)
        best_extra = {"fitness": optimizer.best_fitness, "seed": int(seed), "generation": generation,
                      "optimizer": optimizer.name}
        atomic_write(out / "best.json",
                     lambda p, extra=best_extra: save_genome(p, optimizer.best_genes, config, extra))
        write_history(out, history)
        save_checkpoint(out, optimizer, history, int(seed), population, result.fitness)
        if on_generation is not None:
            on_generation(row)
    best_genes, best_fitness = optimizer.best_genes.copy(), optimizer.best_fitness
    if (config.vary.conditions and config.select.battery != "none") or coarser(config):
        best_genes, best_fitness = _judged_best(out, config, optimizer, base, int(seed), pool)
    best = Network.from_params(decode(best_genes, config)[0])
    return EvolutionResult(out, history, best_genes, best_fitness, best, int(seed), optimizer.stop())


def _check_evaluator(config: Config, evaluator: Evaluator) -> None:
    if config.vary.conditions and not hasattr(evaluator, "at"):
        raise ConfigError("vary.conditions needs an evaluator from make_evaluator (one that takes the generation's "
                          "conditions); the evaluator given does not")


def _judged_best(out: Path, config: Config, optimizer: Optimizer, base, seed: int,
                 pool: np.ndarray | None = None) -> tuple[np.ndarray, float]:
    """best.json of a finished run that is judged, chosen deterministically (a resumed run that had
    finished its generations chooses the same):

    - select.battery: the genome of the last evaluated population (a quality-diversity archive's
      elites), with the best so far and `pool`'s, that survives the most of the fixed battery of
      `cpgwalk.evolution.select.validation_conditions`, then scores the highest mean over it;
    - else, a quality-diversity run searched at a coarse step: the archive's elite of the highest
      fitness at the fine step (evaluation.fine_dt);
    - else the best so far.

    At a coarse step the battery and the elites are evaluated at the fine step, and best.json gets the
    chosen genome's `fine_dt` record (`cpgwalk.evaluation.judge.fine_record`) beside the search's fitness."""
    extra: dict = {"seed": seed, "generation": optimizer.generation - 1, "optimizer": optimizer.name}
    chosen, fitness = optimizer.best_genes.copy(), float(optimizer.best_fitness)
    last = read_checkpoint(out)["evaluated_population"]
    if config.vary.conditions and config.select.battery != "none":
        more = [] if pool is None else [np.asarray(pool, dtype=np.float64).reshape(-1, config.n_genes)]
        genes = np.unique(np.vstack([optimizer.best_genes[None, :], optimizer.candidates(last), *more]), axis=0)
        index, record = validated_choice(genes, fine_config(config), base.inner_for)
        chosen, fitness = genes[index].copy(), record["mean_fitness"]
        extra["validated"] = record
    elif quality_diversity(config.ga.optimizer) and len(optimizer.candidates(last)):
        genes = optimizer.candidates(last)
        judged = evaluate(genes, fine_config(config.without_vary())).fitness
        index = int(np.argmax(np.where(np.isfinite(judged), judged, -np.inf)))
        chosen, fitness = genes[index].copy(), None  # its fitness at the search's step: the fine record's
        extra["fine_choice"] = {"candidates": int(len(genes)), "fine_fitness": float(judged[index])}
    if coarser(config):
        extra["fine_dt"] = fine_record(chosen, config)
    extra["fitness"] = extra["fine_dt"]["search_fitness"] if fitness is None else fitness
    atomic_write(out / "best.json", lambda p: save_genome(p, chosen, config, extra))
    return chosen, extra["fitness"]

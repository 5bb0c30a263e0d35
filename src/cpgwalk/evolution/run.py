"""A whole evolution run: `evolve`, the public entry point, runs one stage (`cpgwalk.evolution.loop`) or
the two of [incremental] (`cpgwalk.evolution.stages`) in a run directory (`cpgwalk.evolution.rundir`,
docs/rundir.md). A run killed at any moment loses at most the generation in progress; ``resume=True``
continues it to exactly the result of an uninterrupted run."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import numpy as np

from ..config import Config, check_battery, check_stages
from ..errors import ConfigError
from ..evaluation.protocol import Evaluator, Progress
from ..files import unlock_run_dir
from .loop import EvolutionResult, evolve_one
from .rundir import (
    check_run_dir,
    check_seed,
    initial_genomes,
    load_run_config,
    read_history,
    resumed_config,
    run_dir_path,
)
from .stages import evolve_stages

__all__ = ["EvolutionResult", "check_run_dir", "evolve", "initial_genomes", "load_run_config", "read_history"]


def evolve(config: Config | None, seed: int = 0, out_dir: str | Path = "runs/run", resume: bool = False,
           force: bool = False, threads: int | None = None, evaluator: Evaluator | None = None,
           progress: Progress | None = None,
           on_generation: Callable[[dict[str, float]], None] | None = None,
           initial: np.ndarray | None = None,
           evaluator_for: Callable[[Config], Evaluator] | None = None) -> EvolutionResult:
    """Evolve CPG networks with any optimizer of the registry (ga.optimizer: the GA of docs/model.md §8,
    CMA-ES, MAP-Elites, CMA-ME, ...); fitness maximised.

    config: the configuration (None with resume: use the run's stored one).
    initial: genomes (k, n_genes) to start from instead of random ones (incremental evolution; kept in
    the checkpoint and in RUN_DIR/init.npz).
    progress(done, total) is called during each generation; on_generation(row) after it.
    evaluator_for(config): the evaluator of a configuration, for a run of two stages
    (incremental.generations; `cpgwalk.evolution.stages`), whose stages evaluate differently.
    """
    out = run_dir_path(out_dir)
    try:
        if resume:
            check_run_dir(out, True, False)
            config = resumed_config(out, config)
        if config is None:
            raise ConfigError("evolve needs a configuration (or resume=True)")
        check_battery(config)
        check_stages(config)
        if not resume:
            check_seed(seed)
        if config.incremental.generations:
            if initial is not None:
                raise ConfigError("--init goes with a run of one stage: the second stage of "
                                  "incremental.generations starts from the first stage's genomes")
            if evaluator_for is None and evaluator is not None:
                raise ConfigError("a run of two stages (incremental.generations) takes evaluator_for, not one "
                                  "evaluator")
            return evolve_stages(config, seed, out, resume, force, threads, evaluator_for, progress, on_generation)
        return evolve_one(config, seed, out, resume, force, threads, evaluator, progress, on_generation, initial)
    finally:
        unlock_run_dir(out)

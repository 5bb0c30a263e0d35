"""Two stages in one run directory (`[incremental]`, docs/howto/robust.md): the configured optimizer
without [vary] (typically MAP-Elites, to find planted walkers), then a GA or CMA-ES started from the
first stage's walkers and their mutants under [vary] (incremental evolution).

Run directory: ``config.toml`` and ``run.json`` of the whole run, ``stage1/`` and ``stage2/`` (each
a complete run directory of its own stage), ``seeds.json`` (the genomes that started stage 2 and
why), and ``history.csv`` / ``best.json`` of the whole run (stage 1's generations, then stage 2's;
the best of the latest stage). ``--resume`` continues whichever stage was running; the selection
between the stages is deterministic, so a run killed anywhere resumes to the uninterrupted result.
"""

from __future__ import annotations

import json
import shutil
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from ..config import ONE_PUSH, Config
from ..cpg.genome import Network, decode
from ..evaluation.evaluators import make_evaluator
from ..evaluation.protocol import Evaluator, Progress
from ..evaluation.simulate import max_threads
from ..files import atomic_write
from ..spec.descriptors import DESCRIPTORS
from .budget import check_run_fits
from .loop import EvolutionResult, evolve_one
from .optimizer import require_optimizer_library
from .rundir import (
    check_seed,
    load_run_config,
    prepare_run_dir,
    read_checkpoint,
    read_history,
    run_seed,
    write_history,
    write_run_start,
)

STAGES = ("stage1", "stage2")


def stage_configs(config: Config) -> tuple[Config, Config]:
    """The two stages' configurations: the first without [vary] and [incremental]; the second with
    incremental.optimizer for incremental.generations generations and [vary] as configured (and without
    objective.pushes and the push train where incremental.objective_pushes is false)."""
    inc = config.incremental
    first = config.without_vary()
    second = config.replace(ga={"optimizer": inc.optimizer, "generations": inc.generations},
                            incremental={"generations": 0, "objective_pushes": True},
                            objective={} if inc.objective_pushes else ONE_PUSH)
    return first, second


def first_stage_genomes(stage_dir: Path) -> tuple[np.ndarray, np.ndarray]:
    """(genes, fitness) the second stage chooses from: a quality-diversity archive's elites, else the
    first stage's last evaluated population."""
    from .qd import load_archive
    if (stage_dir / "archive.npz").exists():
        archive = load_archive(stage_dir / "archive.npz")
        return archive["genes"], archive["fitness"]
    z = read_checkpoint(stage_dir)
    return z["evaluated_population"], z["evaluated_fitness"]


def select_seeds(genes: np.ndarray, fitness: np.ndarray, config: Config,
                 evaluator_for: Callable[[Config], Evaluator]) -> tuple[np.ndarray, dict[str, Any]]:
    """The genomes that start the second stage, and a record of the choice. Every candidate is
    evaluated once on flat ground with the objective off but its posture limits kept; the walkers
    (no fall, >= incremental.min_distance, >= incremental.min_touchdowns alternating touchdowns) are
    taken, least slip per metre first, at most incremental.seeds of them; if there is none, the
    incremental.seeds fittest candidates of the first stage."""
    inc = config.incremental
    flat = config.without_vary().without_objective().replace(
        terrain={"slope": 0.0},
        objective={"min_hip_height": config.objective.min_hip_height, "max_tilt": config.objective.max_tilt})
    with evaluator_for(flat) as evaluator:
        result = evaluator.evaluate(genes)
    desc = result.descriptors
    touchdowns = desc[:, DESCRIPTORS.index("touchdowns")]
    slip = desc[:, DESCRIPTORS.index("slip_per_m")]
    walker = (~result.fell) & (result.fitness >= inc.min_distance) & (touchdowns >= inc.min_touchdowns)
    index = np.flatnonzero(walker)
    if index.size:
        chosen = index[np.lexsort((-result.fitness[index], slip[index]))][:inc.seeds]
        how = "walkers, least slip per metre first"
    else:
        chosen = np.argsort(-np.where(np.isfinite(fitness), fitness, -np.inf), kind="stable")[:inc.seeds]
        how = "no walker: the fittest of the first stage"
    record = {"how": how, "candidates": int(genes.shape[0]), "walkers": int(index.size),
              "chosen": [{"index": int(i), "first_stage_fitness": float(fitness[i]),
                          "flat_distance": float(result.fitness[i]), "fell": bool(result.fell[i]),
                          "touchdowns": float(touchdowns[i]), "slip_per_m": float(slip[i])} for i in chosen]}
    return genes[chosen], record


def _finished(stage_dir: Path, generations: int) -> bool:
    history = stage_dir / "history.csv"
    return history.exists() and len(history.read_text().splitlines()) - 1 >= generations


def _publish(out: Path, first_generations: int) -> list[dict[str, float]]:
    """The whole run's history.csv (stage 2's generations and evaluations after stage 1's) and best.json
    (the latest stage's), from the stages' own files."""
    history = read_history(out / "stage1") if (out / "stage1" / "history.csv").exists() else []
    if (out / "stage2" / "history.csv").exists():
        before = history[-1]["evaluations"] if history else 0.0
        for row in read_history(out / "stage2"):
            history.append({**row, "generation": row["generation"] + first_generations,
                            "evaluations": row["evaluations"] + before})
    for row in history:
        for key in ("generation", "evaluations", "feedback_off_walkers"):
            row[key] = int(row[key])
    write_history(out, history)
    for stage in reversed(STAGES):
        if (out / stage / "best.json").exists():
            atomic_write(out / "best.json", lambda p, s=stage: shutil.copyfile(out / s / "best.json", p))
            break
    return history


def evolve_stages(config: Config, seed: int, out: Path, resume: bool, force: bool, threads: int | None,
                  evaluator_for: Callable[[Config], Evaluator] | None, progress: Progress | None,
                  on_generation: Callable[[dict[str, float]], None] | None) -> EvolutionResult:
    """`cpgwalk.evolution.run.evolve` for a configuration with a second stage (incremental.generations);
    with `resume`, `config` is the run directory's stored one (`rundir.resumed_config`)."""
    if evaluator_for is None:
        def evaluator_for(cfg: Config) -> Evaluator:
            return make_evaluator("local", cfg, threads)
    seed = run_seed(out) if resume else seed
    check_seed(seed)
    first, second = stage_configs(config)
    for stage_config in (first, second):
        check_run_fits(stage_config, threads or max_threads())
        require_optimizer_library(stage_config)
    out = prepare_run_dir(out, resume, force)  # and this process holds its lock (evolve gives it back)
    if not resume:
        write_run_start(out, config, seed, stages=list(STAGES))
    g1 = first.ga.generations

    def relay(stage_offset: int):
        def on_row(row: dict[str, float]) -> None:
            _publish(out, g1)
            if on_generation is not None:
                on_generation({**row, "generation": row["generation"] + stage_offset})
        return on_row

    def run_stage(stage_config: Config, stage: Path, **options) -> EvolutionResult:
        """The stage's run, resumed where it has started (its run.json written), else new."""
        started = (stage / "run.json").exists()
        with evaluator_for(stage_config) as evaluator:
            return evolve_one(load_run_config(stage) if started else stage_config, seed, stage, resume=started,
                              force=stage.exists() and not started, threads=threads, evaluator=evaluator,
                              progress=progress, **options)

    stage1, stage2 = out / "stage1", out / "stage2"
    if not _finished(stage1, g1):
        run_stage(first, stage1, on_generation=relay(0))
    # select.candidates = run: the final choice also weighs every genome of stage 1 (its archive)
    pool = first_stage_genomes(stage1)[0] if config.select.candidates == "run" else None
    if (stage2 / "run.json").exists():
        result = run_stage(second, stage2, on_generation=relay(g1), pool=pool)
    else:
        genes, fitness = first_stage_genomes(stage1)
        seeds, record = select_seeds(genes, fitness, config, evaluator_for)
        atomic_write(out / "seeds.json", lambda p: p.write_text(json.dumps(record, indent=2) + "\n"))
        result = run_stage(second, stage2, on_generation=relay(g1), initial=seeds, pool=pool)
    history = _publish(out, g1)
    best = Network.from_params(decode(result.best_genes, config)[0])
    return EvolutionResult(out, history, result.best_genes.copy(), result.best_fitness, best, int(seed),
                           result.stop_reasons)

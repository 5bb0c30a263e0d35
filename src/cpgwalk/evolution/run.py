"""A whole evolution run and its run directory.

Files: ``config.toml`` (resolved), ``run.json`` (seed, version), ``history.csv`` (a row per
generation), ``best.json`` (the best genome) and ``checkpoint.npz``, written atomically
after every generation. A run killed at any moment loses at most the generation in
progress; ``resume=True`` continues it to exactly the result of an uninterrupted run.
"""

from __future__ import annotations

import csv
import json
import math
import shutil
import time
import tomllib
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .._version import __version__
from ..config import Config, config_from_dict, config_to_dict, config_to_toml
from ..core.step import N_DESCRIPTORS
from ..cpg.genome import FEEDBACK_OFF_BELOW, P_A1, P_A2, Network, decode, save_genome
from ..errors import ConfigError, RunDirError
from ..evaluation.evaluators import ReusingEvaluator, make_evaluator
from ..evaluation.judge import coarser, fine_config, fine_record
from ..evaluation.protocol import Evaluator, Progress
from ..evaluation.simulate import max_threads
from ..evaluation.vary import conditions_change
from ..files import (
    LOCK_NAME,
    atomic_write,
    in_use_message,
    lock_run_dir,
    read_npz,
    run_in_use,
    unlock_run_dir,
    write_text,
)
from .budget import check_run_fits
from .ga import GeneticAlgorithm
from .qd import QD_OPTIMIZERS, QualityDiversity, save_archive

HISTORY_FIELDS = ("generation", "best", "best_so_far", "mean", "median", "best_walker", "fraction_fallen",
                  "feedback_off_walkers", "evaluations", "wall_seconds", "coverage", "qd_score", "elites")
QD_FIELDS = ("coverage", "qd_score", "elites")  # the archive's, after the generation (nan for the GA and CMA-ES)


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


def generation_stats(generation: int, fitness: np.ndarray, fell: np.ndarray, params: np.ndarray,
                     best_so_far: float, evaluations: int, wall_seconds: float) -> dict[str, float]:
    """One history row. Mean and median are over finite fitness values (-inf = diverged);
    best_walker is the best fitness among the individuals that did not fall (nan if none)."""
    finite = fitness[np.isfinite(fitness)]
    walkers = ~fell
    fb_off = (np.abs(params[:, P_A1]) <= FEEDBACK_OFF_BELOW) & (np.abs(params[:, P_A2]) <= FEEDBACK_OFF_BELOW)
    return {
        "generation": generation,
        "best": float(fitness.max()),
        "best_so_far": float(best_so_far),
        "mean": float(finite.mean()) if finite.size else math.nan,
        "median": float(np.median(finite)) if finite.size else math.nan,
        "best_walker": float(fitness[walkers].max()) if walkers.any() else math.nan,
        "fraction_fallen": float(fell.mean()),
        "feedback_off_walkers": int((walkers & fb_off).sum()),
        "evaluations": int(evaluations),
        "wall_seconds": round(float(wall_seconds), 3),
        **{name: math.nan for name in QD_FIELDS},
    }


def _save_genes(path: Path, genes: np.ndarray) -> None:
    with open(path, "wb") as fh:
        np.savez(fh, genes=genes)


def initial_genomes(source: str | Path, config: Config) -> np.ndarray:
    """The genomes `evolve --init` starts from (k, n_genes), checked against `config`'s layout: a genome
    file; a folder of genome files (e.g. `cpgwalk archive --export`'s, all of them, in name order); or a
    run directory — its archive's elites, fittest first, if it is a quality-diversity run, else its
    best.json."""
    from ..cpg.genome import load_genome
    from .qd import load_archive
    path = Path(source)
    if path.is_file():
        return load_genome(path, config)[None, :]
    if (path / "archive.npz").exists():
        archive = load_archive(path / "archive.npz")
        genes = archive["genes"][np.argsort(-archive["fitness"], kind="stable")]
        if genes.shape[0] == 0 or genes.shape[1] != config.n_genes:
            raise ConfigError(f"--init {str(source)!r} is invalid: its archive holds {genes.shape[0]} elites of "
                              f"{genes.shape[1] if genes.ndim == 2 else 0} genes; the configuration's layout "
                              f"{config.genome.layout!r} has {config.n_genes}")
        return genes
    if (path / "best.json").exists():
        return load_genome(path / "best.json", config)[None, :]
    files = sorted(p for p in path.glob("*.json")) if path.is_dir() else []
    if not files:
        raise ConfigError(f"--init {str(source)!r} is invalid: not a genome file, a folder of genome files or a "
                          "run directory")
    return np.stack([load_genome(p, config) for p in files])


def _require_optimizer_library(config: Config) -> None:
    """The one-line error of a missing optimizer library (pycma, pyribs), before a run directory is made."""
    if config.ga.optimizer in QD_OPTIMIZERS:
        from .qd import _ribs
        _ribs()
    elif config.ga.optimizer == "cmaes":
        from .cmaes import _cma
        _cma()


def make_optimizer(config: Config, seed: int, arrays=None, initial: np.ndarray | None = None):
    """The configured optimizer (ga.optimizer), new (from `initial` genomes, if given) or restored
    from checkpoint arrays."""
    if config.ga.optimizer in QD_OPTIMIZERS:
        if arrays is None:
            return QualityDiversity(config, seed, initial)
        return QualityDiversity.from_state_arrays(config, seed, arrays)
    if config.ga.optimizer == "cmaes":
        from .cmaes import CmaEs
        cls = CmaEs
    else:
        cls = GeneticAlgorithm
    if arrays is None:
        return cls(config.n_genes, config.ga, seed, initial=initial)
    return cls.from_state_arrays(config.n_genes, config.ga, seed, arrays)


def _save_checkpoint(out: Path, optimizer, history: list[dict[str, float]], seed: int,
                     evaluated: np.ndarray, fitness: np.ndarray) -> None:
    arrays = {f"opt_{k}": v for k, v in optimizer.state_arrays().items()}

    def write(p: Path) -> None:
        with open(p, "wb") as fh:
            np.savez(fh, optimizer=np.array(optimizer.name), history=np.array(json.dumps(history)), seed=seed,
                     evaluated_population=evaluated, evaluated_fitness=fitness, version=np.array(__version__),
                     **arrays)
    atomic_write(out / "checkpoint.npz", write)


CHECKPOINT_KEYS = ("optimizer", "seed", "history", "evaluated_population", "evaluated_fitness")


def read_checkpoint(out: Path) -> dict[str, np.ndarray]:
    """RUN/checkpoint.npz's arrays, checked to hold what every checkpoint holds (RunDirError otherwise)."""
    path = out / "checkpoint.npz"
    z = read_npz(path, "checkpoint")
    missing = [k for k in CHECKPOINT_KEYS if k not in z]
    if missing:
        raise RunDirError(f"checkpoint {path} cannot be read: it lacks {', '.join(missing)}")
    pop, fit = z["evaluated_population"], z["evaluated_fitness"]
    if pop.ndim != 2 or fit.shape != (pop.shape[0],) or pop.dtype.kind != "f" or fit.dtype.kind != "f":
        raise RunDirError(f"checkpoint {path} is inconsistent: evaluated_population of shape {pop.shape} and "
                          f"evaluated_fitness of shape {fit.shape}")
    return z


def _load_checkpoint(out: Path, config: Config):
    z = read_checkpoint(out)
    path = out / "checkpoint.npz"
    try:
        name = str(z["optimizer"])
        seed = int(z["seed"])
        history = json.loads(str(z["history"]))
        arrays = {k[4:]: v for k, v in z.items() if k.startswith("opt_")}
    except (KeyError, ValueError, TypeError) as exc:
        raise RunDirError(f"checkpoint {path} cannot be read: {exc}") from None
    if name != config.ga.optimizer:
        raise RunDirError(f"checkpoint {path} is of optimizer {name!r} but the run's "
                          f"configuration says {config.ga.optimizer!r}")
    if not isinstance(history, list) or not all(isinstance(row, dict) for row in history):
        raise RunDirError(f"checkpoint {path} cannot be read: its history is not a list of rows")
    return make_optimizer(config, seed, arrays), history, seed


def _write_history(out: Path, history: list[dict[str, float]]) -> None:
    def write(p: Path) -> None:
        with open(p, "w", newline="") as fh:
            w = csv.DictWriter(fh, fieldnames=HISTORY_FIELDS)
            w.writeheader()
            for row in history:
                w.writerow(row)
    atomic_write(out / "history.csv", write)


def read_history(run_dir: str | Path) -> list[dict[str, float]]:
    """history.csv of a run directory as a list of dicts of numbers."""
    path = Path(run_dir) / "history.csv"
    try:
        with open(path, newline="") as fh:
            rows = list(csv.DictReader(fh))
    except FileNotFoundError:
        raise RunDirError(f"{run_dir} is not a run directory: no history.csv") from None
    except (OSError, UnicodeDecodeError, csv.Error) as exc:
        raise RunDirError(f"{path} cannot be read: {exc}") from None
    out = []
    for line, row in enumerate(rows, start=2):
        try:
            if None in row or None in row.values() or "generation" not in row:
                raise ValueError("its columns do not match the header")
            out.append({k: float(v) if v != "" else math.nan for k, v in row.items()})
        except ValueError as exc:
            raise RunDirError(f"{path} cannot be read: line {line}: {exc}") from None
    return out


def load_run_config(run_dir: str | Path) -> Config:
    """The resolved configuration stored in a run directory."""
    path = Path(run_dir) / "config.toml"
    try:
        return config_from_dict(tomllib.loads(path.read_text()))
    except FileNotFoundError:
        raise RunDirError(f"{run_dir} is not a run directory: no config.toml") from None
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{path} is not valid TOML: {exc}") from None


def resumed_config(out: Path, config: Config | None) -> Config:
    """The stored configuration of the run directory `out` that --resume continues; `config`, if given,
    must equal it (ConfigError otherwise)."""
    stored = load_run_config(out)
    if config is None:
        return stored
    given, kept = config_to_dict(config), config_to_dict(stored)
    differ = [(key, given[key], kept[key]) for key in ("preset",) if given[key] != kept[key]]
    differ += [(f"{section}.{key}", given[section][key], value) for section, values in kept.items()
               if isinstance(values, dict) for key, value in values.items() if given[section][key] != value]
    if differ:
        key, new, old = differ[0]
        more = f" (and {len(differ) - 1} more)" if len(differ) > 1 else ""
        raise ConfigError(f"--resume continues {out} with its stored configuration, but {key} = {new!r} was given "
                          f"where the run has {old!r}{more}: drop the option or start a new run")
    return stored


def check_seed(seed: object) -> None:
    """A run's seed: a whole number >= 0 (ConfigError otherwise)."""
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ConfigError(f"seed = {seed!r} is invalid: must be a whole number >= 0")


def _entries(out: Path) -> list[Path]:
    """What a run directory holds besides its lock."""
    return [p for p in out.iterdir() if p.name != LOCK_NAME]


def check_run_dir(out_dir: str | Path, resume: bool, force: bool) -> Path:
    """Raise RunDirError if the run directory cannot be used as asked (another process is writing it,
    it exists without --resume or --force, ...); touches nothing."""
    out = Path(out_dir)
    if resume and force:
        raise RunDirError("--resume and --force exclude each other: choose one")
    if out.exists() and not out.is_dir():
        raise RunDirError(f"run directory {out} is a file: give a folder")
    pid = run_in_use(out) if out.is_dir() else None
    if pid is not None:
        raise RunDirError(in_use_message(out, pid))
    if resume:
        if not any((out / name).exists() for name in ("checkpoint.npz", "stage1/checkpoint.npz", "run.json")):
            why = "" if out.is_dir() else " (the folder does not exist)"
            raise RunDirError(f"cannot resume: {out} holds no checkpoint.npz and no run.json{why}")
        return out
    if out.exists() and _entries(out):
        if not force:
            raise RunDirError(f"run directory {out} already exists: pass --resume to continue it or --force "
                              "to overwrite it")
        if not (out / "config.toml").exists() and not (out / "checkpoint.npz").exists():
            raise RunDirError(f"--force refuses to delete {out}: it does not look like a cpgwalk run directory")
    return out


def prepare_run_dir(out_dir: str | Path, resume: bool, force: bool) -> Path:
    """Check the run directory, take its lock for this process (`files.lock_run_dir`; given back by
    `unlock_run_dir` or the process's end) and, for a new run, empty it; never overwrite silently."""
    out = check_run_dir(out_dir, resume, force)
    lock_run_dir(out)
    if resume:
        # temp files of a writer killed mid-write (the files they were to replace are intact)
        for stale in out.glob(".*.tmp"):
            stale.unlink()
        return out
    for entry in _entries(out):
        if entry.is_dir() and not entry.is_symlink():
            shutil.rmtree(entry)
        else:
            entry.unlink()
    return out


def evolve(config: Config | None, seed: int = 0, out_dir: str | Path = "runs/run", resume: bool = False,
           force: bool = False, threads: int | None = None, evaluator: Evaluator | None = None,
           progress: Progress | None = None,
           on_generation: Callable[[dict[str, float]], None] | None = None,
           initial: np.ndarray | None = None,
           evaluator_for: Callable[[Config], Evaluator] | None = None) -> EvolutionResult:
    """Evolve CPG networks with the GA of docs/model.md §8, CMA-ES, MAP-Elites or CMA-ME (ga.optimizer);
    fitness maximised.

    config: the configuration (None with resume: use the run's stored one).
    initial: genomes (k, n_genes) to start from instead of random ones (incremental evolution; kept in
    the checkpoint and in RUN_DIR/init.npz).
    progress(done, total) is called during each generation; on_generation(row) after it.
    evaluator_for(config): the evaluator of a configuration, for a run of two stages
    (incremental.generations; `cpgwalk.evolution.stages`), whose stages evaluate differently.
    """
    try:
        return _evolve(config, seed, Path(out_dir), resume, force, threads, evaluator, progress, on_generation,
                       initial, evaluator_for)
    finally:
        unlock_run_dir(out_dir)


def _evolve(config: Config | None, seed: int, out: Path, resume: bool, force: bool, threads: int | None,
            evaluator: Evaluator | None, progress: Progress | None,
            on_generation: Callable[[dict[str, float]], None] | None, initial: np.ndarray | None,
            evaluator_for: Callable[[Config], Evaluator] | None) -> EvolutionResult:
    if resume:
        check_run_dir(out, True, False)
        config = resumed_config(out, config)
    if config is not None and config.incremental.generations:
        if initial is not None:
            raise ConfigError("--init goes with a run of one stage: the second stage of incremental.generations "
                              "starts from the first stage's genomes")
        from .stages import evolve_stages
        if evaluator_for is None and evaluator is not None:
            raise ConfigError("a run of two stages (incremental.generations) takes evaluator_for, not one evaluator")
        return evolve_stages(config, seed, out, resume, force, threads, evaluator_for, progress, on_generation)
    if config is None:
        raise ConfigError("evolve needs a configuration (or resume=True)")
    check_run_fits(config, threads or max_threads())  # before anything is written
    if resume:
        out = prepare_run_dir(out, True, False)
        if (out / "checkpoint.npz").exists():
            optimizer, history, seed = _load_checkpoint(out, config)
        else:  # killed before its first generation ended: it starts again from its seed (and --init genomes)
            seed = run_seed(out)
            initial = read_npz(out / "init.npz", "init")["genes"] if (out / "init.npz").exists() else None
            optimizer, history = make_optimizer(config, seed, initial=initial), []
        base = evaluator or make_evaluator("local", config, threads)
        _check_evaluator(config, base)
    else:
        check_seed(seed)
        _require_optimizer_library(config)
        if initial is not None:
            from ..cpg.genome import check_genes
            initial = check_genes(initial, config)
        optimizer, history = make_optimizer(config, int(seed), initial=initial), []
        base = evaluator or make_evaluator("local", config, threads)
        _check_evaluator(config, base)
        out = prepare_run_dir(out, False, force)
        write_text(out / "config.toml", config_to_toml(config))
        if initial is not None:
            atomic_write(out / "init.npz", lambda p, g=initial: _save_genes(p, g))
        # written last: a directory with run.json is a whole run's start, which --resume can continue
        write_text(out / "run.json", json.dumps({"seed": int(seed), "cpgwalk_version": __version__,
                                                 "preset": config.preset}, indent=2) + "\n")
    evaluator = ReusingEvaluator(base)
    evaluations = int(history[-1]["evaluations"]) if history else 0
    while not optimizer.stop():
        started = time.perf_counter()
        generation = optimizer.generation
        quality_diversity = isinstance(optimizer, QualityDiversity)
        if config.vary.conditions:
            base.at(int(seed), generation)
            if conditions_change(config, generation):
                # new conditions: every result kept so far (the elite's, the best's, an archive's) is of other ones
                evaluator.forget()
                if quality_diversity:
                    elites = optimizer.elites().genes
                    again = evaluator.evaluate(elites) if len(elites) else None
                    optimizer.conditions_changed(again.fitness if again else np.empty(0),
                                                 again.descriptors if again else np.empty((0, N_DESCRIPTORS)))
                    evaluations += len(elites)
                else:
                    optimizer.conditions_changed()
        population = optimizer.ask()
        result = evaluator.evaluate(population, progress)
        if quality_diversity:
            optimizer.tell(result.fitness, result.descriptors)
        else:
            optimizer.tell(result.fitness)
        evaluations += population.shape[0]
        row = generation_stats(generation, result.fitness, result.fell, decode(population, config),
                               optimizer.best_fitness, evaluations, time.perf_counter() - started)
        if quality_diversity:
            row.update(optimizer.archive_stats())
            atomic_write(out / "archive.npz", lambda p: save_archive(p, optimizer))
        history.append(row)
        best_extra = {"fitness": optimizer.best_fitness, "seed": int(seed), "generation": generation,
                      "optimizer": optimizer.name}
        atomic_write(out / "best.json",
                      lambda p, extra=best_extra: save_genome(p, optimizer.best_genes, config, extra))
        _write_history(out, history)
        _save_checkpoint(out, optimizer, history, int(seed), population, result.fitness)
        if on_generation is not None:
            on_generation(row)
    best_genes, best_fitness = optimizer.best_genes.copy(), optimizer.best_fitness
    if (config.vary.conditions and config.vary.validate) or coarser(config):
        best_genes, best_fitness = _judged_best(out, config, optimizer, base, int(seed))
    best = Network.from_params(decode(best_genes, config)[0])
    return EvolutionResult(out, history, best_genes, best_fitness, best, int(seed), optimizer.stop())


def _check_evaluator(config: Config, evaluator: Evaluator) -> None:
    if config.vary.conditions and not hasattr(evaluator, "at"):
        raise ConfigError("vary.conditions needs an evaluator from make_evaluator (one that takes the generation's "
                          "conditions); the evaluator given does not")


def run_seed(out: Path) -> int:
    """The seed in RUN/run.json (RunDirError if it cannot be read)."""
    try:
        seed = json.loads((out / "run.json").read_text())["seed"]
    except (OSError, KeyError, TypeError, ValueError) as exc:
        raise RunDirError(f"{out / 'run.json'} cannot be read: {exc}") from None
    check_seed(seed)
    return int(seed)


def _judged_best(out: Path, config: Config, optimizer, base, seed: int) -> tuple[np.ndarray, float]:
    """best.json of a finished run that is judged, chosen deterministically (a resumed run that had
    finished its generations chooses the same):

    - vary.validate: the genome of the last evaluated population (a quality-diversity archive's
      elites), with the best so far, that survives the most of the fixed battery of
      `cpgwalk.evaluation.vary.validation_conditions`, then scores the highest mean over it;
    - else, a quality-diversity run searched at a coarse step: the archive's elite of the highest
      fitness at the fine step (evaluation.fine_dt);
    - else the best so far.

    At a coarse step the battery and the elites are evaluated at the fine step, and best.json gets the
    chosen genome's `fine_dt` record (`cpgwalk.evaluation.judge.fine_record`) beside the search's fitness."""
    from ..evaluation.evaluators import evaluate
    from ..evaluation.vary import validated_choice
    extra: dict = {"seed": seed, "generation": optimizer.generation - 1, "optimizer": optimizer.name}
    quality_diversity = isinstance(optimizer, QualityDiversity)
    chosen, fitness = optimizer.best_genes.copy(), float(optimizer.best_fitness)
    if config.vary.conditions and config.vary.validate:
        genes = optimizer.elites().genes if quality_diversity else read_checkpoint(out)["evaluated_population"]
        genes = np.unique(np.vstack([optimizer.best_genes[None, :], genes]), axis=0)
        index, record = validated_choice(genes, fine_config(config), base.inner_for)
        chosen, fitness = genes[index].copy(), record["mean_fitness"]
        extra["validated"] = record
    elif quality_diversity and len(optimizer.elites().genes):
        elites = optimizer.elites()
        judged = evaluate(elites.genes, fine_config(config.without_vary())).fitness
        index = int(np.argmax(np.where(np.isfinite(judged), judged, -np.inf)))
        chosen, fitness = elites.genes[index].copy(), float(elites.fitness[index])
        extra["fine_choice"] = {"candidates": int(len(elites.genes)), "fine_fitness": float(judged[index])}
    extra["fitness"] = fitness
    if coarser(config):
        extra["fine_dt"] = fine_record(chosen, config)
    atomic_write(out / "best.json", lambda p: save_genome(p, chosen, config, extra))
    return chosen, fitness

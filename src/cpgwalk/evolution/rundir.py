"""The run directory (docs/rundir.md): its files written and read back, and the checks and lock that
come before a run writes it.

``config.toml`` (resolved), ``run.json`` (seed, version; written last of a run's start), ``history.csv``
(a row per generation), ``best.json`` (the best genome) and ``checkpoint.npz``, written atomically after
every generation; ``init.npz`` for a run started from given genomes; ``.lock`` while a run writes it.
"""

from __future__ import annotations

import csv
import json
import math
import shutil
import tomllib
from pathlib import Path

import numpy as np

from .._version import __version__
from ..config import Config, check_repertoire, config_from_dict, config_to_dict, config_to_toml, resolve_paths
from ..cpg.genome import FEEDBACK_OFF_BELOW, P_A1, P_A2
from ..errors import ConfigError, RunDirError
from ..files import (
    LOCK_NAME,
    RUN_FILES,
    atomic_write,
    holds_lock,
    in_use_message,
    lock_run_dir,
    read_npz,
    run_in_use,
    write_text,
)
from .optimizer import Optimizer, make_optimizer

HISTORY_FIELDS = ("generation", "best", "best_so_far", "mean", "median", "best_walker", "fraction_fallen",
                  "feedback_off_walkers", "evaluations", "wall_seconds", "coverage", "qd_score", "elites")


QD_FIELDS = ("coverage", "qd_score", "elites")  # the archive's, after the generation (nan for the GA and CMA-ES)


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


def save_genes(path: Path, genes: np.ndarray) -> None:
    """An .npz of genomes (init.npz)."""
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


def save_checkpoint(out: Path, optimizer: Optimizer, history: list[dict[str, float]], seed: int,
                    evaluated: np.ndarray, fitness: np.ndarray) -> None:
    """RUN/checkpoint.npz: the optimizer's state arrays, the history and the last evaluated population."""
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


def load_checkpoint(out: Path, config: Config) -> tuple[Optimizer, list[dict[str, float]], int]:
    """The optimizer restored from RUN/checkpoint.npz, the history so far and the run's seed."""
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


def write_history(out: Path, history: list[dict[str, float]]) -> None:
    """RUN/history.csv (HISTORY_FIELDS), written atomically."""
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


def genome_file(given: str | Path, field: str = "GENOME") -> Path:
    """The genome file `given` names: the file itself, or a run directory's best.json (`field`: how the
    caller's error names it)."""
    path = Path(given)
    if path.is_dir():
        if not (path / "best.json").exists():
            raise ConfigError(f"{field} {str(given)!r} is a folder without best.json: give a genome file or a run "
                              "directory")
        return path / "best.json"
    return path


def load_run_config(run_dir: str | Path, check: bool = True) -> Config:
    """The resolved configuration stored in a run directory. check False: its cpg.repertoire is not read (a
    caller that replaces it, or checks the configuration it builds on this one)."""
    path = Path(run_dir) / "config.toml"
    try:
        cfg = resolve_paths(config_from_dict(tomllib.loads(path.read_text())), run_dir)
    except FileNotFoundError:
        raise RunDirError(f"{run_dir} is not a run directory: no config.toml") from None
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{path} is not valid TOML: {exc}") from None
    if check:
        check_repertoire(cfg)
    return cfg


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
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or not 0 <= seed < 2**63:
        # below 2^63: the checkpoint keeps it in an int64 array, which --resume reads back
        raise ConfigError(f"seed = {seed!r} is invalid: must be a whole number from 0 to 2^63 - 1")


def run_seed(out: Path) -> int:
    """The seed in RUN/run.json (RunDirError if it cannot be read)."""
    try:
        seed = json.loads((out / "run.json").read_text())["seed"]
    except (OSError, KeyError, TypeError, ValueError) as exc:
        raise RunDirError(f"{out / 'run.json'} cannot be read: {exc}") from None
    check_seed(seed)
    return int(seed)


def _entries(out: Path) -> list[Path]:
    """What a run directory holds besides its lock."""
    return [p for p in out.iterdir() if p.name != LOCK_NAME]


STAGE_NAMES = ("stage1", "stage2")


def _is_run_entry(entry: Path) -> bool:
    """Whether `entry` is something a run directory holds (docs/rundir.md): a run file, a stage folder, a
    writer's temporary file, or what cpgwalk's commands write into it by default (`report`'s report/ folder,
    `plot`'s evolution*.png and .pdf)."""
    if entry.name.startswith(".") and entry.name.endswith(".tmp"):
        return True
    if entry.name in (*STAGE_NAMES, "report"):
        return entry.is_dir() and not entry.is_symlink()
    if entry.name.startswith("evolution") and entry.suffix in (".png", ".pdf"):
        return entry.is_file()
    return entry.name in RUN_FILES and entry.is_file()


def _stage_of(out: Path) -> Path | None:
    """The run directory `out` is a stage of (a stageN folder beside a run.json) when another process, or
    none, is running that run, else None: a stage is run by its run alone (`evolution.stages`)."""
    parent = out.resolve().parent
    if out.resolve().name in STAGE_NAMES and (parent / "run.json").is_file() and not holds_lock(parent):
        return parent
    return None


def run_dir_path(out_dir: str | Path) -> Path:
    """The run directory `out_dir` names; an empty name is refused (Path('') would be the working folder)."""
    if not str(out_dir).strip():
        raise RunDirError("--out '' is invalid: give the run directory's path")
    return Path(out_dir)


def check_run_dir(out_dir: str | Path, resume: bool, force: bool) -> Path:
    """Raise RunDirError if the run directory cannot be used as asked (another process is writing it,
    it exists without --resume or --force, ...); touches nothing."""
    out = Path(out_dir)
    if resume and force:
        raise RunDirError("--resume and --force exclude each other: choose one")
    if out.exists() and not out.is_dir():
        raise RunDirError(f"run directory {out} is a file: give a folder")
    whole = _stage_of(out)
    if whole is not None:
        raise RunDirError(f"run directory {out} is a stage of the run {whole}: --force or --resume the whole run "
                          "(--out " + str(whole) + ")")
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
        foreign = [p.name for p in _entries(out) if not _is_run_entry(p)]
        if not (out / "config.toml").exists() and not (out / "checkpoint.npz").exists() or foreign:
            why = f" (it holds {foreign[0]!r}, which no run writes)" if foreign else ""
            raise RunDirError(f"--force refuses to delete {out}: it does not look like a cpgwalk run directory{why}")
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


def write_run_start(out: Path, config: Config, seed: int, initial: np.ndarray | None = None,
                    stages: list[str] | None = None) -> None:
    """A new run's config.toml, init.npz (the genomes it starts from, if any) and run.json, the last:
    a directory with run.json is a whole run's start, which --resume can continue."""
    write_text(out / "config.toml", config_to_toml(config))
    if initial is not None:
        atomic_write(out / "init.npz", lambda p, g=initial: save_genes(p, g))
    record = {"seed": int(seed), "cpgwalk_version": __version__, "preset": config.preset}
    if stages is not None:
        record["stages"] = stages
    write_text(out / "run.json", json.dumps(record, indent=2) + "\n")

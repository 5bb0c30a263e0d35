"""A repertoire of gaits, one a slope, built over a finished run: multi-task MAP-Elites with the slope
as the task (Mouret & Maguire 2020) through pyribs, for the switching controller of docs/model.md eq.
5.13 (docs/howto/robust.md, "A repertoire that switches on the sensed slope").

The tasks are whole-degree slopes (-5..+5 by default). The archive is a pyribs `GridArchive` with one
cell a task, its measure the task's slope. A genome's fitness on a task is the run's own objective (its
configuration without [vary], at the search step evaluation.dt) on that slope, earned as the controller
runs it there: the archive's current elites with the genome as that task's, the run's best the 0 deg
elite and the warm-up (the best walks until a touchdown senses the slope; then the nearest elite). The
archive starts from every genome the run holds (its best, a quality-diversity archive's elites, the last
evaluated population), each evaluated on every task with the best alone beside it. Each iteration a
pyribs `GaussianEmitter` mutates elites (sigma qd.sigma, genes clipped to [0, 1]); a mutant is evaluated
on its parent's task or a neighbouring one (MT-ME's choice of a task near the parent's, in a
one-dimensional task space: the parent is taken to be the elite nearest the mutant in gene space, the
neighbour drawn uniformly from -1, 0, +1 cells) and competes in that task's cell.

The controller is then chosen at the fine step (evaluation.fine_dt) by the slopes it walks (each task
slope with the objective off and the target's posture as limits: no fall, >= WALKED m in
evaluation.duration, the hip never below UPRIGHT_HIP, |theta1| never above UPRIGHT_TILT): starting from
the archive's elites, each task in turn, nearest 0 deg first, keeps its elite, takes one of its
`judge_top` fittest genomes at the search step, or is left out, whichever makes the whole controller walk
the most grounds: the task slopes and the sixteen courses whose slope changes along the way (then the most
metres on them); then, of every band of slopes around 0, the band whose elites are left out (the flat one
walking it alone) where that walks more. A search-step elite may be a lucky one, and an elite that walks
its own slope may make a neighbouring slope or a course fall after a switch: the choice sees both.

With `course_tasks` a task is a course instead of its slope alone: the task's slope entered from a
neighbouring task's at a kink 0.3-0.6 m ahead (drawn each iteration: the phase the gait meets it at), so
that an elite is chosen for being switched into as well as for its own slope.

Then the switches between the kept elites are checked before they are trusted (`cpgwalk.evolution.switches`:
each ordered pair on a ramp from one slope to the other, met at four phases, at the fine step) and the
allowed ones written with them (eq. 5.18 follows them; `check_switches=False` leaves every switch allowed).

Written at the end, atomically: RUN/repertoire.json (`cpgwalk.config.repertoire`) and RUN/config.toml
with cpg.repertoire = "repertoire.json", so that `simulate(best["genes"], load_config(path=RUN /
"config.toml"))` and every command that takes the run directory run the switching controller. The
result depends on the run and these settings alone (the generators seeded from the run's seed, the
evaluations independent of the thread count); a killed build writes nothing, and building again gives
the same file.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..config import Config, Repertoire, config_to_toml, read_repertoire, switching_refused, write_repertoire
from ..cpg.genome import decode, load_genome
from ..errors import ConfigError, RunDirError
from ..evaluation.courses import COURSE_DISTANCE, COURSES, ramp_terrain
from ..evaluation.judge import judge_config, task_config
from ..evaluation.protocol import EvaluationResult
from ..evaluation.simulate import elite_rows, evaluate_switching
from ..files import atomic_write, lock_run_dir, unlock_run_dir
from ..spec.target import WALKED
from .qd import INVALID, load_archive, ribs_library
from .rundir import load_run_config, read_checkpoint, read_history, run_seed
from .switches import SwitchCheck
from .switches import check_switches as check_switch_graph

FILE = "repertoire.json"
MAX_EVALUATIONS = 2_000_000


@dataclass(frozen=True)
class RepertoireBuild:
    """What `build_repertoire` made: the repertoire written, the tasks searched, per task the archive's
    elite's search fitness (nan: empty cell) and whether the elite kept walks its slope at the fine step,
    the evaluations spent, the wall time (s) and the switches' check (None: not checked)."""

    repertoire: Repertoire
    tasks: np.ndarray
    task_fitness: np.ndarray
    walks: np.ndarray
    evaluations: int
    seconds: float
    switches: SwitchCheck | None = None


def run_genomes(run: Path, cfg: Config) -> np.ndarray:
    """Every genome a run directory holds, its best first: best.json, then (for each stage, or the run
    itself) a quality-diversity archive's elites and the last evaluated population; duplicates dropped."""
    parts = [load_genome(run / "best.json", cfg)[None, :]]
    for folder in [run / "stage1", run / "stage2"] if (run / "stage1").is_dir() else [run]:
        if (folder / "archive.npz").exists():
            parts.append(load_archive(folder / "archive.npz")["genes"])
        if (folder / "checkpoint.npz").exists():
            parts.append(read_checkpoint(folder)["evaluated_population"])
    genes = np.concatenate([p for p in parts if p.size and p.shape[1] == cfg.n_genes])
    _, first = np.unique(genes, axis=0, return_index=True)
    return genes[np.sort(first)]


def course_task_config(cfg: Config, slope: float, from_slope: float, ahead: float) -> Config:
    """The search's configuration on a course task: `from_slope` deg from placing, then `slope` deg beyond the
    hip's x at placing + `ahead` m (a kink: `terrain.ramp_x`), so that the task's elite is switched into."""
    on = task_config(cfg, from_slope)
    return on.replace(terrain=ramp_terrain(on.start.hip_x, slope, ahead))


def controllers(elite_sets: list[dict[float, np.ndarray]], slope: float, best: np.ndarray, cfg: Config,
                threads: int | None, allowed: np.ndarray | None = None) -> EvaluationResult:
    """Switching controllers evaluated on `slope` under cfg: each a {slope (deg): genes} set of elites,
    warmed up by `best` (eq. 5.13: the flat elite walks until a touchdown senses the slope), with the
    switches `allowed` ((K, K) bool; None: all)."""
    best_row = decode(best, cfg)[0]
    reps = []
    for elites in elite_sets:
        slopes = sorted(elites)
        reps.append(elite_rows(np.tan(np.radians(slopes)), decode(np.stack([elites[x] for x in slopes]), cfg), cfg,
                               allowed))
    return evaluate_switching(best_row, reps, cfg, threads)


def _evaluate_on_tasks(genes: np.ndarray, task: np.ndarray, tasks: np.ndarray, elites: dict[float, np.ndarray],
                       best: np.ndarray, cfg: Config, threads: int | None,
                       ground: Callable[[int], Config] | None = None) -> np.ndarray:
    """Each genome's fitness on its own task (an index into tasks) as the controller of the elites so far
    with it as that task's elite runs it there (the search step, the run's objective); a task's together.
    ground(k): task k's configuration (None: its slope, `task_config`)."""
    fitness = np.empty(len(genes))
    for k in np.unique(task):
        rows = np.flatnonzero(task == k)
        slope = float(tasks[k])
        on = task_config(cfg, slope) if ground is None else ground(int(k))
        fitness[rows] = controllers([{**elites, slope: genes[i]} for i in rows], slope, best, on, threads).fitness
    return fitness


COURSE_AHEAD = (0.3, 0.6)  # m: a course task's kink this far ahead of placing, drawn each iteration (the phase)


def _course_grounds(cfg: Config, tasks: np.ndarray, rng: np.random.Generator) -> Callable[[int], Config]:
    """One iteration's course tasks: each task's slope entered from a neighbouring task's (drawn, the one
    below or above), at a kink COURSE_AHEAD m ahead (drawn uniformly: the phase the gait meets it at)."""
    n = len(tasks)
    below = rng.random(n) < 0.5
    ahead = rng.uniform(*COURSE_AHEAD, size=n)

    def ground(k: int) -> Config:
        j = (k - 1 if k > 0 else 1) if below[k] else (k + 1 if k < n - 1 else n - 2)
        return course_task_config(cfg, float(tasks[k]), float(tasks[j]), float(ahead[k]))
    return ground


def _current(archive, tasks: np.ndarray, best: np.ndarray) -> dict[float, np.ndarray]:
    """The archive's elites as a controller's set, the run's best the 0 deg one."""
    data = archive.data()
    valid = np.asarray(data["objective"]) > INVALID
    out = {float(tasks[c]): np.asarray(x) for c, x in zip(np.asarray(data["index"])[valid],
                                                          np.asarray(data["solution"])[valid], strict=True)}
    out[0.0] = best
    return out


def _score(results: list[EvaluationResult], needed: list[float], option: int) -> tuple[int, float]:
    """(grounds walked, metres on them) of one option across the per-ground results; a ground is walked
    with no fall and at least its `needed` metres."""
    walked, metres = 0, 0.0
    for r, need in zip(results, needed, strict=True):
        ok = not r.fell[option] and r.fitness[option] >= need
        walked += int(ok)
        metres += float(r.fitness[option]) if ok else 0.0
    return walked, metres


def check_build(slopes: np.ndarray, iterations: int, batch: int, judge_top: int = 8) -> None:
    """The build's settings, checked before anything runs (one-line ConfigError)."""
    if len(slopes) < 2 or np.any(np.diff(slopes) != 1.0) or 0.0 not in slopes or np.abs(slopes).max() > 20:
        raise ConfigError(f"--slopes {slopes.tolist()} is invalid: whole degrees LO..HI in steps of 1, "
                          "including 0, within +-20")
    if iterations < 0 or batch < 1 or iterations * batch > MAX_EVALUATIONS:
        raise ConfigError(f"--iterations {iterations} x --batch {batch} is invalid: iterations >= 0, batch >= 1, "
                          f"at most {MAX_EVALUATIONS} evaluations")
    if not 1 <= judge_top <= 100:
        raise ConfigError(f"--judge-top {judge_top} is invalid: 1 to 100 genomes a task")


def build_repertoire(run: str | Path, slopes: tuple[int, int] = (-5, 5), iterations: int = 100, batch: int = 64,
                     threads: int | None = None, min_span: float | None = None, judge_top: int = 8,
                     courses: bool = True, check_switches: bool = True, course_tasks: bool = False,
                     progress: Callable[[int, int, float], None] | None = None) -> RepertoireBuild:
    """Build RUN's repertoire (the module's docstring) and write it into the run directory.

    slopes: the tasks' lowest and highest slope (whole degrees, 0 between them); iterations, batch: the
    MT-ME iterations after the start and the mutants a iteration; min_span: cpg.slope_min_span (m) for
    the controller's sensing, searched with and written into RUN/config.toml (None: the run's);
    judge_top: the fittest genomes of each task (at the search step) judged at the fine step; courses:
    judge the controller on the sixteen courses too; check_switches: check the switches between the kept
    elites and write the allowed ones (`cpgwalk.evolution.switches`); course_tasks: each task a course that
    enters its slope from a neighbouring task's (`_course_grounds`) instead of its slope alone;
    progress(iteration, iterations, coverage) after each."""
    started = time.perf_counter()
    run = Path(run)
    if not (run / "best.json").exists():
        raise RunDirError(f"{run} is not a finished run directory: no best.json")
    tasks = np.arange(int(slopes[0]), int(slopes[1]) + 1, dtype=np.float64)
    check_build(tasks, iterations, batch, judge_top)
    cfg = load_run_config(run, check=False).replace(cpg={"repertoire": ""})  # built anew: the old one unread
    refused = switching_refused(cfg, f"cpgwalk repertoire {run}")
    if refused is not None:
        raise refused
    generations = cfg.ga.generations + cfg.incremental.generations
    if len(read_history(run)) < generations:
        raise RunDirError(f"{run} has not finished ({len(read_history(run))} of {generations} generations): "
                          "finish it first (cpgwalk evolve --resume)")
    if min_span is not None:
        cfg = cfg.replace(cpg={"slope_min_span": min_span})
    ribs = ribs_library("cpgwalk repertoire")
    lock_run_dir(run)  # held for the whole build: no evolve --force, --resume or second build meanwhile
    try:
        return _search(run, cfg, ribs, tasks, iterations, batch, threads, judge_top, courses, check_switches,
                       course_tasks, progress, started)
    finally:
        unlock_run_dir(run)


def _search(run: Path, cfg: Config, ribs: Any, tasks: np.ndarray, iterations: int, batch: int,
            threads: int | None, judge_top: int, courses: bool, check_switches: bool, course_tasks: bool,
            progress: Callable[[int, int, float], None] | None, started: float) -> RepertoireBuild:
    """`build_repertoire`'s search and its end, the run's lock held."""
    genes = run_genomes(run, cfg)
    best = genes[0]
    seed = run_seed(run)
    streams = np.random.SeedSequence([int(seed), 5, 13]).spawn(4)  # eq. 5.13's repertoire: its own streams
    rng = np.random.Generator(np.random.PCG64(streams[0]))
    course_rng = np.random.Generator(np.random.PCG64(streams[3]))  # course tasks' draws (the others unchanged)

    def ground() -> Callable[[int], Config] | None:
        return _course_grounds(cfg, tasks, course_rng) if course_tasks else None
    n_tasks = len(tasks)
    lo, hi = tasks[0] - 0.5, tasks[-1] + 0.5
    archive = ribs.archives.GridArchive(solution_dim=cfg.n_genes, dims=[n_tasks], ranges=[(lo, hi)],
                                        seed=int(streams[1].generate_state(1, np.uint32)[0]))

    def told(task: np.ndarray, fitness: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """pyribs' objective (a diverged evaluation: INVALID) and measures (the task's slope)."""
        return np.where(np.isfinite(fitness), fitness, INVALID), tasks[task][:, None]

    # the start: every genome of the run on every task, the run's best the flat elite
    start_genes = np.repeat(genes, n_tasks, axis=0)
    start_task = np.tile(np.arange(n_tasks), len(genes))
    fitness = _evaluate_on_tasks(start_genes, start_task, tasks, {0.0: best}, best, cfg, threads, ground())
    objective, measures = told(start_task, fitness)
    archive.add(start_genes, objective, measures)
    evaluations = len(start_genes)
    history = [(start_genes, start_task, fitness)]  # every evaluation: the fine step chooses among them
    emitter = ribs.emitters.GaussianEmitter(archive, sigma=cfg.qd.sigma, bounds=[(0.0, 1.0)] * cfg.n_genes,
                                            batch_size=batch, initial_solutions=genes[:1],
                                            seed=int(streams[2].generate_state(1, np.uint32)[0]))
    for it in range(iterations):
        x = np.clip(np.asarray(emitter.ask(), dtype=np.float64), 0.0, 1.0)
        data = archive.data()
        elite_genes, elite_cells = np.asarray(data["solution"]), np.asarray(data["index"])
        nearest = np.argmin(((x[:, None, :] - elite_genes[None, :, :]) ** 2).sum(axis=2), axis=1)
        task = np.clip(elite_cells[nearest] + rng.integers(-1, 2, size=len(x)), 0, n_tasks - 1)
        fitness = _evaluate_on_tasks(x, task, tasks, _current(archive, tasks, best), best, cfg, threads, ground())
        objective, measures = told(task, fitness)
        emitter.tell(x, objective, measures, archive.add(x, objective, measures))
        history.append((x, task, fitness))
        evaluations += len(x)
        if progress is not None:
            progress(it + 1, iterations, len(archive) / n_tasks)
    return _finish(run, cfg, tasks, best, _current(archive, tasks, best), history, evaluations, iterations, batch,
                   judge_top, courses, check_switches, seed, started, threads, course_tasks)


def _finish(run: Path, cfg: Config, tasks: np.ndarray, best: np.ndarray, elites: dict[float, np.ndarray],
            told: list[tuple[np.ndarray, ...]], evaluations: int, iterations: int, batch: int, judge_top: int,
            courses: bool, check_switches: bool, seed: int, started: float, threads: int | None,
            course_tasks: bool = False) -> RepertoireBuild:
    """The controller chosen at the fine step, by the grounds it walks (the task slopes, and with `courses`
    the sixteen courses): starting from the archive's elites, each task in turn (nearest 0 deg first) keeps
    its elite, takes one of its judge_top fittest genomes at the search step, or is left out, whichever makes
    the whole controller walk the most grounds (then the most metres on them); then the elites of a band of
    slopes around 0 (every band of task slopes a <= 0 <= b) are left out where that walks more, the flat elite
    walking the band alone. The repertoire written into the run directory."""
    genes = np.concatenate([t[0] for t in told])
    task = np.concatenate([t[1] for t in told])
    fitness = np.concatenate([t[2] for t in told])
    # the grounds the controller is judged on: each task's slope, and (courses) the sixteen courses whose
    # slope changes along the way (`cpgwalk.evaluation.courses`), each with the metres that count as walked
    judges = [(judge_config(cfg, x), WALKED) for x in tasks]
    if courses:
        flat = judge_config(cfg, 0.0)
        judges += [(flat.replace(terrain=c.terrain(flat.start.hip_x)), COURSE_DISTANCE) for c in COURSES]
    needed = [need for _, need in judges]
    current = dict(elites)

    def results(options: list[dict[float, np.ndarray]], allowed: np.ndarray | None = None) -> list[EvaluationResult]:
        return [controllers(options, 0.0, best, judge, threads, allowed) for judge, _ in judges]

    for k in sorted(range(len(tasks)), key=lambda i: (abs(tasks[i]), tasks[i])):
        slope = float(tasks[k])
        if slope == 0.0:
            continue
        rows = np.flatnonzero((task == k) & np.isfinite(fitness))
        order = rows[np.argsort(-fitness[rows], kind="stable")]
        _, first = np.unique(genes[order], axis=0, return_index=True)
        alternatives = [genes[i] for i in order[np.sort(first)][:judge_top]]
        without = {x: g for x, g in current.items() if x != slope}
        options = ([current] if slope in current else []) + [{**without, slope: g} for g in alternatives] + [without]
        scored = results(options)
        scores = [_score(scored, needed, i) for i in range(len(options))]
        current = options[max(range(len(options)), key=lambda i: (scores[i], -i))]  # ties: the earlier
    # then bands: the flat elite alone across a band of slopes around 0, the others only outside it (a
    # switch into a specialist where the flat gait walks too can only lose what it walks, as on a course)
    bands = [(a, b) for a in tasks[tasks <= 0] for b in tasks[tasks >= 0]]
    options = [{x: g for x, g in current.items() if x == 0.0 or not a <= x <= b} for a, b in bands]
    scored = results([current, *options])
    scores = [_score(scored, needed, i) for i in range(len(options) + 1)]
    current = [current, *options][max(range(len(options) + 1), key=lambda i: (scores[i], -i))]  # ties: the earlier
    # the switches between the chosen elites checked, and the controller judged as it runs them
    kept = sorted(current)
    switches = check_switch_graph(np.array(kept), np.stack([current[x] for x in kept]), best, cfg, threads=threads) \
        if check_switches else None
    final = results([current], None if switches is None else switches.allowed)
    walks = np.array([not r.fell[0] and r.fitness[0] >= WALKED for r in final[:len(tasks)]])
    distance = np.array([r.fitness[0] for r in final[:len(tasks)]])
    courses_walked = [bool(not r.fell[0] and r.fitness[0] >= COURSE_DISTANCE) for r in final[len(tasks):]]
    cell_fitness = np.full(len(tasks), np.nan)
    for k, x in enumerate(tasks):
        rows = np.flatnonzero((task == k) & np.isfinite(fitness))
        if float(x) in current and rows.size:
            same = rows[np.all(genes[rows] == current[float(x)], axis=1)]
            cell_fitness[k] = fitness[same].max() if same.size else np.nan
    keep = np.isin(tasks, kept)
    cell_genes = np.stack([current[float(x)] if float(x) in current else np.full(cfg.n_genes, np.nan) for x in tasks])
    record = {"run_seed": int(seed), "tasks_deg": tasks.tolist(), "iterations": int(iterations), "batch": int(batch),
              "sigma": cfg.qd.sigma, "evaluations": int(evaluations), "search_dt": cfg.evaluation.dt,
              "judge_dt": cfg.evaluation.fine_dt, "judge_top": int(judge_top),
              "tasks": "courses entering each slope from a neighbouring one" if course_tasks else "slopes",
              "slope_min_span": cfg.cpg.slope_min_span,
              "task_fitness": [None if not np.isfinite(f) else float(f) for f in cell_fitness],
              "fine_distance": [None if not np.isfinite(d) else float(d) for d in distance],
              "walks": walks.tolist(), "zero_is_run_best": True,
              "chosen_by": "the slopes " + ("and courses " if courses else "") + "the whole controller walks at the "
                           "fine step",
              "courses": {c.name: w for c, w in zip(COURSES, courses_walked, strict=False)} if courses else None}
    if switches is not None:
        record["switch_check"] = switches.record()
    repertoire = Repertoire(tasks[keep], cell_genes[keep], cell_fitness[keep], record,
                            None if switches is None else switches.allowed)
    write_built(run, cfg, repertoire)
    return RepertoireBuild(repertoire, tasks, cell_fitness, walks, evaluations, time.perf_counter() - started, switches)


def write_built(run: Path, cfg: Config, repertoire: Repertoire) -> None:
    """RUN/repertoire.json and RUN/config.toml naming it (with the sensing it was built with), written
    atomically together: a failure leaves both as they were."""
    sensing = {"repertoire": FILE, "slope_min_span": cfg.cpg.slope_min_span}  # relative: the run's own
    text = config_to_toml(load_run_config(run, check=False).replace(cpg=sensing))
    old = (run / FILE).read_bytes() if (run / FILE).is_file() else None
    write_repertoire(run / FILE, repertoire)
    try:
        atomic_write(run / "config.toml", lambda p: p.write_text(text))
    except BaseException:  # config.toml unchanged (a full disk, a kill): the controller file as it was too
        if old is None:
            (run / FILE).unlink(missing_ok=True)
        else:
            atomic_write(run / FILE, lambda p: p.write_bytes(old))
        raise


def recheck_switches(run: str | Path, threads: int | None = None) -> SwitchCheck:
    """Check the switches of RUN's repertoire again (`cpgwalk repertoire RUN --check-switches`) and write the
    allowed ones into RUN/repertoire.json; the elites are left as they are."""
    run = Path(run)
    cfg = load_run_config(run, check=False)
    repertoire = read_repertoire(cfg)
    if repertoire is None:
        raise RunDirError(f"{run} has no repertoire: build it first (cpgwalk repertoire {run})")
    best = load_genome(run / "best.json", cfg)
    lock_run_dir(run)
    try:
        switches = check_switch_graph(repertoire.slopes_deg, repertoire.genes, best, cfg, threads=threads)
        record = {**repertoire.record, "switch_check": switches.record()}
        write_repertoire(run / FILE, dataclasses.replace(repertoire, record=record, allowed=switches.allowed))
    finally:
        unlock_run_dir(run)
    return switches

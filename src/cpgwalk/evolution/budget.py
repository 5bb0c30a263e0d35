"""What a run will cost, estimated before it starts: refuse what cannot fit, tell what will be long.

The memory figure is per individual of the population, measured on this package's GA run
(genes of the population and of the next one, decoded parameters, connection weights,
results, the re-use table of the previous generation, the checkpoint's copy), rounded up;
the time figure assumes every individual walks its whole evaluation (a fall ends one early,
so real runs are faster, most of all in the first generations).
"""

from __future__ import annotations

import os
from dataclasses import dataclass

from ..config import Config, check_scorable
from ..errors import ConfigError
from .select import battery_size

# a run whose upper bound is longer than this cannot be meant to finish (days on the threads it is given)
MAX_RUN_DAYS = 365
BYTES_PER_INDIVIDUAL = 4096  # measured 1.7 kB (tracemalloc peak of a GA run, per individual), doubled for headroom
NS_PER_INDIVIDUAL_STEP = 20.0  # the lane kernel on one thread of a 2-core AVX-512 VM (benchmarks/bench.py)


@dataclass(frozen=True)
class RunEstimate:
    """Steps (individual-steps, warm-up included) and bytes of a run, and a time bound."""

    steps_per_generation: float
    generations: int
    bytes: float
    threads: int
    validation_steps: float = 0.0  # [select]'s battery after the last generation, at the fine step

    @property
    def seconds_per_generation(self) -> float:
        """Upper bound (every individual walks the whole evaluation), seconds."""
        return self.steps_per_generation * NS_PER_INDIVIDUAL_STEP * 1e-9 / self.threads

    @property
    def validation_seconds(self) -> float:
        """Upper bound of the battery's time, seconds."""
        return self.validation_steps * NS_PER_INDIVIDUAL_STEP * 1e-9 / self.threads

    @property
    def seconds(self) -> float:
        return self.seconds_per_generation * self.generations + self.validation_seconds


def available_memory() -> int | None:
    """Bytes of memory available to a new allocation (Linux MemAvailable, else physical), or None."""
    try:
        with open("/proc/meminfo") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except OSError:
        pass
    try:
        return os.sysconf("SC_PHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (ValueError, OSError, AttributeError):
        return None


def estimate_run(cfg: Config, threads: int) -> RunEstimate:
    """The run's work; for a run of two stages (incremental.generations) both, [vary] in the second only
    (steps_per_generation then their mean over all generations)."""
    ev = cfg.evaluation
    one = cfg.ga.population * (round(cfg.cpg.warmup / ev.dt) + round(ev.duration / ev.dt))
    # each terrain and push of the objective, and each condition set of [vary], is a whole evaluation of the
    # population
    terrains = max(1, len(cfg.objective.slopes)) * max(1, len(cfg.objective.pushes))
    conditions = max(1, cfg.vary.conditions)
    g1, g2 = cfg.ga.generations, cfg.incremental.generations
    if g2:
        second = terrains if cfg.incremental.objective_pushes else max(1, len(cfg.objective.slopes))
        total = one * (terrains * g1 + second * conditions * g2)
    else:
        total = terrains * conditions * one * g1
    validation = 0.0
    if cfg.vary.conditions and cfg.select.battery != "none":
        # every candidate (the last population; with select.candidates = run also the first stage's, at most as
        # many again) under every condition set of the battery, at the fine step
        fine = cfg.evaluation.fine_dt
        candidates = cfg.ga.population * (2 if cfg.select.candidates == "run" else 1)
        validation = float(candidates * battery_size(cfg)
                           * (round(cfg.cpg.warmup / fine) + round(ev.duration / fine)))
    return RunEstimate(float(total / (g1 + g2)), g1 + g2, float(cfg.ga.population * BYTES_PER_INDIVIDUAL),
                       max(1, int(threads)), validation)


def check_run_fits(cfg: Config, threads: int) -> RunEstimate:
    """The run's estimate; ConfigError in one line when its memory exceeds what this machine has, or its
    evaluations leave nothing to score (`config.check_scorable`)."""
    check_scorable(cfg)
    est = estimate_run(cfg, threads)
    free = available_memory()
    if free is not None and est.bytes > free:
        raise ConfigError(f"ga.population = {cfg.ga.population} needs about {est.bytes / 1e9:.3g} GB of memory "
                          f"({BYTES_PER_INDIVIDUAL / 1e3:.1f} kB per individual); this machine has "
                          f"{free / 1e9:.3g} GB available")
    days = est.seconds / 86400
    if days > MAX_RUN_DAYS:
        what = (f"select.battery = {cfg.select.battery!r} (the battery of {battery_size(cfg)} condition sets for "
                f"{cfg.ga.population} candidates at the fine step)" if est.validation_seconds > est.seconds / 2
                else
                f"ga.population = {cfg.ga.population} x {est.generations} generations")
        raise ConfigError(f"{what} is invalid: the run would take up to {days:.3g} days on {est.threads} "
                          f"thread{'s' if est.threads > 1 else ''}; at most {MAX_RUN_DAYS} days")
    return est


def describe(est: RunEstimate) -> str:
    """One line for the user: the work and its upper time bound."""
    battery = f" and a battery of {est.validation_steps:.3g}" if est.validation_steps else ""
    return (f"{est.generations} generations of {est.steps_per_generation:.3g} individual-steps each{battery}; at most "
            f"{_duration(est.seconds)} on {est.threads} thread{'s' if est.threads > 1 else ''} "
            f"(~{NS_PER_INDIVIDUAL_STEP:.0f} ns per step, less when individuals fall)")


def _duration(seconds: float) -> str:
    if seconds < 120:
        return f"{seconds:.0f} s"
    if seconds < 7200:
        return f"{seconds / 60:.0f} min"
    if seconds < 2 * 86400:
        return f"{seconds / 3600:.1f} h"
    return f"{seconds / 86400:.1f} days"

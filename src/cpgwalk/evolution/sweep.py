"""Many independent runs (seeds x presets x grid values) as Ray tasks, each in its own run
directory; finished runs are skipped and interrupted ones resumed.

A sweep file (TOML)::

    out = "runs/sweep"            # root of the run directories
    seeds = [0, 1, 2]
    presets = ["paper", "original"]
    threads = 1                   # evaluation threads per run (one CPU per Ray task)

    [set]                         # overrides for every run (section.key = value)
    "ga.generations" = 10

    [grid]                        # every combination of these values
    "terrain.slope" = [-2.0, 0.0, 2.0]
"""

from __future__ import annotations

import itertools
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..config import PRESETS, Config, load_config
from ..errors import ConfigError
from ..extras import require
from ..files import read_toml


@dataclass(frozen=True)
class SweepRun:
    name: str
    config: Config
    seed: int
    out_dir: Path


def _slug(text: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.=+-]", "_", text)


def load_sweep(path: str | Path) -> tuple[list[SweepRun], int]:
    """The runs of a sweep file, each configuration checked; and the threads per run."""
    p = Path(path)
    data = read_toml(p, "sweep")
    allowed = {"out", "seeds", "presets", "threads", "set", "grid"}
    unknown = sorted(set(data) - allowed)
    if unknown:
        raise ConfigError(f"sweep file {p}: unknown key {unknown[0]!r} (keys: {', '.join(sorted(allowed))})")
    seeds = data.get("seeds", [0])
    if not isinstance(seeds, list) or not seeds or not all(isinstance(s, int) and s >= 0 for s in seeds):
        raise ConfigError(f"sweep file {p}: seeds = {seeds!r} is invalid: a list of whole numbers >= 0")
    presets = data.get("presets", ["paper"])
    if not isinstance(presets, list) or not presets or any(pr not in PRESETS for pr in presets):
        raise ConfigError(f"sweep file {p}: presets = {presets!r} is invalid: a list from {', '.join(PRESETS)}")
    base: dict[str, Any] = dict(data.get("set", {}))
    grid: dict[str, list[Any]] = data.get("grid", {})
    for key, values in grid.items():
        if not isinstance(values, list) or not values:
            raise ConfigError(f"sweep file {p}: grid.{key} = {values!r} is invalid: a non-empty list of values")
    threads = data.get("threads", 1)
    if not isinstance(threads, int) or threads < 1:
        raise ConfigError(f"sweep file {p}: threads = {threads!r} is invalid: a whole number >= 1")
    root = Path(data.get("out", "runs/sweep"))
    runs = []
    keys = list(grid)
    for preset in presets:
        for combo in itertools.product(*(grid[k] for k in keys)):
            overrides = {**base, **dict(zip(keys, combo, strict=True))}
            cfg = load_config(preset=preset, overrides=overrides)
            label = "-".join([preset] + [f"{k.split('.')[-1]}={v}" for k, v in zip(keys, combo, strict=True)])
            for seed in seeds:
                name = _slug(f"{label}-seed{seed}")
                runs.append(SweepRun(name, cfg, seed, root / name))
    return runs, threads


def run_state(run: SweepRun) -> str:
    """'done', 'partial' (a checkpoint to resume) or 'new'."""
    history = run.out_dir / "history.csv"
    if (run.out_dir / "checkpoint.npz").exists() and history.exists():
        rows = len(history.read_text().splitlines()) - 1
        return "done" if rows >= run.config.ga.generations else "partial"
    return "new"


def _execute(config: Config, seed: int, out_dir: str, threads: int) -> tuple[str, float]:
    """One run on a Ray worker: new, or resumed from its checkpoint."""
    from .run import evolve
    run = SweepRun(Path(out_dir).name, config, seed, Path(out_dir))
    state = run_state(run)
    if state == "partial":
        result = evolve(None, seed, out_dir, resume=True, threads=threads)
    else:
        result = evolve(config, seed, out_dir, force=True, threads=threads)
    return out_dir, result.best_fitness


def sweep(path: str | Path, address: str | None = None, on_update=None) -> dict[str, Any]:
    """Run every pending run of a sweep file as a Ray task (one CPU each); returns a summary.

    on_update(done, total, latest_name) is called as runs finish.
    """
    from ..evaluation.ray import connect
    runs, threads = load_sweep(path)
    pending = [r for r in runs if run_state(r) != "done"]
    skipped = len(runs) - len(pending)
    ray = require("ray", "cpgwalk sweep")
    started = connect(address)
    try:
        task = ray.remote(num_cpus=threads, max_retries=3)(_execute)
        refs = {task.remote(r.config, r.seed, str(r.out_dir), threads): r for r in pending}
        best: dict[str, float] = {}
        done = skipped
        if on_update is not None:
            on_update(done, len(runs), None)
        while refs:
            ready, _ = ray.wait(list(refs), num_returns=1)
            for ref in ready:
                run = refs.pop(ref)
                _, fitness = ray.get(ref)
                best[run.name] = fitness
                done += 1
                if on_update is not None:
                    on_update(done, len(runs), run.name)
    finally:
        if started:
            ray.shutdown()
    return {"runs": len(runs), "skipped": skipped, "ran": len(pending), "best": best}

"""A quality-diversity run's archive as a result: its elites listed, measured, filtered, exported.

Every elite of RUN_DIR/archive.npz is a row: its cell, its fitness (under the run's objective) and
its six gait descriptors. `measure_elites` adds what the elite does on flat ground with the
objective off (as `cpgwalk analyze` measures it): fell, distance, median stance slip, lowest hip,
largest |theta1|, upright, and whether it is a real walker (`REAL_WALKER`); with slopes, how many
of -5..+5 deg it walks. `parse_where` and `select` filter rows by a small expression language.
A real walker by that test need not step: a crouched shuffle that keeps both feet down may pass it
(`steps` tells).
"""

from __future__ import annotations

import math
import operator
import re
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..config import Config
from ..errors import ConfigError, RunDirError
from ..spec.descriptors import DESCRIPTORS
from ..spec.target import UPRIGHT_HIP, UPRIGHT_TILT
from .gait import RECORD_INTERVAL, measure
from .stats import slope_sweep

# the real-walker test of the robust-walking target (docs/howto/qd.md): no fall in 10 s on flat ground,
# at least this far, median stance slip below this, and upright (hip and theta1 within gait.UPRIGHT_*)
REAL_WALKER_DISTANCE = 1.0   # m
REAL_WALKER_SLIP = 0.01      # m
SLOPES = tuple(range(-5, 6))  # deg

MEASURED = ("fell", "distance", "steps", "slip", "hip_min", "tilt", "upright", "walker")
OPERATORS = {"<=": operator.le, ">=": operator.ge, "!=": operator.ne, "<": operator.lt, ">": operator.gt,
             "=": operator.eq}
_CONDITION = re.compile(r"^([a-z_0-9]+)(<=|>=|!=|<|>|=)(.+)$")


def archive_rows(archive: dict[str, np.ndarray]) -> list[dict[str, Any]]:
    """One row per elite: index (in the archive's cell order), cell, fitness and the gait descriptors."""
    rows = []
    names = [str(n) for n in archive["gait_names"]]
    for i in range(len(archive["fitness"])):
        row: dict[str, Any] = {"elite": i, "cell": int(archive["cells"][i]), "fitness": float(archive["fitness"][i])}
        row.update({name: float(v) for name, v in zip(names, archive["gait"][i], strict=True)})
        rows.append(row)
    return rows


def flat_config(config: Config) -> Config:
    """The run's body and ground on flat terrain with the objective off, at the fine step
    (evaluation.fine_dt): where an elite is measured."""
    from ..evaluation.judge import fine_config
    return fine_config(config.without_objective().replace(terrain={"slope": 0.0}))


def measure_elite(genes: np.ndarray, config: Config, slopes: bool = False) -> dict[str, Any]:
    """What one elite does on flat ground with the objective off (and on the slopes, if asked)."""
    from ..evaluation.simulate import record_interval, simulate
    flat = flat_config(config)
    r = simulate(genes, flat, record_every=record_interval(flat, RECORD_INTERVAL))
    a = measure(r.data, flat, r.fell, r.t_end)
    tilt = max(abs(a.theta1_min), abs(a.theta1_max))
    out: dict[str, Any] = {"fell": a.fell, "distance": a.distance, "steps": a.steps, "slip": a.slip_median,
                           "hip_min": a.hip_height_min, "tilt": tilt, "upright": a.upright}
    out["walker"] = is_real_walker(out)
    if slopes:
        out["slopes"] = slopes_walked(genes, config)
    return out


def slopes_walked(genes: np.ndarray, config: Config) -> int:
    """How many of SLOPES the genome walks on the run's body and ground with the objective off
    (`stats.slope_sweep`'s criterion)."""
    return sum(row["walked"] for row in slope_sweep(genes, flat_config(config), list(SLOPES)))


def is_real_walker(m: dict[str, Any]) -> bool:
    """No fall, >= REAL_WALKER_DISTANCE, median stance slip < REAL_WALKER_SLIP, hip never below
    UPRIGHT_HIP and |theta1| never above UPRIGHT_TILT."""
    slip = m["slip"]
    return (not m["fell"] and m["distance"] >= REAL_WALKER_DISTANCE and slip == slip and slip < REAL_WALKER_SLIP
            and m["hip_min"] >= UPRIGHT_HIP and m["tilt"] <= UPRIGHT_TILT)


def measure_elites(rows: list[dict[str, Any]], genes: np.ndarray, config: Config, slopes: bool = False,
                   threads: int | None = None) -> list[dict[str, Any]]:
    """The rows with `measure_elite`'s columns added (elites simulated in parallel)."""
    from ..evaluation.simulate import parallel_map
    measured = parallel_map(lambda i: measure_elite(genes[rows[i]["elite"]], config, slopes), range(len(rows)),
                            threads)
    return [{**row, **m} for row, m in zip(rows, measured, strict=True)]


BOOLEAN = ("fell", "upright", "walker")  # the yes/no fields; every other field is a number


def parse_where(text: str, fields: Sequence[str]) -> list[tuple[str, str, Any]]:
    """Conditions like ``"slip<0.01 hip_min>=0.12 fell=no"``: NAME OP VALUE separated by spaces, OP one
    of < <= > >= = !=, VALUE a number (not nan) for a number field or yes/no for a yes/no field (BOOLEAN).
    Raises ConfigError naming the bad part."""
    out = []
    for part in text.split():
        m = _CONDITION.match(part)
        if not m:
            raise ConfigError(f"--where condition {part!r} is invalid: expected NAME OP VALUE with OP one of "
                              "< <= > >= = !=, e.g. slip<0.01")
        name, op, raw = m.groups()
        if name not in fields:
            raise ConfigError(f"--where field {name!r} is invalid: allowed: {', '.join(fields)}")
        if raw[0] in "<>=!":
            raise ConfigError(f"--where operator {op + raw[0]!r} in {part!r} is invalid: allowed: < <= > >= = !=")
        if name in BOOLEAN:
            if raw not in ("yes", "no", "true", "false"):
                raise ConfigError(f"--where value {raw!r} in {part!r} is invalid: {name} is yes or no")
            if op not in ("=", "!="):
                raise ConfigError(f"--where condition {part!r} is invalid: yes/no take = or !=")
            value: Any = raw in ("yes", "true")
        else:
            try:
                value = float(raw)
            except ValueError:
                raise ConfigError(f"--where value {raw!r} in {part!r} is invalid: {name} is a number") from None
            if math.isnan(value):
                raise ConfigError(f"--where value {raw!r} in {part!r} is invalid: a number, not nan")
        out.append((name, op, value))
    return out


def select(rows: list[dict[str, Any]], conditions: list[tuple[str, str, Any]]) -> list[dict[str, Any]]:
    """The rows meeting every condition (a nan value meets none)."""
    def ok(row: dict[str, Any]) -> bool:
        for name, op, value in conditions:
            v = row[name]
            if isinstance(v, float) and math.isnan(v):
                return False
            if not OPERATORS[op](v, value):
                return False
        return True
    return [row for row in rows if ok(row)]


def cell_grid(archive: dict[str, np.ndarray], values: np.ndarray) -> np.ndarray:
    """`values` (one per elite) on the archive's grid (bins of the first two axes; a third axis is
    reduced by the maximum, a single axis is one row); empty cells nan."""
    bins = [int(b) for b in archive["bins"]]
    grid = np.full(bins, np.nan)
    index = np.unravel_index(archive["cells"].astype(np.int64), bins)
    grid[index] = values  # one elite a cell
    if grid.ndim == 3:
        grid = np.fmax.reduce(grid, axis=2)  # the best over the third axis (nan where all are empty)
    if grid.ndim == 1:
        grid = grid[:, None]
    return grid


def run_archive(run_dir: str | Path) -> dict[str, np.ndarray]:
    """RUN_DIR/archive.npz, checked; one-line errors for a missing folder, a run of two stages (whose
    archive is its first stage's) and a run that is not quality diversity."""
    from ..evolution.qd import load_archive
    run = Path(run_dir)
    path = run / "archive.npz"
    if not run.is_dir():
        raise RunDirError(f"run directory {str(run)!r} does not exist" if not run.exists() else
                          f"{str(run)!r} is not a run directory: it is a file")
    if not path.exists():
        if (run / "stage1" / "archive.npz").exists():
            raise RunDirError(f"{run} is a run of two stages: its archive is its first stage's, "
                              f"cpgwalk archive {run / 'stage1'}")
        if not (run / "config.toml").exists():
            raise RunDirError(f"{run} has no archive.npz: it is not a run directory (no config.toml)")
        raise RunDirError(f"{run} has no archive.npz: it is not a quality-diversity run "
                          "(ga.optimizer = map-elites or cma-me)")
    return load_archive(path)


@dataclass
class ArchiveQuery:
    """The rows of an archive query (`query`), the columns they can have and whether they were measured."""

    rows: list[dict[str, Any]]
    fields: tuple[str, ...]
    measured: bool
    conditions: list[tuple[str, str, Any]]


def query(archive: dict[str, np.ndarray], config: Config, where: str | None = None, sort: str = "fitness",
          top: int | None = None, measure: bool = False, slopes: bool = False) -> ArchiveQuery:
    """The elites of `archive` (a run's, read by `run_archive`) as rows: filtered by `where` (`parse_where`'s
    language; the conditions on the stored columns first, the measured ones after measuring), measured on flat
    ground at the fine step when asked or needed (`measure_elites`; `slopes` adds the slopes walked), sorted
    by `sort`, largest first (nan last, then the archive's order), at most `top`. ConfigError for a bad
    request."""
    if top is not None and top < 1:
        raise ConfigError(f"--top {top} is invalid: must be >= 1")
    plain = ("elite", "cell", "fitness", *DESCRIPTORS)
    fields = (*plain, *MEASURED, "slopes")
    conditions = parse_where(where, fields) if where else []
    if sort not in fields:
        raise ConfigError(f"--sort {sort!r} is invalid: allowed: {', '.join(fields)}")
    needs = {name for name, _, _ in conditions} | {sort}
    measure = measure or slopes or bool(needs & set(MEASURED))
    if "slopes" in needs and not slopes:
        raise ConfigError("--where/--sort on slopes needs --analyze")
    rows = select(archive_rows(archive), [c for c in conditions if c[0] in plain])  # the cheap conditions first
    if measure:
        rows = select(measure_elites(rows, archive["genes"], config, slopes=False),
                      [c for c in conditions if c[0] in MEASURED])
    if slopes:
        for row in rows:
            row["slopes"] = slopes_walked(archive["genes"][row["elite"]], config)
        rows = select(rows, [c for c in conditions if c[0] == "slopes"])
    rows.sort(key=lambda r: (-r[sort] if r[sort] == r[sort] else math.inf, r["elite"]))
    return ArchiveQuery(rows[:top] if top else rows, fields, measure, conditions)


def check_export_dir(out: Path) -> None:
    """An export folder must be new or empty (ConfigError otherwise, naming what it is)."""
    if out.exists() and (not out.is_dir() or any(out.iterdir())):
        what = "a file" if not out.is_dir() else (
            "a run directory" if (out / "run.json").exists() or (out / "history.csv").exists() else "not empty")
        raise ConfigError(f"--export {str(out)!r} is invalid: it is {what}; give a new or empty folder")


def export_elites(out: Path, rows: list[dict[str, Any]], archive: dict[str, np.ndarray], config: Config,
                  run_dir: Path) -> None:
    """The rows' elites as genome files (out/elite-CELL.json) and the run's config.toml, in a new folder
    `out`, all or nothing (`files.atomic_folder`)."""
    from ..config import config_to_toml
    from ..cpg.genome import save_genome
    from ..files import atomic_folder
    check_export_dir(out)

    def fill(folder: Path) -> None:
        (folder / "config.toml").write_text(config_to_toml(config))
        for row in rows:
            extra = {"fitness": row["fitness"], "cell": row["cell"], "run": str(run_dir),
                     "descriptors": {k: row[k] if row[k] == row[k] else None for k in map(str, archive["gait_names"])}}
            save_genome(folder / f"elite-{row['cell']}.json", archive["genes"][row["elite"]], config, extra)
    atomic_folder(out, fill)

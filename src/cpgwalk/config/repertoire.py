"""A repertoire's file (`cpg.repertoire`): the elites of a switching controller, one a slope
(docs/model.md eq. 5.13; built by `cpgwalk repertoire`, docs/howto/robust.md).

The file is JSON (no code is read): ``{"format": "cpgwalk-repertoire/1", "slopes_deg": [...],
"genes": [[...], ...], "fitness": [...], "record": {...}}``, one elite per slope, its genes in the
configuration's gene layout, and optionally ``"switches": [[0 or 1, ...], ...]``, the K x K switches
i -> j that were checked and allowed (`cpgwalk.evolution.switches`; eq. 5.18). A relative
``cpg.repertoire`` in a TOML file is relative to that file's folder (`resolve_paths`), so a run
directory's config.toml names its own ``repertoire.json``.
"""

from __future__ import annotations

import functools
import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ..errors import ConfigError
from ..spec.genes import SENSED_LAYOUTS

if TYPE_CHECKING:
    from .resolve import Config

FORMAT = "cpgwalk-repertoire/1"
MAX_ELITES = 64
KEY = "cpg.repertoire"
# the largest file read (bytes): 64 elites of 50 genes written by `write_repertoire` take ~60 kB, and the
# record with its courses a few kB more
MAX_BYTES = 4 * 1024 * 1024


@dataclass(frozen=True)
class Repertoire:
    """The elites: slopes_deg (K,) in degrees, distinct and ascending; genes (K, n_genes) in [0, 1];
    fitness (K,) each elite's fitness on its slope where it was searched; record: how it was made."""

    slopes_deg: np.ndarray
    genes: np.ndarray
    fitness: np.ndarray
    record: dict[str, Any] = field(default_factory=dict)
    allowed: np.ndarray | None = None  # (K, K) bool: switch i -> j checked and allowed; None: never checked

    @property
    def gradients(self) -> np.ndarray:
        """tan(slope) of each elite: what the sensed gradient (eq. 5.10) is compared with."""
        return np.tan(np.radians(self.slopes_deg))


def resolve_paths(cfg: Config, folder: str | Path) -> Config:
    """`cfg` with a relative cpg.repertoire made relative to `folder` (the folder of the file that named it)."""
    name = cfg.cpg.repertoire
    if not name or Path(name).is_absolute():
        return cfg
    return cfg.replace(cpg={"repertoire": str((Path(folder) / name).resolve())})


def _bad(path: str, why: str) -> ConfigError:
    return ConfigError(f"{KEY} = {path!r} is invalid: {why}")


def _numbers(value: Any) -> bool:
    """Whether a JSON value is a list (of lists) of numbers only (no strings, no true/false, no null)."""
    if isinstance(value, list):
        return all(_numbers(v) for v in value)
    return isinstance(value, int | float) and not isinstance(value, bool)


def switching_refused(cfg: Config, what: str) -> ConfigError | None:
    """Why `cfg` cannot run a switching controller (`what` names the request), or None: genome.body (the
    controller changes the CPG, not the body) and the layouts that schedule their own gains on the sensed
    slope. One check for cpg.repertoire and `cpgwalk repertoire`."""
    if cfg.genome.body:
        return ConfigError(f"{what} is invalid with genome.body = true: a switching controller changes the CPG, "
                           "not the body it walks with")
    if cfg.genome.layout in SENSED_LAYOUTS:
        return ConfigError(f"{what} is invalid with genome.layout = {cfg.genome.layout!r}: the controller switches "
                           "between gaits of fixed gains, and that layout schedules its own")
    return None


@functools.lru_cache(maxsize=16)
def _parsed(path: str, mtime_ns: int, size: int) -> Any:
    """The JSON of a repertoire file, parsed once per version of it (its path, modification time and size):
    `simulate`, `continue_from` and every evaluation read the configuration's repertoire. Callers must not
    change what it returns."""
    return json.loads(Path(path).read_text())


def read_repertoire(cfg: Config) -> Repertoire | None:
    """The configuration's repertoire, checked against its gene layout (None when cpg.repertoire is
    empty); ConfigError naming cpg.repertoire and what is wrong otherwise."""
    path = cfg.cpg.repertoire
    if not path:
        return None
    try:
        p = Path(path)
        if p.exists() and not p.is_file():
            raise _bad(path, "not a regular file")
        stat = p.stat()
        if stat.st_size > MAX_BYTES:
            raise _bad(path, f"the file has {stat.st_size} bytes, more than a repertoire's {MAX_BYTES}")
        data = _parsed(str(p.resolve()), stat.st_mtime_ns, stat.st_size)
    except FileNotFoundError:
        raise _bad(path, "no such file (cpgwalk repertoire RUN_DIR builds it again; --set cpg.repertoire='' "
                         "runs without it)") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise _bad(path, f"it cannot be read ({exc})") from None
    except json.JSONDecodeError as exc:
        raise _bad(path, f"it is not JSON ({exc})") from None
    if not isinstance(data, dict) or data.get("format") != FORMAT:
        raise _bad(path, f"not a repertoire file (expected \"format\": \"{FORMAT}\")")
    for name in ("slopes_deg", "genes"):
        if not _numbers(data.get(name)):
            raise _bad(path, f"{name} must be a list of numbers (no strings, true/false or null)")
    try:
        slopes = np.array(data["slopes_deg"], dtype=np.float64)
        genes = np.array(data["genes"], dtype=np.float64)
        fitness = np.array(data.get("fitness", [math.nan] * len(slopes)), dtype=np.float64)
    except (KeyError, TypeError, ValueError) as exc:
        raise _bad(path, f"slopes_deg, genes and fitness must be lists of numbers ({exc})") from None
    k = len(slopes)
    if slopes.ndim != 1 or not 1 <= k <= MAX_ELITES:
        raise _bad(path, f"slopes_deg must list 1 to {MAX_ELITES} slopes, got shape {slopes.shape}")
    if genes.shape != (k, cfg.n_genes):
        raise _bad(path, f"genes has shape {genes.shape}: expected ({k}, {cfg.n_genes}), one genome of the "
                         f"{cfg.genome.layout} layout a slope")
    if fitness.shape != (k,):
        raise _bad(path, f"fitness has shape {fitness.shape}: expected ({k},)")
    if not np.all(np.isfinite(slopes)) or np.any(np.abs(slopes) >= 45.0) or np.any(np.diff(slopes) <= 0):
        raise _bad(path, f"slopes_deg {slopes.tolist()} must be finite, within +-45 deg and strictly ascending")
    if not np.all(np.isfinite(genes)) or genes.min() < 0.0 or genes.max() > 1.0:
        raise _bad(path, "every gene must be a number in [0, 1]")
    record = data.get("record", {})
    allowed = None
    if data.get("switches") is not None:
        switches = data["switches"]
        if not _numbers(switches) or np.array(switches).shape != (k, k) or \
                not np.isin(np.array(switches, dtype=np.float64), (0.0, 1.0)).all():
            raise _bad(path, f"switches must be a {k} x {k} list of 0 and 1 (switch i -> j allowed), one row an elite")
        allowed = np.array(switches, dtype=np.float64) == 1.0
    return Repertoire(slopes, genes, fitness, record if isinstance(record, dict) else {}, allowed)


def first_hops(allowed: np.ndarray | None, k: int) -> np.ndarray:
    """(K, K) elite indices: from elite i towards the wanted elite j, the first elite of the shortest chain of
    allowed switches i -> ... -> j (eq. 5.18; of chains as short, the one through the lowest indices), i where
    no chain leads to j, j itself where every switch is allowed (allowed None) or i -> j is."""
    if allowed is None:
        return np.tile(np.arange(k, dtype=np.float64), (k, 1))
    hops = np.empty((k, k))
    for i in range(k):
        first = np.full(k, -1)  # breadth first from i: each elite's first hop on a shortest chain
        first[i] = i
        frontier = [i]
        while frontier:
            nxt = []
            for a in frontier:
                for b in np.flatnonzero(allowed[a]):
                    if first[b] < 0:
                        first[b] = b if a == i else first[a]
                        nxt.append(int(b))
            frontier = sorted(nxt)
        hops[i] = np.where(first < 0, i, first)
    return hops


def check_repertoire(cfg: Config) -> None:
    """The repertoire a configuration names, read and checked up front (one-line ConfigError)."""
    if not cfg.cpg.repertoire:
        return
    refused = switching_refused(cfg, f"{KEY} = {cfg.cpg.repertoire!r}")
    if refused is not None:
        raise refused
    read_repertoire(cfg)


def write_repertoire(path: str | Path, repertoire: Repertoire) -> None:
    """The repertoire as its JSON file at `path` (written atomically)."""
    from ..files import atomic_write
    data = {"format": FORMAT, "slopes_deg": [float(s) for s in repertoire.slopes_deg],
            "genes": [[float(g) for g in row] for row in repertoire.genes],
            "fitness": [float(f) if math.isfinite(f) else None for f in repertoire.fitness],
            "record": repertoire.record}
    if repertoire.allowed is not None:
        data["switches"] = [[int(a) for a in row] for row in repertoire.allowed]
    atomic_write(Path(path), lambda p: p.write_text(json.dumps(data, indent=1) + "\n"))

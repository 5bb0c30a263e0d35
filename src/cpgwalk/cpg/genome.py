"""Genes in [0, 1] and the CPG network they decode to (docs/model.md §6).

The gene tables (`cpgwalk.config.GENE_LAYOUTS`: name, parameter, kind, range, unit) are
declared once; decoding, `best.json`, `config show`, the documentation and the CLI all read them.
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..config import GENE_LAYOUTS, NEURONS, WEIGHT_NAMES, Config
from ..errors import GenomeError
from ..spec.genes import REFLEX_LAYOUTS, REFLEX_TARGETS, SCHEDULE_GRADIENT

# the decoded parameter vector the compiled core reads (declared in cpgwalk.spec.params)
from ..spec.params import (  # noqa: F401, E402  (re-exported: cpgwalk.cpg.genome has always offered them)
    N_PARAMS,
    P_A1,
    P_A2,
    P_A3,
    P_A4,
    P_A5,
    P_A6,
    P_BETA,
    P_BODY,
    P_REFLEX,
    P_RESET,
    P_SLOPE,
    P_TAU,
    P_TAU_PRIME,
    P_U0,
    P_W,
    P_W1,
    PARAM_NAMES,
    REFLEX_PARAMS,
    SCHEDULED,
)

LAYOUTS = GENE_LAYOUTS  # docs/model.md §6, declared in cpgwalk.config (name, parameter, kind, range, unit)

FEEDBACK_OFF_BELOW = 1e-2  # |a| <= this counts as "feedback off" (the paper's statistic)


def gene_names(layout: str) -> list[str]:
    """Human names of the genes of a layout, e.g. ``['w', 'u0', ..., 'w1_on', ...]``."""
    return [gene.name for gene in LAYOUTS[layout]]


@dataclass(frozen=True)
class Network:
    """A decoded CPG parameter set (effective values: switched-off weights are 0)."""

    tau: float
    tau_prime: float
    beta: float
    u0: float
    w: float
    weights: tuple[float, ...]  # w1..w8
    a1: float
    a2: float
    a3: float = 0.0  # Link 1 tilt feedback into the hips (genome.layout = "tilt" or "balance"; 0: none)
    a4: float = 0.0  # foot placement: the body's velocity into the swing hip (layout "balance"; eq. 5.8)
    reset: float = 0.0  # touchdown phase-reset strength in [0, 1] (layout "balance"; eq. 5.9)
    a5: float = 0.0  # the sensed gradient into both hips (layout "slope"; eq. 5.12)
    # layout "slope": each of SCHEDULED's change per unit of the sensed gradient (eq. 5.11); (): none
    slopes: tuple[float, ...] = ()
    a6: float = 0.0  # the rate of Link 1's tilt into both hips (layout "gyro"; eq. 5.14)
    # layout "reflex": the servo reflexes' ten parameters, spec.params.REFLEX_PARAMS (eqs. 5.15-5.17); (): none
    reflexes: tuple[float, ...] = ()

    def to_params(self) -> np.ndarray:
        """The parameter vector of PARAM_NAMES order (float64, shape (N_PARAMS,))."""
        p = np.zeros(N_PARAMS)
        p[:P_BODY] = [self.tau, self.tau_prime, self.beta, self.u0, self.w, *self.weights,
                      self.a1, self.a2, self.a3, self.a4, self.reset]
        p[P_A5] = self.a5
        p[P_A6] = self.a6
        p[P_SLOPE:P_SLOPE + len(self.slopes)] = self.slopes
        p[P_REFLEX:P_REFLEX + len(self.reflexes)] = self.reflexes
        return p  # (the body parameters, genome.body's, 0: a network has none)

    @classmethod
    def from_params(cls, p: np.ndarray) -> Network:
        p = [float(x) for x in p]
        return cls(p[P_TAU], p[P_TAU_PRIME], p[P_BETA], p[P_U0], p[P_W], tuple(p[P_W1:P_W1 + 8]),
                   p[P_A1], p[P_A2], p[P_A3] if len(p) > P_A3 else 0.0, p[P_A4] if len(p) > P_A4 else 0.0,
                   p[P_RESET] if len(p) > P_RESET else 0.0, p[P_A5] if len(p) > P_A5 else 0.0,
                   tuple(p[P_SLOPE:P_SLOPE + len(SCHEDULED)]) if any(p[P_SLOPE:P_SLOPE + len(SCHEDULED)]) else (),
                   p[P_A6] if len(p) > P_A6 else 0.0,
                   tuple(p[P_REFLEX:P_REFLEX + len(REFLEX_PARAMS)]) if any(p[P_REFLEX:P_REFLEX + len(REFLEX_PARAMS)])
                   else ())

    @property
    def feedback_off(self) -> bool:
        """Both feedback paths off (switched off or |a| <= 0.01), as the paper counts them."""
        return abs(self.a1) <= FEEDBACK_OFF_BELOW and abs(self.a2) <= FEEDBACK_OFF_BELOW

    def describe(self) -> dict[str, Any]:
        """Parameters with names and units, for best.json and reports."""
        d = asdict(self)
        d["weights"] = list(self.weights)
        if self.slopes:  # the slope layout's schedule (eq. 5.11), per unit of the sensed gradient
            d["slopes"] = dict(zip(SCHEDULED, self.slopes, strict=True))
        else:
            del d["slopes"]
        if self.reflexes:  # the reflex layout's servo reflexes (eqs. 5.15-5.17)
            d["reflexes"] = dict(zip(REFLEX_PARAMS, self.reflexes, strict=True))
        else:
            del d["reflexes"]
        for optional in ("a5", "a6"):  # the slope and gyro layouts' gains, where set
            if not d[optional]:
                del d[optional]
        return {"values": d, "units": {"tau": "s", "tau_prime": "s", "knee time constants": "tau * knee_tau_ratio"}}


def _layout_hint(layout: str) -> str:
    """The option that selects a gene layout: its preset where one has it by default."""
    from ..config import PRESETS, load_config
    for preset in PRESETS:
        if load_config(preset=preset).genome.layout == layout:
            return f"--preset {preset}"
    return f"--set genome.layout={layout}"


def check_genes(genes: Any, cfg: Config) -> np.ndarray:
    """Validate a genome array: 1-D or 2-D, the layout's length, finite, within [0, 1]."""
    arr = np.asarray(genes, dtype=np.float64)
    if arr.ndim == 1:
        arr = arr[None, :]
    n = cfg.n_genes
    if arr.ndim != 2 or arr.shape[1] != n:
        raise GenomeError(f"genes have shape {np.shape(genes)}: the {cfg.genome.layout} layout needs "
                          f"{n} genes per individual")
    if not np.all(np.isfinite(arr)):
        raise GenomeError("genes contain a non-finite value: every gene must lie in [0, 1]")
    if arr.min(initial=0.0) < 0 or arr.max(initial=0.0) > 1:
        bad = arr[(arr < 0) | (arr > 1)][0]
        raise GenomeError(f"gene value {float(bad)!r} is out of range: every gene must lie in [0, 1]")
    return arr


def decode(genes: Any, cfg: Config) -> np.ndarray:
    """Genes (N, n_genes) in [0, 1] -> parameter matrix (N, N_PARAMS) in PARAM_NAMES order."""
    arr = check_genes(genes, cfg)
    table = cfg.genes
    gc = cfg.genome
    params = np.zeros((arr.shape[0], N_PARAMS))
    params[:, P_W] = gc.fixed_w
    on = {name: np.ones(arr.shape[0], dtype=bool) for name in PARAM_NAMES}
    for col, gene in enumerate(table):
        if gene.kind == "value":
            lo, hi = getattr(gc, gene.range_key)
            params[:, PARAM_NAMES.index(gene.parameter)] = lo + arr[:, col] * (hi - lo)
        elif gene.kind == "schedule":  # eq. 5.11: p1 in [-c, c]
            lo, hi = getattr(gc, gene.range_key)
            c = gc.schedule_range * (hi - lo) / SCHEDULE_GRADIENT
            params[:, PARAM_NAMES.index(gene.parameter)] = c * (2.0 * arr[:, col] - 1.0)
        else:
            on[gene.parameter] = arr[:, col] >= gc.switch_threshold
    for name, mask in on.items():
        params[~mask, PARAM_NAMES.index(name)] = 0.0
        if name in SCHEDULED:  # a path switched off is not scheduled either
            params[~mask, P_SLOPE + SCHEDULED.index(name)] = 0.0
    if gc.layout in REFLEX_LAYOUTS:  # a reflex switched off keeps no target
        for gains, targets in REFLEX_TARGETS.items():
            off = np.all([params[:, PARAM_NAMES.index(g)] == 0.0 for g in gains], axis=0)
            for target in targets:
                params[off, PARAM_NAMES.index(target)] = 0.0
    if gc.body and gc.body_total_mass:  # the masses scaled to the [body] section's total
        b = cfg.body
        m, m1, m2 = params[:, P_BODY], params[:, P_BODY + 1], params[:, P_BODY + 3]
        scale = (b.m + 2.0 * (b.m1 + b.m2)) / (m + 2.0 * (m1 + m2))
        params[:, P_BODY] *= scale
        params[:, P_BODY + 1] *= scale
        params[:, P_BODY + 3] *= scale
    return params


def decoded_body(genes: Any, cfg: Config) -> dict[str, float] | None:
    """The body a genome of genome.body evolved, under the [body] names (kg, m, kg m^2); None without
    genome.body."""
    if not cfg.genome.body:
        return None
    from ..config import BODY_FIELDS
    p = decode(genes, cfg)[0]
    return {name: float(p[P_BODY + i]) for i, name in enumerate(BODY_FIELDS)}


def evolved_config(genes: Any, cfg: Config) -> Config:
    """`cfg` with its [body] section the genome's evolved body (genome.body) and start.hip_height that
    body's (the evaluations place every body with the [body] leg's gap under its feet), e.g. for the
    MJCF export, the figures and MuJoCo; `cfg` itself without genome.body. The genome evaluates under
    it exactly as under `cfg`."""
    body = decoded_body(genes, cfg)
    if body is None:
        return cfg
    height = cfg.start.hip_height + ((body["l1"] + body["l2"]) - (cfg.body.l1 + cfg.body.l2))
    return cfg.replace(body=body, start={"hip_height": height})


def encode_network(net: Network, cfg: Config) -> np.ndarray:
    """Genes that decode to `net` (switch genes 1 or 0). Raises GenomeError if out of range."""
    if cfg.genome.body:
        raise GenomeError("a network alone cannot be encoded with genome.body = true: its body genes are unknown")
    table = LAYOUTS[cfg.genome.layout]
    p = net.to_params()
    genes = np.zeros(len(table))
    for col, gene in enumerate(table):
        idx = PARAM_NAMES.index(gene.parameter)
        if gene.kind == "switch":
            genes[col] = 1.0 if p[idx] != 0 else 0.0
            continue
        lo, hi = getattr(cfg.genome, gene.range_key)
        if gene.kind == "schedule":
            c = cfg.genome.schedule_range * (hi - lo) / SCHEDULE_GRADIENT
            x = 0.5 if c == 0 else 0.5 * (p[idx] / c + 1.0)
            if not -1e-12 <= x <= 1 + 1e-12:
                raise GenomeError(f"{gene.parameter} = {p[idx]} is outside +-{c:g} (genome.schedule_range)")
            genes[col] = min(max(x, 0.0), 1.0)
            continue
        if p[idx] == 0 and gene.parameter in PARAM_NAMES[P_W1:]:
            genes[col] = (0 - lo) / (hi - lo) if lo <= 0 <= hi else 0.0
            continue
        x = (p[idx] - lo) / (hi - lo)
        if not -1e-12 <= x <= 1 + 1e-12:
            raise GenomeError(f"{gene.parameter} = {p[idx]} is outside genome.{gene.range_key} [{lo}, {hi}]")
        genes[col] = min(max(x, 0.0), 1.0)
    if cfg.genome.layout == "original" and abs(net.w - cfg.genome.fixed_w) > 1e-12:
        raise GenomeError(f"w = {net.w} cannot be encoded: the original layout fixes w at {cfg.genome.fixed_w}")
    return genes


def template_weights(params: np.ndarray, cfg: Config) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The CPG's connections in the compiled core's form: (to, from, weights).

    to, from: (T,) neuron indices of the configured template's T connections, the same for
    every individual; weights: (N, T) their weights per parameter row (0 where a connection is
    off). The core sums the connections into each neuron in template order.
    """
    params = np.atleast_2d(params)
    tmpl = cfg.cpg.template
    conn_to = np.array([NEURONS.index(t[0]) for t in tmpl], dtype=np.int64)
    conn_from = np.array([NEURONS.index(t[1]) for t in tmpl], dtype=np.int64)
    wcol = np.array([P_W + WEIGHT_NAMES.index(t[2]) for t in tmpl], dtype=np.int64)
    weights = np.ascontiguousarray(params[:, wcol]) if len(tmpl) else np.zeros((params.shape[0], 0))
    return conn_to, conn_from, weights


def weight_matrices(params: np.ndarray, cfg: Config) -> np.ndarray:
    """The (N, 8, 8) matrices W[to, from] of parameter rows under the configured template
    (a pair listed twice in the template gets the sum of its weights)."""
    params = np.atleast_2d(params)
    W = np.zeros((params.shape[0], 8, 8))
    for to, frm, wname in cfg.cpg.template:
        W[:, NEURONS.index(to), NEURONS.index(frm)] += params[:, P_W + WEIGHT_NAMES.index(wname)]
    return W


def weight_matrix(net: Network, cfg: Config) -> np.ndarray:
    """The 8 x 8 matrix W (row <- column) of a network under the configured template."""
    return weight_matrices(net.to_params(), cfg)[0]


def save_genome(path: str | Path, genes: np.ndarray, cfg: Config, extra: dict[str, Any] | None = None) -> None:
    """Write a genome JSON: genes, gene names, decoded parameters, preset, layout, version."""
    from .._version import __version__
    genes = check_genes(genes, cfg)[0]
    net = Network.from_params(decode(genes, cfg)[0])
    doc = {"genes": genes.tolist(), "gene_names": [gene.name for gene in cfg.genes],
           "layout": cfg.genome.layout, "preset": cfg.preset, "cpgwalk_version": __version__,
           "parameters": net.describe()}
    body = decoded_body(genes, cfg)
    if body is not None:
        doc["body"] = body
    doc.update(extra or {})
    Path(path).write_text(json.dumps(doc, indent=2, allow_nan=True) + "\n")


def genome_preset(path: str | Path) -> str | None:
    """The preset a genome file names (its "preset" key), if it names a known one; None otherwise
    (also for a file that cannot be read: `load_genome` reports that)."""
    from ..config import PRESETS
    try:
        doc = json.loads(Path(path).read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError):
        return None
    preset = doc.get("preset") if isinstance(doc, dict) else None
    if preset is not None and preset not in PRESETS:
        raise GenomeError(f"genome file {str(path)!r} names preset {preset!r}, which cpgwalk does not have: allowed: "
                          f"{', '.join(PRESETS)} (or give --preset)")
    return preset


def load_genome(path: str | Path, cfg: Config) -> np.ndarray:
    """Read the genes of a genome JSON (e.g. a run's best.json) and check them against `cfg`."""
    p = Path(path)
    try:
        doc = json.loads(p.read_text())
    except FileNotFoundError:
        raise GenomeError(f"genome file {str(p)!r} does not exist") from None
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise GenomeError(f"genome file {str(p)!r} is not valid JSON: {exc}") from None
    genes = doc.get("genes") if isinstance(doc, dict) else doc
    if not isinstance(genes, list) or not all(isinstance(g, (int, float)) and not isinstance(g, bool)
                                              for g in genes):
        raise GenomeError(f"genome file {str(p)!r}: 'genes' must be a list of numbers")
    layout = doc.get("layout") if isinstance(doc, dict) else None
    if layout is not None and layout not in GENE_LAYOUTS:
        raise GenomeError(f"genome file {str(p)!r} has layout {layout!r}, which cpgwalk does not have: allowed: "
                          f"{', '.join(GENE_LAYOUTS)}")
    if layout is not None and layout != cfg.genome.layout:
        raise GenomeError(f"genome file {str(p)!r} has layout {layout!r} but the configuration uses "
                          f"{cfg.genome.layout!r} (try {_layout_hint(layout)}, or the run's config.toml)")
    has_body = isinstance(doc, dict) and "body" in doc
    if layout is not None and has_body != cfg.genome.body:  # a file save_genome wrote
        raise GenomeError(f"genome file {str(p)!r} {'has' if has_body else 'has no'} evolved body but the "
                          f"configuration has genome.body = {str(cfg.genome.body).lower()} (try --set "
                          f"genome.body={str(has_body).lower()}, or the run's config.toml)")
    try:
        return check_genes(genes, cfg)[0]
    except GenomeError as exc:
        raise GenomeError(f"genome file {str(p)!r}: {exc}") from None

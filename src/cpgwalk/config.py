"""The configuration: every constant of docs/model.md, its unit, its check, and the two presets.

A `Config` is a frozen dataclass of frozen section dataclasses (picklable, hashable).
Sections follow docs/model.md: body, ground, terrain, cpg, genome, start, evaluation, ga.
Units are SI; angles in radians unless a field says degrees.
"""

from __future__ import annotations

import dataclasses
import difflib
import functools
import itertools
import math
import tomllib
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, NoReturn

import tomli_w

from .errors import ConfigError
from .spec.optimizers import OPTIMIZERS, quality_diversity

PRESETS = ("paper", "original", "robust")

# one evaluation (CPG warm-up + body) may take at most this many steps: ~20 s of one core at ~20 ns
MAX_STEPS_PER_EVALUATION = 10**9
MAX_CELLS = 10**6  # a quality-diversity archive's cells (its arrays: about 300 bytes a cell)

NEURONS = ("RH-F", "RH-E", "LH-F", "LH-E", "RK-F", "RK-E", "LK-F", "LK-E")
WEIGHT_NAMES = ("w",) + tuple(f"w{i}" for i in range(1, 9))

# docs/model.md §5: (to, from, weight) — row ← column; knees never drive hips.
DEFAULT_TEMPLATE: tuple[tuple[str, str, str], ...] = (
    ("RH-F", "RH-E", "w"), ("RH-E", "RH-F", "w"),
    ("LH-F", "LH-E", "w"), ("LH-E", "LH-F", "w"),
    ("RK-F", "RK-E", "w"), ("RK-E", "RK-F", "w"),
    ("LK-F", "LK-E", "w"), ("LK-E", "LK-F", "w"),
    ("RH-F", "LH-F", "w1"), ("RH-F", "LH-E", "w2"), ("LH-F", "RH-F", "w1"), ("LH-F", "RH-E", "w2"),
    ("RH-E", "LH-F", "w3"), ("RH-E", "LH-E", "w4"), ("LH-E", "RH-F", "w3"), ("LH-E", "RH-E", "w4"),
    ("RK-F", "RH-F", "w5"), ("RK-F", "RH-E", "w6"), ("LK-F", "LH-F", "w5"), ("LK-F", "LH-E", "w6"),
    ("RK-E", "RH-F", "w7"), ("RK-E", "RH-E", "w8"), ("LK-E", "LH-F", "w7"), ("LK-E", "LH-E", "w8"),
)


@dataclass(frozen=True)
class Gene:
    """One gene of a layout (genes live in [0, 1]). A value gene maps linearly onto the range
    `genome.<range_key>` of its parameter; a switch gene turns its parameter on when it is at
    least `genome.switch_threshold` (off: the parameter is 0)."""

    name: str             # as in genome files, e.g. "w1" or "w1_on"
    parameter: str        # the decoded parameter it sets (cpgwalk.cpg.genome.PARAM_NAMES)
    kind: str             # "value" or "switch"
    range_key: str = ""   # value genes: the genome section's key of its range
    unit: str = ""
    doc: str = ""


def _value(parameter: str, range_key: str, doc: str, unit: str = "") -> Gene:
    return Gene(parameter, parameter, "value", range_key, unit, doc)


def _switch(parameter: str) -> Gene:
    return Gene(parameter + "_on", parameter, "switch", doc=f"{parameter} on when >= the switch threshold")


_WEIGHTS = tuple(_value(f"w{i}", "weight_range", f"inter-unit weight w{i} (docs/model.md §5)") for i in range(1, 9))
_WEIGHT_SWITCHES = tuple(_switch(f"w{i}") for i in range(1, 9))
_TAU = _value("tau", "tau_range", "hip time constant (knees: x cpg.knee_tau_ratio)", "s")
_TAU_PRIME = _value("tau_prime", "tau_prime_range", "hip adaptation time constant", "s")
_U0 = _value("u0", "u0_range", "tonic input")
_BETA = _value("beta", "beta_range", "self-inhibition")
_A1 = _value("a1", "feedback_range", "hip feedback gain (eq. 5.5)")
_A2 = _value("a2", "feedback_range", "knee feedback gain (eq. 5.6)")
_A3 = _value("a3", "tilt_feedback_range", "Link 1 tilt feedback gain into both hips (eq. 5.7)")
_A4 = _value("a4", "placement_feedback_range", "foot placement: the body's horizontal velocity into the swing "
             "leg's hip (eq. 5.8)", "s/m")
_RESET = _value("reset", "reset_range", "touchdown phase reset: how far the hip units' states move to the set "
                "phase at a touchdown (eq. 5.9)")

# docs/model.md §6: the gene tables, declared once; decoding, genome files, `config show`, the
# docs and the CLI read them.
_PAPER_GENES = (_value("w", "w_range", "flexor-extensor weight in every unit"), _U0, _TAU, _TAU_PRIME, _BETA,
                *_WEIGHTS, *_WEIGHT_SWITCHES, _A1, _A2, _switch("a1"), _switch("a2"))
GENE_LAYOUTS: dict[str, tuple[Gene, ...]] = {
    "paper": _PAPER_GENES,
    "original": (*_WEIGHTS, *_WEIGHT_SWITCHES, _U0, _TAU, _TAU_PRIME, _BETA, _A1, _A2),
    # the paper's genes and a vestibular path: Link 1's tilt fed to both hip units (eq. 5.7)
    "tilt": (*_PAPER_GENES, _A3, _switch("a3")),
    # tilt's genes and two balance paths: foot placement (eq. 5.8) and touchdown phase resetting (eq. 5.9)
    "balance": (*_PAPER_GENES, _A3, _switch("a3"), _A4, _switch("a4"), _RESET, _switch("reset")),
}
# the layouts whose feedback paths (eqs. 5.8, 5.9) the kernels compute
BALANCE_LAYOUTS = ("balance",)

# genome.body: the body gene block after any layout's genes, under the [body] names (docs/model.md §6)
BODY_GENES: tuple[Gene, ...] = (
    _value("body_m", "body_m_range", "Link 1's mass (body.m)", "kg"),
    _value("body_m1", "body_m1_range", "each thigh's mass (body.m1)", "kg"),
    _value("body_l1", "body_l1_range", "each thigh's length (body.l1)", "m"),
    _value("body_m2", "body_m2_range", "each shank's mass (body.m2)", "kg"),
    _value("body_l2", "body_l2_range", "each shank's length (body.l2)", "m"),
    _value("body_link1_inertia", "body_link1_inertia_range", "Link 1's inertia about the hip (body.link1_inertia; "
           "multibody)", "kg m^2"),
)
BODY_FIELDS = ("m", "m1", "l1", "m2", "l2", "link1_inertia")  # the [body] names of BODY_GENES, in order

Check = Callable[[str, Any], Any]  # (key, value) -> the value converted, or ConfigError


def _fail(key: str, value: Any, allowed: str) -> NoReturn:
    raise ConfigError(f"{key} = {value!r} is invalid: {allowed}")


def _number(key: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        _fail(key, value, "must be a number")
    value = float(value)
    if math.isnan(value):
        _fail(key, value, "must be a number, not nan")
    return value


def positive(key: str, value: Any) -> float:
    """> 0 and finite."""
    value = _number(key, value)
    if not (value > 0 and math.isfinite(value)):
        _fail(key, value, "must be > 0 and finite")
    return value


def nonnegative(key: str, value: Any) -> float:
    """>= 0 and finite."""
    value = _number(key, value)
    if not value >= 0 or math.isinf(value):
        _fail(key, value, "must be >= 0 and finite")
    return value


def nonnegative_or_inf(key: str, value: Any) -> float:
    """>= 0, inf allowed."""
    value = _number(key, value)
    if not value >= 0:
        _fail(key, value, "must be >= 0 (inf allowed)")
    return value


def positive_or_inf(key: str, value: Any) -> float:
    """> 0, inf allowed."""
    value = _number(key, value)
    if not value > 0:
        _fail(key, value, "must be > 0 (inf allowed)")
    return value


def finite(key: str, value: Any) -> float:
    value = _number(key, value)
    if not math.isfinite(value):
        _fail(key, value, "must be finite")
    return value


def unit_interval(key: str, value: Any) -> float:
    """In [0, 1]."""
    value = _number(key, value)
    if not 0 <= value <= 1:
        _fail(key, value, "must be in [0, 1]")
    return value


def slope_degrees(key: str, value: Any) -> float:
    value = _number(key, value)
    if not -45 < value < 45:
        _fail(key, value, "must be in (-45, 45) degrees")
    return value


def boolean(key: str, value: Any) -> bool:
    if not isinstance(value, bool):
        _fail(key, value, "must be true or false")
    return value


def whole(low: int) -> Check:
    """A whole number >= low."""
    def check(key: str, value: Any) -> int:
        if isinstance(value, bool) or not isinstance(value, (int, float)) or int(value) != value:
            _fail(key, value, "must be a whole number")
        value = int(value)
        if value < low:
            _fail(key, value, f"must be >= {low}")
        return value
    return check


def one_of(*choices: str) -> Check:
    def check(key: str, value: Any) -> str:
        if value not in choices:
            _fail(key, value, "allowed: " + ", ".join(choices))
        return value
    check.choices = choices  # type: ignore[attr-defined]
    return check


class _Names:
    """The names a check allows, read afresh each time (a registry that can grow)."""

    def __init__(self, names: Callable[[], tuple[str, ...]]):
        self.names = names

    def __iter__(self):
        return iter(self.names())


def optimizer_name(second_stage: bool = False) -> Check:
    """A name of the optimizer registry (`cpgwalk.spec.optimizers`); second_stage: one that can run the
    second stage of [incremental]."""
    def names() -> tuple[str, ...]:
        return tuple(name for name, spec in OPTIMIZERS.items() if spec.second_stage or not second_stage)

    def check(key: str, value: Any) -> str:
        if value not in names():
            _fail(key, value, "allowed: " + ", ".join(names()))
        return value
    check.choices = _Names(names)  # type: ignore[attr-defined]
    return check


def _floats(key: str, value: Any) -> tuple[float, ...]:
    if not isinstance(value, (list, tuple)) or any(isinstance(v, bool) or not isinstance(v, (int, float))
                                                    for v in value):
        _fail(key, value, "must be a list of numbers")
    vals = tuple(float(v) for v in value)
    if any(not math.isfinite(v) for v in vals):
        _fail(key, value, "every number must be finite")
    return vals


def floats(key: str, value: Any) -> tuple[float, ...]:
    """A list of finite numbers."""
    return _floats(key, value)


def eight(key: str, value: Any) -> tuple[float, ...]:
    """Eight finite numbers, one per neuron."""
    vals = _floats(key, value)
    if len(vals) != 8:
        _fail(key, value, "must be 8 numbers, one per neuron")
    return vals


def interval(key: str, value: Any) -> tuple[float, float]:
    """[low, high] with low < high."""
    vals = _floats(key, value)
    if len(vals) != 2 or not vals[0] < vals[1]:
        _fail(key, value, "must be [low, high] with low < high")
    return vals  # type: ignore[return-value]


def positive_interval(key: str, value: Any) -> tuple[float, float]:
    """[low, high] with 0 < low < high."""
    vals = interval(key, value)
    if vals[0] <= 0:
        _fail(key, value, "must be [low, high] with 0 < low < high")
    return vals


def nonnegative_interval(key: str, value: Any) -> tuple[float, float]:
    """[low, high] with 0 <= low < high."""
    vals = interval(key, value)
    if vals[0] < 0:
        _fail(key, value, "must be [low, high] with 0 <= low < high")
    return vals


def unit_interval_pair(key: str, value: Any) -> tuple[float, float]:
    """[low, high] with 0 <= low < high <= 1."""
    vals = interval(key, value)
    if not (0.0 <= vals[0] and vals[1] <= 1.0):
        _fail(key, value, "must be [low, high] with 0 <= low < high <= 1")
    return vals


def connection_template(key: str, value: Any) -> tuple[tuple[str, str, str], ...]:
    """A list of [to, from, weight] triples."""
    if not isinstance(value, (list, tuple)):
        _fail(key, value, "must be a list of [to, from, weight] triples")
    out = []
    for item in value:
        ok = isinstance(item, (list, tuple)) and len(item) == 3
        if not ok or item[0] not in NEURONS or item[1] not in NEURONS or item[2] not in WEIGHT_NAMES:
            _fail(key, item, f"each entry is [to, from, weight] with neurons in {', '.join(NEURONS)} "
                             f"and weight in {', '.join(WEIGHT_NAMES)}")
        out.append(tuple(item))
    return tuple(out)


def _spec(default: Any, doc: str, unit: str = "", check: Check = finite) -> Any:
    """A dataclass field carrying its documentation, unit and validator."""
    meta = {"doc": doc, "unit": unit, "check": check, "choices": getattr(check, "choices", ())}
    if isinstance(default, (list, tuple)):
        return field(default=tuple(default), metadata=meta)
    return field(default=default, metadata=meta)


@dataclass(frozen=True)
class Body:
    """docs/model.md §1-§3: the five-link walker and its dynamics."""

    m: float = _spec(0.100, "Link 1 (point mass at the hip)", "kg", positive)
    m1: float = _spec(0.010, "each thigh (uniform rod)", "kg", positive)
    l1: float = _spec(0.09, "each thigh's length", "m", positive)
    m2: float = _spec(0.060, "each shank (uniform rod)", "kg", positive)
    l2: float = _spec(0.10, "each shank's length", "m", positive)
    g: float = _spec(9.81, "gravity", "m/s^2", nonnegative)
    omega_max: float = _spec(5.51, "largest joint speed", "rad/s", positive)
    hip_range: tuple = _spec((math.pi / 2, 3 * math.pi / 2), "hip angle range (pi = straight down)", "rad", interval)
    knee_range: tuple = _spec((0.0, math.pi / 2), "knee angle range (>= 0 folds backward)", "rad", interval)
    dynamics: str = _spec("multibody", "multibody (docs/model.md §2) or simplified (the original's, §3)", "",
                          one_of("multibody", "simplified"))
    damping: float = _spec(10.0, "simplified dynamics only: velocity damping rate", "1/s", nonnegative)
    link1_inertia: float = _spec(0.0, "multibody only: Link 1's moment of inertia about the hip (0: a point "
                                 "mass, the paper's)", "kg m^2", nonnegative)


@dataclass(frozen=True)
class Ground:
    """docs/model.md §4: the spring(-damper) contact."""

    k_x: float = _spec(3000.0, "horizontal ground stiffness", "N/m", nonnegative)
    k_y: float = _spec(30000.0, "vertical ground stiffness", "N/m", positive)
    b_x: float = _spec(10.0, "horizontal ground damping", "N s/m", nonnegative)
    b_y: float = _spec(100.0, "vertical ground damping", "N s/m", nonnegative)
    mu: float = _spec(1.0, "Coulomb friction coefficient (inf = no sliding)", "", nonnegative_or_inf)
    clip_normal: bool = _spec(True, "clip the vertical ground force at >= 0", "", boolean)


@dataclass(frozen=True)
class Terrain:
    """docs/model.md §4: p(x) = x tan(slope) + Fourier series + steps."""

    slope: float = _spec(0.0, "ground slope (positive = uphill ahead)", "deg", slope_degrees)
    fourier_a: tuple = _spec((), "cosine coefficients a_k, k = 1..K", "m", floats)
    fourier_b: tuple = _spec((), "sine coefficients b_k, k = 1..K", "m", floats)
    wavelength: float = _spec(1.0, "Fourier base wavelength lambda", "m", positive)
    step_x: tuple = _spec((), "positions of steps", "m", floats)
    step_height: tuple = _spec((), "heights of steps (rise at step_x)", "m", floats)


@dataclass(frozen=True)
class Cpg:
    """docs/model.md §5: the Matsuoka network."""

    knee_tau_ratio: float = _spec(0.5, "knee units' time constants as a fraction of the hips'", "", positive)
    knee_feedback: str = _spec("other", "knee feedback from the other leg's shank (original) or its own (printed)",
                               "", one_of("other", "own"))
    warmup: float = _spec(1.0, "CPG runs alone (no feedback) before the body is placed", "s", nonnegative)
    u_initial: tuple = _spec((0.1, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0), "initial inner states u, neuron order "
                             + ",".join(NEURONS), "", eight)
    template: tuple = _spec(DEFAULT_TEMPLATE, "connections [to, from, weight name]", "",
                          connection_template)


@dataclass(frozen=True)
class Genome:
    """docs/model.md §6: gene layout and ranges (genes live in [0, 1])."""

    layout: str = _spec("paper", "paper (25 genes), original (22 genes), tilt (27: paper + the tilt feedback a3) or "
                        "balance (31: tilt + foot placement a4 and touchdown phase reset)",
                        "", one_of(*GENE_LAYOUTS))
    w_range: tuple = _spec((-4.0, 0.0), "flexor-extensor weight w (paper layout)", "", interval)
    fixed_w: float = _spec(-2.0, "w when the layout does not evolve it (original)", "", finite)
    u0_range: tuple = _spec((0.0, 5.0), "tonic input u0", "", interval)
    tau_range: tuple = _spec((0.005, 0.5), "hip time constant tau", "s", positive_interval)
    tau_prime_range: tuple = _spec((0.005, 0.5), "hip adaptation time constant tau'", "s", positive_interval)
    beta_range: tuple = _spec((0.0, 5.0), "self-inhibition beta", "", interval)
    weight_range: tuple = _spec((-2.0, 2.0), "inter-unit weights w1..w8", "", interval)
    feedback_range: tuple = _spec((0.0, 2.0), "feedback gains a1, a2", "", interval)
    tilt_feedback_range: tuple = _spec((-2.0, 2.0), "tilt feedback gain a3 (tilt and balance layouts)", "1/rad",
                                       interval)
    placement_feedback_range: tuple = _spec((-4.0, 4.0), "foot placement gain a4 (balance layout, eq. 5.8)", "s/m",
                                            interval)
    reset_range: tuple = _spec((0.0, 1.0), "touchdown phase-reset strength (balance layout, eq. 5.9)", "",
                               unit_interval_pair)
    body: bool = _spec(False, "co-evolve the body: six genes after the layout's, Link 1's and the legs' masses, "
                       "the lengths and Link 1's inertia (docs/howto/morphology.md)", "", boolean)
    body_m_range: tuple = _spec((0.05, 0.2), "genome.body: Link 1's mass m", "kg", positive_interval)
    body_m1_range: tuple = _spec((0.005, 0.02), "genome.body: each thigh's mass m1", "kg", positive_interval)
    body_l1_range: tuple = _spec((0.06, 0.12), "genome.body: each thigh's length l1", "m", positive_interval)
    body_m2_range: tuple = _spec((0.03, 0.09), "genome.body: each shank's mass m2", "kg", positive_interval)
    body_l2_range: tuple = _spec((0.07, 0.13), "genome.body: each shank's length l2", "m", positive_interval)
    body_link1_inertia_range: tuple = _spec((0.0, 2e-3), "genome.body: Link 1's inertia about the hip "
                                            "(multibody)", "kg m^2", nonnegative_interval)
    body_total_mass: bool = _spec(False, "genome.body: hold the total mass m + 2 (m1 + m2) at the [body] "
                                  "section's (the decoded masses scaled to it)", "", boolean)
    switch_threshold: float = _spec(0.5, "a switch gene turns its parameter on when >= this", "", unit_interval)


@dataclass(frozen=True)
class Start:
    """docs/model.md §7: the initial pose and the hold."""

    hip_x: float = _spec(0.01, "hip x at placing", "m", finite)
    hip_height: float = _spec(0.21, "hip height above p(hip_x)", "m", positive)
    theta1: float = _spec(1.56 - math.pi / 2, "Link 1 tilt from the vertical", "rad", finite)
    hip_angle: float = _spec(math.pi, "both hip angles (pi = straight down)", "rad", finite)
    hip_split: float = _spec(0.0, "the right hip this far ahead of the left (hips at hip_angle +- split/2; "
                             "0: legs together, the paper's)", "rad", finite)
    knee_angle: float = _spec(0.0, "both knee angles", "rad", finite)
    hold: float = _spec(0.2, "the hip (and in multibody, theta1) is held this long", "s", nonnegative)


@dataclass(frozen=True)
class Evaluation:
    """docs/model.md §7: one evaluation."""

    dt: float = _spec(1e-5, "time step (body and CPG)", "s", positive)
    fine_dt: float = _spec(1e-5, "the fine step a gait is judged at when evaluation.dt is coarser: a search's best "
                           "is evaluated again at it (best.json's fine_dt), and analyze, archive --measure and "
                           "reproduce measure at it (docs/model.md, The time step)", "s", positive)
    duration: float = _spec(10.0, "longest evaluation, hold included", "s", positive)
    fitness: str = _spec("hip", "hip: hip displacement; rearmost: max(x of rearmost point, 0.001)",
                         "", one_of("hip", "rearmost"))
    score_after: float = _spec(0.0, "hip fitness: count the hip's progress only from this long after the hold "
                               "(the start transient not scored; an evaluation that ends before scores 0)", "s",
                               nonnegative)
    score_from_touchdown: int = _spec(0, "hip fitness: count the hip's progress only from the step of this "
                                      "alternating touchdown on (a start on the gait's own cycle; an evaluation "
                                      "that does not reach it scores 0; 0: off)", "", whole(0))


@dataclass(frozen=True)
class Ga:
    """docs/model.md §8: the genetic algorithm (fitness is maximised); also the choice of optimizer."""

    optimizer: str = _spec("ga", "ga (docs/model.md §8), cmaes (pycma, same genome, bounds [0, 1]), the "
                           "quality-diversity optimizers map-elites and cma-me (pyribs; the [qd] section), or any "
                           "other of the registry (cpgwalk.spec.optimizers)", "", optimizer_name())
    cmaes_sigma: float = _spec(0.25, "CMA-ES initial step size (genes in [0, 1]); its population is ga.population",
                               "", positive)
    population: int = _spec(200, "individuals per generation", "", whole(2))
    generations: int = _spec(30, "generations", "", whole(1))
    crossover: float = _spec(0.8, "crossover probability p_c", "", unit_interval)
    mutation: float = _spec(0.3, "mutation probability p_m", "", unit_interval)
    mutation_operator: str = _spec("one-point", "scale: every gene with p_m; one-point: one gene with p_m",
                                   "", one_of("scale", "one-point"))
    tournament_size: int = _spec(8, "tournament size", "", whole(1))
    tournament_probability: float = _spec(0.75, "probability to take a challenger that is >= the current",
                                          "", unit_interval)
    elitism: bool = _spec(True, "slot 0 holds the best individual found so far", "", boolean)
    init_sigma: float = _spec(0.02, "evolve --init: the given genomes' mutants are genes x (1 + init_sigma N(0, 1))",
                              "", positive)


def slopes_list(key: str, value: Any) -> tuple[float, ...]:
    """A list of slopes, each in (-45, 45) degrees."""
    vals = _floats(key, value)
    for v in vals:
        slope_degrees(key, v)
    return vals


@dataclass(frozen=True)
class Objective:
    """What a genome is scored on (docs/howto/objective.md). Off by default: the configured terrain alone."""

    slopes: tuple = _spec((), "score each genome on each of these slopes instead of terrain.slope "
                          "(the rest of the terrain as configured); empty: the configured terrain alone",
                          "deg", slopes_list)
    aggregate: str = _spec("min", "how the terrains' fitness values combine: min, mean, or lexicographic "
                           "(terrains walked without a fall first, then the mean fitness)", "",
                           one_of("min", "mean", "lexicographic"))
    min_hip_height: float = _spec(0.0, "the evaluation ends as a fall when the hip comes this close to the "
                                  "ground under it (0: only at the ground)", "m", nonnegative)
    max_tilt: float = _spec(math.inf, "the evaluation ends as a fall when |theta1| exceeds this (inf: never)",
                            "rad", positive_or_inf)
    slip_weight: float = _spec(0.0, "fitness minus this times the distance the feet's anchors slid under "
                               "friction (m per m of slip; 0: no penalty)", "", nonnegative)
    push_impulse: float = _spec(0.0, "a horizontal push at the hip during every evaluation (positive forward; "
                                "0: none)", "N s", finite)
    push_time: float = _spec(2.0, "when the push lands, after placing (after start.hold)", "s", positive)
    survival: bool = _spec(False, "a fall scales a positive fitness by the fraction of evaluation.duration "
                           "survived (fitness x t_fall / duration): a lunge no longer pays", "", boolean)


def descriptor_names(key: str, value: Any) -> tuple[str, ...]:
    """1 to 3 distinct names of gait descriptors (cpgwalk.core.step.DESCRIPTORS)."""
    from .core.step import DESCRIPTORS
    if not isinstance(value, (list, tuple)) or not 1 <= len(value) <= 3 or len(set(value)) != len(value) \
            or any(v not in DESCRIPTORS for v in value):
        _fail(key, value, f"must be 1 to 3 distinct names of {', '.join(DESCRIPTORS)}")
    return tuple(value)


def intervals(key: str, value: Any) -> tuple[tuple[float, float], ...]:
    """A list of [low, high] pairs, low < high."""
    if not isinstance(value, (list, tuple)):
        _fail(key, value, "must be a list of [low, high] pairs")
    return tuple(interval(key, v) for v in value)


def whole_numbers(low: int) -> Check:
    """A list of whole numbers >= low."""
    one = whole(low)

    def check(key: str, value: Any) -> tuple[int, ...]:
        if not isinstance(value, (list, tuple)):
            _fail(key, value, f"must be a list of whole numbers >= {low}")
        return tuple(one(key, v) for v in value)
    return check


@dataclass(frozen=True)
class Qd:
    """Quality diversity (docs/howto/qd.md): the archive's descriptors and grid, and the emitters of
    ga.optimizer = map-elites or cma-me. ga.population solutions an iteration (split evenly over the
    emitters), ga.generations iterations."""

    descriptors: tuple = _spec(("slip_per_m", "touchdowns"), "the archive's axes: 1 to 3 gait descriptors "
                               "(docs/analysis.md, Descriptors)", "", descriptor_names)
    ranges: tuple = _spec(((0.0, 1.0), (0.0, 50.0)), "[low, high] of each descriptor (values outside go to the "
                          "edge cells)", "", intervals)
    bins: tuple = _spec((20, 25), "cells along each descriptor", "", whole_numbers(1))
    emitters: int = _spec(5, "emitters (Gaussian for map-elites, CMA-ES for cma-me); each asks "
                          "ga.population / emitters solutions an iteration", "", whole(1))
    sigma: float = _spec(0.08, "map-elites: the Gaussian mutation's step size; cma-me: CMA-ES's initial step "
                         "size (genes in [0, 1])", "", positive)
    score_offset: float = _spec(-1.0, "the QD score sums fitness - score_offset over the archive's elites", "m",
                                finite)


def optional_range(check: Check) -> Check:
    """[] (not varied) or [low, high] with low <= high, each end passing `check`."""
    def range_check(key: str, value: Any) -> tuple[float, ...]:
        if isinstance(value, (list, tuple)) and len(value) == 0:
            return ()
        if not isinstance(value, (list, tuple)) or len(value) != 2:
            _fail(key, value, "must be [] (not varied) or [low, high]")
        vals = (check(key, value[0]), check(key, value[1]))
        if not vals[0] <= vals[1]:
            _fail(key, value, "must be [low, high] with low <= high")
        return vals
    return range_check


VARIED = ("slope", "hold", "hip_height", "hip_split", "theta1", "push_impulse", "push_time", "mu", "mass_scale",
          "rough", "dt")  # vary's ranges, in the order they are drawn (cpgwalk.evaluation.vary)
# the coarsest step vary.dt may draw: the largest the time-step study supports for any preset (robust's: the
# ranking of its genomes by distance and slopes walked kept within 0.05 of a finer step's; docs/model.md §10)
VARY_DT_MAX = 1e-4
# where each varied quantity (and the rough ground's coefficients) goes in a configuration; mass_scale
# scales [body]'s masses and rough is drawn into fourier_a/b (`Config.under_conditions`)
VARY_PLACES = {"slope": ("terrain", "slope"), "hold": ("start", "hold"), "hip_height": ("start", "hip_height"),
               "hip_split": ("start", "hip_split"), "theta1": ("start", "theta1"),
               "push_impulse": ("objective", "push_impulse"), "push_time": ("objective", "push_time"),
               "mu": ("ground", "mu"), "fourier_a": ("terrain", "fourier_a"), "fourier_b": ("terrain", "fourier_b"),
               "dt": ("evaluation", "dt")}


def studied_step(key: str, value: Any) -> float:
    """A time step > 0 and at most VARY_DT_MAX s."""
    value = positive(key, value)
    if value > VARY_DT_MAX * (1 + 1e-12):
        _fail(key, value, f"must be at most {VARY_DT_MAX:g} s, the coarsest step the time-step study supports "
                          "(docs/model.md, The time step)")
    return value


@dataclass(frozen=True)
class Vary:
    """Conditions that vary across generations (docs/howto/robust.md): every `every` generations,
    `conditions` sets of conditions are drawn from the run's seed and the generation, common to the
    whole population; each genome's fitness combines its fitness under each set. A range [] keeps
    the configured value; [low, high] draws it uniformly. Off (conditions = 0) by default."""

    conditions: int = _spec(0, "condition sets a generation (0: off, the configured conditions alone)", "",
                            whole(0))
    every: int = _spec(1, "draw new conditions every this many generations", "", whole(1))
    aggregate: str = _spec("mean", "how a genome's fitness values under the condition sets combine: mean, min or "
                           "quantile (vary.quantile's, the lower value)", "", one_of("mean", "min", "quantile"))
    quantile: float = _spec(0.25, "vary.aggregate = quantile: which quantile", "", unit_interval)
    slope: tuple = _spec((), "ground slope (replaces terrain.slope)", "deg", optional_range(slope_degrees))
    hold: tuple = _spec((), "start.hold", "s", optional_range(nonnegative))
    hip_height: tuple = _spec((), "start.hip_height", "m", optional_range(positive))
    hip_split: tuple = _spec((), "start.hip_split", "rad", optional_range(finite))
    theta1: tuple = _spec((), "start.theta1", "rad", optional_range(finite))
    push_impulse: tuple = _spec((), "objective.push_impulse (positive forward)", "N s", optional_range(finite))
    push_time: tuple = _spec((), "objective.push_time (after start.hold)", "s", optional_range(positive))
    mu: tuple = _spec((), "ground.mu", "", optional_range(nonnegative))
    mass_scale: tuple = _spec((), "every mass (m, m1, m2) and body.link1_inertia times this", "",
                              optional_range(positive))
    rough: tuple = _spec((), "a rough ground: replaces terrain.fourier_a/b by vary.rough_harmonics random "
                         "harmonics of terrain.wavelength whose amplitudes sum to this", "m",
                         optional_range(nonnegative))
    rough_harmonics: int = _spec(4, "harmonics of a vary.rough ground", "", whole(1))
    dt: tuple = _spec((), "evaluation.dt: the time step as a condition (a gait that exists at one step only is "
                      "no gait); from evaluation.fine_dt up to the study's coarsest", "s", optional_range(studied_step))
    widen_generations: int = _spec(0, "the ranges widen from the configured value (e.g. terrain.slope; 0 for "
                                   "rough, 1 for mass_scale), vary.widen_from of the way to their ends at generation "
                                   "0, all the way at this generation (0: the whole ranges from the start)",
                                   "", whole(0))
    widen_from: float = _spec(0.1, "the ranges' fraction at generation 0 when vary.widen_generations > 0", "",
                              unit_interval)
    validate: bool = _spec(False, "after the last generation, best.json is the genome of the last population (or "
                           "archive) that survives the most of a fixed battery — the configured conditions and each "
                           "varied quantity at either end of its range, the others as configured — then the "
                           "highest mean fitness over it", "", boolean)


@dataclass(frozen=True)
class Incremental:
    """A second stage (docs/howto/robust.md): after the run of ga.optimizer without [vary], the run's
    best genomes and their mutants start a second run under [vary] (incremental evolution). Off
    (generations = 0) by default."""

    generations: int = _spec(0, "generations of the second stage (0: off, one stage)", "", whole(0))
    optimizer: str = _spec("ga", "the second stage's optimizer: ga or cmaes (one that starts from given genomes)",
                           "", optimizer_name(second_stage=True))
    seeds: int = _spec(20, "at most this many of the first stage's genomes (a quality-diversity archive's "
                       "elites, else its last population) start the second stage", "", whole(1))
    min_distance: float = _spec(1.0, "a first-stage genome is a walker when, on flat ground with the posture "
                                "limits, it goes this far in evaluation.duration without a fall", "m", nonnegative)
    min_touchdowns: int = _spec(10, "... with at least this many alternating touchdowns (steps, not a shuffle)",
                                "", whole(0))


SECTIONS: dict[str, type] = {
    "body": Body, "ground": Ground, "terrain": Terrain, "cpg": Cpg,
    "genome": Genome, "start": Start, "evaluation": Evaluation, "ga": Ga, "objective": Objective, "qd": Qd,
    "vary": Vary, "incremental": Incremental,
}


@dataclass(frozen=True)
class Config:
    """The whole resolved configuration. Build it with `load_config`."""

    preset: str = "paper"
    body: Body = field(default_factory=Body)
    ground: Ground = field(default_factory=Ground)
    terrain: Terrain = field(default_factory=Terrain)
    cpg: Cpg = field(default_factory=Cpg)
    genome: Genome = field(default_factory=Genome)
    start: Start = field(default_factory=Start)
    evaluation: Evaluation = field(default_factory=Evaluation)
    ga: Ga = field(default_factory=Ga)
    objective: Objective = field(default_factory=Objective)
    qd: Qd = field(default_factory=Qd)
    vary: Vary = field(default_factory=Vary)
    incremental: Incremental = field(default_factory=Incremental)

    def replace(self, **sections: Mapping[str, Any]) -> Config:
        """A copy with some values changed, e.g. ``cfg.replace(evaluation={"duration": 1.0})``."""
        return _apply(self, {s: dict(v) for s, v in sections.items()}, "replace")

    def without_objective(self) -> Config:
        """This configuration with the objective's options off (the body, ground and terrain as they
        are): how a gait evolved under an objective is measured."""
        return _apply(self, {"objective": {name: f.default for name, f in Objective.__dataclass_fields__.items()}},
                      "replace")

    def without_vary(self) -> Config:
        """This configuration with [vary] off (no condition sets, no ranges) and one stage (no
        [incremental]): the fixed conditions it was configured with."""
        return _apply(self, {"vary": {"conditions": 0, "validate": False, **{name: () for name in VARIED}},
                             "incremental": {"generations": 0}}, "replace")

    def under_conditions(self, drawn: Mapping[str, Any]) -> Config:
        """This configuration under one of [vary]'s condition sets, {quantity: value} (VARIED, and a rough
        ground's "fourier_a", "fourier_b"): the drawn values in place (mass_scale scales [body]'s masses
        and Link 1's inertia) and [vary] off."""
        sections: dict[str, dict[str, Any]] = {}
        for name, value in drawn.items():
            if name in VARY_PLACES:
                section, key = VARY_PLACES[name]
                sections.setdefault(section, {})[key] = value
        if "mass_scale" in drawn:
            b, k = self.body, drawn["mass_scale"]
            sections["body"] = {"m": b.m * k, "m1": b.m1 * k, "m2": b.m2 * k, "link1_inertia": b.link1_inertia * k}
        return self.without_vary().replace(**sections)

    @property
    def n_genes(self) -> int:
        """Genome length of this configuration's layout (with the body genes of genome.body)."""
        return len(self.genes)

    @property
    def genes(self) -> tuple[Gene, ...]:
        """The genes of this configuration's layout, in genome order, then genome.body's."""
        return GENE_LAYOUTS[self.genome.layout] + (BODY_GENES if self.genome.body else ())


_PRESET_VALUES: dict[str, dict[str, dict[str, Any]]] = {
    "paper": {},
    "original": {
        "body": {"dynamics": "simplified"},
        "ground": {"b_x": 0.0, "b_y": 0.0, "mu": math.inf, "clip_normal": False},
        "genome": {"layout": "original", "weight_range": (-2.0, 0.0)},
        "evaluation": {"fitness": "rearmost"},
        # the original's form starts the hips at 3.14 rad in its own convention (2 pi - hip angle here)
        "start": {"hip_angle": 2 * math.pi - 3.14},
        "ga": {"crossover": 0.75, "mutation": 0.32, "mutation_operator": "scale"},
    },
    # round two of the robust-walking study's best candidate, qd+vary4+validate (docs/howto/robust.md):
    # the paper's body and physics, the tilt feedback a3, legs apart at placing, posture constraints and
    # survival scaling; MAP-Elites on flat ground for 30 iterations, then 30 GA generations from its
    # walkers under four condition sets a generation (the start's hold and height, and a slope range
    # widening from +-0.5 to +-5 deg over 20 generations), best.json validated on a fixed battery. It
    # does not reach the study's target; see the docs for what it does reach.
    "robust": {
        "genome": {"layout": "tilt"},
        "start": {"hip_split": 0.4},
        "objective": {"survival": True, "min_hip_height": 0.12, "max_tilt": 0.6},
        "ga": {"optimizer": "map-elites"},
        "incremental": {"generations": 30},
        "vary": {"conditions": 4, "hold": (0.1, 0.4), "hip_height": (0.2, 0.215), "slope": (-5.0, 5.0),
                 "widen_generations": 20, "widen_from": 0.1, "validate": True},
    },
}


def _apply(base: Config, values: Mapping[str, Any], source: str) -> Config:
    """Return `base` with nested `values` {section: {key: value}} applied and checked."""
    sections = {}
    for name, section_values in values.items():
        if name == "preset":
            continue
        if name not in SECTIONS:
            close = difflib.get_close_matches(name, list(SECTIONS), n=1)
            hint = f" (did you mean '{close[0]}'?)" if close else ""
            raise ConfigError(f"unknown section '{name}' in {source}{hint}; sections: {', '.join(SECTIONS)}")
        if not isinstance(section_values, Mapping):
            raise ConfigError(f"{name} in {source} must be a table of key = value")
        cls = SECTIONS[name]
        fields = {f.name: f for f in dataclasses.fields(cls)}
        current = getattr(base, name)
        changes = {}
        for key, value in section_values.items():
            if key not in fields:
                close = difflib.get_close_matches(key, list(fields), n=1)
                hint = f" (did you mean '{name}.{close[0]}'?)" if close else ""
                raise ConfigError(f"unknown key '{name}.{key}' in {source}{hint}")
            changes[key] = fields[key].metadata["check"](f"{name}.{key}", value)
        sections[name] = dataclasses.replace(current, **changes)
    cfg = dataclasses.replace(base, **sections)
    _check_whole(cfg)
    return cfg


def _check_whole(cfg: Config) -> None:
    """Checks that involve more than one value."""
    t = cfg.terrain
    if len(t.fourier_a) != len(t.fourier_b):
        raise ConfigError(f"terrain.fourier_b has {len(t.fourier_b)} values but terrain.fourier_a has "
                          f"{len(t.fourier_a)}: they must be the same length")
    if len(t.step_x) != len(t.step_height):
        raise ConfigError(f"terrain.step_height has {len(t.step_height)} values but terrain.step_x has "
                          f"{len(t.step_x)}: they must be the same length")
    ev = cfg.evaluation
    if ev.dt > ev.duration:
        raise ConfigError(f"evaluation.dt = {ev.dt!r} is invalid: must be <= evaluation.duration ({ev.duration})")
    warm_steps = cfg.cpg.warmup / ev.dt
    body_steps = ev.duration / ev.dt
    if warm_steps + body_steps > MAX_STEPS_PER_EVALUATION:
        raise ConfigError(
            f"evaluation.dt = {ev.dt!r} makes one evaluation {warm_steps:.3g} warm-up steps (cpg.warmup = "
            f"{cfg.cpg.warmup!r} s) + {body_steps:.3g} body steps (evaluation.duration = {ev.duration!r} s): "
            f"at most {MAX_STEPS_PER_EVALUATION:.0e} steps in all (about 20 s of one core); raise evaluation.dt "
            "or shorten cpg.warmup / evaluation.duration")
    if ev.fine_dt > ev.dt * (1 + 1e-12):
        raise ConfigError(f"evaluation.fine_dt = {ev.fine_dt!r} is invalid: must be <= evaluation.dt ({ev.dt!r} s), "
                          "the step it judges (set both, e.g. --dt 5e-6 --set evaluation.fine_dt=5e-6)")
    if ev.score_from_touchdown > 0 and ev.fitness != "hip":
        raise ConfigError(f"evaluation.score_from_touchdown = {ev.score_from_touchdown!r} is invalid with "
                          f"evaluation.fitness = {ev.fitness!r}: it counts the hip's progress (fitness = hip)")
    most = max_touchdowns(ev.duration - cfg.start.hold)
    if ev.score_from_touchdown > most:
        from .core.step import MIN_SWING
        raise ConfigError(f"evaluation.score_from_touchdown = {ev.score_from_touchdown!r} is invalid: at most {most} "
                          f"alternating touchdowns fit in the {ev.duration - cfg.start.hold:g} s after the hold "
                          f"(a touchdown follows at least {MIN_SWING} s in the air)")
    if ev.score_after > 0:
        if ev.fitness != "hip":
            raise ConfigError(f"evaluation.score_after = {ev.score_after!r} is invalid with evaluation.fitness = "
                              f"{ev.fitness!r}: it counts the hip's progress (fitness = hip)")
        if not cfg.start.hold + ev.score_after < ev.duration:
            raise ConfigError(f"evaluation.score_after = {ev.score_after!r} is invalid: start.hold "
                              f"({cfg.start.hold} s) + score_after must be < evaluation.duration ({ev.duration} s)")
    lo, hi = cfg.body.hip_range
    if not lo <= cfg.start.hip_angle <= hi:
        raise ConfigError(f"start.hip_angle = {cfg.start.hip_angle!r} is invalid: must lie in body.hip_range "
                          f"[{lo}, {hi}]")
    ob = cfg.objective
    if ob.push_impulse != 0.0 and not cfg.start.hold < ob.push_time < ev.duration:
        raise ConfigError(f"objective.push_time = {ob.push_time!r} is invalid: the push must land after start.hold "
                          f"({cfg.start.hold} s) and before evaluation.duration ({ev.duration} s)")
    split = cfg.start.hip_split
    if not _hips_in_range(cfg, split):
        raise ConfigError(f"start.hip_split = {split!r} is invalid: both hips (start.hip_angle +- split/2) must lie "
                          f"in body.hip_range [{lo}, {hi}]")
    lo, hi = cfg.body.knee_range
    if not lo <= cfg.start.knee_angle <= hi:
        raise ConfigError(f"start.knee_angle = {cfg.start.knee_angle!r} is invalid: must lie in "
                          f"body.knee_range [{lo}, {hi}]")
    qd = cfg.qd
    for name in ("ranges", "bins"):
        if len(getattr(qd, name)) != len(qd.descriptors):
            raise ConfigError(f"qd.{name} = {_plain(getattr(qd, name))!r} is invalid: one entry per descriptor of "
                              f"qd.descriptors ({len(qd.descriptors)})")
    if quality_diversity(cfg.ga.optimizer) and cfg.ga.population % qd.emitters:
        raise ConfigError(f"qd.emitters = {qd.emitters!r} is invalid: must divide ga.population "
                          f"({cfg.ga.population}) into equal batches")
    _check_vary(cfg)
    g = cfg.genome
    if g.body:
        gap = cfg.start.hip_height - (cfg.body.l1 + cfg.body.l2)
        if not gap > 0:
            raise ConfigError(f"genome.body = true needs the feet above the ground at placing: start.hip_height "
                              f"({cfg.start.hip_height} m) must exceed body.l1 + body.l2 "
                              f"({cfg.body.l1 + cfg.body.l2:.4g} m), the gap every evolved body is placed with")
        # against the [body] leg and the longest evolved one: an evolved body becomes the [body] of the
        # configuration it is measured under (cpg.genome.evolved_config), which must pass this check too
        shortest = g.body_l1_range[0] + g.body_l2_range[0]
        longest = max(cfg.body.l1 + cfg.body.l2, g.body_l1_range[1] + g.body_l2_range[1])
        if shortest < 0.5 * longest:
            raise ConfigError(f"genome.body_l1_range = {list(g.body_l1_range)!r} and genome.body_l2_range = "
                              f"{list(g.body_l2_range)!r} are invalid: the shortest leg ({shortest:.4g} m) must be "
                              f"at least half the longest, of the ranges and the [body] leg ({longest:.4g} m), "
                              "to stand over the posture limits")
    cells = math.prod(qd.bins)
    if cells > MAX_CELLS:
        raise ConfigError(f"qd.bins = {list(qd.bins)!r} is invalid: {cells} cells, at most {MAX_CELLS}")


def _check_vary(cfg: Config) -> None:
    """[vary]'s checks that involve other sections: every drawn condition set must be a valid configuration."""
    v = cfg.vary
    varied = [name for name in VARIED if getattr(v, name)]
    if not v.conditions:
        if varied:
            raise ConfigError(f"vary.{varied[0]} = {_plain(getattr(v, varied[0]))!r} is set but vary.conditions = 0: "
                              f"set vary.conditions >= 1 (or vary.{varied[0]} = [])")
        if v.validate:
            raise ConfigError("vary.validate = true is invalid with vary.conditions = 0: it validates a run under "
                              "varied conditions (set vary.conditions >= 1 and a range, or vary.validate = false)")
        return
    if not varied:
        raise ConfigError(f"vary.conditions = {v.conditions} is invalid: no range of vary is set (one of "
                          f"{', '.join('vary.' + n for n in VARIED)})")
    if v.slope and cfg.objective.slopes:
        raise ConfigError(f"vary.slope = {list(v.slope)!r} is invalid with objective.slopes set: choose one")
    hold_max = v.hold[1] if v.hold else cfg.start.hold
    if v.push_impulse or cfg.objective.push_impulse:
        lo, hi = v.push_time or (cfg.objective.push_time, cfg.objective.push_time)
        if not (hold_max < lo and hi < cfg.evaluation.duration):
            raise ConfigError(f"vary.push_time = {[lo, hi]!r} is invalid: every push must land after the longest "
                              f"hold ({hold_max} s) and before evaluation.duration ({cfg.evaluation.duration} s)")
    if v.hip_split and not _hips_in_range(cfg, max(abs(s) for s in v.hip_split)):
        lo, hi = cfg.body.hip_range
        raise ConfigError(f"vary.hip_split = {list(v.hip_split)!r} is invalid: both hips (start.hip_angle +- "
                          f"split/2) must lie in body.hip_range [{lo}, {hi}]")
    _check_vary_corners(cfg)


def _vary_corners(cfg: Config) -> Iterator[tuple[dict[str, float], Callable[[], Config]]]:
    """Every corner of the box of [vary]'s ranges (each varied quantity at either end; drawn values never
    leave the box: `cpgwalk.evaluation.vary.draw_conditions`): (the drawn values, a function that gives
    that condition set's configuration or raises its ConfigError)."""
    v = cfg.vary
    varied = [name for name in VARIED if getattr(v, name)]
    for ends in itertools.product((0, 1), repeat=len(varied)):
        drawn = {name: getattr(v, name)[e] for name, e in zip(varied, ends, strict=True)}
        full = dict(drawn)
        if "rough" in drawn:  # its harmonics' coefficients: only their count matters to the checks
            full.update(fourier_a=(0.0,) * v.rough_harmonics, fourier_b=(0.0,) * v.rough_harmonics)
        yield drawn, functools.partial(cfg.under_conditions, full)


def _corner_error(cfg: Config, drawn: dict[str, float], exc: ConfigError) -> ConfigError:
    """The one-line error of a condition set at a corner of [vary]'s box: naming the range when one varies."""
    if len(drawn) == 1:
        (name, value), = drawn.items()
        return ConfigError(f"vary.{name} = {_plain(getattr(cfg.vary, name))!r} is invalid: at its end {value:g} the "
                           f"conditions are not a valid configuration: {exc}")
    where = ", ".join(f"vary.{name} at {value:g}" for name, value in drawn.items())
    return ConfigError(f"vary's ranges are invalid together: with {where} the conditions are not a valid "
                       f"configuration: {exc}")


@functools.lru_cache(maxsize=64)
def _check_vary_corners(cfg: Config) -> None:
    """Every condition set [vary] can draw is a valid configuration, checked at every corner of the box of
    ranges: enough for the checks of `_check_whole`, each of which holds on a box when it holds at its
    corners (bounds on a value, a sum or a difference)."""
    for drawn, config_at in _vary_corners(cfg):
        try:
            config_at()
        except ConfigError as exc:
            raise _corner_error(cfg, drawn, exc) from None


def check_scorable(cfg: Config) -> None:
    """A configuration a search can score (`cpgwalk evolve` checks it before a run directory is made):
    its hold, and every hold [vary] can draw, leaves time to score. A configuration held all along is
    still a valid one to simulate."""
    def check(c: Config) -> None:
        if not c.start.hold < c.evaluation.duration:
            raise ConfigError(f"start.hold = {c.start.hold!r} is invalid: it leaves nothing to score; must be < "
                              f"evaluation.duration ({c.evaluation.duration} s)")
    check(cfg)
    if cfg.vary.conditions:
        for drawn, config_at in _vary_corners(cfg):
            try:
                check(config_at())
            except ConfigError as exc:
                raise _corner_error(cfg, drawn, exc) from None


def max_touchdowns(seconds: float) -> int:
    """The most alternating touchdowns there can be in `seconds`: each foot's touchdowns are at least
    MIN_SWING s apart (a touchdown ends that long in the air: `cpgwalk.core.step`), both feet count."""
    from .core.step import MIN_SWING
    return 2 * (int(max(seconds, 0.0) / MIN_SWING) + 1)


def _hips_in_range(cfg: Config, split: float) -> bool:
    """Both hips at placing, start.hip_angle +- split / 2, within body.hip_range."""
    lo, hi = cfg.body.hip_range
    return lo <= cfg.start.hip_angle - abs(split) / 2 and cfg.start.hip_angle + abs(split) / 2 <= hi


def parse_override(text: str) -> tuple[str, str, Any]:
    """Parse ``section.key=value`` (value in TOML syntax; bare words are strings)."""
    if "=" not in text or "." not in text.split("=", 1)[0]:
        raise ConfigError(f"--set {text!r} is invalid: expected section.key=value, e.g. ground.mu=0.8")
    path, raw = text.split("=", 1)
    section, key = path.strip().split(".", 1)
    raw = raw.strip()
    try:
        value = tomllib.loads(f"v = {raw}")["v"]
    except tomllib.TOMLDecodeError:
        value = raw
    return section, key, value


def load_config(path: str | Path | None = None, preset: str = "paper",
                overrides: Mapping[str, Any] | list[str] | None = None, base: Config | None = None) -> Config:
    """Resolve a configuration: the preset, then a TOML file, then overrides.

    `overrides` is either a list of ``"section.key=value"`` strings or a mapping
    ``{"section.key": value}`` / ``{"section": {"key": value}}``. `base`: a resolved configuration
    (e.g. a run's) to start from instead of the preset; the file and the overrides apply on top of
    it. Raises `ConfigError`.
    """
    if preset not in PRESETS:
        close = difflib.get_close_matches(str(preset), PRESETS, n=1)
        hint = f" (did you mean '{close[0]}'?)" if close else ""
        raise ConfigError(f"preset = {preset!r} is invalid{hint}: allowed: {', '.join(PRESETS)}")
    cfg = base if base is not None else _apply(Config(preset=preset), _PRESET_VALUES[preset], f"preset {preset}")
    if path is not None:
        from .files import read_toml
        p = Path(path)
        data = read_toml(p, "config")
        file_preset = data.get("preset", cfg.preset)
        if file_preset not in PRESETS:
            raise ConfigError(f"preset = {file_preset!r} in {p} is invalid: allowed: {', '.join(PRESETS)}")
        if base is None and all(section in data for section in STORED_SECTIONS):
            # a whole stored configuration (a run's config.toml, `config show`): what it lacks — a section
            # or key of a later version — is that option's default, not the preset's present value
            cfg = _apply(Config(preset=file_preset), data, str(p))
        else:
            if file_preset != cfg.preset and base is None:  # the file's preset is the base its values refer to
                cfg = load_config(None, file_preset)
            cfg = _apply(cfg, data, str(p))
    if overrides:
        nested: dict[str, dict[str, Any]] = {}
        items = overrides.items() if isinstance(overrides, Mapping) else (
            ((s + "." + k), v) for s, k, v in map(parse_override, overrides))
        for name, value in items:
            if isinstance(value, Mapping) and "." not in name:
                nested.setdefault(name, {}).update(value)
                continue
            if "." not in name:
                raise ConfigError(f"override {name!r} is invalid: expected section.key")
            section, key = name.split(".", 1)
            nested.setdefault(section, {})[key] = value
        cfg = _apply(cfg, nested, "overrides")
    _check_whole_steps(cfg)
    return cfg


def _check_whole_steps(cfg: Config) -> None:
    """A configuration given (`load_config`): evaluation.duration and start.hold whole numbers of both
    evaluation.dt and evaluation.fine_dt, so that the search and the judging run the same body time. (The
    holds [vary] draws are rounded to the nearest step.)"""
    ev = cfg.evaluation
    for key, seconds in (("evaluation.duration", ev.duration), ("start.hold", cfg.start.hold)):
        for step_key, step in (("evaluation.dt", ev.dt), ("evaluation.fine_dt", ev.fine_dt)):
            n = seconds / step
            if abs(n - round(n)) > 1e-6 * max(1.0, n):
                raise ConfigError(f"{key} = {seconds!r} is invalid: must be a whole number of {step_key} "
                                  f"({step!r} s): {n:.6g} steps")


def config_to_dict(cfg: Config) -> dict[str, Any]:
    """Nested plain dict (lists for tuples), as written to config.toml."""
    out: dict[str, Any] = {"preset": cfg.preset}
    for name in SECTIONS:
        sec = getattr(cfg, name)
        out[name] = {f.name: _plain(getattr(sec, f.name)) for f in dataclasses.fields(sec)}
    return out


def _plain(v: Any) -> Any:
    if isinstance(v, tuple):
        return [_plain(x) for x in v]
    return v


def config_to_toml(cfg: Config, comments: bool = True) -> str:
    """The resolved configuration as TOML text (values written by tomli-w), with units and
    descriptions as comments, and the layout's gene table as a comment after [genome]."""
    lines = [tomli_w.dumps({"preset": cfg.preset}).rstrip(), ""]
    for name, cls in SECTIONS.items():
        lines.append(f"[{name}]")
        sec = getattr(cfg, name)
        for f in dataclasses.fields(cls):
            if comments:
                unit = f" [{f.metadata['unit']}]" if f.metadata["unit"] else ""
                lines.append(f"# {f.metadata['doc']}{unit}")
            lines.append(tomli_w.dumps({f.name: _plain(getattr(sec, f.name))}).rstrip())
        if comments and name == "genome":
            lines.append(f"# the {cfg.genome.layout} layout's {cfg.n_genes} genes, each in [0, 1]:")
            for i, gene in enumerate(cfg.genes):
                how = (f"-> {gene.parameter} in genome.{gene.range_key} {list(getattr(sec, gene.range_key))}"
                       if gene.kind == "value" else f"-> {gene.parameter} on when >= {sec.switch_threshold}")
                lines.append(f"#   {i:2d} {gene.name:<10} {how}")
        lines.append("")
    return "\n".join(lines)


# the sections every stored configuration has had (config_to_toml writes them all): a file with all of
# them is read as a whole configuration
STORED_SECTIONS = ("body", "ground", "terrain", "cpg", "genome", "start", "evaluation", "ga")


def config_from_dict(data: Mapping[str, Any]) -> Config:
    """Rebuild a Config from `config_to_dict` output (e.g. a run's config.toml). A value the stored
    configuration lacks (a section or key added by a later version) takes its field's default — the
    option off — not the preset's present value: an old run reads back as it ran."""
    preset = data.get("preset", "paper")
    if preset not in PRESETS:
        raise ConfigError(f"preset = {preset!r} in the stored config is invalid: allowed: {', '.join(PRESETS)}")
    return _apply(Config(preset=preset), {k: v for k, v in data.items() if k != "preset"}, "stored config")

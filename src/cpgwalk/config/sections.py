"""The configuration's sections (docs/model.md): frozen dataclasses whose fields carry each value's
default, documentation, unit and check (`values.spec_field`). Units are SI; angles in radians unless a
field says degrees."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any

from ..spec.genes import DEFAULT_TEMPLATE, GENE_LAYOUTS, NEURONS
from .values import (
    Check,
    boolean,
    connection_template,
    descriptor_names,
    eight,
    finite,
    floats,
    interval,
    intervals,
    margin_degrees,
    nonnegative,
    nonnegative_interval,
    nonnegative_or_inf,
    one_of,
    optimizer_name,
    optional_range,
    positive,
    positive_interval,
    positive_or_inf,
    pushes_list,
    slope_degrees,
    slopes_degrees,
    slopes_list,
    studied_step,
    text,
    unit_interval,
    unit_interval_pair,
    whole,
    whole_numbers,
)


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
    touchdown: str = _spec("first-step", "where a touchdown fixes the contact's anchor: first-step (the foot's "
                           "position at the first body step below the ground, the original's rule) or crossing "
                           "(where the foot's path within that step crosses the ground, eq. 4.1b; the paper and "
                           "robust presets' choice)", "",
                           one_of("first-step", "crossing"))


@dataclass(frozen=True)
class Terrain:
    """docs/model.md §4: p(x) = x tan(slope) + Fourier series + steps + ramps."""

    slope: float = _spec(0.0, "ground slope (positive = uphill ahead)", "deg", slope_degrees)
    fourier_a: tuple = _spec((), "cosine coefficients a_k, k = 1..K", "m", floats)
    fourier_b: tuple = _spec((), "sine coefficients b_k, k = 1..K", "m", floats)
    wavelength: float = _spec(1.0, "Fourier base wavelength lambda", "m", positive)
    step_x: tuple = _spec((), "positions of steps", "m", floats)
    step_height: tuple = _spec((), "heights of steps (rise at step_x)", "m", floats)
    ramp_x: tuple = _spec((), "positions where the slope changes, increasing", "m", floats)
    ramp_slope: tuple = _spec((), "the ground's slope beyond each ramp_x (a kink, no jump)", "deg", slopes_degrees)

    @property
    def is_plane(self) -> bool:
        """No Fourier term, step or ramp is listed: p(x) = x tan(slope), the kernels' plane variant."""
        return not self.fourier_a and not self.step_x and not self.ramp_x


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
    slope_filter: float = _spec(0.5, "slope layout and cpg.repertoire: each touchdown moves the sensed gradient "
                                "this fraction of the way to the line through both feet (eq. 5.10; 1: no filtering)",
                                "", unit_interval)
    slope_min_span: float = _spec(0.05, "slope layout and cpg.repertoire: a touchdown re-measures the gradient "
                                  "only when the feet are at least this far apart along x (eq. 5.10)", "m",
                                  nonnegative)
    slope_limit: float = _spec(0.2, "slope layout and cpg.repertoire: the sensed gradient is held within +- "
                               "this (0.2: 11.3 degrees)", "", nonnegative)
    repertoire: str = _spec("", "a repertoire's JSON file (`cpgwalk repertoire`; relative to the config file "
                            "that names it): the elite whose slope is nearest the sensed one drives the CPG (eq. "
                            "5.13); empty: none", "", text)
    repertoire_mode: str = _spec("switch", "cpg.repertoire: switch (one elite drives the CPG, eq. 5.13) or "
                                 "interpolate (the parameters a linear function of the sensed gradient between the "
                                 "two elites around it, eq. 5.19)", "", one_of("switch", "interpolate"))
    switch_dwell: int = _spec(0, "cpg.repertoire: touchdowns a gait is held after a switch before the next switch "
                              "(eq. 5.18; 0: a switch at any touchdown)", "touchdowns", whole(0, 1000))
    switch_margin: float = _spec(0.0, "cpg.repertoire: a switch waits until the sensed gradient lies past the "
                                 "driving elite's band by more than tan(this) (eq. 5.18; 0: no hysteresis)", "deg",
                                 margin_degrees)
    switch_graph: bool = _spec(True, "cpg.repertoire: follow the repertoire's checked switches (a switch it does "
                               "not allow goes through the nearest chain of allowed ones, or is not taken); false: "
                               "every switch allowed", "", boolean)


@dataclass(frozen=True)
class Genome:
    """docs/model.md §6: gene layout and ranges (genes live in [0, 1])."""

    layout: str = _spec("paper", "paper (25 genes), original (22 genes), tilt (27: paper + the tilt feedback a3), "
                        "balance (31: tilt + foot placement a4 and touchdown phase reset), slope (41: balance + "
                        "the sensed slope, its term a5 into the hips and nine parameters scheduled on it), gyro "
                        "(33: balance + the tilt's rate a6) or reflex (45: balance + the servo reflexes, eqs. "
                        "5.15-5.17)",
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
    gyro_feedback_range: tuple = _spec((-0.5, 0.5), "tilt-rate feedback gain a6 (gyro layout, eq. 5.14)", "s/rad",
                                       interval)
    reset_range: tuple = _spec((0.0, 1.0), "touchdown phase-reset strength (balance layout, eq. 5.9)", "",
                               unit_interval_pair)
    swing_gain_range: tuple = _spec((0.0, 20.0), "reflex layout: the swing hip's tracking gain (eq. 5.15)", "1/rad",
                                    interval)
    swing_target_range: tuple = _spec((-0.5, 0.5), "reflex layout: the swing thigh's target angle phi0 (eq. 5.15)",
                                      "rad", interval)
    swing_distance_range: tuple = _spec((-10.0, 10.0), "reflex layout: the swing target's c_d (eq. 5.15)", "rad/m",
                                        interval)
    swing_velocity_range: tuple = _spec((-2.0, 2.0), "reflex layout: the swing target's c_v (eq. 5.15)", "rad s/m",
                                        interval)
    step_gain_range: tuple = _spec((0.0, 100.0), "reflex layout: the stepping reflex's hip and knee gains (eq. "
                                   "5.16)", "1/m", interval)
    step_nominal_range: tuple = _spec((-0.05, 0.1), "reflex layout: the nominal capture point ahead of the stance "
                                      "foot (eq. 5.16)", "m", interval)
    step_band_range: tuple = _spec((0.0, 0.05), "reflex layout: the stepping reflex's dead band (eq. 5.16)", "m",
                                   nonnegative_interval)
    torso_gain_range: tuple = _spec((0.0, 10.0), "reflex layout: the torso's gain through the stance hip (eq. "
                                    "5.17)", "1/rad", interval)
    torso_target_range: tuple = _spec((-0.3, 0.3), "reflex layout: Link 1's target tilt (eq. 5.17)", "rad",
                                      interval)
    slope_feedback_range: tuple = _spec((-10.0, 10.0), "slope term a5: the sensed gradient into both hips (slope "
                                        "layout, eq. 5.12)", "", interval)
    schedule_range: float = _spec(0.5, "slope layout: at a gradient of tan 5 deg a schedule gene's extreme moves "
                                  "its parameter by this fraction of the parameter's range (eq. 5.11)", "",
                                  nonnegative)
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
    push_count: int = _spec(1, "pushes in each pushed walk: the push (objective.push_impulse, or each of "
                            "objective.pushes) and push_count - 1 more, objective.push_interval apart, each "
                            "opposite in sign to the one before (1: the one push)", "", whole(1))
    push_interval: float = _spec(1.0, "time between the pushes of a train (objective.push_count > 1)", "s",
                                 positive)
    pushes: tuple = _spec((), "score each genome under each of these [impulse, time] pushes (N s, s; impulse 0: "
                          "none), crossed with objective.slopes and combined by objective.aggregate, instead of "
                          "objective.push_impulse; empty: the one push of objective.push_impulse", "", pushes_list)
    survival: bool = _spec(False, "a fall scales a positive fitness by the fraction of evaluation.duration "
                           "survived (fitness x t_fall / duration): a lunge no longer pays", "", boolean)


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


# select.battery = target: the pushes land this long after objective.push_time (s), a quarter of a 0.2 s step apart
BATTERY_PUSH_PHASES = (0.0, 0.05, 0.1, 0.15)
# objective values that leave one push, objective.push_impulse's (or none): no objective.pushes, no train
ONE_PUSH = MappingProxyType({"pushes": (), "push_count": 1})
VARIED = ("slope", "hold", "hip_height", "hip_split", "theta1", "push_impulse", "push_time", "mu", "mass_scale",
          "rough", "dt")  # vary's ranges, in the order they are drawn (cpgwalk.evaluation.vary)
# where each varied quantity (and the rough ground's coefficients) goes in a configuration; mass_scale
# scales [body]'s masses and rough is drawn into fourier_a/b (`Config.under_conditions`)
VARY_PLACES = {"slope": ("terrain", "slope"), "hold": ("start", "hold"), "hip_height": ("start", "hip_height"),
               "hip_split": ("start", "hip_split"), "theta1": ("start", "theta1"),
               "push_impulse": ("objective", "push_impulse"), "push_time": ("objective", "push_time"),
               "mu": ("ground", "mu"), "fourier_a": ("terrain", "fourier_a"), "fourier_b": ("terrain", "fourier_b"),
               "dt": ("evaluation", "dt")}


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
    objective_pushes: bool = _spec(True, "the second stage scores under objective.pushes and the push train "
                                   "(objective.push_count) too (false: the first stage only; [vary]'s pushes may "
                                   "then stand in for them)", "", boolean)


@dataclass(frozen=True)
class Select:
    """How best.json is chosen after the last generation (docs/howto/robust.md, "The choice of the best"): the
    search's best genome, or the candidate that counts the most of a battery of conditions at the fine step,
    then the highest mean fitness over it (`evolution.select`)."""

    battery: str = _spec("none", "none (the search's best), bounds (the configured conditions and each varied "
                         "quantity of [vary] at either end of its range, the others as configured; a candidate "
                         "counts a condition it survives) or target (the robust-walking target's: the configured "
                         "conditions, every whole degree of vary.slope's range, pushes of select.push forward and "
                         "backward at four phases, each start quantity varied at either end; a candidate counts a "
                         "condition it walks: no fall and a fitness >= 0.5 m)", "", one_of("none", "bounds", "target"))
    candidates: str = _spec("population", "the battery's candidates: population (the last population or archive, "
                            "with the best so far) or run (also every genome of a two-stage run's first stage: its "
                            "MAP-Elites archive)", "", one_of("population", "run"))
    gate: bool = _spec(False, "select.battery = target: the genomes that, under the configured conditions, walk >= "
                       "1 m without a fall, step (>= 10 touchdowns), stay upright (|theta1| <= 0.6 rad, mean hip >= "
                       "0.12 m) and slide <= 0.2 m a metre are chosen among (none: every genome); the count ranks "
                       "among them", "", boolean)
    push: float = _spec(0.05, "select.battery = target: the pushes' impulse, forward and backward, at "
                        "objective.push_time + 0, 0.05, 0.1, 0.15 s (0: no pushes)", "N s", nonnegative)


SECTIONS: dict[str, type] = {
    "body": Body, "ground": Ground, "terrain": Terrain, "cpg": Cpg,
    "genome": Genome, "start": Start, "evaluation": Evaluation, "ga": Ga, "objective": Objective, "qd": Qd,
    "vary": Vary, "incremental": Incremental, "select": Select,
}

# [vary]'s keys of the choice of best.json before it had a section of its own: a stored config.toml that has
# them reads (with a note) as the [select] values they meant (`resolve.moved_to_select`)
MOVED_TO_SELECT = ("validate", "battery", "validate_from", "battery_gate", "battery_push")


# Options that did not pay, removed by docs/architecture.md's rule ("Options and the rule they pass"):
# "section.key": (the value at which a stored configuration reads as it ran, the last commit that had it, where
# the study keeps what it measured). A stored config.toml with the key at that value reads with the key dropped;
# any other value is refused, naming the commit.
REMOVED: dict[str, tuple[object, str, str]] = {
    "vary.battery_draws": (0, "b431b6e", "docs/study/round-3.md#the-preset-now"),
    "incremental.neutral_slope": (False, "b431b6e",
                                  "docs/study/round-3.md#a-cpg-that-senses-the-slope-round-threes-lever-3"),
}

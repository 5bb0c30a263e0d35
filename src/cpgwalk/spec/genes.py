"""The gene tables (docs/model.md §6), declared once: the neurons, the connection template, every gene of
every layout with its parameter, range key and unit, and the body genes. Decoding, genome files,
`config show`, the docs and the CLI read them."""

from __future__ import annotations

from dataclasses import dataclass

from .params import SCHEDULED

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
    least `genome.switch_threshold` (off: the parameter is 0); a schedule gene (the slope layout)
    maps onto its base parameter's change per unit of the sensed gradient, p1 in
    [-c, c] with c = genome.schedule_range (hi - lo) / SCHEDULE_GRADIENT (eq. 5.11; 0 where the base
    parameter is switched off)."""

    name: str             # as in genome files, e.g. "w1" or "w1_on"
    parameter: str        # the decoded parameter it sets (cpgwalk.cpg.genome.PARAM_NAMES)
    kind: str             # "value", "switch" or "schedule"
    range_key: str = ""   # value and schedule genes: the genome section's key of its (base parameter's) range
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
_A6 = _value("a6", "gyro_feedback_range", "Link 1's rate of tilt into both hips' flexors (eq. 5.14)", "s/rad")
_RESET = _value("reset", "reset_range", "touchdown phase reset: how far the hip units' states move to the set "
                "phase at a touchdown (eq. 5.9)")

# the slope layout's schedule: a gene for each of SCHEDULED (eq. 5.11), p = p0 + p1 g on the sensed ground
# gradient g (eq. 5.10), over its base parameter's range
_BASE_RANGES = {"tau": "tau_range", "tau_prime": "tau_prime_range", "beta": "beta_range", "u0": "u0_range",
                "a1": "feedback_range", "a2": "feedback_range", "a3": "tilt_feedback_range",
                "a4": "placement_feedback_range", "reset": "reset_range"}
assert tuple(_BASE_RANGES) == SCHEDULED
_A5 = _value("a5", "slope_feedback_range", "the sensed gradient into both hips' flexors (eq. 5.12)")
# the reflex layout's servo reflexes (eqs. 5.15-5.17): added to the joints' commanded speed, not to a neuron
_REFLEX = (
    _value("swing_gain", "swing_gain_range", "swing hip: gain of its tracking of the world-frame target (eq. 5.15)",
           "1/rad"),
    _value("swing_target", "swing_target_range", "swing hip: the target's thigh angle phi0 from the vertical "
           "(eq. 5.15)", "rad"),
    _value("swing_distance", "swing_distance_range", "swing hip: the target's c_d, per metre of the centre of "
           "mass ahead of the stance foot (eq. 5.15)", "rad/m"),
    _value("swing_velocity", "swing_velocity_range", "swing hip: the target's c_v, per m/s of the centre of "
           "mass's velocity (eq. 5.15)", "rad s/m"),
    _value("step_hip", "step_gain_range", "stepping reflex: the swing hip's speed per metre of capture-point "
           "error beyond the band (eq. 5.16)", "1/m"),
    _value("step_knee", "step_gain_range", "stepping reflex: the swing knee's extension per metre of "
           "capture-point error beyond the band (eq. 5.16)", "1/m"),
    _value("step_nominal", "step_nominal_range", "stepping reflex: the nominal capture point ahead of the stance "
           "foot (eq. 5.16)", "m"),
    _value("step_band", "step_band_range", "stepping reflex: the dead band around the nominal capture point "
           "(eq. 5.16)", "m"),
    _value("torso_gain", "torso_gain_range", "torso: the stance hip's speed per radian of Link 1's tilt from its "
           "target (eq. 5.17)", "1/rad"),
    _value("torso_target", "torso_target_range", "torso: Link 1's target tilt (eq. 5.17)", "rad"),
    _switch("swing_gain"), _switch("step_hip"), _switch("step_knee"), _switch("torso_gain"),
)
# a reflex's targets are 0 where every gain that reads them is switched off (so that a reflex off is all 0)
REFLEX_TARGETS = {("swing_gain",): ("swing_target", "swing_distance", "swing_velocity"),
                  ("step_hip", "step_knee"): ("step_nominal", "step_band"), ("torso_gain",): ("torso_target",)}
_SCHEDULE = tuple(Gene(f"{name}_slope", f"{name}_slope", "schedule", key,
                       doc=f"{name}'s change per unit of the sensed gradient (eq. 5.11)")
                  for name, key in _BASE_RANGES.items())


@dataclass(frozen=True)
class FeedbackPath:
    """One sensory feedback path into the CPG (docs/model.md §5), declared once: its genes (in layout
    order), the decoded parameters that carry its gains (a path whose gains are all 0 does nothing), the
    model vector's flag the kernels test before computing it (`core.layout`'s name; "": always computed,
    its gain 0 where off), what a real walker senses for it, and what a host that senses nothing (the
    hardware host, `hardware.host.HostCpg`) says when the path's gains are set. Its arithmetic is the
    kernels' (docs/architecture.md, "A feedback path")."""

    name: str
    equations: str
    genes: tuple[Gene, ...]
    parameters: tuple[str, ...]
    model_flag: str = ""
    senses: str = ""
    unsensed: str = ""  # "": a host without sensors runs it (from the commanded pose)


FEEDBACK_PATHS: dict[str, FeedbackPath] = {path.name: path for path in (
    FeedbackPath("joint", "5.5, 5.6", (_A1, _A2, _switch("a1"), _switch("a2")), ("a1", "a2"),
                 senses="the hip and knee angles (the servos' positions)"),
    FeedbackPath("tilt", "5.7", (_A3, _switch("a3")), ("a3",), senses="Link 1's tilt (an IMU)",
                 unsensed="the tilt feedback: no tilt is sensed"),
    FeedbackPath("placement", "5.8", (_A4, _switch("a4")), ("a4",), "M_PLACEMENT",
                 senses="the body's horizontal velocity", unsensed="foot placement: no velocity is sensed"),
    FeedbackPath("reset", "5.9", (_RESET, _switch("reset")), ("reset",), "M_RESET",
                 senses="the feet's touchdowns (contact switches)"),
    FeedbackPath("slope", "5.10-5.12", (_A5, *_SCHEDULE), ("a5", *(gene.parameter for gene in _SCHEDULE)),
                 "M_SENSED", senses="the feet's contacts, the joint angles and Link 1's tilt (the line through both "
                 "feet at each touchdown)",
                 unsensed="the sensed slope: no tilt or foot contact is sensed, so the gradient stays 0 and the "
                 "flat-ground parameters run"),
    FeedbackPath("gyro", "5.14", (_A6, _switch("a6")), ("a6",), "M_GYRO",
                 senses="Link 1's rate of tilt (an IMU's gyroscope, or its tilt differenced over a control step)",
                 unsensed="the tilt-rate feedback: no rate of tilt is sensed"),
    FeedbackPath("reflex", "5.15-5.17", _REFLEX, tuple(gene.parameter for gene in _REFLEX[:10]), "M_REFLEX",
                 senses="the joint angles, Link 1's tilt (an IMU), the feet's contacts and the centre of mass's "
                 "horizontal velocity",
                 unsensed="the servo reflexes: no tilt, contact or velocity is sensed"),
)}

# each layout: its genes before the feedback paths, then its paths' genes in order
_PAPER_BASE = (_value("w", "w_range", "flexor-extensor weight in every unit"), _U0, _TAU, _TAU_PRIME, _BETA,
               *_WEIGHTS, *_WEIGHT_SWITCHES)
LAYOUT_PATHS: dict[str, tuple[str, ...]] = {
    "paper": ("joint",),
    "original": ("joint",),
    # the paper's genes and a vestibular path: Link 1's tilt fed to both hip units (eq. 5.7)
    "tilt": ("joint", "tilt"),
    # tilt's genes and two balance paths: foot placement (eq. 5.8) and touchdown phase resetting (eq. 5.9)
    "balance": ("joint", "tilt", "placement", "reset"),
    # balance's and the sensed slope: the slope term a5 into both hips (eq. 5.12) and the schedule (eq. 5.11)
    "slope": ("joint", "tilt", "placement", "reset", "slope"),
    # balance's and the rate of Link 1's tilt into both hips (eq. 5.14): with the tilt, a PD of the body's pitch
    "gyro": ("joint", "tilt", "placement", "reset", "gyro"),
    # balance's and the servo reflexes (eqs. 5.15-5.17): swing-hip placement in the world frame, a stepping
    # reflex on the capture point and the torso held through the stance hip, on the joints' commanded speed
    "reflex": ("joint", "tilt", "placement", "reset", "reflex"),
}
# the original's layout keeps the stored network's order, and its feedback gains have no switches
_ORIGINAL = (*_WEIGHTS, *_WEIGHT_SWITCHES, _U0, _TAU, _TAU_PRIME, _BETA, _A1, _A2)
GENE_LAYOUTS: dict[str, tuple[Gene, ...]] = {
    layout: _ORIGINAL if layout == "original" else
    _PAPER_BASE + tuple(gene for name in paths for gene in FEEDBACK_PATHS[name].genes)
    for layout, paths in LAYOUT_PATHS.items()}
# the gradient at which a schedule gene's extreme moves its parameter by genome.schedule_range of its
# range: 5 degrees, the target's steepest slope
SCHEDULE_GRADIENT = 0.08748866352592401  # tan(5 deg)


def layouts_with(path: str) -> tuple[str, ...]:
    """The layouts whose CPG has this feedback path."""
    return tuple(layout for layout, paths in LAYOUT_PATHS.items() if path in paths)


# the layouts whose feedback paths (eqs. 5.8, 5.9) the kernels compute
BALANCE_LAYOUTS = layouts_with("placement")
assert BALANCE_LAYOUTS == layouts_with("reset")


def scheduled_ranges(genome) -> tuple[tuple[float, float], ...]:
    """The ranges (lo, hi) of SCHEDULED's parameters in a genome section (`config.Genome`), which hold
    their scheduled values (eq. 5.11)."""
    return tuple(tuple(getattr(genome, key)) for key in _BASE_RANGES.values())


# the layouts whose CPG senses the slope and schedules its parameters on it (eqs. 5.10-5.12)
SENSED_LAYOUTS = layouts_with("slope")
# the layouts whose CPG feeds the rate of Link 1's tilt to the hips (eq. 5.14)
GYRO_LAYOUTS = layouts_with("gyro")
REFLEX_LAYOUTS = layouts_with("reflex")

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

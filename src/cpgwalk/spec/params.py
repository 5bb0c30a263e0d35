"""The decoded parameter vector the compiled core reads (one row per individual), declared once: the
genome's decoding (`cpgwalk.cpg.genome`) writes it and the kernels (`cpgwalk.core`) read it, both by
these indices."""

from __future__ import annotations

# in this order; a name is also the parameter a gene sets (`cpgwalk.spec.genes.Gene.parameter`)
PARAM_NAMES = ("tau", "tau_prime", "beta", "u0", "w") + tuple(f"w{i}" for i in range(1, 9)) + (
    "a1", "a2", "a3", "a4", "reset",
    "body_m", "body_m1", "body_l1", "body_m2", "body_l2", "body_link1_inertia",  # genome.body (else 0: unused)
    # the slope layout (docs/model.md §5, the sensed slope): the slope term into the hips, then each
    # scheduled parameter's change per unit of the sensed gradient (p = p0 + p1 g, eq. 5.11)
    "a5", "tau_slope", "tau_prime_slope", "beta_slope", "u0_slope", "a1_slope", "a2_slope", "a3_slope", "a4_slope",
    "reset_slope",
    "a6",  # the gyro layout's tilt-rate feedback into the hips (eq. 5.14)
    # the reflex layout's servo reflexes (docs/model.md §5, eqs. 5.15-5.17), added to the joints' commanded speed:
    # the swing hip's target in the world frame (gain, phi0, c_d, c_v), the stepping reflex on the capture point
    # (hip gain, knee gain, nominal, dead band) and the torso held through the stance hip (gain, target)
    "swing_gain", "swing_target", "swing_distance", "swing_velocity",
    "step_hip", "step_knee", "step_nominal", "step_band",
    "torso_gain", "torso_target")
N_PARAMS = len(PARAM_NAMES)

P_TAU = PARAM_NAMES.index("tau")              # hip time constant (s; knees x cpg.knee_tau_ratio)
P_TAU_PRIME = PARAM_NAMES.index("tau_prime")  # hip adaptation time constant (s)
P_BETA = PARAM_NAMES.index("beta")
P_U0 = PARAM_NAMES.index("u0")
P_W = PARAM_NAMES.index("w")
P_W1 = PARAM_NAMES.index("w1")                # w1..w8 at P_W1..P_W1 + 7
P_A1 = PARAM_NAMES.index("a1")
P_A2 = PARAM_NAMES.index("a2")
P_A3 = PARAM_NAMES.index("a3")
P_A4 = PARAM_NAMES.index("a4")                # the balance layout's placement gain (eq. 5.8)
P_RESET = PARAM_NAMES.index("reset")          # and its phase-reset strength (eq. 5.9)
P_BODY = PARAM_NAMES.index("body_m")          # genome.body: m, m1, l1, m2, l2, link1_inertia at P_BODY..+5
P_A5 = PARAM_NAMES.index("a5")                # the slope layout's slope term into both hips (eq. 5.12)
P_A6 = PARAM_NAMES.index("a6")                # the gyro layout's tilt-rate gain into both hips (eq. 5.14)
P_REFLEX = PARAM_NAMES.index("swing_gain")    # the reflex layout's ten parameters at P_REFLEX..+9 (eqs. 5.15-5.17)
REFLEX_PARAMS = PARAM_NAMES[P_REFLEX:P_REFLEX + 10]
# the parameters the slope layout schedules on the sensed gradient, in this order, and their slopes p1
SCHEDULED = ("tau", "tau_prime", "beta", "u0", "a1", "a2", "a3", "a4", "reset")
P_SLOPE = PARAM_NAMES.index("tau_slope")      # p1 of SCHEDULED[j] at P_SLOPE + j
assert PARAM_NAMES[P_SLOPE:P_SLOPE + len(SCHEDULED)] == tuple(f"{n}_slope" for n in SCHEDULED)

"""The records every kernel passes (docs/model.md §1-§3): the body's constants (`Body`, from the model vector:
`body_constants`), its state between steps (`BodyState`, loaded from and stored to a structure of arrays),
the gait counters (`GaitCounters`) and what the middle of a step hands on (`Between`); and the divergence
bounds."""

import math
from collections import namedtuple

from numba import njit

from ..spec.descriptors import MIN_SWING
from ..spec.params import P_BODY
from .layout import (
    DYN_MULTIBODY,
    FIT_REARMOST,
    KNEE_FB_OTHER,
    M_BODY_GENES,
    M_BX,
    M_BY,
    M_CAPTURE_TIME,
    M_CLIP,
    M_DAMPING,
    M_DT,
    M_DYNAMICS,
    M_FITNESS,
    M_G,
    M_HIP_HI,
    M_HIP_LO,
    M_HOLD_STEPS,
    M_KNEE_FB,
    M_KNEE_HI,
    M_KNEE_LO,
    M_KNEE_TAU_RATIO,
    M_KX,
    M_KY,
    M_L1,
    M_L2,
    M_LINK1_INERTIA,
    M_M,
    M_M1,
    M_M2,
    M_MAX_TILT,
    M_MIN_HIP,
    M_MU,
    M_NSTEPS,
    M_OMEGA,
    M_PLACEMENT,
    M_PUSH_COUNT,
    M_PUSH_IMPULSE,
    M_PUSH_INTERVAL,
    M_PUSH_STEP,
    M_REFLEX,
    M_RESET,
    M_SCORE_STEP,
    M_SCORE_TOUCHDOWNS,
    M_SLIP_WEIGHT,
    M_TOUCHDOWN,
)

# |state| beyond this is a diverging state: the evaluation ends as a fall
DIVERGED = 1e6


# Link 1 turning faster than this is a diverging state too (rad/s): pi/4 in one step of the coarsest step
# the time-step study covers, 5e-4 s, so that the test is the same rate at every step up to it; beyond
# it, pi/4 in one step (the rotation's sin/cos kernel holds up to pi/4) is the tighter bound
MAX_SPIN = 0.25 * math.pi / 5e-4


PI = math.pi


QUARTER_PI = 0.25 * math.pi


Body = namedtuple("Body", (
    "l1", "l2", "mass", "inv_mass", "grav", "dt", "inv_dt", "omega_dt",
    "hip_range", "knee_range", "w_thigh", "w_shank",
    "inertia_rods", "leg_cross", "thigh_rate", "shank_rate", "damp",
    "ground",  # (k_x, 1/k_x, k_y, b_x, b_y, mu, clip, the anchor at the crossing)
    "multibody", "knee_other", "rearmost", "n_steps", "hold_steps", "knee_tau_ratio",
    "limits",  # the objective's (min_hip_height, max_tilt, slip_weight)
    "push",    # the objective's push: (body steps after which the first lands, -1: none; its impulse N s; steps
               # between pushes; pushes, alternating in sign)
    "min_swing_steps",  # MIN_SWING in body steps
    "paths",   # (foot placement on, phase reset on, the body step the fitness counts from (0: placing), and
               # the alternating touchdown it counts from (0: none))
    "reflex",  # the reflex layout's servo reflexes: (on, the capture point's 1 / omega0 in s; eqs. 5.15-5.17)
))


# The body's state between two steps (a record, so that every kernel passes the same thing).
# Angles in rad; positions in m; the points relative to the hip H. mom_*, ang: multibody P = M dC/dt
# (kg m/s) and L about C (kg m^2/s); simplified M v and Link 1's omega (rad/s), with v in vel_*.
BodyState = namedtuple("BodyState", (
    "theta1", "hip_r", "hip_l", "knee_r", "knee_l",
    "hip_x", "hip_y", "com_x", "com_y",
    "mom_x", "mom_y", "ang", "vel_x", "vel_y",
    "contact_r", "contact_l", "anchor_rx", "anchor_ry", "anchor_lx", "anchor_ly",
    "knee_rx", "knee_ry", "knee_lx", "knee_ly", "foot_rx", "foot_ry", "foot_lx", "foot_ly",
    "slip",  # m: how far the anchors have slid under Coulomb friction so far, both feet
))


# What the gait descriptors accumulate over an evaluation, step by step (`counted`): the hip's height
# above the ground summed over the steps after the hold; the largest |theta1|; the steps the feet
# were in stance (in contact, or in the air between a contact and a bounce), both feet together; the
# steps each foot has been in the air (-inf until its first contact: that stance is the landing, not
# a step); the side of the last counted touchdown (-1 none, 0 right, 1 left) and the alternating
# touchdowns. All float64. (The lane kernel keeps the air counts as step numbers of each foot's
# last contact change instead: `foot_event`.)
GaitCounters = namedtuple("GaitCounters", (
    "hip_height_sum", "tilt_max", "stance", "air_r", "air_l", "last_side", "touchdowns",
))


# What `body_prepare` hands to the ground and to `body_advance` within one step: C relative to
# the hip, h and 1/I_C (eqs. 2.7, 2.8; multibody), the feet's velocities (2.10) and world positions.
Between = namedtuple("Between", (
    "com_rx", "com_ry", "h", "inv_inertia", "vr_x", "vr_y", "vl_x", "vl_y", "x_r", "y_r", "x_l", "y_l",
))


@njit(cache=True, inline="always")
def load_body(buf, base, stride):
    """The `BodyState` whose fields lie in buf at base, base + stride, ... in BodyState order
    (contacts as 0.0 / 1.0): a lane of the lane kernel's rows (stride LANES) or a full-state vector
    (stride 1). Straight-line loads, so that a lane loop stays vectorisable."""
    return BodyState(
        buf[base], buf[base + 1 * stride], buf[base + 2 * stride], buf[base + 3 * stride], buf[base + 4 * stride],
        buf[base + 5 * stride], buf[base + 6 * stride], buf[base + 7 * stride], buf[base + 8 * stride],
        buf[base + 9 * stride], buf[base + 10 * stride], buf[base + 11 * stride], buf[base + 12 * stride],
        buf[base + 13 * stride], buf[base + 14 * stride] != 0.0, buf[base + 15 * stride] != 0.0,
        buf[base + 16 * stride], buf[base + 17 * stride], buf[base + 18 * stride], buf[base + 19 * stride],
        buf[base + 20 * stride], buf[base + 21 * stride], buf[base + 22 * stride], buf[base + 23 * stride],
        buf[base + 24 * stride], buf[base + 25 * stride], buf[base + 26 * stride], buf[base + 27 * stride],
        buf[base + 28 * stride])


@njit(cache=True, inline="always")
def store_body(buf, base, stride, st):
    """`load_body`'s inverse."""
    buf[base] = st.theta1
    buf[base + 1 * stride] = st.hip_r
    buf[base + 2 * stride] = st.hip_l
    buf[base + 3 * stride] = st.knee_r
    buf[base + 4 * stride] = st.knee_l
    buf[base + 5 * stride] = st.hip_x
    buf[base + 6 * stride] = st.hip_y
    buf[base + 7 * stride] = st.com_x
    buf[base + 8 * stride] = st.com_y
    buf[base + 9 * stride] = st.mom_x
    buf[base + 10 * stride] = st.mom_y
    buf[base + 11 * stride] = st.ang
    buf[base + 12 * stride] = st.vel_x
    buf[base + 13 * stride] = st.vel_y
    buf[base + 14 * stride] = 1.0 if st.contact_r else 0.0
    buf[base + 15 * stride] = 1.0 if st.contact_l else 0.0
    buf[base + 16 * stride] = st.anchor_rx
    buf[base + 17 * stride] = st.anchor_ry
    buf[base + 18 * stride] = st.anchor_lx
    buf[base + 19 * stride] = st.anchor_ly
    buf[base + 20 * stride] = st.knee_rx
    buf[base + 21 * stride] = st.knee_ry
    buf[base + 22 * stride] = st.knee_lx
    buf[base + 23 * stride] = st.knee_ly
    buf[base + 24 * stride] = st.foot_rx
    buf[base + 25 * stride] = st.foot_ry
    buf[base + 26 * stride] = st.foot_lx
    buf[base + 27 * stride] = st.foot_ly
    buf[base + 28 * stride] = st.slip


@njit(cache=True, inline="always")
def body_constants(model):
    """The model vector's constants, with the derived ones (no division left for the step)."""
    return body_constants_of(model, model[M_M], model[M_M1], model[M_L1], model[M_M2], model[M_L2],
                             model[M_LINK1_INERTIA])


@njit(cache=True, inline="always")
def individual_body(model, params):
    """`body_constants` of one individual: with genome.body (model[M_BODY_GENES]) its own body, the
    parameters P_BODY.. (m, m1, l1, m2, l2, link1_inertia); else the model's."""
    if model[M_BODY_GENES] != 0.0:
        return body_constants_of(model, params[P_BODY], params[P_BODY + 1], params[P_BODY + 2], params[P_BODY + 3],
                                 params[P_BODY + 4], params[P_BODY + 5])
    return body_constants(model)


@njit(cache=True, inline="always")
def body_constants_of(model, m, m1, l1, m2, l2, link1_inertia):
    """`body_constants` for the body (m, m1, l1, m2, l2, link1_inertia) with the rest of the model.
    At most 30 fields: a call of more arguments compiles to a form Numba cannot inline."""
    mass = m + 2.0 * (m1 + m2)
    dt = model[M_DT]
    inv_mass = 1.0 / mass
    inertia1 = m1 * l1 * l1 / 12.0
    inertia2 = m2 * l2 * l2 / 12.0
    leg_const = m1 * l1 * l1 / 4.0 + m2 * (l1 * l1 + l2 * l2 / 4.0)
    return Body(
        l1, l2, mass, inv_mass, model[M_G], dt, 1.0 / dt, model[M_OMEGA] * dt,
        (model[M_HIP_LO], model[M_HIP_HI]), (model[M_KNEE_LO], model[M_KNEE_HI]),
        # C relative to the hip = w_thigh (K_R + K_L) + w_shank (K_R + F_R + K_L + F_L)
        0.5 * m1 * inv_mass, 0.5 * m2 * inv_mass,
        # constant part of the body's inertia about the hip (eq. 2.7 with Link 1's own I_1, which
        # adds nothing to h: Link 1 does not turn with theta1 frozen), and the knee cross term
        2.0 * (leg_const + inertia1 + inertia2) + link1_inertia, m2 * l1 * l2,
        m1 * l1 * l1 / 4.0 + m2 * l1 * l1 + inertia1, m2 * l2 * l2 / 4.0 + inertia2,
        math.exp(-model[M_DAMPING] * dt),
        (model[M_KX], 1.0 / model[M_KX] if model[M_KX] > 0.0 else 0.0, model[M_KY], model[M_BX], model[M_BY],
         model[M_MU], model[M_CLIP] != 0.0, model[M_TOUCHDOWN] != 0.0),
        int(model[M_DYNAMICS]) == DYN_MULTIBODY, int(model[M_KNEE_FB]) == KNEE_FB_OTHER,
        int(model[M_FITNESS]) == FIT_REARMOST,
        int(model[M_NSTEPS]), int(model[M_HOLD_STEPS]), model[M_KNEE_TAU_RATIO],
        (model[M_MIN_HIP], model[M_MAX_TILT], model[M_SLIP_WEIGHT]),
        (int(model[M_PUSH_STEP]), model[M_PUSH_IMPULSE], int(model[M_PUSH_INTERVAL]),
         int(model[M_PUSH_COUNT])),
        float(int(MIN_SWING / dt + 0.5)),
        (model[M_PLACEMENT] != 0.0, model[M_RESET] != 0.0, int(model[M_SCORE_STEP]), model[M_SCORE_TOUCHDOWNS]),
        (model[M_REFLEX] != 0.0, model[M_CAPTURE_TIME]),
    )

"""The arithmetic of one time step (docs/model.md §1-§7), as inline functions of scalars and records.

Every kernel that steps the model is built from these, in the same order of stages:
`rollout.run_one` (one individual, scalar, recording; also the GPU's device function),
`lanes` (many individuals in SIMD lanes, one stage a loop over the lanes), `cpgcode` (the
lanes' generated CPG stage) and `hostcpg` (the hardware host). A step is: `write_feedback`
(eqs. 5.5, 5.6) -> `cpg_step` / `neuron_update` (5.1-5.3) -> `unit_outputs` (5.4) ->
`body_prepare` (1.5, 1.3, 1.4, 2.7-2.10) -> p(x) under the feet -> `body_advance` (4.2-4.4,
then 2.1, 2.2, 2.6 / 3.1-3.5) -> `raised_peak` -> `has_fallen` (§7). The body's state between
steps is a `BodyState` record; `Between` carries what the middle of a step needs.

Same functions, same operations in the same order, fused multiply-adds only where written
(`core.fused.fma`, never left to the compiler, with the plain formula and its equation number
beside each): the kernels give the same result bit for bit."""

import math
from collections import namedtuple

import numpy as np
from numba import njit

from ..spec.descriptors import DESCRIPTORS, MIN_SWING, N_DESCRIPTORS, SLIP_PROGRESS_FLOOR  # noqa: F401
from ..spec.params import P_BODY, P_TAU, P_TAU_PRIME
from .fused import fma
from .layout import (
    DYN_MULTIBODY,
    FIT_REARMOST,
    KNEE_FB_OTHER,
    M_BODY_GENES,
    M_BX,
    M_BY,
    M_CLIP,
    M_DAMPING,
    M_DT,
    M_DYNAMICS,
    M_FITNESS,
    M_G,
    M_HIP_ANGLE0,
    M_HIP_HEIGHT,
    M_HIP_HI,
    M_HIP_LO,
    M_HIP_SPLIT,
    M_HIP_X0,
    M_HOLD_STEPS,
    M_KNEE_ANGLE0,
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
    M_PUSH_IMPULSE,
    M_PUSH_STEP,
    M_RESET,
    M_SCORE_STEP,
    M_SCORE_TOUCHDOWNS,
    M_SLIP_WEIGHT,
    M_THETA1,
)
from .trig import sincos, sincos_kernel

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
    "ground",  # (k_x, 1/k_x, k_y, b_x, b_y, mu, clip)
    "multibody", "knee_other", "rearmost", "n_steps", "hold_steps", "knee_tau_ratio",
    "limits",  # the objective's (min_hip_height, max_tilt, slip_weight)
    "push",    # the objective's push: (body steps after which it lands, -1: none; impulse N s)
    "min_swing_steps",  # MIN_SWING in body steps
    "paths",   # (foot placement on, phase reset on, the body step the fitness counts from (0: placing), and
               # the alternating touchdown it counts from (0: none))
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
         model[M_MU], model[M_CLIP] != 0.0),
        int(model[M_DYNAMICS]) == DYN_MULTIBODY, int(model[M_KNEE_FB]) == KNEE_FB_OTHER,
        int(model[M_FITNESS]) == FIT_REARMOST,
        int(model[M_NSTEPS]), int(model[M_HOLD_STEPS]), model[M_KNEE_TAU_RATIO],
        (model[M_MIN_HIP], model[M_MAX_TILT], model[M_SLIP_WEIGHT]),
        (int(model[M_PUSH_STEP]), model[M_PUSH_IMPULSE]),
        float(int(MIN_SWING / dt + 0.5)),
        (model[M_PLACEMENT] != 0.0, model[M_RESET] != 0.0, int(model[M_SCORE_STEP]), model[M_SCORE_TOUCHDOWNS]),
    )


@njit(cache=True, inline="always")
def time_constants(params, i, dt, ratio):
    """(dt / tau_i, dt / tau'_i) of neuron i (knee units, 4..7, slower by `ratio`)."""
    r = 1.0 if i < 4 else ratio
    return dt / (params[P_TAU] * r), dt / (params[P_TAU_PRIME] * r)


@njit(cache=True, inline="always")
def relu(u):
    """max(0, u) that keeps NaN: a diverged CPG must show in its outputs."""
    return 0.0 if u <= 0.0 else u


@njit(cache=True, inline="always")
def neuron_update(u, v, y, act, feedback, dt_tau, dt_tau_p, beta, u0):
    """One explicit Euler step of one Matsuoka neuron: new (u, v)."""
    # eq. 5.1: tau du/dt = u0 - u + sum_j W_ij y_j - beta v + f
    du_dt_tau = fma(-beta, v, u0 - u + act) + feedback
    # explicit Euler: u + (dt/tau) (tau du/dt);  eq. 5.2: v + (dt/tau') (y - v)
    return fma(du_dt_tau, dt_tau, u), fma(y - v, dt_tau_p, v)


@njit(cache=True, inline="always")
def cpg_step(u, v, y, act, feedback, dt_tau, dt_tau_p, beta, u0, conn_to, conn_from, conn_w):
    """One step of the eight neurons; u, v, y updated in place.

    conn_to, conn_from, conn_w: the T connections (neuron indices, weights), summed into each
    neuron in this order.
    """
    for i in range(8):
        act[i] = 0.0
    for t in range(conn_to.shape[0]):
        act[conn_to[t]] = fma(conn_w[t], y[conn_from[t]], act[conn_to[t]])  # act_i += W_ij y_j (eq. 5.1)
    for i in range(8):
        u[i], v[i] = neuron_update(u[i], v[i], y[i], act[i], feedback[i], dt_tau[i], dt_tau_p[i], beta, u0)
    for i in range(8):
        y[i] = relu(u[i])


@njit(cache=True, inline="always")
def feedback_terms(a1, a2, a3, theta1, hip_r, hip_l, knee_r, knee_l, t_r, t_l, knee_other):
    """The feedback of docs/model.md §5 into the flexor of each unit (the extensor gets minus it):
    (hip right, hip left, knee right, knee left). t_r, t_l: 1.0 for a foot in contact; a3: the
    tilt feedback gain (eq. 5.7; 0 in the paper's and the original's layouts)."""
    phi_r = theta1 + hip_r - PI      # eq. 1.1
    phi_l = theta1 + hip_l - PI
    psi_r = phi_r - knee_r           # eq. 1.2
    psi_l = phi_l - knee_l
    # eqs. 5.5, 5.6
    # eq. 5.7 adds a3 theta1 to both (a3 = 0: exactly eq. 5.5)
    tilt = a3 * theta1
    f_hip_r = a1 * (phi_l - phi_r + t_l) + tilt
    f_hip_l = a1 * (phi_r - phi_l + t_r) + tilt
    if knee_other:
        return f_hip_r, f_hip_l, a2 * t_l * psi_l, a2 * t_r * psi_r
    return f_hip_r, f_hip_l, a2 * t_l * psi_r, a2 * t_r * psi_l


@njit(cache=True, inline="always")
def placement_feedback(f_hip_r, f_hip_l, a4_per_mass, mom_x, t_r, t_l):
    """Foot placement (eq. 5.8), the CPG form of Raibert's: the swing leg's hip unit (foot off the
    ground, t = 0) gets a4 v_x, the body's horizontal velocity v_x = P_x / M (centre of mass), added
    to its flexor's feedback (the extensor's gets minus it). a4_per_mass = a4 / M, so that
    a4 v_x = a4_per_mass P_x. Returns (f_hip_r, f_hip_l)."""
    drive = a4_per_mass * mom_x  # a4 v_x
    # eq. 5.8: f_hip += a4 v_x (1 - t)
    return fma(drive, 1.0 - t_r, f_hip_r), fma(drive, 1.0 - t_l, f_hip_l)


@njit(cache=True, inline="always")
def phase_reset(u_rf, u_re, u_lf, u_le, strength, u0, t_r, t_l, prev_r, prev_l):
    """Touchdown phase resetting (eq. 5.9, after Aoi & Tsuchiya 2005): when a foot touches down
    (in contact now, not at the previous CPG step) the hip units' inner states move the fraction
    `strength` of the way to the set phase "this leg extends, the other flexes": the touching
    leg's hip flexor to 0 and its extensor to u0, the other hip's flexor to u0 and extensor to 0.
    The right foot's reset first, then the left's. No touchdown: the states unchanged (k = 0).
    Returns the hip neurons' new u (RH-F, RH-E, LH-F, LH-E)."""
    k_r = strength * (t_r * (1.0 - prev_r))  # strength at the right foot's touchdown, else 0
    # eq. 5.9: u <- u + k (u* - u)
    u_rf = fma(k_r, 0.0 - u_rf, u_rf)
    u_re = fma(k_r, u0 - u_re, u_re)
    u_lf = fma(k_r, u0 - u_lf, u_lf)
    u_le = fma(k_r, 0.0 - u_le, u_le)
    k_l = strength * (t_l * (1.0 - prev_l))
    u_lf = fma(k_l, 0.0 - u_lf, u_lf)
    u_le = fma(k_l, u0 - u_le, u_le)
    u_rf = fma(k_l, u0 - u_rf, u_rf)
    u_re = fma(k_l, 0.0 - u_re, u_re)
    return u_rf, u_re, u_lf, u_le


@njit(cache=True, inline="always")
def reset_hip_units(u, y, strength, u0, t_r, t_l, prev_r, prev_l):
    """`phase_reset` on a CPG's state arrays, in place: the hip neurons' u moved (eq. 5.9) and their
    outputs y = relu(u) at once (eq. 5.3)."""
    u[0], u[1], u[2], u[3] = phase_reset(u[0], u[1], u[2], u[3], strength, u0, t_r, t_l, prev_r, prev_l)
    for i in range(4):
        y[i] = relu(u[i])


@njit(cache=True, inline="always")
def scored_from(score_x, hip_x, steps_done, score_step, touchdowns, score_touchdowns):
    """The hip x the fitness counts from after `steps_done` body steps and `touchdowns` alternating
    touchdowns (counted after the step): the hip's x while steps_done <= score_step
    (evaluation.score_after) or touchdowns < score_touchdowns (evaluation.score_from_touchdown), then
    held; an evaluation that ends before scores 0."""
    return hip_x if (steps_done <= score_step or touchdowns < score_touchdowns) else score_x


@njit(cache=True, inline="always")
def write_feedback(feedback, a1, a2, a3, theta1, hip_r, hip_l, knee_r, knee_l, t_r, t_l, knee_other):
    """`feedback_terms` into the eight neurons (f_E = -f_F in every unit)."""
    f_hip_r, f_hip_l, f_knee_r, f_knee_l = feedback_terms(a1, a2, a3, theta1, hip_r, hip_l, knee_r, knee_l,
                                                          t_r, t_l, knee_other)
    write_unit_feedback(feedback, f_hip_r, f_hip_l, f_knee_r, f_knee_l)


@njit(cache=True, inline="always")
def write_unit_feedback(feedback, f_hip_r, f_hip_l, f_knee_r, f_knee_l):
    """The four units' flexor feedback into the eight neurons (f_E = -f_F in every unit)."""
    feedback[0] = f_hip_r
    feedback[1] = extensor_feedback(f_hip_r)
    feedback[2] = f_hip_l
    feedback[3] = extensor_feedback(f_hip_l)
    feedback[4] = f_knee_r
    feedback[5] = extensor_feedback(f_knee_r)
    feedback[6] = f_knee_l
    feedback[7] = extensor_feedback(f_knee_l)


@njit(cache=True, inline="always")
def extensor_feedback(flexor_feedback):
    """-f as 0 - f: a zero stays +0.0, like the warm-up's zero feedback, so that the lane kernel
    (which stores one value per unit) matches the scalar path to the sign of zero."""
    return 0.0 - flexor_feedback


@njit(cache=True, inline="always")
def unit_outputs(y_rh_f, y_rh_e, y_lh_f, y_lh_e, y_rk_f, y_rk_e, y_lk_f, y_lk_e):
    """The four unit outputs o = y_F - y_E (eq. 5.4): hip right, hip left, knee right, knee left."""
    return y_rh_f - y_rh_e, y_lh_f - y_lh_e, y_rk_f - y_rk_e, y_lk_f - y_lk_e


@njit(cache=True, inline="always")
def outputs_diverged(out_hr, out_hl, out_kr, out_kl):
    """True when a unit output is not finite."""
    return not (abs(out_hr) + abs(out_hl) + abs(out_kr) + abs(out_kl) < 1e300)


@njit(cache=True, inline="always")
def joint_update(angle, output, omega_dt, low, high):
    """New joint angle under speed omega*clip(output, -1, 1), clamped to [low, high]."""
    if output > 1.0:
        output = 1.0
    elif output < -1.0:
        output = -1.0
    new = fma(omega_dt, output, angle)  # eq. 1.5 over one step: angle + omega_max dt clip(o)
    if new < low:
        new = low
    elif new > high:
        new = high
    return new


@njit(cache=True, inline="always")
def driven_joint(b, angle, output, joint_range):
    """`joint_update` within joint_range = (low, high): (new angle, its rate in rad/s)."""
    new = joint_update(angle, output, b.omega_dt, joint_range[0], joint_range[1])
    return new, (new - angle) * b.inv_dt


@njit(cache=True, inline="always")
def leg_points(l1, l2, theta1, hip, knee):
    """Knee and foot relative to the hip, with the leg's (sin, cos) of thigh and shank."""
    phi = theta1 + hip - PI          # eq. 1.1
    psi = phi - knee                 # eq. 1.2
    s_t, c_t = sincos(phi)
    s_s, c_s = sincos(psi)
    # eq. 1.3: K = l1 e(phi), F = K + l2 e(psi), e(a) = (sin a, -cos a)
    knee_x, knee_y = l1 * s_t, -l1 * c_t
    return knee_x, knee_y, fma(l2, s_s, knee_x), fma(-l2, c_s, knee_y), s_t, c_t, s_s, c_s


@njit(cache=True, inline="always")
def com_offset(w_thigh, w_shank, knee_r, knee_l, foot_r, foot_l):
    """One coordinate of C relative to the hip (or of its velocity) from the knees' and feet's."""
    # eq. 1.4: c = [m1 (K_R + K_L) + m2 (K_R + F_R + K_L + F_L)] / (2M) = w_thigh (...) + w_shank (...)
    return fma(w_thigh, knee_r + knee_l, w_shank * (knee_r + foot_r + knee_l + foot_l))


@njit(cache=True, inline="always")
def ground_torque(com_x, com_y, x_r, y_r, x_l, y_l, force_rx, force_ry, force_lx, force_ly):
    """Torque of the two ground forces about C (N m)."""
    # eq. 2.2: (F_R - C) x f_R + (F_L - C) x f_L, (a x b) = a_x b_y - a_y b_x
    return fma(x_r - com_x, force_ry, -(y_r - com_y) * force_rx) + fma(x_l - com_x, force_ly,
                                                                     -(y_l - com_y) * force_lx)


@njit(cache=True, inline="always")
def body_prepare(b, multibody, held, st, out_hr, out_hl, out_kr, out_kl):
    """First half of a body step (docs/model.md §2 step 1 / §3 step 1): the joints driven by the
    unit outputs (eq. 1.5), then the body's points (1.3, 1.4), I_C and h (2.7, 2.8), the hip and
    the feet's velocities (2.9, 2.10).

    st: the `BodyState`; multibody: b.multibody, a separate argument so that a kernel can pass a
    constant. Returns the state with the new joints, points, hip and C, and the `Between` record.
    """
    theta1, hip_r, hip_l, knee_r, knee_l = st.theta1, st.hip_r, st.hip_l, st.knee_r, st.knee_l
    hip_x, hip_y, com_x, com_y = st.hip_x, st.hip_y, st.com_x, st.com_y
    mom_x, mom_y, ang, vel_x, vel_y = st.mom_x, st.mom_y, st.ang, st.vel_x, st.vel_y
    hip_r, rate_hr = driven_joint(b, hip_r, out_hr, b.hip_range)
    hip_l, rate_hl = driven_joint(b, hip_l, out_hl, b.hip_range)
    knee_r, rate_kr = driven_joint(b, knee_r, out_kr, b.knee_range)
    knee_l, rate_kl = driven_joint(b, knee_l, out_kl, b.knee_range)

    # points relative to the hip at the new joint angles and the current theta1
    l1, l2 = b.l1, b.l2
    knee_rx, knee_ry, foot_rx, foot_ry, s_tr, c_tr, s_sr, c_sr = leg_points(l1, l2, theta1, hip_r, knee_r)
    knee_lx, knee_ly, foot_lx, foot_ly, s_tl, c_tl, s_sl, c_sl = leg_points(l1, l2, theta1, hip_l, knee_l)
    w_thigh, w_shank = b.w_thigh, b.w_shank
    com_rx = com_offset(w_thigh, w_shank, knee_rx, knee_lx, foot_rx, foot_lx)
    com_ry = com_offset(w_thigh, w_shank, knee_ry, knee_ly, foot_ry, foot_ly)

    # joint-driven velocities relative to the hip (theta1 frozen): thigh omega_t = hip rate, shank
    # omega_s = hip rate - knee rate; dK/dt|0 = l1 omega_t e'(phi), dF/dt|0 = dK/dt|0 + l2 omega_s e'(psi),
    # e'(a) = (cos a, sin a)
    w_tr, w_tl = rate_hr, rate_hl
    w_sr, w_sl = rate_hr - rate_kr, rate_hl - rate_kl
    l1_w_tr, l1_w_tl = l1 * w_tr, l1 * w_tl
    kd_rx, kd_ry = l1_w_tr * c_tr, l1_w_tr * s_tr
    kd_lx, kd_ly = l1_w_tl * c_tl, l1_w_tl * s_tl
    l2_w_sr, l2_w_sl = l2 * w_sr, l2 * w_sl
    fd_rx, fd_ry = fma(l2_w_sr, c_sr, kd_rx), fma(l2_w_sr, s_sr, kd_ry)
    fd_lx, fd_ly = fma(l2_w_sl, c_sl, kd_lx), fma(l2_w_sl, s_sl, kd_ly)

    h = 0.0
    inv_inertia = 0.0
    if multibody:
        cd_x = com_offset(w_thigh, w_shank, kd_rx, kd_lx, fd_rx, fd_lx)
        cd_y = com_offset(w_thigh, w_shank, kd_ry, kd_ly, fd_ry, fd_ly)
        # cos(theta_knee) = cos(phi - psi) = cos phi cos psi + sin phi sin psi
        cos_kr = fma(c_tr, c_sr, s_tr * s_sr)
        cos_kl = fma(c_tl, c_sl, s_tl * s_sl)
        # eq. 2.7: I_C = inertia_rods + m2 l1 l2 (cos theta_knee,R + cos theta_knee,L) - M |c|^2
        inertia_c = fma(-b.mass, fma(com_rx, com_rx, com_ry * com_ry),
                        fma(b.leg_cross, cos_kr + cos_kl, b.inertia_rods))
        inv_inertia = 1.0 / inertia_c
        # eq. 2.8: h = thigh_rate (omega_tR + omega_tL) + shank_rate (omega_sR + omega_sL)
        #            + (m2 l1 l2 / 2) [cos theta_knee,R (omega_tR + omega_sR) + cos theta_knee,L (...)]
        #            - M (c_x dc_y/dt - c_y dc_x/dt)
        h = fma(b.thigh_rate, w_tr + w_tl, b.shank_rate * (w_sr + w_sl)) \
            + fma(0.5 * b.leg_cross, fma(cos_kr, w_tr + w_sr, cos_kl * (w_tl + w_sl)),
                  -b.mass * fma(com_rx, cd_y, -com_ry * cd_x))
        if held:
            com_x = hip_x + com_rx
            com_y = hip_y + com_ry
            theta1_rate = 0.0
            hv_x = hv_y = 0.0
        else:
            hip_x = com_x - com_rx
            hip_y = com_y - com_ry
            theta1_rate = (ang - h) * inv_inertia  # eq. 2.6: (L - h) / I_C
            # eq. 2.9: dH/dt = P/M - (dc/dt|0 + theta1' z x c), z x (x, y) = (-y, x)
            hv_x = fma(mom_x, b.inv_mass, -fma(-theta1_rate, com_ry, cd_x))
            hv_y = fma(mom_y, b.inv_mass, -fma(theta1_rate, com_rx, cd_y))
        # eq. 2.10: v_F = dH/dt + theta1' z x r_F + dr_F/dt|0
        vr_x = fma(-theta1_rate, foot_ry, hv_x) + fd_rx
        vr_y = fma(theta1_rate, foot_rx, hv_y) + fd_ry
        vl_x = fma(-theta1_rate, foot_ly, hv_x) + fd_lx
        vl_y = fma(theta1_rate, foot_lx, hv_y) + fd_ly
    else:
        com_x = hip_x + com_rx
        com_y = hip_y + com_ry
        # the rigid body's velocity at the foot: v + omega z x r_F + dr_F/dt|0
        vr_x = fma(-ang, foot_ry, vel_x) + fd_rx
        vr_y = fma(ang, foot_rx, vel_y) + fd_ry
        vl_x = fma(-ang, foot_ly, vel_x) + fd_lx
        vl_y = fma(ang, foot_lx, vel_y) + fd_ly
    new = BodyState(theta1, hip_r, hip_l, knee_r, knee_l, hip_x, hip_y, com_x, com_y, mom_x, mom_y, ang, vel_x, vel_y,
                    st.contact_r, st.contact_l, st.anchor_rx, st.anchor_ry, st.anchor_lx, st.anchor_ly,
                    knee_rx, knee_ry, knee_lx, knee_ly, foot_rx, foot_ry, foot_lx, foot_ly, st.slip)
    between = Between(com_rx, com_ry, h, inv_inertia, vr_x, vr_y, vl_x, vl_y,
                      hip_x + foot_rx, hip_y + foot_ry, hip_x + foot_lx, hip_y + foot_ly)
    return new, between


@njit(cache=True, inline="always")
def ground_force(contact, anchor_x, anchor_y, x, y, vx, vy, ground_y, kx, inv_kx, ky, bx, by, mu, clip):
    """Contact update and ground force on one foot (docs/model.md §4).

    Returns (contact, anchor_x, anchor_y, force_x, force_y, slide); forces in newtons, slide the
    distance (m) the anchor slid under friction in this step.
    inv_kx = 1 / kx (a multiplication is cheaper than a division in the vectorised step).
    """
    if contact:
        if y > ground_y:
            contact = False
    elif y <= ground_y:
        contact = True
        anchor_x = x
        anchor_y = y
    if not contact:
        return False, anchor_x, anchor_y, 0.0, 0.0, 0.0
    force_x = fma(-kx, x - anchor_x, -bx * vx)  # eq. 4.2: -k_x (x_F - A_x) - b_x dx_F/dt
    force_y = fma(-ky, y - anchor_y, -by * vy)  # eq. 4.3: -k_y (y_F - A_y) - b_y dy_F/dt
    if clip and force_y < 0.0:
        force_y = 0.0
    if mu == np.inf:
        return True, anchor_x, anchor_y, force_x, force_y, 0.0
    limit = mu * force_y if force_y > 0.0 else 0.0
    if abs(force_x) > limit:
        # Coulomb: the anchor slides along x so that |F_x| = mu F_y
        force_x = limit if force_x > 0 else -limit
        if kx > 0.0:
            slid_from = anchor_x
            anchor_x = fma(fma(bx, vx, force_x), inv_kx, x)  # eq. 4.4: x_F + (F_x + b_x dx_F/dt) / k_x
            return True, anchor_x, anchor_y, force_x, force_y, abs(anchor_x - slid_from)
    return True, anchor_x, anchor_y, force_x, force_y, 0.0


@njit(cache=True, inline="always")
def rotate(cos_d, sin_d, x, y):
    """(x, y) rotated by the angle with this cosine and sine."""
    # (cos d x - sin d y, sin d x + cos d y)
    return fma(cos_d, x, -sin_d * y), fma(sin_d, x, cos_d * y)


@njit(cache=True, inline="always")
def body_advance(b, multibody, held, st, between, ground_r, ground_l):
    """Second half of a body step: contacts and ground forces on the feet (docs/model.md §4,
    eqs. 4.2-4.4), then the body's update — multibody: eqs. 2.1, 2.2, 2.6 in the order of (2.11);
    simplified: eqs. 3.1-3.5. ground_r, ground_l: p(x) under each foot (m). Returns the new
    `BodyState` (the knees and feet relative to the hip rotated with Link 1)."""
    contact_r, contact_l = st.contact_r, st.contact_l
    anchor_rx, anchor_ry, anchor_lx, anchor_ly = st.anchor_rx, st.anchor_ry, st.anchor_lx, st.anchor_ly
    x_r, y_r, x_l, y_l = between.x_r, between.y_r, between.x_l, between.y_l
    vr_x, vr_y, vl_x, vl_y = between.vr_x, between.vr_y, between.vl_x, between.vl_y
    hip_x, hip_y, com_x, com_y = st.hip_x, st.hip_y, st.com_x, st.com_y
    mom_x, mom_y, ang, vel_x, vel_y, theta1 = st.mom_x, st.mom_y, st.ang, st.vel_x, st.vel_y, st.theta1
    h, inv_inertia = between.h, between.inv_inertia
    com_rx, com_ry = between.com_rx, between.com_ry
    knee_rx, knee_ry, knee_lx, knee_ly = st.knee_rx, st.knee_ry, st.knee_lx, st.knee_ly
    foot_rx, foot_ry, foot_lx, foot_ly = st.foot_rx, st.foot_ry, st.foot_lx, st.foot_ly
    kx, inv_kx, ky, bx, by, mu, clip = b.ground
    contact_r, anchor_rx, anchor_ry, force_rx, force_ry, slide_r = ground_force(
        contact_r, anchor_rx, anchor_ry, x_r, y_r, vr_x, vr_y, ground_r, kx, inv_kx, ky, bx, by, mu, clip)
    contact_l, anchor_lx, anchor_ly, force_lx, force_ly, slide_l = ground_force(
        contact_l, anchor_lx, anchor_ly, x_l, y_l, vl_x, vl_y, ground_l, kx, inv_kx, ky, bx, by, mu, clip)
    dt = b.dt
    if multibody:
        if not held:
            # symplectic Euler in the order of (2.11):
            # eq. 2.1: P += dt (F_R + F_L - M g y)
            mom_x = fma(force_rx + force_lx, dt, mom_x)
            mom_y = fma(fma(-b.mass, b.grav, force_ry + force_ly), dt, mom_y)
            # eq. 2.2: L += dt [(F_R - C) x f_R + (F_L - C) x f_L], about the current C
            ang = fma(ground_torque(com_x, com_y, x_r, y_r, x_l, y_l, force_rx, force_ry, force_lx, force_ly),
                      dt, ang)
            # C += dt P / M (the new P)
            com_x = fma(mom_x * b.inv_mass, dt, com_x)
            com_y = fma(mom_y * b.inv_mass, dt, com_y)
            delta = (ang - h) * inv_inertia * dt  # eq. 2.6 with the new L: dt (L - h) / I_C
            # the hip and the relative points after the rotation by delta; beyond MAX_SPIN (1571 rad/s),
            # or pi/4 in one step, the state has diverged: theta1 becomes NaN
            theta1 = theta1 + delta if abs(delta) <= min(QUARTER_PI, MAX_SPIN * dt) else np.nan
            sin_d, cos_d = sincos_kernel(delta)
            com_rx, com_ry = rotate(cos_d, sin_d, com_rx, com_ry)
            knee_rx, knee_ry = rotate(cos_d, sin_d, knee_rx, knee_ry)
            knee_lx, knee_ly = rotate(cos_d, sin_d, knee_lx, knee_ly)
            foot_rx, foot_ry = rotate(cos_d, sin_d, foot_rx, foot_ry)
            foot_lx, foot_ly = rotate(cos_d, sin_d, foot_lx, foot_ly)
            hip_x = com_x - com_rx
            hip_y = com_y - com_ry
    else:
        # the original's rigid-body update (docs/model.md §3), in its order
        if contact_r or contact_l:
            if contact_r:
                dx, dy = com_x - anchor_rx, com_y - anchor_ry
            else:
                dx, dy = com_x - anchor_lx, com_y - anchor_ly
            torque = ground_torque(com_x, com_y, x_r, y_r, x_l, y_l, force_rx, force_ry, force_lx, force_ly)
            ang = fma(torque / (b.mass * fma(dx, dx, dy * dy)), dt, ang)  # eq. 3.1: omega += dt tau / (M |C - A|^2)
        theta1 = fma(ang, dt, theta1)  # eq. 3.2
        if not held:
            hip_x = fma(vel_x, dt, hip_x)  # eq. 3.3: H += dt v (the old v)
            hip_y = fma(vel_y, dt, hip_y)
        # eq. 3.4: v += dt ((F_R + F_L) / M - g y)
        vel_x = fma((force_rx + force_lx) * b.inv_mass, dt, vel_x)
        vel_y = fma(fma(force_ry + force_ly, b.inv_mass, -b.grav), dt, vel_y)
        # eq. 3.5: damping exp(-damping dt)
        vel_x *= b.damp
        vel_y *= b.damp
        ang *= b.damp
        mom_x = b.mass * vel_x
        mom_y = b.mass * vel_y
    return BodyState(theta1, st.hip_r, st.hip_l, st.knee_r, st.knee_l, hip_x, hip_y, com_x, com_y,
                     mom_x, mom_y, ang, vel_x, vel_y, contact_r, contact_l, anchor_rx, anchor_ry, anchor_lx, anchor_ly,
                     knee_rx, knee_ry, knee_lx, knee_ly, foot_rx, foot_ry, foot_lx, foot_ly,
                     st.slip + (slide_r + slide_l))


@njit(cache=True, inline="always")
def has_fallen(st, ground_hip, limits):
    """docs/model.md §7: the hip or a knee at or below p(x_hip), or a non-finite / diverging state;
    with the objective's constraints (limits = (min_hip_height, max_tilt, slip_weight)) also the
    hip within min_hip_height of p(x_hip), or |theta1| beyond max_tilt (off: 0 and inf)."""
    hip_x, hip_y, theta1 = st.hip_x, st.hip_y, st.theta1
    return not (hip_y > ground_hip + limits[0] and hip_y + st.knee_ry > ground_hip
                and hip_y + st.knee_ly > ground_hip and abs(theta1) <= limits[1]
                and abs(hip_x) < DIVERGED and abs(hip_y) < DIVERGED and abs(theta1) < DIVERGED)


@njit(cache=True, inline="always")
def pushed_body(b, multibody, st, steps_done):
    """The objective's push (b.push) if it lands now, after `steps_done` body steps: a horizontal
    impulse J at the hip. Multibody: P_x += J and, about C, L += (H - C) x (J, 0) = -(y_H - y_C) J;
    simplified: v_x += J / M (its momentum row follows)."""
    if steps_done != b.push[0]:
        return st
    impulse = b.push[1]
    mom_x, ang, vel_x = st.mom_x, st.ang, st.vel_x
    if multibody:
        mom_x = mom_x + impulse
        ang = ang - (st.hip_y - st.com_y) * impulse
    else:
        vel_x = vel_x + impulse * b.inv_mass
        mom_x = b.mass * vel_x
    return BodyState(
        st.theta1, st.hip_r, st.hip_l, st.knee_r, st.knee_l, st.hip_x, st.hip_y, st.com_x, st.com_y,
        mom_x, st.mom_y, ang, vel_x, st.vel_y, st.contact_r, st.contact_l,
        st.anchor_rx, st.anchor_ry, st.anchor_lx, st.anchor_ly, st.knee_rx, st.knee_ry, st.knee_lx, st.knee_ly,
        st.foot_rx, st.foot_ry, st.foot_lx, st.foot_ly, st.slip)


@njit(cache=True, inline="always")
def raised_peak(peak, st, diverged):
    """The highest hip height so far, with this step's (a diverged step is not part of the evaluation)."""
    return st.hip_y if st.hip_y > peak and not diverged else peak


@njit(cache=True, inline="always")
def placed_body(model, b, ground_start):
    """The body at placing (docs/model.md §7) as a `BodyState`: theta1, the hips at start.hip_angle
    ± start.hip_split / 2 (right ahead; 0: both legs alike), the hip at start.hip_height above
    ground_start = p(x_hip), at rest, no contact."""
    theta1 = model[M_THETA1]
    hip_r = model[M_HIP_ANGLE0] + 0.5 * model[M_HIP_SPLIT]
    hip_l = model[M_HIP_ANGLE0] - 0.5 * model[M_HIP_SPLIT]
    knee = model[M_KNEE_ANGLE0]
    hip_x = model[M_HIP_X0]
    hip_y = ground_start + model[M_HIP_HEIGHT]
    if model[M_BODY_GENES] != 0.0:  # every body placed with the [body] leg's gap under its feet
        hip_y = ground_start + (model[M_HIP_HEIGHT] + ((b.l1 + b.l2) - (model[M_L1] + model[M_L2])))
    knee_rx, knee_ry, foot_rx, foot_ry, _, _, _, _ = leg_points(b.l1, b.l2, theta1, hip_r, knee)
    knee_lx, knee_ly, foot_lx, foot_ly, _, _, _, _ = leg_points(b.l1, b.l2, theta1, hip_l, knee)
    com_x = hip_x + com_offset(b.w_thigh, b.w_shank, knee_rx, knee_lx, foot_rx, foot_lx)   # eq. 1.4
    com_y = hip_y + com_offset(b.w_thigh, b.w_shank, knee_ry, knee_ly, foot_ry, foot_ly)
    return BodyState(theta1, hip_r, hip_l, knee, knee, hip_x, hip_y, com_x, com_y, 0.0, 0.0, 0.0, 0.0, 0.0,
                     False, False, 0.0, 0.0, 0.0, 0.0, knee_rx, knee_ry, knee_lx, knee_ly, foot_rx, foot_ry, foot_lx,
                     foot_ly, 0.0)


@njit(cache=True, inline="always")
def final_fitness(b, st, hip_x_start, outputs_finite):
    """(fitness, diverged): the fitness of the final state (docs/model.md §7, eqs. 7.1, 7.2),
    -inf when not finite. hip_x_start: the hip x the hip fitness counts from (at placing, or at
    evaluation.score_after: `scored_from`)."""
    hip_x, hip_y, theta1 = st.hip_x, st.hip_y, st.theta1
    if b.rearmost:
        rear = min(hip_x, hip_x + st.knee_rx, hip_x + st.knee_lx, hip_x + st.foot_rx, hip_x + st.foot_lx)
        fitness = max(rear, 0.001)
    else:
        fitness = hip_x - hip_x_start
    fitness -= b.limits[2] * st.slip  # the objective's slip penalty (off: 0)
    finite = abs(hip_x) < DIVERGED and abs(hip_y) < DIVERGED and abs(theta1) < DIVERGED and outputs_finite
    if not finite or not (abs(fitness) < DIVERGED):
        return -np.inf, True
    return fitness, False


@njit(cache=True, inline="always")
def counters_start():
    """The gait counters at placing."""
    return GaitCounters(0.0, 0.0, 0.0, -np.inf, -np.inf, -1.0, 0.0)


@njit(cache=True, inline="always")
def counted(c, st, ground_hip, held, min_swing_steps):
    """The gait counters after a body step that reached `st` (held: the step was in the hold).
    A touchdown: a foot's contact after at least min_swing_steps in the air, once the foot has
    landed; touchdowns count only when they alternate (left before right within a step, as
    `analysis.gait.measure` orders them). The scalar kernels' form (`run_one`, CUDA); the lane kernel
    counts the same in two parts (`posture_terms` in the next step's CPG stage, `foot_event` when a
    contact changes)."""
    down_r = st.contact_r and c.air_r >= min_swing_steps
    down_l = st.contact_l and c.air_l >= min_swing_steps
    # a bounce (back in contact after less than min_swing_steps in the air) belongs to the stance
    bounce_r = c.air_r if st.contact_r and 0.0 <= c.air_r < min_swing_steps else 0.0
    bounce_l = c.air_l if st.contact_l and 0.0 <= c.air_l < min_swing_steps else 0.0
    on = (1.0 if st.contact_r else 0.0) + (1.0 if st.contact_l else 0.0)
    last_side, touchdowns = alternating_touchdowns(down_r, down_l, c.last_side, c.touchdowns)
    hip_height_sum, tilt_max = counted_posture(c.hip_height_sum, c.tilt_max, st, ground_hip, held)
    return GaitCounters(
        hip_height_sum, tilt_max, c.stance + (on + (bounce_r + bounce_l)),
        0.0 if st.contact_r else c.air_r + 1.0, 0.0 if st.contact_l else c.air_l + 1.0, last_side, touchdowns)


@njit(cache=True, inline="always")
def alternating_touchdowns(down_r, down_l, last_side, touchdowns):
    """(the side of the last counted touchdown, the alternating touchdowns) after a step in which the
    right / left foot touched down (down_r, down_l): a touchdown counts only when its side differs
    from the last one counted, the left before the right within a step."""
    left_counts = down_l and last_side != 1.0
    side = 1.0 if left_counts else last_side
    right_counts = down_r and side != 0.0
    return 0.0 if right_counts else side, touchdowns + (1.0 if left_counts else 0.0) + (1.0 if right_counts else 0.0)


@njit(cache=True, inline="always")
def counted_posture(hip_height_sum, tilt_max, st, ground_hip, held):
    """The hip-height sum and the largest |theta1| after a body step that reached `st` (`counted`'s)."""
    return posture_terms(hip_height_sum, tilt_max, st.hip_y, st.theta1, ground_hip, held)


@njit(cache=True, inline="always")
def posture_terms(hip_height_sum, tilt_max, hip_y, theta1, ground_hip, held):
    """`counted_posture` of the state's hip height hip_y and tilt theta1 (m, rad): the lane kernel's CPG
    stage counts them so, from the state the last body step stored."""
    return hip_height_sum + (0.0 if held else hip_y - ground_hip), max(tilt_max, abs(theta1))


@njit(cache=True, inline="always")
def foot_event(seen, mark, contact, steps_done, min_swing_steps):
    """A foot's part of `counted` at the steps where its contact changes, for the lane kernel, whose
    every other step then costs nothing: the same counts, as whole numbers of steps. seen: the
    foot's contact (0.0 / 1.0) at its last change; mark: the step its contact began while in
    contact, else its last step in contact (inf before its first contact); contact: after step
    steps_done. Returns (seen, mark, touched down, stance steps to add): a contact spell adds its
    steps when it ends (`open_stance` adds the one still running at the end), a bounce (back in
    contact after less than min_swing_steps in the air) its air steps."""
    if contact == seen:
        return seen, mark, False, 0.0
    if contact != 0.0:
        air = (steps_done - 1.0) - mark  # `counted`'s air count before this step (-inf: the landing)
        if air >= min_swing_steps:
            return contact, steps_done, True, 0.0
        return contact, steps_done, False, air if air >= 0.0 else 0.0
    return contact, steps_done - 1.0, False, steps_done - mark  # lifted off: in contact mark..steps_done-1


@njit(cache=True, inline="always")
def open_stance(seen, mark, steps_done):
    """(the stance steps of a contact spell still running after steps_done steps, `counted`'s air count)."""
    if seen != 0.0:
        return steps_done + 1.0 - mark, 0.0
    return 0.0, steps_done - mark


@njit(cache=True, inline="always")
def write_descriptors(out, c, st, hip_x_start, steps_done, dt, hold_steps, diverged):
    """The gait descriptors (`DESCRIPTORS`; docs/analysis.md) of an evaluation that ended in `st` after
    `steps_done` body steps, into out[0..N_DESCRIPTORS-1]: mean hip height above the ground after
    the hold (m; nan if none), largest |theta1| (rad), the anchors' slide per metre of hip progress
    (progress floored at SLIP_PROGRESS_FLOOR), alternating touchdowns, duty factor (the fraction
    of the steps a foot was in stance, bounces merged into it, both feet's mean) and mean forward
    speed (m/s). All nan for a diverged evaluation (its last state is not the body's)."""
    if diverged:
        for i in range(N_DESCRIPTORS):
            out[i] = np.nan
        return
    progress = st.hip_x - hip_x_start
    after_hold = steps_done - (hold_steps + 1) if steps_done > hold_steps + 1 else 0  # steps with step > hold
    out[0] = c.hip_height_sum / after_hold if after_hold > 0 else np.nan
    out[1] = c.tilt_max
    out[2] = st.slip / max(progress, SLIP_PROGRESS_FLOOR)
    out[3] = c.touchdowns
    out[4] = c.stance / (2.0 * steps_done) if steps_done > 0 else 0.0
    out[5] = progress / (steps_done * dt) if steps_done > 0 else 0.0

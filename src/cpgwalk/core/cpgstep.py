"""The CPG's part of a step (docs/model.md §5): the feedback (eqs. 5.5-5.9), one explicit Euler step of the
eight Matsuoka neurons (5.1-5.3) and the units' outputs (5.4)."""

import math

from numba import njit

from ..spec.params import P_TAU, P_TAU_PRIME
from .fused import fma
from .layout import M_SCHEDULE_HI, M_SCHEDULE_LO
from .records import PI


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
    cpg_step_scheduled(u, v, y, act, feedback, dt_tau, dt_tau_p, 1.0, 1.0, beta, u0, conn_to, conn_from, conn_w)


@njit(cache=True, inline="always")
def cpg_step_scheduled(u, v, y, act, feedback, dt_tau, dt_tau_p, tau_factor, tau_p_factor, beta, u0, conn_to,
                       conn_from, conn_w):
    """`cpg_step` with every neuron's dt / tau and dt / tau' multiplied by tau_factor, tau_p_factor
    (the slope layout's scheduled time constants, `time_factor`; 1.0: exactly `cpg_step`)."""
    for i in range(8):
        act[i] = 0.0
    for t in range(conn_to.shape[0]):
        act[conn_to[t]] = fma(conn_w[t], y[conn_from[t]], act[conn_to[t]])  # act_i += W_ij y_j (eq. 5.1)
    for i in range(8):
        u[i], v[i] = neuron_update(u[i], v[i], y[i], act[i], feedback[i], dt_tau[i] * tau_factor,
                                   dt_tau_p[i] * tau_p_factor, beta, u0)
    for i in range(8):
        y[i] = relu(u[i])


@njit(cache=True, inline="always")
def sensed_gradient(gradient, t_r, t_l, prev_r, prev_l, foot_rx, foot_ry, foot_lx, foot_ly, gain, min_span, limit):
    """The slope layout's sensed ground gradient after a CPG step's contacts (eq. 5.10): when a foot
    touches down (in contact now, not at the previous CPG step, as eq. 5.9 sees it) with the other
    foot on the ground and the feet at least min_span apart along x, the gradient of the line through
    both feet, m = (y_R - y_L) / (x_R - x_L), from the feet relative to the hip (the joint angles'
    kinematics, eq. 1.3, turned by Link 1's tilt: what a walker's encoders and IMU give), and
    g <- g + gain (m - g), held within +-limit. Otherwise g unchanged. Written without a branch the
    lanes' loop cannot select."""
    dx = foot_rx - foot_lx
    measured = measures_line(t_r, t_l, prev_r, prev_l, dx, min_span)
    m = (foot_ry - foot_ly) / (dx if measured else 1.0)
    # eq. 5.10: g <- g + gain (m - g), clipped
    moved = min(max(fma(gain, m - gradient, gradient), -limit), limit)
    return moved if measured else gradient


@njit(cache=True, inline="always")
def first_gradient(t_r, t_l, prev_r, prev_l, foot_rx, foot_ry, foot_lx, foot_ly, min_span, limit):
    """A switching controller's first measurement of the gradient (eq. 5.13): eq. 5.10's line through
    both feet taken whole (gain 1) at the first touchdown that measures it, held within +-limit; nan
    while none has."""
    dx = foot_rx - foot_lx
    if measures_line(t_r, t_l, prev_r, prev_l, dx, min_span):
        return min(max((foot_ry - foot_ly) / dx, -limit), limit)
    return math.nan


@njit(cache=True, inline="always")
def came_down(t_r, t_l, prev_r, prev_l):
    """> 0 where a foot is in contact at this CPG step and was not at the previous one (a touchdown, as eq. 5.9
    sees it), else 0: contacts as 0.0 / 1.0, without a branch the lanes' loop cannot select."""
    return t_r * (1.0 - prev_r) + t_l * (1.0 - prev_l)


@njit(cache=True, inline="always")
def measures_line(t_r, t_l, prev_r, prev_l, dx, min_span):
    """Whether this CPG step's contacts measure the line through both feet (eq. 5.10): a foot touched
    down (in contact now, not at the previous CPG step), the other is on the ground, and the feet are
    dx >= min_span apart along x. Without a branch, for the lanes."""
    return (came_down(t_r, t_l, prev_r, prev_l) > 0.0) & (t_r * t_l > 0.0) & (abs(dx) >= min_span)


@njit(cache=True, inline="always")
def scheduled_value(base, slope, gradient, lo, hi):
    """A scheduled parameter at the sensed gradient (eq. 5.11): p = p0 + p1 g, held within its gene
    range [lo, hi] widened to hold p0 (a path switched off, p0 = 0 = p1, stays 0). At g = 0, p0 exactly."""
    return min(max(fma(slope, gradient, base), min(lo, base)), max(hi, base))


@njit(cache=True, inline="always")
def time_factor(base, slope, gradient, lo, hi):
    """tau0 / tau(g) for a scheduled time constant (eq. 5.11): dt / tau(g) = (dt / tau0) * this, which
    is 1.0 exactly at g = 0."""
    return base / scheduled_value(base, slope, gradient, lo, hi)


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
def gyro_feedback(f_hip_r, f_hip_l, a6_per_dt, theta1, tilt_prev):
    """The gyro layout's tilt-rate feedback (eq. 5.14): both hips' flexors get a6 dtheta1/dt (the
    extensors minus it), the rate estimated from the tilt this CPG step sees and the one the last
    saw, (theta1 - theta1') / dt, as a walker's IMU differenced over a control step gives it.
    a6_per_dt = a6 / dt. Returns (f_hip_r, f_hip_l)."""
    drive = a6_per_dt * (theta1 - tilt_prev)  # a6 (theta1 - theta1') / dt
    return f_hip_r + drive, f_hip_l + drive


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
def dead_band(error, band):
    """error beyond +-band: sign(e) max(|e| - band, 0), as e - clip(e, -band, band) (no branch)."""
    return error - min(max(error, -band), band)


@njit(cache=True, inline="always")
def servo_reflex(out_hr, out_hl, out_kr, out_kl, theta1, hip_r, hip_l, t_r, t_l, com_x, foot_rx, foot_lx, velocity,
                 gains, capture_time):
    """The reflex layout's servo reflexes (eqs. 5.15-5.17), added to the unit outputs o, the joints' commanded
    speed in units of omega_max (eq. 1.5), after the CPG step: not to a neuron's input. A leg swings (s = 1)
    when its foot is off the ground and the other's on it; com_x, foot_rx, foot_lx: x relative to the hip (m);
    velocity: the centre of mass's (m/s); gains: spec.params.REFLEX_PARAMS' ten values; capture_time:
    1 / omega0 (s). All gains 0: the outputs unchanged. Returns the four outputs."""
    swing_gain, swing_target, c_d, c_v, step_hip, step_knee, nominal, band, torso_gain, torso_target = gains
    swing_r = (1.0 - t_r) * t_l  # the right leg swings over the left foot
    swing_l = (1.0 - t_l) * t_r
    d_r = com_x - foot_lx  # the centre of mass ahead of the stance foot
    d_l = com_x - foot_rx
    # eq. 5.15: the swing thigh (phi, eq. 1.1) tracks phi0 + c_d d + c_v v in the world frame
    place_r = swing_gain * (fma(c_v, velocity, fma(c_d, d_r, swing_target)) - (theta1 + hip_r - PI))
    place_l = swing_gain * (fma(c_v, velocity, fma(c_d, d_l, swing_target)) - (theta1 + hip_l - PI))
    # eq. 5.16: the capture point xi = d + v / omega0 past the nominal's band swings the hip and extends the knee
    beyond_r = dead_band(fma(velocity, capture_time, d_r) - nominal, band)
    beyond_l = dead_band(fma(velocity, capture_time, d_l) - nominal, band)
    # eq. 5.17: the stance hip turns Link 1 towards its target
    torso = torso_gain * (theta1 - torso_target)
    return (out_hr + (swing_r * fma(step_hip, beyond_r, place_r) + t_r * torso),
            out_hl + (swing_l * fma(step_hip, beyond_l, place_l) + t_l * torso),
            out_kr - swing_r * step_knee * abs(beyond_r),
            out_kl - swing_l * step_knee * abs(beyond_l))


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
def modulation_flag(modulation):
    """1 when a CPG-RL action's modulation (8 values: each unit's tonic offset, then its output
    offset, `cpgwalk.cpg.modulation`) changes anything, else 0 (an int: the kernels pass it on as one)."""
    flag = 0
    for i in range(8):
        if modulation[i] != 0.0:
            flag = 1
    return flag


@njit(cache=True, inline="always")
def add_tonic_offsets(feedback, modulation):
    """Each unit's tonic offset into both its neurons' input: it enters eq. 5.1 as u0 does."""
    for i in range(8):
        feedback[i] += modulation[i // 2]


@njit(cache=True, inline="always")
def unit_outputs(y_rh_f, y_rh_e, y_lh_f, y_lh_e, y_rk_f, y_rk_e, y_lk_f, y_lk_e):
    """The four unit outputs o = y_F - y_E (eq. 5.4): hip right, hip left, knee right, knee left."""
    return y_rh_f - y_rh_e, y_lh_f - y_lh_e, y_rk_f - y_rk_e, y_lk_f - y_lk_e


@njit(cache=True, inline="always")
def outputs_diverged(out_hr, out_hl, out_kr, out_kl):
    """True when a unit output is not finite."""
    return not (abs(out_hr) + abs(out_hl) + abs(out_kr) + abs(out_kl) < 1e300)


@njit(cache=True, inline="always")
def schedule(model, base, slope, gradient, inv_mass):
    """The slope layout's scheduled parameters at the sensed gradient (eq. 5.11) from their bases p0 and
    slopes p1 (tuples in spec.params.SCHEDULED order: tau, tau', beta, u0, a1, a2, a3, a4, reset) and the
    ranges in model: (tau0 / tau, tau0' / tau', beta, u0, a1, a2, a3, a4 inv_mass, reset). The scalar path
    and the lanes' schedule stage both call it."""
    lo, hi = M_SCHEDULE_LO, M_SCHEDULE_HI
    return (time_factor(base[0], slope[0], gradient, model[lo], model[hi]),
            time_factor(base[1], slope[1], gradient, model[lo + 1], model[hi + 1]),
            scheduled_value(base[2], slope[2], gradient, model[lo + 2], model[hi + 2]),
            scheduled_value(base[3], slope[3], gradient, model[lo + 3], model[hi + 3]),
            scheduled_value(base[4], slope[4], gradient, model[lo + 4], model[hi + 4]),
            scheduled_value(base[5], slope[5], gradient, model[lo + 5], model[hi + 5]),
            scheduled_value(base[6], slope[6], gradient, model[lo + 6], model[hi + 6]),
            scheduled_value(base[7], slope[7], gradient, model[lo + 7], model[hi + 7]) * inv_mass,
            scheduled_value(base[8], slope[8], gradient, model[lo + 8], model[hi + 8]))

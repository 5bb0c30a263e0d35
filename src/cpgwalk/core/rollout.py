"""One evaluation of one network, and the parallel loop over a population (MODEL.md §2-§6).

All state lives in local scalars of one compiled loop: no allocation and no Python per
time step. The two dynamics (multibody §2a, simplified §2b) share the CPG, the joints,
the kinematics, the ground and the fall test; only the body update differs.
"""

import math

import numpy as np
from numba import njit, prange

from .layout import (
    DYN_MULTIBODY,
    FIT_REARMOST,
    KNEE_FB_OTHER,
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
    M_M,
    M_M1,
    M_M2,
    M_MU,
    M_NSTEPS,
    M_OMEGA,
    M_SLOPE_TAN,
    M_THETA1,
    M_U_INIT,
    M_WARM_STEPS,
    M_WAVELENGTH,
    N_CHANNELS,
)
from .terrain import ground_height

# parameter vector indices (cpgwalk.genome.PARAM_NAMES)
_TAU, _TAU_P, _BETA, _U0, _A1, _A2 = 0, 1, 2, 3, 13, 14

# |state| beyond this is a diverging state: the evaluation ends as a fall
_DIVERGED = 1e6


@njit(cache=True, inline="always")
def cpg_step(u, v, y, act, feedback, dt_tau, dt_tau_p, beta, u0, conn_to, conn_from, conn_w, n_conn):
    """One explicit Euler step of the eight Matsuoka neurons; y = max(0, u) is updated in place."""
    for i in range(8):
        act[i] = 0.0
    for k in range(n_conn):
        act[conn_to[k]] += conn_w[k] * y[conn_from[k]]
    for i in range(8):
        du = (u0 - u[i] + act[i] - beta * v[i] + feedback[i]) * dt_tau[i]
        v[i] += (y[i] - v[i]) * dt_tau_p[i]
        u[i] += du
    for i in range(8):
        # max(0, u) that keeps NaN: a diverged CPG must show in its outputs
        y[i] = 0.0 if u[i] <= 0.0 else u[i]


@njit(cache=True, inline="always")
def write_feedback(feedback, a1, a2, phi_r, phi_l, psi_r, psi_l, t_r, t_l, knee_other):
    """The feedback of MODEL.md §4 into the eight neurons (f_E = -f_F in every unit)."""
    f_hip_r = a1 * (phi_l - phi_r + t_l)
    f_hip_l = a1 * (phi_r - phi_l + t_r)
    if knee_other:
        f_knee_r = a2 * t_l * psi_l
        f_knee_l = a2 * t_r * psi_r
    else:
        f_knee_r = a2 * t_l * psi_r
        f_knee_l = a2 * t_r * psi_l
    feedback[0] = f_hip_r
    feedback[1] = -f_hip_r
    feedback[2] = f_hip_l
    feedback[3] = -f_hip_l
    feedback[4] = f_knee_r
    feedback[5] = -f_knee_r
    feedback[6] = f_knee_l
    feedback[7] = -f_knee_l


@njit(cache=True, inline="always")
def joint_update(angle, output, omega_dt, low, high):
    """New joint angle under speed omega*clip(output, -1, 1), clamped to [low, high]."""
    if output > 1.0:
        output = 1.0
    elif output < -1.0:
        output = -1.0
    new = angle + omega_dt * output
    if new < low:
        new = low
    elif new > high:
        new = high
    return new


@njit(cache=True, inline="always")
def ground_force(contact, anchor_x, anchor_y, x, y, vx, vy, ground_y, kx, ky, bx, by, mu, clip):
    """Contact update and ground force on one foot (MODEL.md §3).

    Returns (contact, anchor_x, anchor_y, force_x, force_y); forces in newtons.
    """
    if contact:
        if y > ground_y:
            contact = False
    elif y <= ground_y:
        contact = True
        anchor_x = x
        anchor_y = y
    if not contact:
        return False, anchor_x, anchor_y, 0.0, 0.0
    force_x = -kx * (x - anchor_x) - bx * vx
    force_y = -ky * (y - anchor_y) - by * vy
    if clip and force_y < 0.0:
        force_y = 0.0
    if mu == np.inf:
        return True, anchor_x, anchor_y, force_x, force_y
    limit = mu * force_y if force_y > 0.0 else 0.0
    if abs(force_x) > limit:
        # Coulomb: the anchor slides along x so that |F_x| = mu F_y
        force_x = limit if force_x > 0 else -limit
        if kx > 0.0:
            anchor_x = x + (force_x + bx * vx) / kx
    return True, anchor_x, anchor_y, force_x, force_y


@njit(cache=True, inline="always")
def small_rotation(delta):
    """(cos, sin) of an angle; series for the small per-step rotations, exact otherwise."""
    if abs(delta) < 1e-2:
        d2 = delta * delta
        return 1.0 - 0.5 * d2 * (1.0 - d2 / 12.0), delta * (1.0 - d2 / 6.0 * (1.0 - d2 / 20.0))
    return math.cos(delta), math.sin(delta)


@njit(cache=True)
def run_one(model, fourier_a, fourier_b, step_x, step_height, params, conn_to, conn_from, conn_w, n_conn,
            scratch, rec, rec_every):
    """Simulate one network. Returns (fitness, fell, t_end, hip_y_max, rows_recorded).

    scratch: a (7, 8) float64 work array (the CPG state), so that nothing is allocated here and
    the same function compiles as a GPU device function.
    rec: (rows, N_CHANNELS) array filled every `rec_every` steps (row 0 = the placed body);
    rec_every = 0 records nothing. Fitness is -inf for a non-finite or diverging state.
    """
    m, m1, l1, m2, l2 = model[M_M], model[M_M1], model[M_L1], model[M_M2], model[M_L2]
    grav = model[M_G]
    mass = m + 2.0 * (m1 + m2)
    dt = model[M_DT]
    omega_dt = model[M_OMEGA] * dt
    hip_lo, hip_hi = model[M_HIP_LO], model[M_HIP_HI]
    knee_lo, knee_hi = model[M_KNEE_LO], model[M_KNEE_HI]
    multibody = int(model[M_DYNAMICS]) == DYN_MULTIBODY
    damp = math.exp(-model[M_DAMPING] * dt)
    kx, ky, bx, by, mu = model[M_KX], model[M_KY], model[M_BX], model[M_BY], model[M_MU]
    clip = model[M_CLIP] != 0.0
    n_steps = int(model[M_NSTEPS])
    hold_steps = int(model[M_HOLD_STEPS])
    knee_other = int(model[M_KNEE_FB]) == KNEE_FB_OTHER
    slope_tan, wavelength = model[M_SLOPE_TAN], model[M_WAVELENGTH]
    pi = math.pi

    # rod inertias about their centres and the constant parts of I about the hip
    inertia1 = m1 * l1 * l1 / 12.0
    inertia2 = m2 * l2 * l2 / 12.0
    leg_const = m1 * l1 * l1 / 4.0 + m2 * (l1 * l1 + l2 * l2 / 4.0)
    leg_cross = m2 * l1 * l2
    thigh_rate = m1 * l1 * l1 / 4.0 + m2 * l1 * l1 + inertia1
    shank_rate = m2 * l2 * l2 / 4.0 + inertia2
    # reciprocals and mass weights, so that no division sits on the step's dependency chain
    inv_dt = 1.0 / dt
    inv_mass = 1.0 / mass
    w_thigh = 0.5 * m1 * inv_mass   # C relative to the hip = w_thigh (K_R + K_L) + w_shank (K_R + F_R + K_L + F_L)
    w_shank = 0.5 * m2 * inv_mass

    # --- CPG set-up and warm-up (no feedback) ---
    tau, tau_p, beta, u0 = params[_TAU], params[_TAU_P], params[_BETA], params[_U0]
    a1, a2 = params[_A1], params[_A2]
    ratio = model[M_KNEE_TAU_RATIO]
    u = scratch[0]
    v = scratch[1]
    y = scratch[2]
    act = scratch[3]
    feedback = scratch[4]
    dt_tau = scratch[5]
    dt_tau_p = scratch[6]
    for i in range(8):
        v[i] = 0.0
        feedback[i] = 0.0
        u[i] = model[M_U_INIT + i]
        y[i] = u[i] if u[i] > 0.0 else 0.0
        r = 1.0 if i < 4 else ratio
        dt_tau[i] = dt / (tau * r)
        dt_tau_p[i] = dt / (tau_p * r)
    for _ in range(int(model[M_WARM_STEPS])):
        cpg_step(u, v, y, act, feedback, dt_tau, dt_tau_p, beta, u0, conn_to, conn_from, conn_w, n_conn)

    # --- body placed ---
    theta1 = model[M_THETA1]
    hip_r = hip_l = model[M_HIP_ANGLE0]
    knee_r = knee_l = model[M_KNEE_ANGLE0]
    hip_x = model[M_HIP_X0]
    hip_y = ground_height(hip_x, slope_tan, fourier_a, fourier_b, wavelength, step_x, step_height) \
        + model[M_HIP_HEIGHT]
    hip_x_start = hip_x
    contact_r = contact_l = False
    anchor_rx = anchor_ry = anchor_lx = anchor_ly = 0.0
    mom_x = mom_y = 0.0          # multibody: P = M dC/dt; simplified: M v
    ang = 0.0                    # multibody: L about C; simplified: omega of Link 1
    vel_x = vel_y = 0.0          # simplified: hip velocity

    # initial geometry (for C and for the record's first row)
    phi_r = theta1 + hip_r - pi
    phi_l = theta1 + hip_l - pi
    psi_r = phi_r - knee_r
    psi_l = phi_l - knee_l
    knee_rx, knee_ry = l1 * math.sin(phi_r), -l1 * math.cos(phi_r)
    knee_lx, knee_ly = l1 * math.sin(phi_l), -l1 * math.cos(phi_l)
    foot_rx, foot_ry = knee_rx + l2 * math.sin(psi_r), knee_ry - l2 * math.cos(psi_r)
    foot_lx, foot_ly = knee_lx + l2 * math.sin(psi_l), knee_ly - l2 * math.cos(psi_l)
    com_rx = w_thigh * (knee_rx + knee_lx) + w_shank * (knee_rx + foot_rx + knee_lx + foot_lx)
    com_ry = w_thigh * (knee_ry + knee_ly) + w_shank * (knee_ry + foot_ry + knee_ly + foot_ly)
    com_x = hip_x + com_rx
    com_y = hip_y + com_ry

    hip_y_max = hip_y
    rows = 0
    if rec_every > 0 and rec.shape[0] > 0:
        _record(rec, 0, 0.0, hip_x, hip_y, theta1, hip_r, hip_l, knee_r, knee_l,
                hip_x + knee_rx, hip_y + knee_ry, hip_x + knee_lx, hip_y + knee_ly,
                hip_x + foot_rx, hip_y + foot_ry, hip_x + foot_lx, hip_y + foot_ly,
                contact_r, contact_l, y, com_x, com_y, mom_x, mom_y, ang if multibody else math.nan)
        rows = 1

    fell = False
    t_end = n_steps * dt
    for step in range(n_steps):
        held = step <= hold_steps

        # feedback from the current state (MODEL.md §4)
        t_r = 1.0 if contact_r else 0.0
        t_l = 1.0 if contact_l else 0.0
        phi_r = theta1 + hip_r - pi
        phi_l = theta1 + hip_l - pi
        psi_r = phi_r - knee_r
        psi_l = phi_l - knee_l
        write_feedback(feedback, a1, a2, phi_r, phi_l, psi_r, psi_l, t_r, t_l, knee_other)
        cpg_step(u, v, y, act, feedback, dt_tau, dt_tau_p, beta, u0, conn_to, conn_from, conn_w, n_conn)
        out_hr = y[0] - y[1]
        out_hl = y[2] - y[3]
        out_kr = y[4] - y[5]
        out_kl = y[6] - y[7]
        if not (abs(out_hr) + abs(out_hl) + abs(out_kr) + abs(out_kl) < 1e300):
            fell = True
            t_end = (step + 1) * dt
            break

        # joints driven by speed (clip, then clamp at the limits)
        new = joint_update(hip_r, out_hr, omega_dt, hip_lo, hip_hi)
        rate_hr = (new - hip_r) * inv_dt
        hip_r = new
        new = joint_update(hip_l, out_hl, omega_dt, hip_lo, hip_hi)
        rate_hl = (new - hip_l) * inv_dt
        hip_l = new
        new = joint_update(knee_r, out_kr, omega_dt, knee_lo, knee_hi)
        rate_kr = (new - knee_r) * inv_dt
        knee_r = new
        new = joint_update(knee_l, out_kl, omega_dt, knee_lo, knee_hi)
        rate_kl = (new - knee_l) * inv_dt
        knee_l = new

        # kinematics relative to the hip at the new joint angles and the current theta1
        phi_r = theta1 + hip_r - pi
        phi_l = theta1 + hip_l - pi
        psi_r = phi_r - knee_r
        psi_l = phi_l - knee_l
        s_tr, c_tr = math.sin(phi_r), math.cos(phi_r)
        s_tl, c_tl = math.sin(phi_l), math.cos(phi_l)
        s_sr, c_sr = math.sin(psi_r), math.cos(psi_r)
        s_sl, c_sl = math.sin(psi_l), math.cos(psi_l)
        knee_rx, knee_ry = l1 * s_tr, -l1 * c_tr
        knee_lx, knee_ly = l1 * s_tl, -l1 * c_tl
        foot_rx, foot_ry = knee_rx + l2 * s_sr, knee_ry - l2 * c_sr
        foot_lx, foot_ly = knee_lx + l2 * s_sl, knee_ly - l2 * c_sl
        com_rx = w_thigh * (knee_rx + knee_lx) + w_shank * (knee_rx + foot_rx + knee_lx + foot_lx)
        com_ry = w_thigh * (knee_ry + knee_ly) + w_shank * (knee_ry + foot_ry + knee_ly + foot_ly)

        # joint-driven velocities relative to the hip (theta1 frozen)
        w_tr, w_tl = rate_hr, rate_hl
        w_sr, w_sl = rate_hr - rate_kr, rate_hl - rate_kl
        kd_rx, kd_ry = l1 * w_tr * c_tr, l1 * w_tr * s_tr
        kd_lx, kd_ly = l1 * w_tl * c_tl, l1 * w_tl * s_tl
        fd_rx, fd_ry = kd_rx + l2 * w_sr * c_sr, kd_ry + l2 * w_sr * s_sr
        fd_lx, fd_ly = kd_lx + l2 * w_sl * c_sl, kd_ly + l2 * w_sl * s_sl

        if multibody:
            cd_x = w_thigh * (kd_rx + kd_lx) + w_shank * (kd_rx + fd_rx + kd_lx + fd_lx)
            cd_y = w_thigh * (kd_ry + kd_ly) + w_shank * (kd_ry + fd_ry + kd_ly + fd_ly)
            cos_kr = c_tr * c_sr + s_tr * s_sr
            cos_kl = c_tl * c_sl + s_tl * s_sl
            # inertia of the frozen body about C, and h: angular momentum of the joint motion
            inertia_c = 2.0 * (leg_const + inertia1 + inertia2) + leg_cross * (cos_kr + cos_kl) \
                - mass * (com_rx * com_rx + com_ry * com_ry)
            inv_inertia = 1.0 / inertia_c
            h = thigh_rate * (w_tr + w_tl) + shank_rate * (w_sr + w_sl) \
                + 0.5 * leg_cross * (cos_kr * (w_tr + w_sr) + cos_kl * (w_tl + w_sl)) \
                - mass * (com_rx * cd_y - com_ry * cd_x)
            if held:
                com_x = hip_x + com_rx
                com_y = hip_y + com_ry
                theta1_rate = 0.0
                hv_x = hv_y = 0.0
            else:
                hip_x = com_x - com_rx
                hip_y = com_y - com_ry
                theta1_rate = (ang - h) * inv_inertia
                # hip velocity: dC/dt - d(c_rel)/dt
                hv_x = mom_x * inv_mass - (-theta1_rate * com_ry + cd_x)
                hv_y = mom_y * inv_mass - (theta1_rate * com_rx + cd_y)
            vr_x = hv_x - theta1_rate * foot_ry + fd_rx
            vr_y = hv_y + theta1_rate * foot_rx + fd_ry
            vl_x = hv_x - theta1_rate * foot_ly + fd_lx
            vl_y = hv_y + theta1_rate * foot_lx + fd_ly
        else:
            com_x = hip_x + com_rx
            com_y = hip_y + com_ry
            vr_x = vel_x - ang * foot_ry + fd_rx
            vr_y = vel_y + ang * foot_rx + fd_ry
            vl_x = vel_x - ang * foot_ly + fd_lx
            vl_y = vel_y + ang * foot_lx + fd_ly

        # ground
        x_r, y_r = hip_x + foot_rx, hip_y + foot_ry
        x_l, y_l = hip_x + foot_lx, hip_y + foot_ly
        g_r = ground_height(x_r, slope_tan, fourier_a, fourier_b, wavelength, step_x, step_height)
        g_l = ground_height(x_l, slope_tan, fourier_a, fourier_b, wavelength, step_x, step_height)
        contact_r, anchor_rx, anchor_ry, force_rx, force_ry = ground_force(
            contact_r, anchor_rx, anchor_ry, x_r, y_r, vr_x, vr_y, g_r, kx, ky, bx, by, mu, clip)
        contact_l, anchor_lx, anchor_ly, force_lx, force_ly = ground_force(
            contact_l, anchor_lx, anchor_ly, x_l, y_l, vl_x, vl_y, g_l, kx, ky, bx, by, mu, clip)

        if multibody:
            if not held:
                # P' = F_R + F_L - M g ;  L' = sum (F_pos - C) x F ;  symplectic Euler
                mom_x += (force_rx + force_lx) * dt
                mom_y += (force_ry + force_ly - mass * grav) * dt
                ang += ((x_r - com_x) * force_ry - (y_r - com_y) * force_rx
                        + (x_l - com_x) * force_ly - (y_l - com_y) * force_lx) * dt
                com_x += mom_x * inv_mass * dt
                com_y += mom_y * inv_mass * dt
                delta = (ang - h) * inv_inertia * dt
                theta1 += delta
                # the hip and the relative points after the rotation by delta
                cd, sd = small_rotation(delta)
                com_rx, com_ry = cd * com_rx - sd * com_ry, sd * com_rx + cd * com_ry
                knee_rx, knee_ry = cd * knee_rx - sd * knee_ry, sd * knee_rx + cd * knee_ry
                knee_lx, knee_ly = cd * knee_lx - sd * knee_ly, sd * knee_lx + cd * knee_ly
                foot_rx, foot_ry = cd * foot_rx - sd * foot_ry, sd * foot_rx + cd * foot_ry
                foot_lx, foot_ly = cd * foot_lx - sd * foot_ly, sd * foot_lx + cd * foot_ly
                hip_x = com_x - com_rx
                hip_y = com_y - com_ry
        else:
            # the original's rigid-body update (MODEL.md §2b), in its order
            if contact_r or contact_l:
                if contact_r:
                    dx, dy = com_x - anchor_rx, com_y - anchor_ry
                else:
                    dx, dy = com_x - anchor_lx, com_y - anchor_ly
                torque = (x_r - com_x) * force_ry - (y_r - com_y) * force_rx \
                    + (x_l - com_x) * force_ly - (y_l - com_y) * force_lx
                ang += torque / (mass * (dx * dx + dy * dy)) * dt
            theta1 += ang * dt
            if not held:
                hip_x += vel_x * dt
                hip_y += vel_y * dt
            vel_x += (force_rx + force_lx) * inv_mass * dt
            vel_y += ((force_ry + force_ly) * inv_mass - grav) * dt
            vel_x *= damp
            vel_y *= damp
            ang *= damp
            mom_x = mass * vel_x
            mom_y = mass * vel_y

        if hip_y > hip_y_max:
            hip_y_max = hip_y

        if rec_every > 0 and (step + 1) % rec_every == 0 and rows < rec.shape[0]:
            _record(rec, rows, (step + 1) * dt, hip_x, hip_y, theta1, hip_r, hip_l, knee_r, knee_l,
                    hip_x + knee_rx, hip_y + knee_ry, hip_x + knee_lx, hip_y + knee_ly,
                    hip_x + foot_rx, hip_y + foot_ry, hip_x + foot_lx, hip_y + foot_ly,
                    contact_r, contact_l, y, com_x, com_y, mom_x, mom_y, ang if multibody else math.nan)
            rows += 1

        # fall: the hip or a knee at or below p(x_hip), or a non-finite / diverging state
        g_hip = ground_height(hip_x, slope_tan, fourier_a, fourier_b, wavelength, step_x, step_height)
        if not (hip_y > g_hip and hip_y + knee_ry > g_hip and hip_y + knee_ly > g_hip
                and abs(hip_x) < _DIVERGED and abs(hip_y) < _DIVERGED and abs(theta1) < _DIVERGED):
            fell = True
            t_end = (step + 1) * dt
            break

    if int(model[M_FITNESS]) == FIT_REARMOST:
        rear = min(hip_x, hip_x + knee_rx, hip_x + knee_lx, hip_x + foot_rx, hip_x + foot_lx)
        fitness = max(rear, 0.001)
    else:
        fitness = hip_x - hip_x_start
    finite = (abs(hip_x) < _DIVERGED and abs(hip_y) < _DIVERGED and abs(theta1) < _DIVERGED
              and abs(out_hr) + abs(out_hl) + abs(out_kr) + abs(out_kl) < 1e300) if n_steps > 0 else True
    if not finite or not (abs(fitness) < _DIVERGED):
        fitness = -np.inf
        fell = True
    return fitness, fell, t_end, hip_y_max, rows


@njit(cache=True, inline="always")
def _record(rec, row, t, hip_x, hip_y, theta1, hip_r, hip_l, knee_r, knee_l, krx, kry, klx, kly,
            frx, fry, flx, fly, contact_r, contact_l, y, com_x, com_y, mom_x, mom_y, ang):
    r = rec[row]
    r[0] = t
    r[1] = hip_x
    r[2] = hip_y
    r[3] = theta1
    r[4] = hip_r
    r[5] = hip_l
    r[6] = knee_r
    r[7] = knee_l
    r[8] = krx
    r[9] = kry
    r[10] = klx
    r[11] = kly
    r[12] = frx
    r[13] = fry
    r[14] = flx
    r[15] = fly
    r[16] = 1.0 if contact_r else 0.0
    r[17] = 1.0 if contact_l else 0.0
    for i in range(8):
        r[18 + i] = y[i]
    r[26] = com_x
    r[27] = com_y
    r[28] = mom_x
    r[29] = mom_y
    r[30] = ang


@njit(cache=True, parallel=True, nogil=True)
def evaluate_population(model, fourier_a, fourier_b, step_x, step_height, params, conn_to, conn_from,
                        conn_w, n_conn, fitness, fell, t_end, hip_y_max, done):
    """Evaluate every row of `params` in parallel; results go into the output arrays.

    done[i] is set to 1 when individual i is finished (read by a progress display).
    """
    no_record = np.empty((0, N_CHANNELS))
    for i in prange(params.shape[0]):
        scratch = np.empty((7, 8))  # once per individual, never per time step
        f, fl, te, hy, _ = run_one(model, fourier_a, fourier_b, step_x, step_height, params[i], conn_to[i],
                                   conn_from[i], conn_w[i], n_conn[i], scratch, no_record, 0)
        fitness[i] = f
        fell[i] = fl
        t_end[i] = te
        hip_y_max[i] = hy
        done[i] = 1

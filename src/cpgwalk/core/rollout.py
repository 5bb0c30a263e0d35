"""One evaluation of one network, scalar, with an optional recorded trajectory (MODEL.md §2-§6).

All state lives in local scalars of one compiled loop: no allocation and no Python per
time step. The step's arithmetic is `cpgwalk.core.step`, shared with the population kernel
`cpgwalk.core.lanes`, which gives the same results bit for bit.
"""

import math

from numba import njit

from .layout import M_HIP_X0, M_SLOPE_TAN, M_U_INIT, M_WARM_STEPS, M_WAVELENGTH
from .step import (
    P_A1,
    P_A2,
    P_BETA,
    P_U0,
    body_advance,
    body_constants,
    body_prepare,
    cpg_step,
    final_fitness,
    has_fallen,
    outputs_diverged,
    placed_body,
    relu,
    time_constants,
    write_feedback,
)
from .terrain import ground_height


@njit(cache=True, error_model="numpy")
def run_one(model, fourier_a, fourier_b, step_x, step_height, params, conn_to, conn_from, conn_w, scratch, rec,
            rec_every):
    """Simulate one network. Returns (fitness, fell, t_end, hip_y_max, rows_recorded).

    conn_to, conn_from, conn_w: the CPG's connections (`genome.template_weights`).
    scratch: a (7, 8) float64 work array (the CPG state), so that nothing is allocated here
    and the same function compiles as a GPU device function.
    rec: (rows, N_CHANNELS) array filled every `rec_every` steps (row 0 = the placed body);
    rec_every = 0 records nothing. Fitness is -inf for a non-finite or diverging state.
    """
    b = body_constants(model)
    slope_tan, wavelength = model[M_SLOPE_TAN], model[M_WAVELENGTH]
    beta, u0, a1, a2 = params[P_BETA], params[P_U0], params[P_A1], params[P_A2]

    # --- CPG set-up and warm-up (no feedback) ---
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
        y[i] = relu(u[i])
        dt_tau[i], dt_tau_p[i] = time_constants(params, i, b.dt, b.knee_tau_ratio)
    for _ in range(int(model[M_WARM_STEPS])):
        cpg_step(u, v, y, act, feedback, dt_tau, dt_tau_p, beta, u0, conn_to, conn_from, conn_w)

    # --- body placed ---
    ground_start = ground_height(model[M_HIP_X0], slope_tan, fourier_a, fourier_b, wavelength, step_x, step_height)
    theta1, hip, knee, hip_x, hip_y, knee_x, knee_y, foot_x, foot_y, com_x, com_y = placed_body(model, b, ground_start)
    hip_r = hip_l = hip
    knee_r = knee_l = knee
    knee_rx = knee_lx = knee_x
    knee_ry = knee_ly = knee_y
    foot_rx = foot_lx = foot_x
    foot_ry = foot_ly = foot_y
    hip_x_start = hip_x
    contact_r = contact_l = False
    anchor_rx = anchor_ry = anchor_lx = anchor_ly = 0.0
    mom_x = mom_y = 0.0          # multibody: P = M dC/dt; simplified: M v
    ang = 0.0                    # multibody: L about C; simplified: omega of Link 1
    vel_x = vel_y = 0.0          # simplified: hip velocity
    out_hr = out_hl = out_kr = out_kl = 0.0

    hip_y_max = hip_y
    rows = 0
    if rec_every > 0 and rec.shape[0] > 0:
        _record(rec, 0, 0.0, hip_x, hip_y, theta1, hip_r, hip_l, knee_r, knee_l,
                knee_rx, knee_ry, knee_lx, knee_ly, foot_rx, foot_ry, foot_lx, foot_ly,
                contact_r, contact_l, y, com_x, com_y, mom_x, mom_y, ang, b.multibody)
        rows = 1

    fell = False
    n_steps = b.n_steps
    t_end = n_steps * b.dt
    for step in range(n_steps):
        held = step <= b.hold_steps
        write_feedback(feedback, a1, a2, theta1, hip_r, hip_l, knee_r, knee_l,
                       1.0 if contact_r else 0.0, 1.0 if contact_l else 0.0, b.knee_other)
        cpg_step(u, v, y, act, feedback, dt_tau, dt_tau_p, beta, u0, conn_to, conn_from, conn_w)
        out_hr = y[0] - y[1]
        out_hl = y[2] - y[3]
        out_kr = y[4] - y[5]
        out_kl = y[6] - y[7]
        if outputs_diverged(out_hr, out_hl, out_kr, out_kl):
            fell = True
            t_end = (step + 1) * b.dt
            break

        (hip_r, hip_l, knee_r, knee_l, knee_rx, knee_ry, knee_lx, knee_ly, foot_rx, foot_ry, foot_lx, foot_ly,
         com_rx, com_ry, h, inv_inertia, hip_x, hip_y, com_x, com_y, vr_x, vr_y, vl_x, vl_y) = body_prepare(
            b, b.multibody, held, theta1, hip_r, hip_l, knee_r, knee_l, out_hr, out_hl, out_kr, out_kl,
            hip_x, hip_y, com_x, com_y, mom_x, mom_y, ang, vel_x, vel_y)
        x_r, y_r = hip_x + foot_rx, hip_y + foot_ry
        x_l, y_l = hip_x + foot_lx, hip_y + foot_ly
        ground_r = ground_height(x_r, slope_tan, fourier_a, fourier_b, wavelength, step_x, step_height)
        ground_l = ground_height(x_l, slope_tan, fourier_a, fourier_b, wavelength, step_x, step_height)
        (contact_r, contact_l, anchor_rx, anchor_ry, anchor_lx, anchor_ly, hip_x, hip_y, com_x, com_y,
         mom_x, mom_y, ang, vel_x, vel_y, theta1, knee_rx, knee_ry, knee_lx, knee_ly,
         foot_rx, foot_ry, foot_lx, foot_ly) = body_advance(
            b, b.multibody, held, (contact_r, contact_l, anchor_rx, anchor_ry, anchor_lx, anchor_ly),
            (x_r, y_r, x_l, y_l, vr_x, vr_y, vl_x, vl_y), ground_r, ground_l,
            hip_x, hip_y, com_x, com_y, mom_x, mom_y, ang, vel_x, vel_y, theta1, h, inv_inertia,
            (com_rx, com_ry, knee_rx, knee_ry, knee_lx, knee_ly, foot_rx, foot_ry, foot_lx, foot_ly))

        if hip_y > hip_y_max:
            hip_y_max = hip_y

        if rec_every > 0 and (step + 1) % rec_every == 0 and rows < rec.shape[0]:
            _record(rec, rows, (step + 1) * b.dt, hip_x, hip_y, theta1, hip_r, hip_l, knee_r, knee_l,
                    knee_rx, knee_ry, knee_lx, knee_ly, foot_rx, foot_ry, foot_lx, foot_ly,
                    contact_r, contact_l, y, com_x, com_y, mom_x, mom_y, ang, b.multibody)
            rows += 1

        ground_hip = ground_height(hip_x, slope_tan, fourier_a, fourier_b, wavelength, step_x, step_height)
        if has_fallen(hip_x, hip_y, theta1, knee_ry, knee_ly, ground_hip):
            fell = True
            t_end = (step + 1) * b.dt
            break

    fitness, diverged = final_fitness(b, hip_x, hip_x_start, hip_y, theta1, knee_rx, knee_lx, foot_rx, foot_lx,
                                      not outputs_diverged(out_hr, out_hl, out_kr, out_kl))
    return fitness, fell or diverged, t_end, hip_y_max, rows


@njit(cache=True, inline="always")
def _record(rec, row, t, hip_x, hip_y, theta1, hip_r, hip_l, knee_r, knee_l, knee_rx, knee_ry, knee_lx, knee_ly,
            foot_rx, foot_ry, foot_lx, foot_ly, contact_r, contact_l, y, com_x, com_y, mom_x, mom_y, ang,
            multibody):
    """One row of the trajectory: world positions of the points, contacts, outputs, C, P, L."""
    r = rec[row]
    r[0] = t
    r[1] = hip_x
    r[2] = hip_y
    r[3] = theta1
    r[4] = hip_r
    r[5] = hip_l
    r[6] = knee_r
    r[7] = knee_l
    r[8] = hip_x + knee_rx
    r[9] = hip_y + knee_ry
    r[10] = hip_x + knee_lx
    r[11] = hip_y + knee_ly
    r[12] = hip_x + foot_rx
    r[13] = hip_y + foot_ry
    r[14] = hip_x + foot_lx
    r[15] = hip_y + foot_ly
    r[16] = 1.0 if contact_r else 0.0
    r[17] = 1.0 if contact_l else 0.0
    for i in range(8):
        r[18 + i] = y[i]
    r[26] = com_x
    r[27] = com_y
    r[28] = mom_x
    r[29] = mom_y
    r[30] = ang if multibody else math.nan

"""One evaluation of one network, scalar, with an optional recorded trajectory (docs/model.md §1-§7).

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
    raised_peak,
    relu,
    time_constants,
    unit_outputs,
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
    st = placed_body(model, b, ground_start)
    hip_x_start = st.hip_x
    out_hr = out_hl = out_kr = out_kl = 0.0

    hip_y_max = st.hip_y
    rows = 0
    if rec_every > 0 and rec.shape[0] > 0:
        _record(rec, 0, 0.0, st, y, b.multibody)
        rows = 1

    fell = False
    n_steps = b.n_steps
    t_end = n_steps * b.dt
    for step in range(n_steps):
        held = step <= b.hold_steps
        # the stages of one step, as the lane kernel runs them (docs/model.md §7 step 3)
        write_feedback(feedback, a1, a2, st.theta1, st.hip_r, st.hip_l, st.knee_r, st.knee_l,
                       1.0 if st.contact_r else 0.0, 1.0 if st.contact_l else 0.0, b.knee_other)
        cpg_step(u, v, y, act, feedback, dt_tau, dt_tau_p, beta, u0, conn_to, conn_from, conn_w)
        out_hr, out_hl, out_kr, out_kl = unit_outputs(y[0], y[1], y[2], y[3], y[4], y[5], y[6], y[7])
        if outputs_diverged(out_hr, out_hl, out_kr, out_kl):
            fell = True
            t_end = (step + 1) * b.dt
            break
        st, between = body_prepare(b, b.multibody, held, st, out_hr, out_hl, out_kr, out_kl)
        ground_r = ground_height(between.x_r, slope_tan, fourier_a, fourier_b, wavelength, step_x, step_height)
        ground_l = ground_height(between.x_l, slope_tan, fourier_a, fourier_b, wavelength, step_x, step_height)
        st = body_advance(b, b.multibody, held, st, between, ground_r, ground_l)
        hip_y_max = raised_peak(hip_y_max, st, False)

        if rec_every > 0 and (step + 1) % rec_every == 0 and rows < rec.shape[0]:
            _record(rec, rows, (step + 1) * b.dt, st, y, b.multibody)
            rows += 1

        ground_hip = ground_height(st.hip_x, slope_tan, fourier_a, fourier_b, wavelength, step_x, step_height)
        if has_fallen(st, ground_hip):
            fell = True
            t_end = (step + 1) * b.dt
            break

    fitness, diverged = final_fitness(b, st, hip_x_start, not outputs_diverged(out_hr, out_hl, out_kr, out_kl))
    return fitness, fell or diverged, t_end, hip_y_max, rows


@njit(cache=True, inline="always")
def _record(rec, row, t, st, y, multibody):
    """One row of the trajectory: world positions of the points, contacts, outputs, C, P, L."""
    r = rec[row]
    hip_x, hip_y = st.hip_x, st.hip_y
    r[0] = t
    r[1] = hip_x
    r[2] = hip_y
    r[3] = st.theta1
    r[4] = st.hip_r
    r[5] = st.hip_l
    r[6] = st.knee_r
    r[7] = st.knee_l
    r[8] = hip_x + st.knee_rx
    r[9] = hip_y + st.knee_ry
    r[10] = hip_x + st.knee_lx
    r[11] = hip_y + st.knee_ly
    r[12] = hip_x + st.foot_rx
    r[13] = hip_y + st.foot_ry
    r[14] = hip_x + st.foot_lx
    r[15] = hip_y + st.foot_ly
    r[16] = 1.0 if st.contact_r else 0.0
    r[17] = 1.0 if st.contact_l else 0.0
    for i in range(8):
        r[18 + i] = y[i]
    r[26] = st.com_x
    r[27] = st.com_y
    r[28] = st.mom_x
    r[29] = st.mom_y
    r[30] = st.ang if multibody else math.nan

"""One evaluation of one network, scalar, with an optional recorded trajectory (docs/model.md §1-§7).

All state lives in local scalars of one compiled loop: no allocation and no Python per
time step. The step's arithmetic is `cpgwalk.core.step`, shared with the population kernel
`cpgwalk.core.lanes`, which gives the same results bit for bit.
"""

import math

import numpy as np
from numba import njit

from ..spec.params import (
    N_PARAMS,
    P_A1,
    P_A2,
    P_A3,
    P_A4,
    P_A5,
    P_A6,
    P_BETA,
    P_REFLEX,
    P_RESET,
    P_SLOPE,
    P_TAU,
    P_TAU_PRIME,
    P_U0,
)
from .cpgstep import came_down
from .fused import fma
from .layout import (
    M_GYRO,
    M_HIP_X0,
    M_INTERPOLATE,
    M_SENSED,
    M_SLOPE_FILTER,
    M_SLOPE_LIMIT,
    M_SLOPE_MIN_SPAN,
    M_SLOPE_TAN,
    M_SWITCH_DWELL,
    M_SWITCH_MARGIN,
    M_U_INIT,
    M_WARM_STEPS,
    M_WAVELENGTH,
    S_ACTIVE,
    S_AIR_L,
    S_AIR_R,
    S_BODY,
    S_GRADIENT,
    S_HIP_X_START,
    S_HIP_Y_MAX,
    S_PREV_L,
    S_PREV_R,
    S_SCORE_X,
    S_SINCE_SWITCH,
    S_STEP,
    S_TILT_PREV,
    S_U,
    S_V,
    S_Y,
)
from .step import (
    add_tonic_offsets,
    body_advance,
    body_prepare,
    counted,
    counters_start,
    cpg_step,
    cpg_step_scheduled,
    feedback_terms,
    final_fitness,
    first_gradient,
    gyro_feedback,
    has_fallen,
    individual_body,
    load_body,
    modulation_flag,
    outputs_diverged,
    placed_body,
    placement_feedback,
    pushed_body,
    raised_peak,
    relu,
    reset_hip_units,
    schedule,
    scored_from,
    sensed_gradient,
    servo_reflex,
    store_body,
    time_constants,
    train_pushed,
    unit_outputs,
    write_descriptors,
    write_unit_feedback,
)
from .terrain import ground_height

_I0 = np.int64(0)  # a typed zero: literal ints would make `_advance` compile a second signature
UNSWITCHED = 1_000_000  # touchdowns since the last switch before any (eq. 5.18): past every cpg.switch_dwell


@njit(cache=True, error_model="numpy", nogil=True)
def run_one(model, ground, params, conn_to, conn_from, conn_w, scratch, rec, rec_every, desc):
    """Simulate one network. Returns (fitness, fell, t_end, hip_y_max, rows_recorded); the gait
    descriptors (`step.DESCRIPTORS`) go into desc (N_DESCRIPTORS float64).

    conn_to, conn_from, conn_w: the CPG's connections (`genome.template_weights`).
    scratch: a (7, 8) float64 work array (the CPG state), so that nothing is allocated here
    and the same function compiles as a GPU device function.
    rec: (rows, N_CHANNELS) array filled every `rec_every` steps (row 0 = the placed body);
    rec_every = 0 records nothing. Fitness is -inf for a non-finite or diverging state.
    """
    return _evaluation(model, ground, params, conn_to, conn_from, conn_w, scratch, rec, rec_every, desc, 0.0,
                       scratch[:0])


@njit(cache=True, error_model="numpy", nogil=True)
def run_switching(model, ground, params, conn_to, conn_from, conn_w, scratch, rec, rec_every, desc, repertoire):
    """`run_one` with a repertoire's switching controller (docs/model.md eq. 5.13): `params` warms the
    CPG up; from placing, the elite whose slope is nearest the sensed gradient drives it (`_advance`;
    the gradient starts unmeasured, nan, and the first measurement is taken whole, `first_gradient`).

    repertoire: (K, 1 + N_PARAMS + T + K) rows of (the elite's gradient tan(slope), its parameter row, its
    T connection weights, its first hops towards each elite: `switch_target`), K >= 1. params and conn_w
    are overwritten with the elite's (pass copies)."""
    return _evaluation(model, ground, params, conn_to, conn_from, conn_w, scratch, rec, rec_every, desc, math.nan,
                       repertoire)


@njit(cache=True, inline="always")
def _evaluation(model, ground, params, conn_to, conn_from, conn_w, scratch, rec, rec_every, desc, gradient,
                repertoire):
    """`run_one` and `run_switching`: the set-up, `_advance` from placing with this gradient and
    repertoire (0 rows: none), the fitness and the descriptors."""
    b = individual_body(model, params)
    u, v, y, act, feedback, dt_tau, dt_tau_p = scratch[0], scratch[1], scratch[2], scratch[3], scratch[4], \
        scratch[5], scratch[6]
    st = _start(b, model, ground, params, conn_to, conn_from, conn_w, u, v, y, act, feedback, dt_tau, dt_tau_p)
    hip_x_start = st.hip_x
    rows = 0
    if rec_every > 0 and rec.shape[0] > 0:
        _record(rec, 0, 0.0, st, y, b.multibody)
        rows = 1
    st, fell, t_end, hip_y_max, rows, finite, _, _, _, done, counters, _, _, score_x, _, _, _, _ = _advance(
        b, model, ground, params, conn_to, conn_from, conn_w, u, v, y, act,
        feedback, dt_tau, dt_tau_p, st, _I0, st.hip_y, rec, rec_every, rows, _I0 - 1, _I0, _I0, _I0, 0.0, 0.0,
        hip_x_start, b.n_steps, _I0, act, gradient, st.theta1, repertoire, _I0 - 1, _I0 + UNSWITCHED)
    fitness, diverged = final_fitness(b, st, score_x, finite)
    write_descriptors(desc, counters, st, hip_x_start, done, b.dt, b.hold_steps, diverged)
    return fitness, fell or diverged, t_end, hip_y_max, rows


@njit(cache=True, inline="always")
def _start(b, model, ground, params, conn_to, conn_from, conn_w, u, v, y, act, feedback, dt_tau, dt_tau_p):
    """The CPG's set-up and 1 s warm-up without feedback (into u, v, y), then the placed body's
    `BodyState` (docs/model.md §5, §7)."""
    beta, u0 = params[P_BETA], params[P_U0]
    for i in range(8):
        v[i] = 0.0
        feedback[i] = 0.0
        u[i] = model[M_U_INIT + i]
        y[i] = relu(u[i])
        dt_tau[i], dt_tau_p[i] = time_constants(params, i, b.dt, b.knee_tau_ratio)
    for _ in range(int(model[M_WARM_STEPS])):
        cpg_step(u, v, y, act, feedback, dt_tau, dt_tau_p, beta, u0, conn_to, conn_from, conn_w)
    ground_start = ground_height(model[M_HIP_X0], model[M_SLOPE_TAN], model[M_WAVELENGTH], ground)
    return placed_body(model, b, ground_start)


@njit(cache=True, error_model="numpy")
def start_state(model, ground, params, conn_to, conn_from, conn_w, scratch, state_out):
    """The full state (`layout.N_STATE` values) at placing, after the CPG's warm-up: where `run_one`
    starts its time loop. For `run_from`."""
    b = individual_body(model, params)
    u, v, y = scratch[0], scratch[1], scratch[2]
    st = _start(b, model, ground, params, conn_to, conn_from, conn_w, u, v, y, scratch[3], scratch[4], scratch[5],
                scratch[6])
    _store_state(state_out, st, u, v, y, 0, st.hip_x, st.hip_y, 0, 0, 0.0, 0.0, st.hip_x, 0.0, st.theta1, -1,
                 UNSWITCHED)


# a function of its own, not inlined: run_one and run_from call the one compiled time loop, which
# halves the scalar kernels' first compilation (docs/performance.md, "The first run")
@njit(cache=True, error_model="numpy", nogil=True)
def _advance(b, model, ground, params, conn_to, conn_from, conn_w, u, v, y, act,
             feedback, dt_tau, dt_tau_p, st, first_step, hip_y_max, rec, rec_every, rows, stop_side, min_air_steps,
             air_r, air_l, prev_r, prev_l, score_x, stop_step, modulated, modulation, gradient, tilt_prev,
             repertoire, active, since_switch):
    """The evaluation's time loop from body step `first_step` to its end, or to body step `stop_step`
    if that comes first (docs/model.md §7 step 3).

    stop_side: 0 / 1 stops after the step in which the right / left foot touches down after at least
    `min_air_steps` steps in the air (air_r, air_l: the steps each has been in the air so far); -1 never.
    prev_r, prev_l: the contacts the last CPG step saw (the phase reset's, eq. 5.9); score_x: the hip x
    the fitness counts from (`step.scored_from`).
    modulated: 1 adds `modulation` (8 values) every step: [0:4] to each unit's tonic drive (both its
    neurons' u0, eq. 5.1), [4:8] to each unit's output before the joint takes it (eq. 1.5), hip right,
    hip left, knee right, knee left (`cpgwalk.envs.cpg_rl`); 0 reads nothing of it (an int, not a bool:
    a literal bool would compile a second signature).
    gradient: the slope layout's sensed ground gradient so far (eq. 5.10; model[M_SENSED] = 0 and no
    repertoire: unused).
    tilt_prev: the tilt the last CPG step saw (the gyro layout's rate, eq. 5.14; theta1 at placing).
    repertoire: a switching controller's elites (`run_switching`; 0 rows: none): from the start and at a
    touchdown, the elite nearest the sensed gradient drives the CPG (eq. 5.13) where eq. 5.18's dwell,
    margin and allowed switches let it, its parameters and weights copied into params and conn_w, the CPG's
    state carried on; with model[M_INTERPOLATE], the two elites around the gradient blended instead (eq. 5.19)
    at every touchdown that moves it.
    active: the elite driving at first_step (-1: the one nearest the gradient carried in); since_switch: the
    touchdowns since its last switch.
    Returns (state, fell, t_end, hip_y_max, rows, outputs finite, stopped at the event, air_r, air_l,
    steps done since placing, the gait counters from first_step on, prev_r, prev_l, score_x, gradient, tilt_prev,
    active, since_switch).
    """
    counters = counters_start()
    slope_tan, wavelength = model[M_SLOPE_TAN], model[M_WAVELENGTH]
    beta, u0, a1, a2, a3 = params[P_BETA], params[P_U0], params[P_A1], params[P_A2], params[P_A3]
    a4_per_mass, reset = params[P_A4] * b.inv_mass, params[P_RESET]
    placement, resetting, score_step, score_touchdowns = b.paths
    sensed = model[M_SENSED] != 0.0
    gyro, a6_per_dt = model[M_GYRO] != 0.0, params[P_A6] * b.inv_dt
    reflex, capture_time = b.reflex
    switching = repertoire.shape[0] > 0
    interpolate = switching and model[M_INTERPOLATE] != 0.0
    dwell, margin = model[M_SWITCH_DWELL], model[M_SWITCH_MARGIN]
    first_hop = 1 + N_PARAMS + conn_w.shape[0]  # the column of the allowed switches' first hops (eq. 5.18)
    if interpolate:  # eq. 5.19: the elites blended at the gradient carried in (unmeasured: at 0)
        blend_elites(repertoire, 0.0 if math.isnan(gradient) else gradient, params, conn_w, dt_tau, dt_tau_p, b.dt,
                     b.knee_tau_ratio)
    elif switching:  # the elite driving, or the one at the gradient carried in (unmeasured: the flat one's)
        if active < 0:
            active = nearest_elite(repertoire, 0.0 if math.isnan(gradient) else gradient)
        load_elite(repertoire, active, params, conn_w, dt_tau, dt_tau_p, b.dt, b.knee_tau_ratio)
    if switching:
        beta, u0, a1, a2, a3 = params[P_BETA], params[P_U0], params[P_A1], params[P_A2], params[P_A3]
        a4_per_mass, reset = params[P_A4] * b.inv_mass, params[P_RESET]
    tau_factor = tau_p_factor = 1.0
    if sensed:  # the slope layout: the parameters scheduled at the gradient carried in (eq. 5.11)
        tau_factor, tau_p_factor, beta, u0, a1, a2, a3, a4_per_mass, reset = scheduled_parameters(
            model, params, gradient, b.inv_mass)
    out_hr = out_hl = out_kr = out_kl = 0.0
    fell = False
    event = False
    n_steps = min(b.n_steps, stop_step)
    t_end = n_steps * b.dt
    done = n_steps
    for step in range(first_step, n_steps):
        held = step <= b.hold_steps
        # the stages of one step, as the lane kernel runs them
        t_r = 1.0 if st.contact_r else 0.0
        t_l = 1.0 if st.contact_l else 0.0
        if sensed or switching:  # the slope layout (eqs. 5.10, 5.11), as the lanes' `stage_schedule` runs it
            if switching and math.isnan(gradient):  # eq. 5.13: the first measurement, whole
                sensed_now = first_gradient(t_r, t_l, prev_r, prev_l, st.foot_rx, st.foot_ry, st.foot_lx, st.foot_ly,
                                            model[M_SLOPE_MIN_SPAN], model[M_SLOPE_LIMIT])
            else:
                sensed_now = sensed_gradient(gradient, t_r, t_l, prev_r, prev_l, st.foot_rx, st.foot_ry, st.foot_lx,
                                             st.foot_ly, model[M_SLOPE_FILTER], model[M_SLOPE_MIN_SPAN],
                                             model[M_SLOPE_LIMIT])
            if sensed_now != gradient and not math.isnan(sensed_now):  # a touchdown measured it: it moves
                gradient = sensed_now
                if interpolate:  # eq. 5.19: the blend at the new gradient, the CPG's state carried
                    blend_elites(repertoire, gradient, params, conn_w, dt_tau, dt_tau_p, b.dt, b.knee_tau_ratio)
                    beta, u0, a1, a2, a3 = params[P_BETA], params[P_U0], params[P_A1], params[P_A2], params[P_A3]
                    a4_per_mass, reset = params[P_A4] * b.inv_mass, params[P_RESET]
                if sensed:
                    tau_factor, tau_p_factor, beta, u0, a1, a2, a3, a4_per_mass, reset = scheduled_parameters(
                        model, params, gradient, b.inv_mass)
            if switching and not interpolate and came_down(t_r, t_l, prev_r, prev_l) > 0.0:
                since_switch += 1
                if since_switch > dwell and not math.isnan(gradient):  # eqs. 5.13, 5.18: the CPG's state carried
                    k = switch_target(repertoire, active, gradient, margin, first_hop)
                    if k != active:
                        active, since_switch = k, 0
                        load_elite(repertoire, k, params, conn_w, dt_tau, dt_tau_p, b.dt, b.knee_tau_ratio)
                        beta, u0, a1, a2, a3 = params[P_BETA], params[P_U0], params[P_A1], params[P_A2], params[P_A3]
                        a4_per_mass, reset = params[P_A4] * b.inv_mass, params[P_RESET]
        f_hip_r, f_hip_l, f_knee_r, f_knee_l = feedback_terms(a1, a2, a3, st.theta1, st.hip_r, st.hip_l, st.knee_r,
                                                              st.knee_l, t_r, t_l, b.knee_other)
        if sensed:  # eq. 5.12: the slope term into both hips
            f_hip_r = fma(params[P_A5], gradient, f_hip_r)
            f_hip_l = fma(params[P_A5], gradient, f_hip_l)
        if gyro:  # eq. 5.14: the rate of tilt into both hips
            f_hip_r, f_hip_l = gyro_feedback(f_hip_r, f_hip_l, a6_per_dt, st.theta1, tilt_prev)
            tilt_prev = st.theta1
        if placement:
            f_hip_r, f_hip_l = placement_feedback(f_hip_r, f_hip_l, a4_per_mass, st.mom_x, t_r, t_l)
        write_unit_feedback(feedback, f_hip_r, f_hip_l, f_knee_r, f_knee_l)
        if modulated:
            add_tonic_offsets(feedback, modulation)
        if resetting:
            reset_hip_units(u, y, reset, u0, t_r, t_l, prev_r, prev_l)
            prev_r, prev_l = t_r, t_l
        elif switching:  # the contacts eq. 5.10's touchdowns are seen against
            prev_r, prev_l = t_r, t_l
        cpg_step_scheduled(u, v, y, act, feedback, dt_tau, dt_tau_p, tau_factor, tau_p_factor, beta, u0, conn_to,
                           conn_from, conn_w)
        out_hr, out_hl, out_kr, out_kl = unit_outputs(y[0], y[1], y[2], y[3], y[4], y[5], y[6], y[7])
        if outputs_diverged(out_hr, out_hl, out_kr, out_kl):
            fell = True
            t_end = (step + 1) * b.dt
            done = step + 1
            break
        if modulated:
            out_hr, out_hl = out_hr + modulation[4], out_hl + modulation[5]
            out_kr, out_kl = out_kr + modulation[6], out_kl + modulation[7]
        if reflex:  # eqs. 5.15-5.17: the servo reflexes on the commanded speeds
            out_hr, out_hl, out_kr, out_kl = servo_reflex(
                out_hr, out_hl, out_kr, out_kl, st.theta1, st.hip_r, st.hip_l, t_r, t_l, st.com_x - st.hip_x,
                st.foot_rx, st.foot_lx, st.mom_x * b.inv_mass, reflex_gains(params), capture_time)
        st = body_step(b, held, st, out_hr, out_hl, out_kr, out_kl, step + 1, slope_tan, wavelength, ground)
        hip_y_max = raised_peak(hip_y_max, st, False)
        ground_hip = ground_height(st.hip_x, slope_tan, wavelength, ground)
        counters = counted(counters, st, ground_hip, held, b.min_swing_steps)
        if score_step > 0 or score_touchdowns > 0:
            score_x = scored_from(score_x, st.hip_x, step + 1, score_step, counters.touchdowns, score_touchdowns)

        if rec_every > 0 and (step + 1) % rec_every == 0 and rows < rec.shape[0]:
            _record(rec, rows, (step + 1) * b.dt, st, y, b.multibody)
            rows += 1

        if has_fallen(st, ground_hip, b.limits):
            fell = True
            t_end = (step + 1) * b.dt
            done = step + 1
            break
        touched = (stop_side == 0 and st.contact_r and air_r >= min_air_steps) or \
                  (stop_side == 1 and st.contact_l and air_l >= min_air_steps)
        air_r = 0 if st.contact_r else air_r + 1
        air_l = 0 if st.contact_l else air_l + 1
        if touched:
            event = True
            t_end = (step + 1) * b.dt
            done = step + 1
            break
    return (st, fell, t_end, hip_y_max, rows, not outputs_diverged(out_hr, out_hl, out_kr, out_kl), event,
            air_r, air_l, done, counters, prev_r, prev_l, score_x, gradient, tilt_prev, active, since_switch)


@njit(cache=True, inline="always")
def reflex_gains(params):
    """The reflex layout's ten parameters of a parameter row (spec.params.REFLEX_PARAMS), as `servo_reflex`
    takes them."""
    p, j = params, P_REFLEX
    return (p[j], p[j + 1], p[j + 2], p[j + 3], p[j + 4], p[j + 5], p[j + 6], p[j + 7], p[j + 8], p[j + 9])


@njit(cache=True, inline="always")
def nearest_elite(repertoire, gradient):
    """The repertoire's row whose gradient (column 0) is nearest `gradient` (the first of a tie)."""
    best, best_distance = 0, abs(repertoire[0, 0] - gradient)
    for k in range(1, repertoire.shape[0]):
        distance = abs(repertoire[k, 0] - gradient)
        if distance < best_distance:
            best, best_distance = k, distance
    return best


@njit(cache=True, inline="always")
def switch_target(repertoire, active, gradient, margin, first_hop):
    """The elite to hand over to at a touchdown (eq. 5.18): the one nearest the gradient where it lies past the
    driving elite's band (between the midpoints to its neighbours' gradients) by more than `margin`, reached
    through the first hop of the allowed switches (columns first_hop.. of the driving elite's row: for each
    wanted elite, the next on the nearest chain of allowed switches, or the driving one where none leads
    there); `active` where none is wanted."""
    wanted = nearest_elite(repertoire, gradient)
    if wanted == active:
        return active
    if margin > 0.0:  # hysteresis: inside the band widened by the margin, the driving elite stays
        last = repertoire.shape[0] - 1
        low = -math.inf if active == 0 else 0.5 * (repertoire[active - 1, 0] + repertoire[active, 0])
        high = math.inf if active == last else 0.5 * (repertoire[active, 0] + repertoire[active + 1, 0])
        if low - margin <= gradient <= high + margin:
            return active
    return int(repertoire[active, first_hop + wanted])


@njit(cache=True, inline="always")
def blend_elites(repertoire, gradient, params, conn_w, dt_tau, dt_tau_p, dt, knee_tau_ratio):
    """The parameters and weights at the gradient (eq. 5.19): linear between the two elites whose gradients
    hold it, p = p_k + w (p_k+1 - p_k), w = (g - g_k) / (g_k+1 - g_k); the end elite's beyond the ends.
    Their time constants into dt_tau, dt_tau_p (the CPG's u, v, y are left as they are)."""
    last = repertoire.shape[0] - 1
    k = 0
    while k < last - 1 and gradient >= repertoire[k + 1, 0]:
        k += 1
    if last == 0 or gradient <= repertoire[0, 0]:
        k, w = 0, 0.0
    elif gradient >= repertoire[last, 0]:
        k, w = last, 0.0
    else:
        w = (gradient - repertoire[k, 0]) / (repertoire[k + 1, 0] - repertoire[k, 0])
    nxt = min(k + 1, last)
    for j in range(N_PARAMS):
        params[j] = fma(w, repertoire[nxt, 1 + j] - repertoire[k, 1 + j], repertoire[k, 1 + j])
    for j in range(conn_w.shape[0]):
        c = 1 + N_PARAMS + j
        conn_w[j] = fma(w, repertoire[nxt, c] - repertoire[k, c], repertoire[k, c])
    for i in range(8):
        dt_tau[i], dt_tau_p[i] = time_constants(params, i, dt, knee_tau_ratio)


@njit(cache=True, inline="always")
def load_elite(repertoire, k, params, conn_w, dt_tau, dt_tau_p, dt, knee_tau_ratio):
    """Elite k's parameter row and connection weights into params and conn_w, and its time constants
    into dt_tau, dt_tau_p (the CPG's u, v, y are left as they are)."""
    for j in range(N_PARAMS):
        params[j] = repertoire[k, 1 + j]
    for j in range(conn_w.shape[0]):
        conn_w[j] = repertoire[k, 1 + N_PARAMS + j]
    for i in range(8):
        dt_tau[i], dt_tau_p[i] = time_constants(params, i, dt, knee_tau_ratio)


@njit(cache=True, inline="always")
def scheduled_parameters(model, params, gradient, inv_mass):
    """The slope layout's scheduled parameters of a parameter row at the sensed gradient (eq. 5.11):
    `step.schedule`'s (tau0 / tau, tau0' / tau', beta, u0, a1, a2, a3, a4 / M, reset)."""
    p, j = params, P_SLOPE
    return schedule(model, (p[P_TAU], p[P_TAU_PRIME], p[P_BETA], p[P_U0], p[P_A1], p[P_A2], p[P_A3], p[P_A4],
                            p[P_RESET]),
                    (p[j], p[j + 1], p[j + 2], p[j + 3], p[j + 4], p[j + 5], p[j + 6], p[j + 7], p[j + 8]),
                    gradient, inv_mass)


@njit(cache=True, inline="always")
def body_step(b, held, st, out_hr, out_hl, out_kr, out_kl, steps_done, slope_tan, wavelength, ground):
    """The body's part of one step after the CPG (docs/model.md §7 step 3): `body_prepare`, p(x) under
    the feet, `body_advance`, and the objective's push (or a train's) if it lands after `steps_done` steps."""
    st, between = body_prepare(b, b.multibody, held, st, out_hr, out_hl, out_kr, out_kl)
    ground_r = ground_height(between.x_r, slope_tan, wavelength, ground)
    ground_l = ground_height(between.x_l, slope_tan, wavelength, ground)
    st = pushed_body(b, b.multibody, body_advance(b, b.multibody, held, st, between, ground_r, ground_l,
                                                  b.ground[7]),
                     steps_done)
    if b.push[3] > 1:
        st = train_pushed(b, b.multibody, st, steps_done)
    return st


@njit(cache=True, error_model="numpy", nogil=True)
def run_from(model, ground, params, conn_to, conn_from, conn_w, scratch, state,
             rec, rec_every, stop_side, min_air_steps, state_out, repertoire):
    """Continue an evaluation from a full state (`layout.N_STATE` values: body, CPG, counters), as
    `run_one` would have continued it, to its end or to a touchdown event (see `_advance`). The
    state reached is written to state_out. Returns (fitness, fell, t_end, hip_y_max, rows, event).
    repertoire: as `run_switching`'s (0 rows: none; a (0, 8) slice of scratch will do)."""
    b = individual_body(model, params)
    st = _resumed(b, params, scratch, state)
    rows = 0
    if rec_every > 0 and rec.shape[0] > 0:
        _record(rec, 0, state[S_STEP] * b.dt, st, scratch[2], b.multibody)
        rows = 1
    fitness, fell, t_end, hip_y_max, rows, event, _ = _continued(
        b, model, ground, params, conn_to, conn_from, conn_w, scratch, state, st,
        rec, rec_every, rows, stop_side, min_air_steps, b.n_steps, _I0, scratch[3], state_out, repertoire)
    return fitness, fell, t_end, hip_y_max, rows, event


@njit(cache=True, error_model="numpy", nogil=True)
def run_modulated(model, ground, params, conn_to, conn_from, conn_w, scratch,
                  state, n_run, modulation, tau_scale, rec, rec_every, rows, state_out):
    """Continue an evaluation from a full state for at most `n_run` body steps with the CPG modulated:
    `modulation` (8 values: each unit's tonic-drive offset, then each unit's output offset, see
    `_advance`) added every step, each unit's time constants tau, tau' multiplied by `tau_scale` (4
    values). With modulation all 0 and tau_scale all 1 it is `run_from`'s loop exactly, so that steps
    of n_run chained give `run_one`'s evaluation bit for bit. rec, rec_every: as `run_one`'s, the rows
    from `rows` on (0: the state given is row 0 first). The state reached goes to state_out. Returns
    (fitness of the state reached, fell, body steps done since placing, rows recorded)."""
    b = individual_body(model, params)
    st = _resumed(b, params, scratch, state)
    if rows == 0 and rec_every > 0 and rec.shape[0] > 0:
        _record(rec, 0, state[S_STEP] * b.dt, st, scratch[2], b.multibody)
        rows = 1
    for i in range(8):  # dt / (tau s): a scale of 1 divides exactly
        scratch[5, i] /= tau_scale[i // 2]
        scratch[6, i] /= tau_scale[i // 2]
    fitness, fell, _, _, rows, _, done = _continued(
        b, model, ground, params, conn_to, conn_from, conn_w, scratch, state, st,
        rec, rec_every, rows, _I0 - 1, _I0, int(state[S_STEP]) + n_run, _I0 + modulation_flag(modulation),
        modulation, state_out, scratch[:0])  # _I0 +: a typed int, or the loop compiles again for a literal
    return fitness, fell, done, rows


@njit(cache=True, inline="always")
def _resumed(b, params, scratch, state):
    """The CPG of a full state into scratch's u, v, y (feedback 0, the time constants of params), and
    its body record."""
    for i in range(8):
        scratch[0, i] = state[S_U + i]
        scratch[1, i] = state[S_V + i]
        scratch[2, i] = state[S_Y + i]
        scratch[4, i] = 0.0
        scratch[5, i], scratch[6, i] = time_constants(params, i, b.dt, b.knee_tau_ratio)
    return load_body(state, S_BODY, 1)


@njit(cache=True, inline="always")
def _continued(b, model, ground, params, conn_to, conn_from, conn_w, scratch,
               state, st, rec, rec_every, rows, stop_side, min_air_steps, stop_step, modulated, modulation,
               state_out, repertoire):
    """`_advance` from a full state and the state reached stored: (fitness, fell, t_end, hip_y_max,
    rows, event, steps done)."""
    u, v, y = scratch[0], scratch[1], scratch[2]
    (st, fell, t_end, hip_y_max, rows, finite, event, air_r, air_l, done, _, prev_r, prev_l, score_x,
     gradient, tilt_prev, active, since_switch) = _advance(
        b, model, ground, params, conn_to, conn_from, conn_w, u, v, y, scratch[3],
        scratch[4], scratch[5], scratch[6], st, int(state[S_STEP]), state[S_HIP_Y_MAX], rec, rec_every, rows,
        stop_side, min_air_steps, int(state[S_AIR_R]), int(state[S_AIR_L]), state[S_PREV_R], state[S_PREV_L],
        state[S_SCORE_X], stop_step, modulated, modulation, state[S_GRADIENT], state[S_TILT_PREV], repertoire,
        int(state[S_ACTIVE]), int(state[S_SINCE_SWITCH]))
    fitness, diverged = final_fitness(b, st, score_x, finite)
    _store_state(state_out, st, u, v, y, done, state[S_HIP_X_START], hip_y_max, air_r, air_l, prev_r, prev_l,
                 score_x, gradient, tilt_prev, active, since_switch)
    return fitness, fell or diverged, t_end, hip_y_max, rows, event, done


@njit(cache=True, inline="always")
def _store_state(out, st, u, v, y, step, hip_x_start, hip_y_max, air_r, air_l, prev_r, prev_l, score_x, gradient,
                 tilt_prev, active, since_switch):
    """A full state vector (`layout.N_STATE`) from the body record, the CPG and the counters."""
    store_body(out, S_BODY, 1, st)
    for i in range(8):
        out[S_U + i] = u[i]
        out[S_V + i] = v[i]
        out[S_Y + i] = y[i]
    out[S_STEP] = step
    out[S_HIP_X_START] = hip_x_start
    out[S_HIP_Y_MAX] = hip_y_max
    out[S_AIR_R] = air_r
    out[S_AIR_L] = air_l
    out[S_PREV_R] = prev_r
    out[S_PREV_L] = prev_l
    out[S_SCORE_X] = score_x
    out[S_GRADIENT] = gradient
    out[S_TILT_PREV] = tilt_prev
    out[S_ACTIVE] = active
    out[S_SINCE_SWITCH] = since_switch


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
    r[31] = st.slip

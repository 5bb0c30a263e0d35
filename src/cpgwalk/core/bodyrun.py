"""The body alone, driven by given unit outputs (an environment's actions): the steps of
`rollout._advance` without the CPG, on full state vectors (`layout.N_STATE`; the CPG part is
left as it is). One call advances one walker, or many (one row each), by whole control intervals:
no Python per physics step.
"""

from numba import njit

from .layout import (
    M_HIP_X0,
    M_SLOPE_TAN,
    M_WAVELENGTH,
    S_AIR_L,
    S_AIR_R,
    S_BODY,
    S_GRADIENT,
    S_HIP_X_START,
    S_HIP_Y_MAX,
    S_PREV_L,
    S_PREV_R,
    S_SCORE_X,
    S_STEP,
    S_TILT_PREV,
)
from .rollout import body_step
from .step import (
    body_constants,
    final_fitness,
    has_fallen,
    load_body,
    outputs_diverged,
    placed_body,
    raised_peak,
    scored_from,
    store_body,
)
from .terrain import ground_height


@njit(cache=True, error_model="numpy")
def body_start(model, ground, state_out):
    """The placed body (docs/model.md §7) into the body part and counters of state_out."""
    b = body_constants(model)
    ground_start = ground_height(model[M_HIP_X0], model[M_SLOPE_TAN], model[M_WAVELENGTH], ground)
    st = placed_body(model, b, ground_start)
    store_body(state_out, S_BODY, 1, st)
    state_out[S_STEP] = 0
    state_out[S_HIP_X_START] = st.hip_x
    state_out[S_HIP_Y_MAX] = st.hip_y
    state_out[S_AIR_R] = 0
    state_out[S_AIR_L] = 0
    state_out[S_PREV_R] = 0.0
    state_out[S_PREV_L] = 0.0
    state_out[S_SCORE_X] = st.hip_x
    state_out[S_GRADIENT] = 0.0
    state_out[S_TILT_PREV] = st.theta1


@njit(cache=True, error_model="numpy", nogil=True, inline="always")
def _body_run(b, model, ground, state, out_hr, out_hl, out_kr, out_kl, n_steps):
    slope_tan, wavelength = model[M_SLOPE_TAN], model[M_WAVELENGTH]
    st = load_body(state, S_BODY, 1)
    first = int(state[S_STEP])
    hip_y_max = state[S_HIP_Y_MAX]
    air_r, air_l = int(state[S_AIR_R]), int(state[S_AIR_L])
    score_x, score_step = state[S_SCORE_X], b.paths[2]
    fell = False
    done = first
    outputs_finite = not outputs_diverged(out_hr, out_hl, out_kr, out_kl)  # as in every evaluation
    if not outputs_finite:
        fell = True
    else:
        for step in range(first, min(first + n_steps, b.n_steps)):
            held = step <= b.hold_steps
            st = body_step(b, held, st, out_hr, out_hl, out_kr, out_kl, step + 1, slope_tan, wavelength, ground)
            hip_y_max = raised_peak(hip_y_max, st, False)
            if score_step > 0:  # (the body alone counts no touchdowns: evaluation.score_from_touchdown is not run)
                score_x = scored_from(score_x, st.hip_x, step + 1, score_step, 0.0, 0.0)
            done = step + 1
            air_r = 0 if st.contact_r else air_r + 1
            air_l = 0 if st.contact_l else air_l + 1
            ground_hip = ground_height(st.hip_x, slope_tan, wavelength, ground)
            if has_fallen(st, ground_hip, b.limits):
                fell = True
                break
    fitness, diverged = final_fitness(b, st, score_x, outputs_finite)
    store_body(state, S_BODY, 1, st)
    state[S_SCORE_X] = score_x
    state[S_STEP] = done
    state[S_HIP_Y_MAX] = hip_y_max
    state[S_AIR_R] = air_r
    state[S_AIR_L] = air_l
    return fell or diverged, fitness, done >= b.n_steps


@njit(cache=True, error_model="numpy", nogil=True)
def body_run(model, ground, state, outputs, n_steps):
    """Advance the walker of `state` (updated in place) by up to n_steps body steps with the unit
    outputs [hip_r, hip_l, knee_r, knee_l] held (eq. 1.5 clips them), stopping at a fall or at the
    evaluation's end. Returns (fell, fitness of the state reached (eqs. 7.1/7.2), reached the end)."""
    b = body_constants(model)
    return _body_run(b, model, ground, state, outputs[0], outputs[1], outputs[2], outputs[3], n_steps)


@njit(cache=True, error_model="numpy", nogil=True)
def body_run_many(model, ground, states, outputs, n_steps, active, fell, fitness, ended):
    """`body_run` for the walkers i with active[i] (rows of states and outputs); results into
    fell[i], fitness[i], ended[i]."""
    b = body_constants(model)
    for i in range(states.shape[0]):
        if active[i]:
            f, fit, end = _body_run(b, model, ground, states[i], outputs[i, 0], outputs[i, 1], outputs[i, 2],
                                    outputs[i, 3], n_steps)
            fell[i], fitness[i], ended[i] = f, fit, end

"""The stages of one time step over the lanes, and a lane's start, warm-up and compaction.

Each stage is a loop over the lanes that calls `cpgwalk.core.step`'s scalar arithmetic element by
element (so that LLVM vectorises it; see `cpgwalk.core.lanes`), compiled once for each dynamics and
body kind as a function of its own (`stage_*`).
"""

from numba import njit

from ..spec.params import (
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
    SCHEDULED,
)
from .lanerows import (
    A1,
    A1_NOW,
    A2,
    A2_NOW,
    A3,
    A3_NOW,
    A4_BASE,
    A4_PER_MASS,
    A4_PER_MASS_NOW,
    A5,
    A6_PER_DT,
    ACTIVE,
    BETA,
    BETA_NOW,
    CONN_W,
    CONTACT_L,
    CONTACT_R,
    DIVERGED,
    DT_TAU_HIP,
    DT_TAU_KNEE,
    DT_TAU_P_HIP,
    DT_TAU_P_KNEE,
    ENDED,
    FELL,
    FOOT_LX,
    FOOT_LY,
    FOOT_RX,
    FOOT_RY,
    GRADIENT,
    GROUND_HIP,
    GROUND_L,
    GROUND_R,
    HIP_X,
    HIP_Y_MAX,
    INV_MASS,
    LANES,
    PREV_L,
    PREV_R,
    REFLEX,
    RESET,
    RESET_NOW,
    SCHEDULE,
    SCORE_X,
    SEEN_L,
    SEEN_R,
    STEP,
    TAU_BASE,
    TAU_F,
    TAU_P_BASE,
    TAU_P_F,
    TILT_PREV,
    TOUCHDOWNS,
    U0,
    U0_NOW,
    WARM_U,
    WARM_V,
    WARM_Y,
    U,
    V,
    Y,
    contact_changed,
    count_events,
    end_flags,
    flag,
    lane_body,
    lane_load_between,
    lane_load_body,
    lane_outputs,
    lane_reflex,
    lane_store_between,
    lane_store_body,
    start_counters,
    store_lane_body,
)
from .layout import (
    M_HIP_X0,
    M_SLOPE_FILTER,
    M_SLOPE_LIMIT,
    M_SLOPE_MIN_SPAN,
    M_SLOPE_TAN,
    M_U_INIT,
    M_WARM_STEPS,
    M_WAVELENGTH,
)
from .step import (
    body_advance,
    body_prepare,
    has_fallen,
    individual_body,
    outputs_diverged,
    placed_body,
    pushed_body,
    raised_peak,
    relu,
    schedule,
    scored_from,
    sensed_gradient,
    time_constants,
    train_pushed,
)
from .terrain import fourier_term, ground_height


# The stages of one step for the lanes, in the order `rollout.run_one` runs them: the CPG
# (`cpgcode`), `step.body_prepare`, p(x) under the feet, `step.body_advance` (with the peak hip
# height), p(x) under the hip, `step.has_fallen`. On plane ground they run as one loop.
@njit(cache=True, inline="always")
def _stage_prepare(s, n_lanes, b, multibody, bodies, reflex):
    """Unit outputs, joints, the body's points and the feet's velocities (`step.body_prepare`).
    bodies (a literal flag, like multibody): each lane its own body (genome.body); reflex (one too): the reflex
    layout's servo reflexes on the outputs (eqs. 5.15-5.17), so that no other layout's loop carries them."""
    for k in range(n_lanes):
        if bodies:
            bk = lane_body(b, s, k)
        else:
            bk = b
        held = s[STEP + k] <= b.hold_steps
        out_hr, out_hl, out_kr, out_kl = lane_outputs(s, k)
        s[DIVERGED + k] = flag(outputs_diverged(out_hr, out_hl, out_kr, out_kl))
        st0 = lane_load_body(s, k)
        if reflex:  # eqs. 5.15-5.17 on the commanded speeds
            out_hr, out_hl, out_kr, out_kl = lane_reflex(s, k, st0, out_hr, out_hl, out_kr, out_kl, bk)
        st, between = body_prepare(bk, multibody, held, st0, out_hr, out_hl, out_kr, out_kl)
        lane_store_body(s, k, st)
        lane_store_between(s, k, between)


@njit(cache=True, inline="always")
def _stage_ground(s, n_lanes, x_row, out_row, slope_tan, wavelength, ground):
    """p(x) of every lane (`terrain.ground_height`, term by term in the same order)."""
    fourier_a, fourier_b, step_x, step_height, ramp_x, ramp_grade = ground
    for k in range(n_lanes):
        s[out_row + k] = s[x_row + k] * slope_tan
    for f in range(fourier_a.shape[0]):
        a_f, b_f = fourier_a[f], fourier_b[f]
        for k in range(n_lanes):
            s[out_row + k] += fourier_term(s[x_row + k], f, a_f, b_f, wavelength)
    for j in range(step_x.shape[0]):
        edge, rise = step_x[j], step_height[j]
        for k in range(n_lanes):
            s[out_row + k] += rise if s[x_row + k] >= edge else 0.0
    for j in range(ramp_x.shape[0]):
        edge, grade = ramp_x[j], ramp_grade[j]
        for k in range(n_lanes):
            s[out_row + k] += (s[x_row + k] - edge) * grade if s[x_row + k] >= edge else 0.0


@njit(cache=True, inline="always")
def _stage_advance(s, n_lanes, b, multibody, bodies):
    """Ground forces and the body's update (`step.body_advance`), and the peak hip height; each touchdown
    rule in a loop of its own (eq. 4.1b's division would otherwise run in every lane, every step)."""
    if b.ground[7]:
        _advance_lanes(s, n_lanes, b, multibody, bodies, True)
    else:
        _advance_lanes(s, n_lanes, b, multibody, bodies, False)


@njit(cache=True, inline="always")
def _advance_lanes(s, n_lanes, b, multibody, bodies, crossing):
    """`_stage_advance`'s loop for one touchdown rule (crossing: a constant)."""
    for k in range(n_lanes):
        if bodies:
            bk = lane_body(b, s, k)
        else:
            bk = b
        held = s[STEP + k] <= b.hold_steps
        st = body_advance(bk, multibody, held, lane_load_body(s, k), lane_load_between(s, k), s[GROUND_R + k],
                          s[GROUND_L + k], crossing)
        st = pushed_body(bk, multibody, st, int(s[STEP + k]) + 1)
        lane_store_body(s, k, st)
        s[HIP_Y_MAX + k] = raised_peak(s[HIP_Y_MAX + k], st, s[DIVERGED + k] != 0.0)
    if b.push[3] > 1:
        _train_pushes(s, n_lanes, b, multibody, bodies, 1)


@njit(cache=True, inline="always")
def _train_pushes(s, n_lanes, b, multibody, bodies, steps_ahead):
    """A push train's later pushes (`step.train_pushed`) after the body stage, in a loop of its own that a
    run without a train never enters: after `pushed_body`, where the scalar path applies them, nothing of
    the stage reads the momenta they change. steps_ahead: 1 where the stage has not yet counted the step."""
    for k in range(n_lanes):
        bk = lane_body(b, s, k) if bodies else b
        st = train_pushed(bk, multibody, lane_load_body(s, k), int(s[STEP + k]) + steps_ahead)
        lane_store_body(s, k, st)


@njit(cache=True, inline="always")
def _stage_end(s, n_lanes, b):
    """Count the step; mark the lanes whose individual ended. Returns how many ended."""
    ended_count = 0
    events = 0
    for k in range(n_lanes):
        st = lane_load_body(s, k)
        events += contact_changed(s[SEEN_R + k], s[SEEN_L + k], st)
        fell = has_fallen(st, s[GROUND_HIP + k], b.limits)
        s[STEP + k], s[FELL + k], s[ENDED + k] = end_flags(s[STEP + k], s[ACTIVE + k], fell,
                                                            s[DIVERGED + k] != 0.0, b.n_steps)
        ended_count += int(s[ENDED + k])
    if events > 0:
        count_events(s, n_lanes, b.min_swing_steps)
    return ended_count


@njit(cache=True, error_model="numpy")
def stage_score(s, n_lanes, score_step, score_touchdowns):
    """After a step (its counts done): the hip x the fitness counts from (`step.scored_from`; only with
    evaluation.score_after or score_from_touchdown, so that a run without them does no work for it)."""
    touchdowns = TOUCHDOWNS
    for k in range(n_lanes):
        s[SCORE_X + k] = scored_from(s[SCORE_X + k], s[HIP_X + k], s[STEP + k], score_step, s[touchdowns + k],
                                     score_touchdowns)


@njit(cache=True, inline="always")
def _stage_body_on_plane(s, n_lanes, b, multibody, slope_tan, n_steps, bodies, reflex):
    """`_stage_prepare`, the ground, `_stage_advance` and `_stage_end` in one loop, for ground
    without Fourier terms or steps (p(x) = x tan(slope)): the step's intermediate values stay
    in registers. The same operations as the separate stages. Returns how many lanes ended.
    A foot's contact changed since its last change (`contact_changed`) exactly when it differs
    from the contact before this step, or this is the lane's first step (its last change is the
    placing's "none seen"): so the test needs no load; ended and changed lanes share one sum. Each
    touchdown rule in a loop of its own, as in `_stage_advance`."""
    if b.ground[7]:
        tally = _plane_lanes(s, n_lanes, b, multibody, slope_tan, n_steps, bodies, True, reflex)
    else:
        tally = _plane_lanes(s, n_lanes, b, multibody, slope_tan, n_steps, bodies, False, reflex)
    if b.push[3] > 1:
        _train_pushes(s, n_lanes, b, multibody, bodies, 0)
    if tally >= 64:
        count_events(s, n_lanes, b.min_swing_steps)
    return tally % 64


@njit(cache=True, inline="always")
def _plane_lanes(s, n_lanes, b, multibody, slope_tan, n_steps, bodies, crossing, reflex):
    """`_stage_body_on_plane`'s loop for one touchdown rule (crossing: a constant) and with or without the servo
    reflexes (reflex: a constant): the tally of ended lanes, + 64 for each lane whose contact changed."""
    tally = 0  # the ended lanes, + 64 for each lane whose contact changed (or that took its first step)
    for k in range(n_lanes):
        if bodies:
            bk = lane_body(b, s, k)
        else:
            bk = b
        step0 = s[STEP + k]
        held = step0 <= b.hold_steps
        out_hr, out_hl, out_kr, out_kl = lane_outputs(s, k)
        diverged = outputs_diverged(out_hr, out_hl, out_kr, out_kl)
        s[DIVERGED + k] = flag(diverged)
        st0 = lane_load_body(s, k)
        if reflex:  # eqs. 5.15-5.17 on the commanded speeds
            out_hr, out_hl, out_kr, out_kl = lane_reflex(s, k, st0, out_hr, out_hl, out_kr, out_kl, bk)
        st, between = body_prepare(bk, multibody, held, st0, out_hr, out_hl, out_kr, out_kl)
        st = body_advance(bk, multibody, held, st, between, between.x_r * slope_tan, between.x_l * slope_tan,
                          crossing)
        st = pushed_body(bk, multibody, st, int(s[STEP + k]) + 1)
        lane_store_body(s, k, st)
        s[HIP_Y_MAX + k] = raised_peak(s[HIP_Y_MAX + k], st, diverged)
        ground_hip = st.hip_x * slope_tan
        changed = (st.contact_r != st0.contact_r) | (st.contact_l != st0.contact_l) | (step0 == 0.0)
        fell = has_fallen(st, ground_hip, b.limits)
        s[STEP + k], s[FELL + k], s[ENDED + k] = end_flags(step0, s[ACTIVE + k], fell, diverged, n_steps)
        tally += int(s[ENDED + k]) + (64 if changed else 0)
    return tally


@njit(cache=True, inline="always")
def _load_cpg(s, k, model, params, conn_w, b):
    """Lane k gets an individual's CPG constants and the CPG's initial state."""
    for t in range(conn_w.shape[0]):
        s[CONN_W + t * LANES + k] = conn_w[t]
    for i in range(8):
        s[U + i * LANES + k] = model[M_U_INIT + i]
        s[V + i * LANES + k] = 0.0
        s[Y + i * LANES + k] = relu(model[M_U_INIT + i])
    # neurons 0..3 (hips) share their time constants, as do 4..7 (knees)
    s[DT_TAU_HIP + k], s[DT_TAU_P_HIP + k] = time_constants(params, 0, b.dt, b.knee_tau_ratio)
    s[DT_TAU_KNEE + k], s[DT_TAU_P_KNEE + k] = time_constants(params, 4, b.dt, b.knee_tau_ratio)
    s[BETA + k] = params[P_BETA]
    s[U0 + k] = params[P_U0]
    s[A1 + k] = params[P_A1]
    s[A2 + k] = params[P_A2]
    s[A3 + k] = params[P_A3]
    s[A4_PER_MASS + k] = params[P_A4] * b.inv_mass
    s[RESET + k] = params[P_RESET]
    # the slope layout's (eqs. 5.11, 5.12; `cpgcode` reads them where the layout senses the slope)
    s[A5 + k] = params[P_A5]
    s[TAU_BASE + k], s[TAU_P_BASE + k], s[A4_BASE + k] = params[P_TAU], params[P_TAU_PRIME], params[P_A4]
    s[INV_MASS + k] = b.inv_mass  # (genome.body: the lane's body, whose rows store_lane_body wrote alike)
    for j in range(len(SCHEDULED)):
        s[SCHEDULE + j * LANES + k] = params[P_SLOPE + j]
    # the scheduled values at g = 0: the bases exactly (eq. 5.11)
    s[TAU_F + k], s[TAU_P_F + k] = 1.0, 1.0
    s[BETA_NOW + k], s[U0_NOW + k], s[RESET_NOW + k] = s[BETA + k], s[U0 + k], s[RESET + k]
    s[A1_NOW + k], s[A2_NOW + k], s[A3_NOW + k] = s[A1 + k], s[A2 + k], s[A3 + k]
    s[A4_PER_MASS_NOW + k] = s[A4_PER_MASS + k]
    s[A6_PER_DT + k] = params[P_A6] * b.inv_dt  # the gyro layout's (eq. 5.14; `cpgcode` reads it there)
    for j in range(10):  # the reflex layout's (eqs. 5.15-5.17; the body stages read them there)
        s[REFLEX + j * LANES + k] = params[P_REFLEX + j]


@njit(cache=True, error_model="numpy")
def stage_schedule(s, n_lanes, model):
    """The slope layout, before each CPG step: each lane's sensed gradient after the contacts the last body
    step reached (`step.sensed_gradient`, eq. 5.10) and, where it changed, its scheduled values (`step.schedule`,
    eq. 5.11) into the rows the CPG stage reads. A scalar loop: the gradient changes at touchdowns only, so
    the CPG stage's every step reads rows instead of computing nine parameters (the scalar path computes them
    every step from the same gradient: the same values)."""
    gain, span, limit = model[M_SLOPE_FILTER], model[M_SLOPE_MIN_SPAN], model[M_SLOPE_LIMIT]
    for k in range(n_lanes):
        g = s[GRADIENT + k]
        new = sensed_gradient(g, s[CONTACT_R + k], s[CONTACT_L + k], s[PREV_R + k], s[PREV_L + k], s[FOOT_RX + k],
                              s[FOOT_RY + k], s[FOOT_LX + k], s[FOOT_LY + k], gain, span, limit)
        if new == g:
            continue
        s[GRADIENT + k] = new
        j = SCHEDULE + k
        (s[TAU_F + k], s[TAU_P_F + k], s[BETA_NOW + k], s[U0_NOW + k], s[A1_NOW + k], s[A2_NOW + k], s[A3_NOW + k],
         s[A4_PER_MASS_NOW + k], s[RESET_NOW + k]) = schedule(
            model, (s[TAU_BASE + k], s[TAU_P_BASE + k], s[BETA + k], s[U0 + k], s[A1 + k], s[A2 + k], s[A3 + k],
                    s[A4_BASE + k], s[RESET + k]),
            (s[j], s[j + LANES], s[j + 2 * LANES], s[j + 3 * LANES], s[j + 4 * LANES], s[j + 5 * LANES],
             s[j + 6 * LANES], s[j + 7 * LANES], s[j + 8 * LANES]), new, s[INV_MASS + k])


@njit(cache=True, error_model="numpy")
def warm_up(s, cpg, model, params, conn_w, first, last, b, warm):
    """The CPG warm-up (no feedback) of individuals first..last-1, LANES at a time, into warm."""
    for start in range(first, last, LANES):
        for k in range(LANES):
            i = min(start + k, last - 1)
            _load_cpg(s, k, model, params[i], conn_w[i], b)
        n_lanes = lanes_needed(last - start)
        for _ in range(int(model[M_WARM_STEPS])):
            cpg(s.ctypes, s.size, n_lanes, b.knee_other, False, b.hold_steps, True, 0.0)
        for k in range(min(LANES, last - start)):
            for i in range(8):
                warm[start + k - first, WARM_U + i] = s[U + i * LANES + k]
                warm[start + k - first, WARM_V + i] = s[V + i * LANES + k]
                warm[start + k - first, WARM_Y + i] = s[Y + i * LANES + k]


@njit(cache=True, inline="always")
def _load(s, k, model, params, conn_w, b, warm_row, placed, active):
    """Lane k starts an individual: warmed CPG, the body as placed."""
    _load_cpg(s, k, model, params, conn_w, b)
    for i in range(8):
        s[U + i * LANES + k] = warm_row[WARM_U + i]
        s[V + i * LANES + k] = warm_row[WARM_V + i]
        s[Y + i * LANES + k] = warm_row[WARM_Y + i]
    lane_store_body(s, k, placed)
    start_counters(s, k)
    for row in (STEP, ENDED, FELL, DIVERGED, PREV_R, PREV_L, GRADIENT):
        s[row + k] = 0.0
    s[SCORE_X + k] = placed.hip_x
    s[TILT_PREV + k] = placed.theta1  # the gyro layout's rate starts at 0 (eq. 5.14)
    s[HIP_Y_MAX + k] = placed.hip_y
    s[ACTIVE + k] = active


@njit(cache=True, inline="always")
def lanes_needed(running):
    """Lanes to compute for this many running individuals: whole vectors of 8, or exactly one or
    two. A lone individual's step costs about half as much in the loops' scalar code (measured:
    one 10 s walker 121 against 221 ns per step), two about the same as in a vector of 8; the
    last of a group of random genomes is often a walker that runs alone for seconds."""
    return running if running <= 2 else min(LANES, (running + 7) // 8 * 8)


@njit(cache=True)
def compact_lanes(s, lane_of, n_lanes, running):
    """Move the running individuals (lane_of >= 0) of lanes 0..n_lanes-1 to the lowest lanes, so
    that the group's last individuals take fewer lanes. Returns the new lane count. A lane moved
    out of is marked inactive: it may still be computed, but never ends or reports."""
    rows = s.size // LANES
    source = n_lanes - 1
    for k in range(n_lanes):
        if lane_of[k] >= 0:
            continue
        while source > k and lane_of[source] < 0:
            source -= 1
        if source <= k:
            break
        for row in range(rows):
            s[row * LANES + k] = s[row * LANES + source]
        lane_of[k] = lane_of[source]
        lane_of[source] = -1
        s[ACTIVE + source] = 0.0
    return lanes_needed(running)


@njit(cache=True, error_model="numpy")
def start_lane(s, k, lane_of, next_individual, first, last, model, params, conn_w, b, warm, placed, ground,
               bodies):
    """Lane k takes the group's next individual, or, when none is left, idles on a copy of the
    first one (lane_of[k] = -1, results ignored). Returns the new next individual. bodies: each
    individual its own body (genome.body), placed and stored in the lane's body rows."""
    i = next_individual if next_individual < last else first
    body = b
    if bodies:
        body = individual_body(model, params[i])  # (its mass also scales the placement gain, eq. 5.8)
        placed = placed_on_ground(model, body, ground)
        store_lane_body(s, k, body)
    if next_individual < last:
        _load(s, k, model, params[i], conn_w[i], body, warm[i - first], placed, 1.0)
        lane_of[k] = next_individual
        return next_individual + 1
    _load(s, k, model, params[i], conn_w[i], body, warm[0], placed, 0.0)
    lane_of[k] = -1
    return next_individual


# Each stage compiles once as a function of its own: inlining them all into the time loop gives
# LLVM one huge function and made the first compilation take ~90 s instead of ~20. The dynamics and body
# kind are literal constants of each (not literal-typed arguments, numba.literally: inside a function of
# its own such a flag is a run-time value, and the lanes measured 4 % slower).
@njit(cache=True, error_model="numpy")
def stage_prepare_multibody(s, n_lanes, b):
    _stage_prepare(s, n_lanes, b, True, False, False)


@njit(cache=True, error_model="numpy")
def stage_prepare_multibody_reflex(s, n_lanes, b):
    _stage_prepare(s, n_lanes, b, True, False, True)


@njit(cache=True, error_model="numpy")
def stage_prepare_multibody_bodies(s, n_lanes, b):
    _stage_prepare(s, n_lanes, b, True, True, False)


@njit(cache=True, error_model="numpy")
def stage_prepare_multibody_bodies_reflex(s, n_lanes, b):
    _stage_prepare(s, n_lanes, b, True, True, True)


@njit(cache=True, error_model="numpy")
def stage_prepare_simplified(s, n_lanes, b):
    _stage_prepare(s, n_lanes, b, False, False, False)


@njit(cache=True, error_model="numpy")
def stage_prepare_simplified_reflex(s, n_lanes, b):
    _stage_prepare(s, n_lanes, b, False, False, True)


@njit(cache=True, error_model="numpy")
def stage_prepare_simplified_bodies(s, n_lanes, b):
    _stage_prepare(s, n_lanes, b, False, True, False)


@njit(cache=True, error_model="numpy")
def stage_prepare_simplified_bodies_reflex(s, n_lanes, b):
    _stage_prepare(s, n_lanes, b, False, True, True)


@njit(cache=True, error_model="numpy")
def stage_advance_multibody(s, n_lanes, b):
    _stage_advance(s, n_lanes, b, True, False)


@njit(cache=True, error_model="numpy")
def stage_advance_multibody_bodies(s, n_lanes, b):
    _stage_advance(s, n_lanes, b, True, True)


@njit(cache=True, error_model="numpy")
def stage_advance_simplified(s, n_lanes, b):
    _stage_advance(s, n_lanes, b, False, False)


@njit(cache=True, error_model="numpy")
def stage_advance_simplified_bodies(s, n_lanes, b):
    _stage_advance(s, n_lanes, b, False, True)


@njit(cache=True, error_model="numpy")
def stage_body_on_plane_multibody(s, n_lanes, b, slope_tan, n_steps):
    return _stage_body_on_plane(s, n_lanes, b, True, slope_tan, n_steps, False, False)


@njit(cache=True, error_model="numpy")
def stage_body_on_plane_multibody_reflex(s, n_lanes, b, slope_tan, n_steps):
    return _stage_body_on_plane(s, n_lanes, b, True, slope_tan, n_steps, False, True)


@njit(cache=True, error_model="numpy")
def stage_body_on_plane_multibody_bodies(s, n_lanes, b, slope_tan, n_steps):
    return _stage_body_on_plane(s, n_lanes, b, True, slope_tan, n_steps, True, False)


@njit(cache=True, error_model="numpy")
def stage_body_on_plane_multibody_bodies_reflex(s, n_lanes, b, slope_tan, n_steps):
    return _stage_body_on_plane(s, n_lanes, b, True, slope_tan, n_steps, True, True)


@njit(cache=True, error_model="numpy")
def stage_body_on_plane_simplified(s, n_lanes, b, slope_tan, n_steps):
    return _stage_body_on_plane(s, n_lanes, b, False, slope_tan, n_steps, False, False)


@njit(cache=True, error_model="numpy")
def stage_body_on_plane_simplified_reflex(s, n_lanes, b, slope_tan, n_steps):
    return _stage_body_on_plane(s, n_lanes, b, False, slope_tan, n_steps, False, True)


@njit(cache=True, error_model="numpy")
def stage_body_on_plane_simplified_bodies(s, n_lanes, b, slope_tan, n_steps):
    return _stage_body_on_plane(s, n_lanes, b, False, slope_tan, n_steps, True, False)


@njit(cache=True, error_model="numpy")
def stage_body_on_plane_simplified_bodies_reflex(s, n_lanes, b, slope_tan, n_steps):
    return _stage_body_on_plane(s, n_lanes, b, False, slope_tan, n_steps, True, True)


@njit(cache=True, error_model="numpy")
def stage_ground(s, n_lanes, x_row, out_row, slope_tan, wavelength, ground):
    _stage_ground(s, n_lanes, x_row, out_row, slope_tan, wavelength, ground)


@njit(cache=True, error_model="numpy")
def stage_end(s, n_lanes, b):
    return _stage_end(s, n_lanes, b)


@njit(cache=True, error_model="numpy")
def placed_on_ground(model, b, ground):
    """The placed body (`step.placed_body`) over the ground at the start."""
    ground_start = ground_height(model[M_HIP_X0], model[M_SLOPE_TAN], model[M_WAVELENGTH], ground)
    return placed_body(model, b, ground_start)

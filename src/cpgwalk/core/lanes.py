"""The population kernel: LANES individuals advance in lockstep, one SIMD lane each.

A thread takes a group of individuals and keeps LANES of them running. Their state is a
structure of arrays, one flat float64 buffer with every variable a row of LANES values at
a fixed offset, and each stage of the time step is a loop over the lanes with no call and
no branch the compiler cannot turn into a select, so LLVM vectorises it (and, the offsets
being constants, without run-time alias checks). When an individual ends (a fall, a
diverging state, the end of the evaluation) its result is written and the next one of the
group takes its lane, so a fall costs no idle lane while work is left. When none is left,
the running individuals move to the lowest lanes and the stages run on as many lanes as
they fill in whole vectors of 8 (`lanes_needed`), or on exactly one or two lanes: the group's
last few individuals cost in proportion to their number, not a full round.

Every stage calls the scalar arithmetic of `cpgwalk.core.step` element by element, so an
individual's result does not depend on its lane, its group or the thread count, and equals
`cpgwalk.core.rollout.run_one`'s bit for bit. The CPG stage (feedback, connections, neurons)
is generated for the configured connection template by `cpgwalk.core.cpgcode` and passed in as a
compiled function: with the connections as constants it is three times faster.

The stages share straight-line helpers for their loads and stores, but keep the branching
arithmetic (`step.body_prepare`, `step.body_advance`, the hip_y_max update) in the loop body:
an inlined helper that takes the state array *and* branches gets reference-count calls inside
the lane loop, which stop its vectorisation (measured: 86 instead of 21 ns per lane-step).
"""

import numpy as np
from numba import njit

from ..spec.params import P_A1, P_A2, P_A3, P_A4, P_BETA, P_RESET, P_U0
from .layout import BODY_FIELDS, M_HIP_X0, M_SLOPE_TAN, M_U_INIT, M_WARM_STEPS, M_WAVELENGTH
from .step import (
    Between,
    Body,
    GaitCounters,
    alternating_touchdowns,
    body_advance,
    body_constants,
    body_prepare,
    counters_start,
    final_fitness,
    foot_event,
    has_fallen,
    individual_body,
    load_body,
    open_stance,
    outputs_diverged,
    placed_body,
    posture_terms,
    pushed_body,
    raised_peak,
    relu,
    scored_from,
    store_body,
    time_constants,
    unit_outputs,
    write_descriptors,
)
from .terrain import fourier_term, ground_height

LANES = 32  # individuals per group in lockstep: two AVX2 / one AVX-512 vector of float64

_ROWS = (
    # body state
    "theta1", "hip_r", "hip_l", "knee_r", "knee_l", "hip_x", "hip_y", "com_x", "com_y",
    "mom_x", "mom_y", "ang", "vel_x", "vel_y", "contact_r", "contact_l",
    "anchor_rx", "anchor_ry", "anchor_lx", "anchor_ly",
    "knee_rx", "knee_ry", "knee_lx", "knee_ly", "foot_rx", "foot_ry", "foot_lx", "foot_ly", "slip",
    "hip_y_max", "step", "active", "ended", "fell", "diverged",
    # the contacts the last CPG step saw (phase reset, eq. 5.9) and the hip x the fitness counts from
    "prev_r", "prev_l", "score_x",
    # the gait descriptors' counters: `step.counted`'s, with each foot's contact and step count at its last
    # change for `step.foot_event` in place of its air count (`_count_events`)
    "hip_height_sum", "tilt_max", "stance", "last_side", "touchdowns", "seen_r", "seen_l", "mark_r", "mark_l",
    # between the stages of one step
    "com_rx", "com_ry", "h", "inv_inertia", "vr_x", "vr_y", "vl_x", "vl_y",
    "x_r", "y_r", "x_l", "y_l", "ground_r", "ground_l", "ground_hip",
    # per-individual constants
    "beta", "u0", "a1", "a2", "a3", "dt_tau_hip", "dt_tau_knee", "dt_tau_p_hip", "dt_tau_p_knee",
    "a4_per_mass", "reset",
    # genome.body: each lane's body constants (`step.Body` fields that depend on the body)
    "l1", "l2", "mass", "inv_mass", "w_thigh", "w_shank", "inertia_rods", "leg_cross", "thigh_rate", "shank_rate",
)
# the body's rows come first, in BodyState order (step.load_body / store_body read them so)
assert _ROWS[:len(BODY_FIELDS)] == BODY_FIELDS
(THETA1, HIP_R, HIP_L, KNEE_R, KNEE_L, HIP_X, HIP_Y, COM_X, COM_Y, MOM_X, MOM_Y, ANG, VEL_X, VEL_Y,
 CONTACT_R, CONTACT_L, ANCHOR_RX, ANCHOR_RY, ANCHOR_LX, ANCHOR_LY,
 KNEE_RX, KNEE_RY, KNEE_LX, KNEE_LY, FOOT_RX, FOOT_RY, FOOT_LX, FOOT_LY, SLIP,
 HIP_Y_MAX, STEP, ACTIVE, ENDED, FELL, DIVERGED, PREV_R, PREV_L, SCORE_X,
 HIP_HEIGHT_SUM, TILT_MAX, STANCE, LAST_SIDE, TOUCHDOWNS, SEEN_R, SEEN_L, MARK_R, MARK_L,
 COM_RX, COM_RY, H, INV_INERTIA, VR_X, VR_Y, VL_X, VL_Y, X_R, Y_R, X_L, Y_L, GROUND_R, GROUND_L, GROUND_HIP,
 BETA, U0, A1, A2, A3, DT_TAU_HIP, DT_TAU_KNEE, DT_TAU_P_HIP, DT_TAU_P_KNEE,
 A4_PER_MASS, RESET,
 L1, L2, MASS, INV_MASS, W_THIGH, W_SHANK, INERTIA_RODS, LEG_CROSS, THIGH_RATE, SHANK_RATE) = (
    i * LANES for i in range(len(_ROWS)))
# CPG: eight rows each (neuron i at +i*LANES); then the T connection weights (T rows)
U = len(_ROWS) * LANES
V = U + 8 * LANES
Y = V + 8 * LANES
CONN_W = Y + 8 * LANES  # + t * LANES: weight of connection t
# per individual after the warm-up: u, v, y of the eight neurons
_WARM_U, _WARM_V, _WARM_Y, WARM_SIZE = 0, 8, 16, 24


@njit(cache=True, inline="always")
def _flag(value):
    return 1.0 if value else 0.0


@njit(cache=True, inline="always")
def _outputs(s, k):
    """Lane k's four unit outputs y_F - y_E (hip right, hip left, knee right, knee left)."""
    return unit_outputs(s[Y + k], s[Y + LANES + k], s[Y + 2 * LANES + k], s[Y + 3 * LANES + k],
                        s[Y + 4 * LANES + k], s[Y + 5 * LANES + k], s[Y + 6 * LANES + k], s[Y + 7 * LANES + k])


@njit(cache=True, inline="always")
def _load_body(s, k):
    """Lane k's `step.BodyState` (its rows are the first, in BodyState order)."""
    return load_body(s, k, LANES)


@njit(cache=True, inline="always")
def _store_body(s, k, st):
    """Lane k's state from a `step.BodyState`."""
    store_body(s, k, LANES, st)


@njit(cache=True, inline="always")
def _lane_body(b, s, k):
    """Lane k's `step.Body` (genome.body): its own body constants from its rows, the rest the group's."""
    return Body(s[L1 + k], s[L2 + k], s[MASS + k], s[INV_MASS + k], b.grav, b.dt, b.inv_dt, b.omega_dt,
                b.hip_range, b.knee_range, s[W_THIGH + k], s[W_SHANK + k], s[INERTIA_RODS + k], s[LEG_CROSS + k],
                s[THIGH_RATE + k], s[SHANK_RATE + k], b.damp, b.ground, b.multibody, b.knee_other, b.rearmost,
                b.n_steps, b.hold_steps, b.knee_tau_ratio, b.limits, b.push, b.min_swing_steps, b.paths)


@njit(cache=True, inline="always")
def _store_lane_body(s, k, bi):
    """`_lane_body`'s rows from an individual's `step.Body`."""
    s[L1 + k], s[L2 + k], s[MASS + k], s[INV_MASS + k] = bi.l1, bi.l2, bi.mass, bi.inv_mass
    s[W_THIGH + k], s[W_SHANK + k], s[INERTIA_RODS + k] = bi.w_thigh, bi.w_shank, bi.inertia_rods
    s[LEG_CROSS + k], s[THIGH_RATE + k], s[SHANK_RATE + k] = bi.leg_cross, bi.thigh_rate, bi.shank_rate


@njit(cache=True, inline="always")
def _contact_changed(seen_r, seen_l, st):
    """1 if a foot's contact changed since its last change (`_count_events` then counts it), else 0.
    (It takes no state array: an inlined helper that takes it and branches stops the lane loop's
    vectorisation, see above.)"""
    return int((_flag(st.contact_r) != seen_r) | (_flag(st.contact_l) != seen_l))


@njit(cache=True, inline="always")
def lane_posture(hip_height_sum, tilt_max, hip_y, theta1, hip_x, ground_hip_row, steps_done, hold_steps, plane,
                 slope_tan):
    """A lane's hip-height sum and largest tilt with the state its last body step stored
    (`step.posture_terms`; that step was held if it began at steps_done - 1 <= hold_steps),
    unchanged before its first step. The ground under the hip: hip_x * slope_tan if plane, else
    the row the ground stage wrote. The CPG stage (`cpgcode`) counts each step so, and
    `_settle_posture` a lane's last."""
    ground_hip = hip_x * slope_tan if plane else ground_hip_row
    counted_sum, counted_tilt = posture_terms(hip_height_sum, tilt_max, hip_y, theta1, ground_hip,
                                              steps_done - 1.0 <= hold_steps)
    if steps_done >= 1.0:
        return counted_sum, counted_tilt
    return hip_height_sum, tilt_max


@njit(cache=True, inline="always")
def _settle_posture(s, k, b, plane, slope_tan):
    """Lane k's posture counters with the state its last body step reached, which the next CPG
    stage would have counted (`lane_posture`): for a lane whose individual ended."""
    s[HIP_HEIGHT_SUM + k], s[TILT_MAX + k] = lane_posture(
        s[HIP_HEIGHT_SUM + k], s[TILT_MAX + k], s[HIP_Y + k], s[THETA1 + k], s[HIP_X + k], s[GROUND_HIP + k],
        s[STEP + k], b.hold_steps, plane, slope_tan)


@njit(cache=True, error_model="numpy")
def _count_events(s, n_lanes, min_swing_steps):
    """After a step in which some lane's foot changed contact (its steps done counted): touchdowns,
    bounces and contact spells (`step.foot_event`), the alternating touchdowns as `step.counted`
    counts them (`step.alternating_touchdowns`). A scalar loop, run on the few steps with a change."""
    for k in range(n_lanes):
        steps_done = s[STEP + k]
        s[SEEN_R + k], s[MARK_R + k], down_r, stance_r = foot_event(s[SEEN_R + k], s[MARK_R + k], s[CONTACT_R + k],
                                                                    steps_done, min_swing_steps)
        s[SEEN_L + k], s[MARK_L + k], down_l, stance_l = foot_event(s[SEEN_L + k], s[MARK_L + k], s[CONTACT_L + k],
                                                                    steps_done, min_swing_steps)
        s[STANCE + k] += stance_r + stance_l
        s[LAST_SIDE + k], s[TOUCHDOWNS + k] = alternating_touchdowns(down_r, down_l, s[LAST_SIDE + k],
                                                                     s[TOUCHDOWNS + k])


@njit(cache=True, inline="always")
def _start_counters(s, k):
    """Lane k's counters at placing (`step.counters_start`; no contact seen yet)."""
    c = counters_start()
    s[HIP_HEIGHT_SUM + k], s[TILT_MAX + k], s[STANCE + k] = c.hip_height_sum, c.tilt_max, c.stance
    s[LAST_SIDE + k], s[TOUCHDOWNS + k] = c.last_side, c.touchdowns
    s[SEEN_R + k], s[SEEN_L + k], s[MARK_R + k], s[MARK_L + k] = 0.0, 0.0, np.inf, np.inf


@njit(cache=True, inline="always")
def _lane_counters(s, k):
    """Lane k's `step.GaitCounters` after its steps done, as `step.counted` has them."""
    steps_done = s[STEP + k]
    open_r, air_r = open_stance(s[SEEN_R + k], s[MARK_R + k], steps_done)
    open_l, air_l = open_stance(s[SEEN_L + k], s[MARK_L + k], steps_done)
    return GaitCounters(s[HIP_HEIGHT_SUM + k], s[TILT_MAX + k], s[STANCE + k] + (open_r + open_l), air_r, air_l,
                        s[LAST_SIDE + k], s[TOUCHDOWNS + k])


@njit(cache=True, inline="always")
def _load_between(s, k):
    """Lane k's `step.Between` record, kept from the prepare stage for the ground and advance stages."""
    return Between(s[COM_RX + k], s[COM_RY + k], s[H + k], s[INV_INERTIA + k], s[VR_X + k], s[VR_Y + k],
                   s[VL_X + k], s[VL_Y + k], s[X_R + k], s[Y_R + k], s[X_L + k], s[Y_L + k])


@njit(cache=True, inline="always")
def _store_between(s, k, between):
    s[COM_RX + k] = between.com_rx
    s[COM_RY + k] = between.com_ry
    s[H + k] = between.h
    s[INV_INERTIA + k] = between.inv_inertia
    s[VR_X + k] = between.vr_x
    s[VR_Y + k] = between.vr_y
    s[VL_X + k] = between.vl_x
    s[VL_Y + k] = between.vl_y
    s[X_R + k] = between.x_r
    s[Y_R + k] = between.y_r
    s[X_L + k] = between.x_l
    s[Y_L + k] = between.y_l


@njit(cache=True, inline="always")
def _end_flags(step, active, fell, diverged, n_steps):
    """After a step: (steps done, fell flag, ended flag), flags as 0.0 / 1.0."""
    step += 1.0
    stopped = fell or diverged
    return step, _flag(stopped), _flag(active != 0.0 and (stopped or step >= n_steps))


# The stages of one step for the lanes, in the order `rollout.run_one` runs them: the CPG
# (`cpgcode`), `step.body_prepare`, p(x) under the feet, `step.body_advance` (with the peak hip
# height), p(x) under the hip, `step.has_fallen`. On plane ground they run as one loop.
@njit(cache=True, inline="always")
def _stage_prepare(s, n_lanes, b, multibody, bodies):
    """Unit outputs, joints, the body's points and the feet's velocities (`step.body_prepare`).
    bodies (a literal flag, like multibody): each lane its own body (genome.body)."""
    for k in range(n_lanes):
        if bodies:
            bk = _lane_body(b, s, k)
        else:
            bk = b
        held = s[STEP + k] <= b.hold_steps
        out_hr, out_hl, out_kr, out_kl = _outputs(s, k)
        s[DIVERGED + k] = _flag(outputs_diverged(out_hr, out_hl, out_kr, out_kl))
        st, between = body_prepare(bk, multibody, held, _load_body(s, k), out_hr, out_hl, out_kr, out_kl)
        _store_body(s, k, st)
        _store_between(s, k, between)


@njit(cache=True, inline="always")
def _stage_ground(s, n_lanes, x_row, out_row, slope_tan, fourier_a, fourier_b, wavelength, step_x, step_height):
    """p(x) of every lane (`terrain.ground_height`, term by term in the same order)."""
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


@njit(cache=True, inline="always")
def _stage_advance(s, n_lanes, b, multibody, bodies):
    """Ground forces and the body's update (`step.body_advance`), and the peak hip height."""
    for k in range(n_lanes):
        if bodies:
            bk = _lane_body(b, s, k)
        else:
            bk = b
        held = s[STEP + k] <= b.hold_steps
        st = body_advance(bk, multibody, held, _load_body(s, k), _load_between(s, k), s[GROUND_R + k],
                          s[GROUND_L + k])
        st = pushed_body(bk, multibody, st, int(s[STEP + k]) + 1)
        _store_body(s, k, st)
        s[HIP_Y_MAX + k] = raised_peak(s[HIP_Y_MAX + k], st, s[DIVERGED + k] != 0.0)


@njit(cache=True, inline="always")
def _stage_end(s, n_lanes, b):
    """Count the step; mark the lanes whose individual ended. Returns how many ended."""
    ended_count = 0
    events = 0
    for k in range(n_lanes):
        st = _load_body(s, k)
        events += _contact_changed(s[SEEN_R + k], s[SEEN_L + k], st)
        fell = has_fallen(st, s[GROUND_HIP + k], b.limits)
        s[STEP + k], s[FELL + k], s[ENDED + k] = _end_flags(s[STEP + k], s[ACTIVE + k], fell,
                                                            s[DIVERGED + k] != 0.0, b.n_steps)
        ended_count += int(s[ENDED + k])
    if events > 0:
        _count_events(s, n_lanes, b.min_swing_steps)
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
def _stage_body_on_plane(s, n_lanes, b, multibody, slope_tan, n_steps, bodies):
    """`_stage_prepare`, the ground, `_stage_advance` and `_stage_end` in one loop, for ground
    without Fourier terms or steps (p(x) = x tan(slope)): the step's intermediate values stay
    in registers. The same operations as the separate stages. Returns how many lanes ended.
    A foot's contact changed since its last change (`_contact_changed`) exactly when it differs
    from the contact before this step, or this is the lane's first step (its last change is the
    placing's "none seen"): so the test needs no load; ended and changed lanes share one sum."""
    tally = 0  # the ended lanes, + 64 for each lane whose contact changed (or that took its first step)
    for k in range(n_lanes):
        if bodies:
            bk = _lane_body(b, s, k)
        else:
            bk = b
        step0 = s[STEP + k]
        held = step0 <= b.hold_steps
        out_hr, out_hl, out_kr, out_kl = _outputs(s, k)
        diverged = outputs_diverged(out_hr, out_hl, out_kr, out_kl)
        s[DIVERGED + k] = _flag(diverged)
        st0 = _load_body(s, k)
        st, between = body_prepare(bk, multibody, held, st0, out_hr, out_hl, out_kr, out_kl)
        st = body_advance(bk, multibody, held, st, between, between.x_r * slope_tan, between.x_l * slope_tan)
        st = pushed_body(bk, multibody, st, int(s[STEP + k]) + 1)
        _store_body(s, k, st)
        s[HIP_Y_MAX + k] = raised_peak(s[HIP_Y_MAX + k], st, diverged)
        ground_hip = st.hip_x * slope_tan
        changed = (st.contact_r != st0.contact_r) | (st.contact_l != st0.contact_l) | (step0 == 0.0)
        fell = has_fallen(st, ground_hip, b.limits)
        s[STEP + k], s[FELL + k], s[ENDED + k] = _end_flags(step0, s[ACTIVE + k], fell, diverged, n_steps)
        tally += int(s[ENDED + k]) + (64 if changed else 0)
    if tally >= 64:
        _count_events(s, n_lanes, b.min_swing_steps)
    return tally % 64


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


@njit(cache=True, error_model="numpy")
def _warm_up(s, cpg, model, params, conn_w, first, last, b, warm):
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
                warm[start + k - first, _WARM_U + i] = s[U + i * LANES + k]
                warm[start + k - first, _WARM_V + i] = s[V + i * LANES + k]
                warm[start + k - first, _WARM_Y + i] = s[Y + i * LANES + k]


@njit(cache=True, inline="always")
def _load(s, k, model, params, conn_w, b, warm_row, placed, active):
    """Lane k starts an individual: warmed CPG, the body as placed."""
    _load_cpg(s, k, model, params, conn_w, b)
    for i in range(8):
        s[U + i * LANES + k] = warm_row[_WARM_U + i]
        s[V + i * LANES + k] = warm_row[_WARM_V + i]
        s[Y + i * LANES + k] = warm_row[_WARM_Y + i]
    _store_body(s, k, placed)
    _start_counters(s, k)
    for row in (STEP, ENDED, FELL, DIVERGED, PREV_R, PREV_L):
        s[row + k] = 0.0
    s[SCORE_X + k] = placed.hip_x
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
def _compact(s, lane_of, n_lanes, running):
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
def _start_lane(s, k, lane_of, next_individual, first, last, model, params, conn_w, b, warm, placed,
                fourier_a, fourier_b, step_x, step_height, bodies):
    """Lane k takes the group's next individual, or, when none is left, idles on a copy of the
    first one (lane_of[k] = -1, results ignored). Returns the new next individual. bodies: each
    individual its own body (genome.body), placed and stored in the lane's body rows."""
    i = next_individual if next_individual < last else first
    body = b
    if bodies:
        body = individual_body(model, params[i])  # (its mass also scales the placement gain, eq. 5.8)
        placed = _placed(model, body, fourier_a, fourier_b, step_x, step_height)
        _store_lane_body(s, k, body)
    if next_individual < last:
        _load(s, k, model, params[i], conn_w[i], body, warm[i - first], placed, 1.0)
        lane_of[k] = next_individual
        return next_individual + 1
    _load(s, k, model, params[i], conn_w[i], body, warm[0], placed, 0.0)
    lane_of[k] = -1
    return next_individual


# Each stage compiles once as a function of its own: inlining them all into the time loop gives
# LLVM one huge function and made the first compilation take ~90 s instead of ~20.
@njit(cache=True, error_model="numpy")
def stage_prepare_multibody(s, n_lanes, b):
    _stage_prepare(s, n_lanes, b, True, False)


@njit(cache=True, error_model="numpy")
def stage_prepare_multibody_bodies(s, n_lanes, b):
    _stage_prepare(s, n_lanes, b, True, True)


@njit(cache=True, error_model="numpy")
def stage_prepare_simplified(s, n_lanes, b):
    _stage_prepare(s, n_lanes, b, False, False)


@njit(cache=True, error_model="numpy")
def stage_prepare_simplified_bodies(s, n_lanes, b):
    _stage_prepare(s, n_lanes, b, False, True)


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
    return _stage_body_on_plane(s, n_lanes, b, True, slope_tan, n_steps, False)


@njit(cache=True, error_model="numpy")
def stage_body_on_plane_multibody_bodies(s, n_lanes, b, slope_tan, n_steps):
    return _stage_body_on_plane(s, n_lanes, b, True, slope_tan, n_steps, True)


@njit(cache=True, error_model="numpy")
def stage_body_on_plane_simplified(s, n_lanes, b, slope_tan, n_steps):
    return _stage_body_on_plane(s, n_lanes, b, False, slope_tan, n_steps, False)


@njit(cache=True, error_model="numpy")
def stage_body_on_plane_simplified_bodies(s, n_lanes, b, slope_tan, n_steps):
    return _stage_body_on_plane(s, n_lanes, b, False, slope_tan, n_steps, True)


@njit(cache=True, error_model="numpy")
def stage_ground(s, n_lanes, x_row, out_row, slope_tan, fourier_a, fourier_b, wavelength, step_x, step_height):
    _stage_ground(s, n_lanes, x_row, out_row, slope_tan, fourier_a, fourier_b, wavelength, step_x, step_height)


@njit(cache=True, error_model="numpy")
def stage_end(s, n_lanes, b):
    return _stage_end(s, n_lanes, b)


@njit(cache=True, inline="always")
def _run_group(model, fourier_a, fourier_b, step_x, step_height, params, cpg, conn_w, first, last,
               fitness, fell, t_end, hip_y_max, desc, done, warm_all, warm_ready, multibody, plane, bodies):
    """Evaluate individuals first..last-1 (rows of params / conn_w) into the output arrays.
    cpg: the CPG stage for the template of conn_w's columns (`cpgwalk.core.cpgcode.cpg_stage`).
    warm_all: (N, WARM_SIZE) the CPG states after the warm-up, rows first..last-1 filled here
    unless warm_ready (`warm_group` filled them: one warm-up serves a genome's every terrain).
    multibody, plane: literal flags (the dynamics; ground without Fourier terms or steps), so that
    each of the `run_group_*` variants compiles only the stages it runs; bodies: the literal flag of
    genome.body (each lane its own body)."""
    b = _body_constants(model)
    slope_tan, wavelength = model[M_SLOPE_TAN], model[M_WAVELENGTH]
    placed = _placed(model, b, fourier_a, fourier_b, step_x, step_height)
    if b.n_steps <= 0:  # nothing to simulate: the placed body is the result (as in run_one)
        for i in range(first, last):
            if bodies:
                placed = _placed(model, individual_body(model, params[i]), fourier_a, fourier_b, step_x, step_height)
            _placed_results(b, placed, i, i + 1, fitness, fell, t_end, hip_y_max, desc, done)
        return

    s = _aligned_zeros(CONN_W + conn_w.shape[1] * LANES)
    warm = warm_all[first:last]
    if not warm_ready:
        _warm_up(s, cpg, model, params, conn_w, first, last, b, warm)

    lane_of = np.full(LANES, -1)
    next_individual = first
    for k in range(LANES):
        next_individual = _start_lane(s, k, lane_of, next_individual, first, last, model, params, conn_w, b, warm,
                                      placed, fourier_a, fourier_b, step_x, step_height, bodies)
    running = int((lane_of >= 0).sum())

    n_lanes = lanes_needed(running)  # (a run-time value: a constant would compile every stage twice)
    while running > 0:
        cpg(s.ctypes, s.size, n_lanes, b.knee_other, True, b.hold_steps, plane, slope_tan)
        if plane and multibody and bodies:
            ended = stage_body_on_plane_multibody_bodies(s, n_lanes, b, slope_tan, b.n_steps)
        elif plane and multibody:
            ended = stage_body_on_plane_multibody(s, n_lanes, b, slope_tan, b.n_steps)
        elif plane and bodies:
            ended = stage_body_on_plane_simplified_bodies(s, n_lanes, b, slope_tan, b.n_steps)
        elif plane:
            ended = stage_body_on_plane_simplified(s, n_lanes, b, slope_tan, b.n_steps)
        else:
            if multibody and bodies:
                stage_prepare_multibody_bodies(s, n_lanes, b)
            elif multibody:
                stage_prepare_multibody(s, n_lanes, b)
            elif bodies:
                stage_prepare_simplified_bodies(s, n_lanes, b)
            else:
                stage_prepare_simplified(s, n_lanes, b)
            stage_ground(s, n_lanes, X_R, GROUND_R, slope_tan, fourier_a, fourier_b, wavelength, step_x, step_height)
            stage_ground(s, n_lanes, X_L, GROUND_L, slope_tan, fourier_a, fourier_b, wavelength, step_x, step_height)
            if multibody and bodies:
                stage_advance_multibody_bodies(s, n_lanes, b)
            elif multibody:
                stage_advance_multibody(s, n_lanes, b)
            elif bodies:
                stage_advance_simplified_bodies(s, n_lanes, b)
            else:
                stage_advance_simplified(s, n_lanes, b)
            stage_ground(s, n_lanes, HIP_X, GROUND_HIP, slope_tan, fourier_a, fourier_b, wavelength, step_x,
                         step_height)
            ended = stage_end(s, n_lanes, b)
        if b.paths[2] > 0 or b.paths[3] > 0:
            stage_score(s, n_lanes, b.paths[2], b.paths[3])
        if ended == 0:
            continue
        for k in range(n_lanes):
            if s[ENDED + k] == 0.0:
                continue
            i = lane_of[k]
            _finish_lane(s, k, i, b, placed.hip_x, fitness, fell, t_end, hip_y_max, desc, done, plane, slope_tan)
            next_individual = _start_lane(s, k, lane_of, next_individual, first, last, model, params, conn_w, b,
                                          warm, placed, fourier_a, fourier_b, step_x, step_height, bodies)
            if lane_of[k] < 0:
                running -= 1
        if next_individual >= last and lanes_needed(running) < n_lanes:
            n_lanes = _compact(s, lane_of, n_lanes, running)


# Helpers of the group loop that run once per individual, not per step: compiled as functions of
# their own (called, not inlined into the loop's IR), which keeps the first compilation short.
@njit(cache=True)
def _aligned_zeros(n):
    """n float64 zeros starting on a 64-byte boundary. Numba's own arrays start 32 bytes past one, so
    that every 512-bit load and store of a lane row would straddle two cache lines (measured: 3-7 %
    of a walker's step)."""
    buf = np.zeros(n + 8)
    skip = ((64 - buf.ctypes.data % 64) % 64) // 8
    return buf[skip:skip + n]


@njit(cache=True, error_model="numpy")
def _body_constants(model):
    return body_constants(model)


@njit(cache=True, error_model="numpy")
def _placed(model, b, fourier_a, fourier_b, step_x, step_height):
    """The placed body (`step.placed_body`) over the ground at the start."""
    ground_start = ground_height(model[M_HIP_X0], model[M_SLOPE_TAN], fourier_a, fourier_b, model[M_WAVELENGTH],
                                 step_x, step_height)
    return placed_body(model, b, ground_start)


@njit(cache=True, error_model="numpy")
def _placed_results(b, placed, first, last, fitness, fell, t_end, hip_y_max, desc, done):
    """Results for an evaluation of no step: the placed body."""
    for i in range(first, last):
        fitness[i], fell[i] = final_fitness(b, placed, placed.hip_x, True)
        write_descriptors(desc[i], counters_start(), placed, placed.hip_x, 0, b.dt, b.hold_steps, fell[i])
        t_end[i] = 0.0
        hip_y_max[i] = placed.hip_y
        done[i] = 1


@njit(cache=True, error_model="numpy")
def _finish_lane(s, k, i, b, hip_x_start, fitness, fell, t_end, hip_y_max, desc, done, plane, slope_tan):
    """Lane k's individual i has ended: its results and gait descriptors."""
    st = _load_body(s, k)
    _settle_posture(s, k, b, plane, slope_tan)
    f, diverged = final_fitness(b, st, s[SCORE_X + k], s[DIVERGED + k] == 0.0)
    write_descriptors(desc[i], _lane_counters(s, k), st, hip_x_start, s[STEP + k], b.dt, b.hold_steps, diverged)
    fitness[i] = f
    fell[i] = s[FELL + k] != 0.0 or diverged
    t_end[i] = s[STEP + k] * b.dt
    hip_y_max[i] = s[HIP_Y_MAX + k]
    done[i] = 1


@njit(cache=True, error_model="numpy", nogil=True)
def run_group_multibody_plane(model, fourier_a, fourier_b, step_x, step_height, params, cpg, conn_w, first,
        last, fitness, fell, t_end, hip_y_max, desc, done, warm_all, warm_ready):
    """`_run_group` for the multibody dynamics on ground p(x) = x tan(slope)."""
    _run_group(model, fourier_a, fourier_b, step_x, step_height, params, cpg, conn_w, first, last,
               fitness, fell, t_end, hip_y_max, desc, done, warm_all, warm_ready, True, True, False)


@njit(cache=True, error_model="numpy", nogil=True)
def run_group_multibody_plane_bodies(model, fourier_a, fourier_b, step_x, step_height, params, cpg, conn_w, first,
        last, fitness, fell, t_end, hip_y_max, desc, done, warm_all, warm_ready):
    """`_run_group` for the multibody dynamics on ground p(x) = x tan(slope); a body each (genome.body)."""
    _run_group(model, fourier_a, fourier_b, step_x, step_height, params, cpg, conn_w, first, last,
               fitness, fell, t_end, hip_y_max, desc, done, warm_all, warm_ready, True, True, True)


@njit(cache=True, error_model="numpy", nogil=True)
def run_group_multibody_rough(model, fourier_a, fourier_b, step_x, step_height, params, cpg, conn_w, first,
        last, fitness, fell, t_end, hip_y_max, desc, done, warm_all, warm_ready):
    """`_run_group` for the multibody dynamics on ground with Fourier terms or steps."""
    _run_group(model, fourier_a, fourier_b, step_x, step_height, params, cpg, conn_w, first, last,
               fitness, fell, t_end, hip_y_max, desc, done, warm_all, warm_ready, True, False, False)


@njit(cache=True, error_model="numpy", nogil=True)
def run_group_multibody_rough_bodies(model, fourier_a, fourier_b, step_x, step_height, params, cpg, conn_w, first,
        last, fitness, fell, t_end, hip_y_max, desc, done, warm_all, warm_ready):
    """`_run_group` for the multibody dynamics on rough or stepped ground; a body each (genome.body)."""
    _run_group(model, fourier_a, fourier_b, step_x, step_height, params, cpg, conn_w, first, last,
               fitness, fell, t_end, hip_y_max, desc, done, warm_all, warm_ready, True, False, True)


@njit(cache=True, error_model="numpy", nogil=True)
def run_group_simplified_plane(model, fourier_a, fourier_b, step_x, step_height, params, cpg, conn_w, first,
        last, fitness, fell, t_end, hip_y_max, desc, done, warm_all, warm_ready):
    """`_run_group` for the simplified dynamics on ground p(x) = x tan(slope)."""
    _run_group(model, fourier_a, fourier_b, step_x, step_height, params, cpg, conn_w, first, last,
               fitness, fell, t_end, hip_y_max, desc, done, warm_all, warm_ready, False, True, False)


@njit(cache=True, error_model="numpy", nogil=True)
def run_group_simplified_plane_bodies(model, fourier_a, fourier_b, step_x, step_height, params, cpg, conn_w, first,
        last, fitness, fell, t_end, hip_y_max, desc, done, warm_all, warm_ready):
    """`_run_group` for the simplified dynamics on ground p(x) = x tan(slope); a body each (genome.body)."""
    _run_group(model, fourier_a, fourier_b, step_x, step_height, params, cpg, conn_w, first, last,
               fitness, fell, t_end, hip_y_max, desc, done, warm_all, warm_ready, False, True, True)


@njit(cache=True, error_model="numpy", nogil=True)
def run_group_simplified_rough(model, fourier_a, fourier_b, step_x, step_height, params, cpg, conn_w, first,
        last, fitness, fell, t_end, hip_y_max, desc, done, warm_all, warm_ready):
    """`_run_group` for the simplified dynamics on ground with Fourier terms or steps."""
    _run_group(model, fourier_a, fourier_b, step_x, step_height, params, cpg, conn_w, first, last,
               fitness, fell, t_end, hip_y_max, desc, done, warm_all, warm_ready, False, False, False)


@njit(cache=True, error_model="numpy", nogil=True)
def run_group_simplified_rough_bodies(model, fourier_a, fourier_b, step_x, step_height, params, cpg, conn_w, first,
        last, fitness, fell, t_end, hip_y_max, desc, done, warm_all, warm_ready):
    """`_run_group` for the simplified dynamics on rough or stepped ground; a body each (genome.body)."""
    _run_group(model, fourier_a, fourier_b, step_x, step_height, params, cpg, conn_w, first, last,
               fitness, fell, t_end, hip_y_max, desc, done, warm_all, warm_ready, False, False, True)


@njit(cache=True, error_model="numpy", nogil=True)
def warm_group(model, params, cpg, conn_w, first, last, warm_all):
    """The CPG warm-up (docs/model.md §5) of individuals first..last-1 into rows first..last-1 of
    warm_all (N, WARM_SIZE), as `_run_group` does it: it depends on no terrain."""
    b = _body_constants(model)
    s = _aligned_zeros(CONN_W + conn_w.shape[1] * LANES)
    _warm_up(s, cpg, model, params, conn_w, first, last, b, warm_all[first:last])



_GROUP_KERNELS = {(mb, pl, bo): globals()[f"run_group_{'multibody' if mb else 'simplified'}_"
                                         f"{'plane' if pl else 'rough'}{'_bodies' if bo else ''}"]
                  for mb in (True, False) for pl in (True, False) for bo in (True, False)}


def group_kernel(multibody: bool, plane: bool, bodies: bool = False):
    """The group evaluator for a dynamics and ground kind, and for a body per individual (genome.body)
    or the model's (each compiles on its first use only).
    Call it as ``kernel(model, fourier_a, fourier_b, step_x, step_height, params, cpg, conn_w,
    first, last, fitness, fell, t_end, hip_y_max, desc, done, warm_all, warm_ready)`` (desc: (N,
    N_DESCRIPTORS) gait descriptors); it releases the GIL, so threads can
    run several groups at once."""
    return _GROUP_KERNELS[(bool(multibody), bool(plane), bool(bodies))]

"""The gait descriptors' counters (docs/analysis.md, Descriptors), step by step: touchdowns alternating
between the feet, stance with bounces merged, the hip height and tilt; the lane kernel's event form
(`foot_event`); the descriptors written at the end."""

import numpy as np
from numba import njit

from ..spec.descriptors import N_DESCRIPTORS, SLIP_PROGRESS_FLOOR
from .records import GaitCounters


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

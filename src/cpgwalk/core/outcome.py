"""How an evaluation ends and what it scores (docs/model.md §7): the fall test, the highest hip, the fitness
(7.1, 7.2; evaluation.score_after and score_from_touchdown)."""

import numpy as np
from numba import njit

from .records import DIVERGED


@njit(cache=True, inline="always")
def scored_from(score_x, hip_x, steps_done, score_step, touchdowns, score_touchdowns):
    """The hip x the fitness counts from after `steps_done` body steps and `touchdowns` alternating
    touchdowns (counted after the step): the hip's x while steps_done <= score_step
    (evaluation.score_after) or touchdowns < score_touchdowns (evaluation.score_from_touchdown), then
    held; an evaluation that ends before scores 0."""
    return hip_x if (steps_done <= score_step or touchdowns < score_touchdowns) else score_x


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
def raised_peak(peak, st, diverged):
    """The highest hip height so far, with this step's (a diverged step is not part of the evaluation)."""
    return st.hip_y if st.hip_y > peak and not diverged else peak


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

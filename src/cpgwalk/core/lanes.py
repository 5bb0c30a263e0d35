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

from .lanerows import (
    CONN_W,
    DIVERGED,
    ENDED,
    FELL,
    GROUND_HIP,
    GROUND_L,
    GROUND_R,
    HIP_X,
    HIP_Y_MAX,
    LANES,
    SCORE_X,
    STEP,
    WARM_SIZE,
    X_L,
    X_R,
    lane_counters,
    lane_load_body,
    settle_posture,
)
from .lanestages import (
    compact_lanes,
    lanes_needed,
    placed_on_ground,
    stage_advance_multibody,
    stage_advance_multibody_bodies,
    stage_advance_simplified,
    stage_advance_simplified_bodies,
    stage_body_on_plane_multibody,
    stage_body_on_plane_multibody_bodies,
    stage_body_on_plane_multibody_bodies_reflex,
    stage_body_on_plane_multibody_reflex,
    stage_body_on_plane_simplified,
    stage_body_on_plane_simplified_bodies,
    stage_body_on_plane_simplified_bodies_reflex,
    stage_body_on_plane_simplified_reflex,
    stage_end,
    stage_ground,
    stage_prepare_multibody,
    stage_prepare_multibody_bodies,
    stage_prepare_multibody_bodies_reflex,
    stage_prepare_multibody_reflex,
    stage_prepare_simplified,
    stage_prepare_simplified_bodies,
    stage_prepare_simplified_bodies_reflex,
    stage_prepare_simplified_reflex,
    stage_schedule,
    stage_score,
    start_lane,
    warm_up,
)
from .layout import M_SENSED, M_SLOPE_TAN, M_WAVELENGTH
from .step import body_constants, counters_start, final_fitness, individual_body, write_descriptors

__all__ = ["LANES", "WARM_SIZE", "group_kernel", "warm_group"]


@njit(cache=True, inline="always")
def _run_group(model, ground, params, cpg, conn_w, first, last, fitness, fell, t_end, hip_y_max, desc, done,
               warm_all, warm_ready, multibody, plane, bodies, reflex):
    """Evaluate individuals first..last-1 (rows of params / conn_w) into the output arrays.
    cpg: the CPG stage for the template of conn_w's columns (`cpgwalk.core.cpgcode.cpg_stage`).
    warm_all: (N, WARM_SIZE) the CPG states after the warm-up, rows first..last-1 filled here
    unless warm_ready (`warm_group` filled them: one warm-up serves a genome's every terrain).
    multibody, plane: literal flags (the dynamics; ground without Fourier terms, steps or ramps), so that
    each of `_group_variant`'s variants compiles only the stages it runs; bodies: the literal flag of
    genome.body (each lane its own body); reflex: the literal flag of the reflex layout (its servo reflexes in the
    body stages, eqs. 5.15-5.17)."""
    b = _body_constants(model)
    slope_tan, wavelength = model[M_SLOPE_TAN], model[M_WAVELENGTH]
    placed = placed_on_ground(model, b, ground)
    if b.n_steps <= 0:  # nothing to simulate: the placed body is the result (as in run_one)
        for i in range(first, last):
            if bodies:
                placed = placed_on_ground(model, individual_body(model, params[i]), ground)
            _placed_results(b, placed, i, i + 1, fitness, fell, t_end, hip_y_max, desc, done)
        return

    s = _aligned_zeros(CONN_W + conn_w.shape[1] * LANES)
    warm = warm_all[first:last]
    if not warm_ready:
        warm_up(s, cpg, model, params, conn_w, first, last, b, warm)

    lane_of = np.full(LANES, -1)
    next_individual = first
    for k in range(LANES):
        next_individual = start_lane(s, k, lane_of, next_individual, first, last, model, params, conn_w, b, warm,
                                      placed, ground, bodies)
    running = int((lane_of >= 0).sum())

    n_lanes = lanes_needed(running)  # (a run-time value: a constant would compile every stage twice)
    sensed = model[M_SENSED] != 0.0  # the slope layout: the gradient and the schedule before each CPG step
    while running > 0:
        if sensed:
            stage_schedule(s, n_lanes, model)
        cpg(s.ctypes, s.size, n_lanes, b.knee_other, True, b.hold_steps, plane, slope_tan)
        if plane and multibody and bodies and reflex:
            ended = stage_body_on_plane_multibody_bodies_reflex(s, n_lanes, b, slope_tan, b.n_steps)
        elif plane and multibody and bodies:
            ended = stage_body_on_plane_multibody_bodies(s, n_lanes, b, slope_tan, b.n_steps)
        elif plane and multibody and reflex:
            ended = stage_body_on_plane_multibody_reflex(s, n_lanes, b, slope_tan, b.n_steps)
        elif plane and multibody:
            ended = stage_body_on_plane_multibody(s, n_lanes, b, slope_tan, b.n_steps)
        elif plane and bodies and reflex:
            ended = stage_body_on_plane_simplified_bodies_reflex(s, n_lanes, b, slope_tan, b.n_steps)
        elif plane and bodies:
            ended = stage_body_on_plane_simplified_bodies(s, n_lanes, b, slope_tan, b.n_steps)
        elif plane and reflex:
            ended = stage_body_on_plane_simplified_reflex(s, n_lanes, b, slope_tan, b.n_steps)
        elif plane:
            ended = stage_body_on_plane_simplified(s, n_lanes, b, slope_tan, b.n_steps)
        else:
            if multibody and bodies and reflex:
                stage_prepare_multibody_bodies_reflex(s, n_lanes, b)
            elif multibody and bodies:
                stage_prepare_multibody_bodies(s, n_lanes, b)
            elif multibody and reflex:
                stage_prepare_multibody_reflex(s, n_lanes, b)
            elif multibody:
                stage_prepare_multibody(s, n_lanes, b)
            elif bodies and reflex:
                stage_prepare_simplified_bodies_reflex(s, n_lanes, b)
            elif bodies:
                stage_prepare_simplified_bodies(s, n_lanes, b)
            elif reflex:
                stage_prepare_simplified_reflex(s, n_lanes, b)
            else:
                stage_prepare_simplified(s, n_lanes, b)
            stage_ground(s, n_lanes, X_R, GROUND_R, slope_tan, wavelength, ground)
            stage_ground(s, n_lanes, X_L, GROUND_L, slope_tan, wavelength, ground)
            if multibody and bodies:
                stage_advance_multibody_bodies(s, n_lanes, b)
            elif multibody:
                stage_advance_multibody(s, n_lanes, b)
            elif bodies:
                stage_advance_simplified_bodies(s, n_lanes, b)
            else:
                stage_advance_simplified(s, n_lanes, b)
            stage_ground(s, n_lanes, HIP_X, GROUND_HIP, slope_tan, wavelength, ground)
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
            next_individual = start_lane(s, k, lane_of, next_individual, first, last, model, params, conn_w, b,
                                          warm, placed, ground, bodies)
            if lane_of[k] < 0:
                running -= 1
        if next_individual >= last and lanes_needed(running) < n_lanes:
            n_lanes = compact_lanes(s, lane_of, n_lanes, running)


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
    st = lane_load_body(s, k)
    settle_posture(s, k, b, plane, slope_tan)
    f, diverged = final_fitness(b, st, s[SCORE_X + k], s[DIVERGED + k] == 0.0)
    write_descriptors(desc[i], lane_counters(s, k), st, hip_x_start, s[STEP + k], b.dt, b.hold_steps, diverged)
    fitness[i] = f
    fell[i] = s[FELL + k] != 0.0 or diverged
    t_end[i] = s[STEP + k] * b.dt
    hip_y_max[i] = s[HIP_Y_MAX + k]
    done[i] = 1


@njit(cache=True, error_model="numpy", nogil=True)
def warm_group(model, params, cpg, conn_w, first, last, warm_all):
    """The CPG warm-up (docs/model.md §5) of individuals first..last-1 into rows first..last-1 of
    warm_all (N, WARM_SIZE), as `_run_group` does it: it depends on no terrain."""
    b = _body_constants(model)
    s = _aligned_zeros(CONN_W + conn_w.shape[1] * LANES)
    warm_up(s, cpg, model, params, conn_w, first, last, b, warm_all[first:last])



def _group_variant(multibody: bool, plane: bool, bodies: bool, reflex: bool):
    """`_run_group` compiled for one dynamics, ground kind, body kind and with or without the servo reflexes:
    the flags are constants of the closure (Numba freezes them, and caches each variant under its name and their
    values)."""
    def run_group(model, ground, params, cpg, conn_w, first, last, fitness, fell, t_end, hip_y_max, desc, done,
                  warm_all, warm_ready):
        _run_group(model, ground, params, cpg, conn_w, first, last, fitness, fell, t_end, hip_y_max, desc, done,
                   warm_all, warm_ready, multibody, plane, bodies, reflex)

    name = (f"run_group_{'multibody' if multibody else 'simplified'}_{'plane' if plane else 'rough'}"
            f"{'_bodies' if bodies else ''}{'_reflex' if reflex else ''}")
    run_group.__name__ = run_group.__qualname__ = name
    run_group.__doc__ = (f"`_run_group` for the {'multibody' if multibody else 'simplified'} dynamics on "
                         f"{'ground p(x) = x tan(slope)' if plane else 'ground with Fourier terms, steps or ramps'}"
                         f"{'; a body each (genome.body)' if bodies else ''}"
                         f"{'; the servo reflexes (the reflex layout)' if reflex else ''}.")
    return njit(cache=True, error_model="numpy", nogil=True)(run_group)


_GROUP_KERNELS = {(mb, pl, bo, rx): _group_variant(mb, pl, bo, rx) for mb in (True, False) for pl in (True, False)
                  for bo in (True, False) for rx in (True, False)}


def group_kernel(multibody: bool, plane: bool, bodies: bool = False, reflex: bool = False):
    """The group evaluator for a dynamics and ground kind, for a body per individual (genome.body) or the
    model's, and with the reflex layout's servo reflexes or without (each compiles on its first use only).
    Call it as ``kernel(model, ground, params, cpg, conn_w, first, last, fitness, fell, t_end, hip_y_max,
    desc, done, warm_all, warm_ready)`` (ground: a `terrain.Ground`; desc: (N, N_DESCRIPTORS) gait
    descriptors); it releases the GIL, so threads can run several groups at once."""
    return _GROUP_KERNELS[(bool(multibody), bool(plane), bool(bodies), bool(reflex))]

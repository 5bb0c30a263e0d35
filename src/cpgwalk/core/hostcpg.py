"""The CPG and the joint-speed integration alone, for driving a real walker (no body model).

Feedback follows docs/model.md §5 with what the host knows: joint angles are the commanded ones
(Link 1 taken upright, theta1 = 0) and a foot is in contact when the commanded pose puts it
lowest (both feet within `contact_tolerance` metres of each other: both in contact).
"""

import math

from numba import njit

from .fused import fma
from .step import (
    add_tonic_offsets,
    cpg_step,
    feedback_terms,
    gyro_feedback,
    joint_update,
    modulation_flag,
    outputs_diverged,
    placement_feedback,
    reset_hip_units,
    write_feedback,
    write_unit_feedback,
)


@njit(cache=True, error_model="numpy")
def advance_joints(u, v, y, act, feedback, dt_tau, dt_tau_p, beta, u0, a1, a2, conn_to, conn_from, conn_w,
                   joints, limits, omega_dt, l1, l2, n_steps, speed_scale, use_feedback, knee_other,
                   contact_tolerance, reset, prev):
    """Advance the CPG and the four joints [hip_r, hip_l, knee_r, knee_l] (rad) by n_steps steps.

    limits: [hip_lo, hip_hi, knee_lo, knee_hi]; speed_scale multiplies every unit output alike
    (the paper's sim-to-real scaling). reset: the touchdown phase reset's strength (eq. 5.9; 0: off)
    at the estimated contacts, prev: the contacts of the step before (2 values, updated).
    Returns False if the CPG state stopped being finite.
    """
    pi = math.pi
    for _ in range(n_steps):
        phi_r = joints[0] - pi
        phi_l = joints[1] - pi
        psi_r = phi_r - joints[2]
        psi_l = phi_l - joints[3]
        if use_feedback:
            foot_r = -l1 * math.cos(phi_r) - l2 * math.cos(psi_r)
            foot_l = -l1 * math.cos(phi_l) - l2 * math.cos(psi_l)
            t_r = 1.0 if foot_r <= foot_l + contact_tolerance else 0.0
            t_l = 1.0 if foot_l <= foot_r + contact_tolerance else 0.0
            write_feedback(feedback, a1, a2, 0.0, 0.0, joints[0], joints[1], joints[2], joints[3], t_r, t_l, knee_other)
            if reset != 0.0:
                reset_hip_units(u, y, reset, u0, t_r, t_l, prev[0], prev[1])
                prev[0], prev[1] = t_r, t_l
        else:
            write_feedback(feedback, 0.0, 0.0, 0.0, 0.0, joints[0], joints[1], joints[2], joints[3], 0.0, 0.0,
                           knee_other)
        cpg_step(u, v, y, act, feedback, dt_tau, dt_tau_p, beta, u0, conn_to, conn_from, conn_w)
        outputs = (y[0] - y[1], y[2] - y[3], y[4] - y[5], y[6] - y[7])
        if outputs_diverged(outputs[0], outputs[1], outputs[2], outputs[3]):
            return False
        for j in range(4):
            lo = limits[0] if j < 2 else limits[2]
            hi = limits[1] if j < 2 else limits[3]
            joints[j] = joint_update(joints[j], speed_scale * outputs[j], omega_dt, lo, hi)
    return True


@njit(cache=True, error_model="numpy")
def warm_up(u, v, y, act, feedback, dt_tau, dt_tau_p, beta, u0, conn_to, conn_from, conn_w, n_steps):
    """The CPG alone, without feedback, for n_steps steps (docs/model.md §5's warm-up)."""
    for i in range(8):
        feedback[i] = 0.0
    for _ in range(n_steps):
        cpg_step(u, v, y, act, feedback, dt_tau, dt_tau_p, beta, u0, conn_to, conn_from, conn_w)


@njit(cache=True, error_model="numpy")
def advance_sensed(u, v, y, act, feedback, dt_tau, dt_tau_p, beta, u0, a1, a2, a3, a4, reset, balance, conn_to,
                   conn_from, conn_w, sensed, t_r, t_l, prev, knee_other, commanded, limits, omega_dt, n_steps,
                   modulation, gyro, a6_per_dt, tilt_prev):
    """n_steps CPG steps with the feedback of docs/model.md §5 from a sensed body, held over them:
    sensed = [theta1, hip_r, hip_l, knee_r, knee_l (rad), v_x (m/s): the body's horizontal velocity], and
    for the slope layout two more, [a5, g]: its slope term's gain and the sensed gradient (eq. 5.12),
    t_r, t_l = 1.0 for a foot in contact (a physics engine's, or an environment's observation).
    balance: the balance layout's foot placement (a4 v_x, eq. 5.8) and touchdown phase reset
    (strength `reset`, eq. 5.9; prev = the contacts at the previous call, updated). The commanded
    joint angles [hip_r, hip_l, knee_r, knee_l] advance with the outputs as in eq. 1.5 (an empty
    array: none). modulation: a CPG-RL action's (`cpgwalk.cpg.modulation`; 8 values, each unit's tonic
    offset then its output offset, added as `rollout._advance` adds them; all 0: none). gyro: the gyro
    layout's tilt-rate feedback (eq. 5.14), a6_per_dt (theta1 - tilt_prev) with a6_per_dt = a6 / the time
    since tilt_prev was sensed. Returns False if the CPG outputs stopped being finite (a fall)."""
    f_hip_r, f_hip_l, f_knee_r, f_knee_l = feedback_terms(a1, a2, a3, sensed[0], sensed[1], sensed[2], sensed[3],
                                                          sensed[4], t_r, t_l, knee_other)
    if sensed.shape[0] >= 8:  # eq. 5.12
        f_hip_r = fma(sensed[6], sensed[7], f_hip_r)
        f_hip_l = fma(sensed[6], sensed[7], f_hip_l)
    if gyro:  # eq. 5.14
        f_hip_r, f_hip_l = gyro_feedback(f_hip_r, f_hip_l, a6_per_dt, sensed[0], tilt_prev)
    if balance:
        f_hip_r, f_hip_l = placement_feedback(f_hip_r, f_hip_l, a4, sensed[5], t_r, t_l)
        reset_hip_units(u, y, reset, u0, t_r, t_l, prev[0], prev[1])
        prev[0], prev[1] = t_r, t_l
    write_unit_feedback(feedback, f_hip_r, f_hip_l, f_knee_r, f_knee_l)
    modulated = modulation_flag(modulation)
    if modulated:
        add_tonic_offsets(feedback, modulation)
    for _ in range(n_steps):
        cpg_step(u, v, y, act, feedback, dt_tau, dt_tau_p, beta, u0, conn_to, conn_from, conn_w)
        outputs = (y[0] - y[1], y[2] - y[3], y[4] - y[5], y[6] - y[7])
        if outputs_diverged(outputs[0], outputs[1], outputs[2], outputs[3]):
            return False
        if commanded.shape[0] == 4:
            for j in range(4):
                lo = limits[0] if j < 2 else limits[2]
                hi = limits[1] if j < 2 else limits[3]
                out = outputs[j] + modulation[4 + j] if modulated else outputs[j]
                commanded[j] = joint_update(commanded[j], out, omega_dt, lo, hi)
    return True

"""The body's part of a step (docs/model.md §1-§3): the joints driven by the unit outputs (1.5), the points
and the inertia (1.3, 1.4, 2.7-2.10: `body_prepare`), and the update of the multibody or the original's
simplified dynamics (2.1, 2.2, 2.6, 2.11 / 3.1-3.5: `body_advance`); the objective's push; the body placed
at the start."""

import numpy as np
from numba import njit

from .contact import ground_force
from .fused import fma
from .layout import M_BODY_GENES, M_HIP_ANGLE0, M_HIP_HEIGHT, M_HIP_SPLIT, M_HIP_X0, M_KNEE_ANGLE0, M_L1, M_L2, M_THETA1
from .records import MAX_SPIN, PI, QUARTER_PI, Between, BodyState
from .trig import sincos, sincos_kernel


@njit(cache=True, inline="always")
def joint_update(angle, output, omega_dt, low, high):
    """New joint angle under speed omega*clip(output, -1, 1), clamped to [low, high]."""
    if output > 1.0:
        output = 1.0
    elif output < -1.0:
        output = -1.0
    new = fma(omega_dt, output, angle)  # eq. 1.5 over one step: angle + omega_max dt clip(o)
    if new < low:
        new = low
    elif new > high:
        new = high
    return new


@njit(cache=True, inline="always")
def driven_joint(b, angle, output, joint_range):
    """`joint_update` within joint_range = (low, high): (new angle, its rate in rad/s)."""
    new = joint_update(angle, output, b.omega_dt, joint_range[0], joint_range[1])
    return new, (new - angle) * b.inv_dt


@njit(cache=True, inline="always")
def leg_points(l1, l2, theta1, hip, knee):
    """Knee and foot relative to the hip, with the leg's (sin, cos) of thigh and shank."""
    phi = theta1 + hip - PI          # eq. 1.1
    psi = phi - knee                 # eq. 1.2
    s_t, c_t = sincos(phi)
    s_s, c_s = sincos(psi)
    # eq. 1.3: K = l1 e(phi), F = K + l2 e(psi), e(a) = (sin a, -cos a)
    knee_x, knee_y = l1 * s_t, -l1 * c_t
    return knee_x, knee_y, fma(l2, s_s, knee_x), fma(-l2, c_s, knee_y), s_t, c_t, s_s, c_s


@njit(cache=True, inline="always")
def com_offset(w_thigh, w_shank, knee_r, knee_l, foot_r, foot_l):
    """One coordinate of C relative to the hip (or of its velocity) from the knees' and feet's."""
    # eq. 1.4: c = [m1 (K_R + K_L) + m2 (K_R + F_R + K_L + F_L)] / (2M) = w_thigh (...) + w_shank (...)
    return fma(w_thigh, knee_r + knee_l, w_shank * (knee_r + foot_r + knee_l + foot_l))


@njit(cache=True, inline="always")
def ground_torque(com_x, com_y, x_r, y_r, x_l, y_l, force_rx, force_ry, force_lx, force_ly):
    """Torque of the two ground forces about C (N m)."""
    # eq. 2.2: (F_R - C) x f_R + (F_L - C) x f_L, (a x b) = a_x b_y - a_y b_x
    return fma(x_r - com_x, force_ry, -(y_r - com_y) * force_rx) + fma(x_l - com_x, force_ly,
                                                                     -(y_l - com_y) * force_lx)


@njit(cache=True, inline="always")
def body_prepare(b, multibody, held, st, out_hr, out_hl, out_kr, out_kl):
    """First half of a body step (docs/model.md §2 step 1 / §3 step 1): the joints driven by the
    unit outputs (eq. 1.5), then the body's points (1.3, 1.4), I_C and h (2.7, 2.8), the hip and
    the feet's velocities (2.9, 2.10).

    st: the `BodyState`; multibody: b.multibody, a separate argument so that a kernel can pass a
    constant. Returns the state with the new joints, points, hip and C, and the `Between` record.
    """
    theta1, hip_r, hip_l, knee_r, knee_l = st.theta1, st.hip_r, st.hip_l, st.knee_r, st.knee_l
    hip_x, hip_y, com_x, com_y = st.hip_x, st.hip_y, st.com_x, st.com_y
    mom_x, mom_y, ang, vel_x, vel_y = st.mom_x, st.mom_y, st.ang, st.vel_x, st.vel_y
    hip_r, rate_hr = driven_joint(b, hip_r, out_hr, b.hip_range)
    hip_l, rate_hl = driven_joint(b, hip_l, out_hl, b.hip_range)
    knee_r, rate_kr = driven_joint(b, knee_r, out_kr, b.knee_range)
    knee_l, rate_kl = driven_joint(b, knee_l, out_kl, b.knee_range)

    # points relative to the hip at the new joint angles and the current theta1
    l1, l2 = b.l1, b.l2
    knee_rx, knee_ry, foot_rx, foot_ry, s_tr, c_tr, s_sr, c_sr = leg_points(l1, l2, theta1, hip_r, knee_r)
    knee_lx, knee_ly, foot_lx, foot_ly, s_tl, c_tl, s_sl, c_sl = leg_points(l1, l2, theta1, hip_l, knee_l)
    w_thigh, w_shank = b.w_thigh, b.w_shank
    com_rx = com_offset(w_thigh, w_shank, knee_rx, knee_lx, foot_rx, foot_lx)
    com_ry = com_offset(w_thigh, w_shank, knee_ry, knee_ly, foot_ry, foot_ly)

    # joint-driven velocities relative to the hip (theta1 frozen): thigh omega_t = hip rate, shank
    # omega_s = hip rate - knee rate; dK/dt|0 = l1 omega_t e'(phi), dF/dt|0 = dK/dt|0 + l2 omega_s e'(psi),
    # e'(a) = (cos a, sin a)
    w_tr, w_tl = rate_hr, rate_hl
    w_sr, w_sl = rate_hr - rate_kr, rate_hl - rate_kl
    l1_w_tr, l1_w_tl = l1 * w_tr, l1 * w_tl
    kd_rx, kd_ry = l1_w_tr * c_tr, l1_w_tr * s_tr
    kd_lx, kd_ly = l1_w_tl * c_tl, l1_w_tl * s_tl
    l2_w_sr, l2_w_sl = l2 * w_sr, l2 * w_sl
    fd_rx, fd_ry = fma(l2_w_sr, c_sr, kd_rx), fma(l2_w_sr, s_sr, kd_ry)
    fd_lx, fd_ly = fma(l2_w_sl, c_sl, kd_lx), fma(l2_w_sl, s_sl, kd_ly)

    h = 0.0
    inv_inertia = 0.0
    if multibody:
        cd_x = com_offset(w_thigh, w_shank, kd_rx, kd_lx, fd_rx, fd_lx)
        cd_y = com_offset(w_thigh, w_shank, kd_ry, kd_ly, fd_ry, fd_ly)
        # cos(theta_knee) = cos(phi - psi) = cos phi cos psi + sin phi sin psi
        cos_kr = fma(c_tr, c_sr, s_tr * s_sr)
        cos_kl = fma(c_tl, c_sl, s_tl * s_sl)
        # eq. 2.7: I_C = inertia_rods + m2 l1 l2 (cos theta_knee,R + cos theta_knee,L) - M |c|^2
        inertia_c = fma(-b.mass, fma(com_rx, com_rx, com_ry * com_ry),
                        fma(b.leg_cross, cos_kr + cos_kl, b.inertia_rods))
        inv_inertia = 1.0 / inertia_c
        # eq. 2.8: h = thigh_rate (omega_tR + omega_tL) + shank_rate (omega_sR + omega_sL)
        #            + (m2 l1 l2 / 2) [cos theta_knee,R (omega_tR + omega_sR) + cos theta_knee,L (...)]
        #            - M (c_x dc_y/dt - c_y dc_x/dt)
        h = fma(b.thigh_rate, w_tr + w_tl, b.shank_rate * (w_sr + w_sl)) \
            + fma(0.5 * b.leg_cross, fma(cos_kr, w_tr + w_sr, cos_kl * (w_tl + w_sl)),
                  -b.mass * fma(com_rx, cd_y, -com_ry * cd_x))
        if held:
            com_x = hip_x + com_rx
            com_y = hip_y + com_ry
            theta1_rate = 0.0
            hv_x = hv_y = 0.0
        else:
            hip_x = com_x - com_rx
            hip_y = com_y - com_ry
            theta1_rate = (ang - h) * inv_inertia  # eq. 2.6: (L - h) / I_C
            # eq. 2.9: dH/dt = P/M - (dc/dt|0 + theta1' z x c), z x (x, y) = (-y, x)
            hv_x = fma(mom_x, b.inv_mass, -fma(-theta1_rate, com_ry, cd_x))
            hv_y = fma(mom_y, b.inv_mass, -fma(theta1_rate, com_rx, cd_y))
        # eq. 2.10: v_F = dH/dt + theta1' z x r_F + dr_F/dt|0
        vr_x = fma(-theta1_rate, foot_ry, hv_x) + fd_rx
        vr_y = fma(theta1_rate, foot_rx, hv_y) + fd_ry
        vl_x = fma(-theta1_rate, foot_ly, hv_x) + fd_lx
        vl_y = fma(theta1_rate, foot_lx, hv_y) + fd_ly
    else:
        com_x = hip_x + com_rx
        com_y = hip_y + com_ry
        # the rigid body's velocity at the foot: v + omega z x r_F + dr_F/dt|0
        vr_x = fma(-ang, foot_ry, vel_x) + fd_rx
        vr_y = fma(ang, foot_rx, vel_y) + fd_ry
        vl_x = fma(-ang, foot_ly, vel_x) + fd_lx
        vl_y = fma(ang, foot_lx, vel_y) + fd_ly
    new = BodyState(theta1, hip_r, hip_l, knee_r, knee_l, hip_x, hip_y, com_x, com_y, mom_x, mom_y, ang, vel_x, vel_y,
                    st.contact_r, st.contact_l, st.anchor_rx, st.anchor_ry, st.anchor_lx, st.anchor_ly,
                    knee_rx, knee_ry, knee_lx, knee_ly, foot_rx, foot_ry, foot_lx, foot_ly, st.slip)
    between = Between(com_rx, com_ry, h, inv_inertia, vr_x, vr_y, vl_x, vl_y,
                      hip_x + foot_rx, hip_y + foot_ry, hip_x + foot_lx, hip_y + foot_ly)
    return new, between


@njit(cache=True, inline="always")
def rotate(cos_d, sin_d, x, y):
    """(x, y) rotated by the angle with this cosine and sine."""
    # (cos d x - sin d y, sin d x + cos d y)
    return fma(cos_d, x, -sin_d * y), fma(sin_d, x, cos_d * y)


@njit(cache=True, inline="always")
def body_advance(b, multibody, held, st, between, ground_r, ground_l, crossing):
    """Second half of a body step: contacts and ground forces on the feet (docs/model.md §4,
    eqs. 4.2-4.4), then the body's update — multibody: eqs. 2.1, 2.2, 2.6 in the order of (2.11);
    simplified: eqs. 3.1-3.5. ground_r, ground_l: p(x) under each foot (m); crossing: the touchdown's
    anchor by eq. 4.1b, else 4.1a (b.ground[7]; the lanes pass it as a constant, so that the loop of the
    first step's rule carries none of the crossing's arithmetic). Returns the new `BodyState` (the knees
    and feet relative to the hip rotated with Link 1)."""
    contact_r, contact_l = st.contact_r, st.contact_l
    anchor_rx, anchor_ry, anchor_lx, anchor_ly = st.anchor_rx, st.anchor_ry, st.anchor_lx, st.anchor_ly
    x_r, y_r, x_l, y_l = between.x_r, between.y_r, between.x_l, between.y_l
    vr_x, vr_y, vl_x, vl_y = between.vr_x, between.vr_y, between.vl_x, between.vl_y
    hip_x, hip_y, com_x, com_y = st.hip_x, st.hip_y, st.com_x, st.com_y
    mom_x, mom_y, ang, vel_x, vel_y, theta1 = st.mom_x, st.mom_y, st.ang, st.vel_x, st.vel_y, st.theta1
    h, inv_inertia = between.h, between.inv_inertia
    com_rx, com_ry = between.com_rx, between.com_ry
    knee_rx, knee_ry, knee_lx, knee_ly = st.knee_rx, st.knee_ry, st.knee_lx, st.knee_ly
    foot_rx, foot_ry, foot_lx, foot_ly = st.foot_rx, st.foot_ry, st.foot_lx, st.foot_ly
    dt = b.dt
    kx, inv_kx, ky, bx, by, mu, clip, _ = b.ground
    contact_r, anchor_rx, anchor_ry, force_rx, force_ry, slide_r = ground_force(
        contact_r, anchor_rx, anchor_ry, x_r, y_r, vr_x, vr_y, ground_r, kx, inv_kx, ky, bx, by, mu, clip,
        crossing, dt)
    contact_l, anchor_lx, anchor_ly, force_lx, force_ly, slide_l = ground_force(
        contact_l, anchor_lx, anchor_ly, x_l, y_l, vl_x, vl_y, ground_l, kx, inv_kx, ky, bx, by, mu, clip,
        crossing, dt)
    if multibody:
        if not held:
            # symplectic Euler in the order of (2.11):
            # eq. 2.1: P += dt (F_R + F_L - M g y)
            mom_x = fma(force_rx + force_lx, dt, mom_x)
            mom_y = fma(fma(-b.mass, b.grav, force_ry + force_ly), dt, mom_y)
            # eq. 2.2: L += dt [(F_R - C) x f_R + (F_L - C) x f_L], about the current C
            ang = fma(ground_torque(com_x, com_y, x_r, y_r, x_l, y_l, force_rx, force_ry, force_lx, force_ly),
                      dt, ang)
            # C += dt P / M (the new P)
            com_x = fma(mom_x * b.inv_mass, dt, com_x)
            com_y = fma(mom_y * b.inv_mass, dt, com_y)
            delta = (ang - h) * inv_inertia * dt  # eq. 2.6 with the new L: dt (L - h) / I_C
            # the hip and the relative points after the rotation by delta; beyond MAX_SPIN (1571 rad/s),
            # or pi/4 in one step, the state has diverged: theta1 becomes NaN
            theta1 = theta1 + delta if abs(delta) <= min(QUARTER_PI, MAX_SPIN * dt) else np.nan
            sin_d, cos_d = sincos_kernel(delta)
            com_rx, com_ry = rotate(cos_d, sin_d, com_rx, com_ry)
            knee_rx, knee_ry = rotate(cos_d, sin_d, knee_rx, knee_ry)
            knee_lx, knee_ly = rotate(cos_d, sin_d, knee_lx, knee_ly)
            foot_rx, foot_ry = rotate(cos_d, sin_d, foot_rx, foot_ry)
            foot_lx, foot_ly = rotate(cos_d, sin_d, foot_lx, foot_ly)
            hip_x = com_x - com_rx
            hip_y = com_y - com_ry
    else:
        # the original's rigid-body update (docs/model.md §3), in its order
        if contact_r or contact_l:
            if contact_r:
                dx, dy = com_x - anchor_rx, com_y - anchor_ry
            else:
                dx, dy = com_x - anchor_lx, com_y - anchor_ly
            torque = ground_torque(com_x, com_y, x_r, y_r, x_l, y_l, force_rx, force_ry, force_lx, force_ly)
            ang = fma(torque / (b.mass * fma(dx, dx, dy * dy)), dt, ang)  # eq. 3.1: omega += dt tau / (M |C - A|^2)
        theta1 = fma(ang, dt, theta1)  # eq. 3.2
        if not held:
            hip_x = fma(vel_x, dt, hip_x)  # eq. 3.3: H += dt v (the old v)
            hip_y = fma(vel_y, dt, hip_y)
        # eq. 3.4: v += dt ((F_R + F_L) / M - g y)
        vel_x = fma((force_rx + force_lx) * b.inv_mass, dt, vel_x)
        vel_y = fma(fma(force_ry + force_ly, b.inv_mass, -b.grav), dt, vel_y)
        # eq. 3.5: damping exp(-damping dt)
        vel_x *= b.damp
        vel_y *= b.damp
        ang *= b.damp
        mom_x = b.mass * vel_x
        mom_y = b.mass * vel_y
    return BodyState(theta1, st.hip_r, st.hip_l, st.knee_r, st.knee_l, hip_x, hip_y, com_x, com_y,
                     mom_x, mom_y, ang, vel_x, vel_y, contact_r, contact_l, anchor_rx, anchor_ry, anchor_lx, anchor_ly,
                     knee_rx, knee_ry, knee_lx, knee_ly, foot_rx, foot_ry, foot_lx, foot_ly,
                     st.slip + (slide_r + slide_l))


@njit(cache=True, inline="always")
def pushed_body(b, multibody, st, steps_done):
    """The objective's push (b.push) if it lands now, after `steps_done` body steps (`impulse_applied`).
    A train's later pushes are `train_pushed`'s."""
    if steps_done != b.push[0]:
        return st
    return impulse_applied(b, multibody, st, b.push[1])


@njit(cache=True, inline="always")
def train_pushed(b, multibody, st, steps_done):
    """A train's later pushes (objective.push_count > 1; its first is `pushed_body`'s): push k = 1 .. count - 1
    lands k * interval steps after the first, with impulse (-1)^k J. Kept apart from `pushed_body` and called
    only where a train is configured: its integer arithmetic in the lanes' body loop made walkers without
    any push 2-5 % slower (benchmarks/kernel_ab.py)."""
    first, impulse, interval, count = b.push
    after = steps_done - first
    if after <= 0:
        return st
    k = after // interval
    if k >= count or after != k * interval:
        return st
    return impulse_applied(b, multibody, st, -impulse if k % 2 == 1 else impulse)


@njit(cache=True, inline="always")
def impulse_applied(b, multibody, st, impulse):
    """A horizontal impulse J (N s) at the hip: multibody, P_x += J and, about C, L += (H - C) x (J, 0) =
    -(y_H - y_C) J; simplified, v_x += J / M (its momentum row follows)."""
    mom_x, ang, vel_x = st.mom_x, st.ang, st.vel_x
    if multibody:
        mom_x = mom_x + impulse
        ang = ang - (st.hip_y - st.com_y) * impulse
    else:
        vel_x = vel_x + impulse * b.inv_mass
        mom_x = b.mass * vel_x
    return BodyState(
        st.theta1, st.hip_r, st.hip_l, st.knee_r, st.knee_l, st.hip_x, st.hip_y, st.com_x, st.com_y,
        mom_x, st.mom_y, ang, vel_x, st.vel_y, st.contact_r, st.contact_l,
        st.anchor_rx, st.anchor_ry, st.anchor_lx, st.anchor_ly, st.knee_rx, st.knee_ry, st.knee_lx, st.knee_ly,
        st.foot_rx, st.foot_ry, st.foot_lx, st.foot_ly, st.slip)


@njit(cache=True, inline="always")
def placed_body(model, b, ground_start):
    """The body at placing (docs/model.md §7) as a `BodyState`: theta1, the hips at start.hip_angle
    ± start.hip_split / 2 (right ahead; 0: both legs alike), the hip at start.hip_height above
    ground_start = p(x_hip), at rest, no contact."""
    theta1 = model[M_THETA1]
    hip_r = model[M_HIP_ANGLE0] + 0.5 * model[M_HIP_SPLIT]
    hip_l = model[M_HIP_ANGLE0] - 0.5 * model[M_HIP_SPLIT]
    knee = model[M_KNEE_ANGLE0]
    hip_x = model[M_HIP_X0]
    hip_y = ground_start + model[M_HIP_HEIGHT]
    if model[M_BODY_GENES] != 0.0:  # every body placed with the [body] leg's gap under its feet
        hip_y = ground_start + (model[M_HIP_HEIGHT] + ((b.l1 + b.l2) - (model[M_L1] + model[M_L2])))
    knee_rx, knee_ry, foot_rx, foot_ry, _, _, _, _ = leg_points(b.l1, b.l2, theta1, hip_r, knee)
    knee_lx, knee_ly, foot_lx, foot_ly, _, _, _, _ = leg_points(b.l1, b.l2, theta1, hip_l, knee)
    com_x = hip_x + com_offset(b.w_thigh, b.w_shank, knee_rx, knee_lx, foot_rx, foot_lx)   # eq. 1.4
    com_y = hip_y + com_offset(b.w_thigh, b.w_shank, knee_ry, knee_ly, foot_ry, foot_ly)
    return BodyState(theta1, hip_r, hip_l, knee, knee, hip_x, hip_y, com_x, com_y, 0.0, 0.0, 0.0, 0.0, 0.0,
                     False, False, 0.0, 0.0, 0.0, 0.0, knee_rx, knee_ry, knee_lx, knee_ly, foot_rx, foot_ry, foot_lx,
                     foot_ly, 0.0)

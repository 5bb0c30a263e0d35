"""The ground's force on a foot (docs/model.md §4): the anchor a touchdown fixes (eq. 4.1a or 4.1b), the
spring-damper at the contact's anchor (eqs. 4.2, 4.3) and Coulomb friction sliding the anchor (4.4)."""

import numpy as np
from numba import njit

from .fused import fma


@njit(cache=True, inline="always")
def touchdown_anchor(x, y, vx, vy, ground_y, crossing, dt):
    """The anchor (m) a touchdown fixes for a foot at (x, y) moving at (vx, vy) (m/s), the ground at
    ground_y under it, in a step of dt (s). first-step (eq. 4.1a): the foot's own position, so that the
    spring's rest lies up to one step's fall below the ground. crossing (eq. 4.1b): where the foot's path
    within the step, (x - vx s, y - vy s) for s in [0, dt] back in time, crossed the ground, at
    s = (ground_y - y) / (-vy); a foot that did not come down (vy >= 0) crossed it where it is, one that was
    already below the ground at the step's start (the ground rose under it) at the step's start."""
    if not crossing:
        return x, y
    depth = ground_y - y
    back = 0.0
    if vy < 0.0:
        back = depth / -vy if depth < -vy * dt else dt
    return fma(-vx, back, x), ground_y  # eq. 4.1b: A = (x_F - back dx_F/dt, p(x_F))


@njit(cache=True, inline="always")
def ground_force(contact, anchor_x, anchor_y, x, y, vx, vy, ground_y, kx, inv_kx, ky, bx, by, mu, clip, crossing, dt):
    """Contact update and ground force on one foot (docs/model.md §4).

    Returns (contact, anchor_x, anchor_y, force_x, force_y, slide); forces in newtons, slide the
    distance (m) the anchor slid under friction in this step. crossing: the touchdown's anchor by eq. 4.1b
    (else 4.1a, `touchdown_anchor`); dt the body step (s).
    inv_kx = 1 / kx (a multiplication is cheaper than a division in the vectorised step).
    """
    if contact:
        if y > ground_y:
            contact = False
    elif y <= ground_y:
        contact = True
        anchor_x, anchor_y = touchdown_anchor(x, y, vx, vy, ground_y, crossing, dt)
    if not contact:
        return False, anchor_x, anchor_y, 0.0, 0.0, 0.0
    force_x = fma(-kx, x - anchor_x, -bx * vx)  # eq. 4.2: -k_x (x_F - A_x) - b_x dx_F/dt
    force_y = fma(-ky, y - anchor_y, -by * vy)  # eq. 4.3: -k_y (y_F - A_y) - b_y dy_F/dt
    if clip and force_y < 0.0:
        force_y = 0.0
    if mu == np.inf:
        return True, anchor_x, anchor_y, force_x, force_y, 0.0
    limit = mu * force_y if force_y > 0.0 else 0.0
    if abs(force_x) > limit:
        # Coulomb: the anchor slides along x so that |F_x| = mu F_y
        force_x = limit if force_x > 0 else -limit
        if kx > 0.0:
            slid_from = anchor_x
            anchor_x = fma(fma(bx, vx, force_x), inv_kx, x)  # eq. 4.4: x_F + (F_x + b_x dx_F/dt) / k_x
            return True, anchor_x, anchor_y, force_x, force_y, abs(anchor_x - slid_from)
    return True, anchor_x, anchor_y, force_x, force_y, 0.0

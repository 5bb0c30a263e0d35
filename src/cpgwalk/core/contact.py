"""The ground's force on a foot (docs/model.md §4): the spring-damper at the contact's anchor (eqs. 4.2, 4.3)
and Coulomb friction sliding the anchor (4.4)."""

import numpy as np
from numba import njit

from .fused import fma


@njit(cache=True, inline="always")
def ground_force(contact, anchor_x, anchor_y, x, y, vx, vy, ground_y, kx, inv_kx, ky, bx, by, mu, clip):
    """Contact update and ground force on one foot (docs/model.md §4).

    Returns (contact, anchor_x, anchor_y, force_x, force_y, slide); forces in newtons, slide the
    distance (m) the anchor slid under friction in this step.
    inv_kx = 1 / kx (a multiplication is cheaper than a division in the vectorised step).
    """
    if contact:
        if y > ground_y:
            contact = False
    elif y <= ground_y:
        contact = True
        anchor_x = x
        anchor_y = y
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

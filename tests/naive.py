"""A plain NumPy implementation of one body step of each dynamics, written from docs/model.md.

Slow and obvious on purpose: the inertia about C and the angular momentum of the joint
motion are summed body by body (eqs. 2.4, 2.5), not taken from the closed forms the kernels
use (2.7, 2.8); sines and cosines are NumPy's; nothing is fused. The tests compare the
compiled step with this one on random states.

A state is a dict: theta1, hip (R, L), knee (R, L), H (hip point), C (centre of mass),
P (multibody: linear momentum; simplified: M v), L (multibody: angular momentum about C;
simplified: omega of Link 1), v (simplified: hip velocity), contact (R, L), anchor (2 x 2).
"""

from __future__ import annotations

import math

import numpy as np


def e(a: float) -> np.ndarray:
    """Unit vector at angle a from the downward vertical (docs/model.md §1)."""
    return np.array([math.sin(a), -math.cos(a)])


def de(a: float) -> np.ndarray:
    """d e(a) / da."""
    return np.array([math.cos(a), math.sin(a)])


def cross(a: np.ndarray, b: np.ndarray) -> float:
    return float(a[0] * b[1] - a[1] * b[0])


def _slope_line(x: float, te) -> float:
    """The slope and the ramps: the line x tan(slope) up to the first ramp_x, then piece by piece the
    height reached plus the run on each piece times its gradient tan(ramp_slope[j])."""
    if not te.ramp_x or x < te.ramp_x[0]:
        return x * math.tan(math.radians(te.slope))
    y = te.ramp_x[0] * math.tan(math.radians(te.slope))
    ends = (*te.ramp_x[1:], math.inf)
    for start, end, angle in zip(te.ramp_x, ends, te.ramp_slope, strict=True):
        y += (min(x, end) - start) * math.tan(math.radians(angle))
        if x < end:
            break
    return y


def ground(x: float, cfg) -> float:
    """p(x), eq. 4.1."""
    te = cfg.terrain
    y = _slope_line(x, te)
    for k, (a, b) in enumerate(zip(te.fourier_a, te.fourier_b, strict=True), start=1):
        arg = 2 * math.pi * k * x / te.wavelength
        y += a * math.cos(arg) + b * math.sin(arg)
    for sx, sh in zip(te.step_x, te.step_height, strict=True):
        y += sh if x >= sx else 0.0
    return y


def joints(state: dict, outputs: np.ndarray, cfg) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Eq. 1.5 over one step: new hip and knee angles (R, L) and their rates (rad/s)."""
    b, dt = cfg.body, cfg.evaluation.dt
    speed = b.omega_max * np.clip(outputs, -1.0, 1.0)
    old = np.array([*state["hip"], *state["knee"]])
    lo = np.array([b.hip_range[0]] * 2 + [b.knee_range[0]] * 2)
    hi = np.array([b.hip_range[1]] * 2 + [b.knee_range[1]] * 2)
    new = np.clip(old + speed * dt, lo, hi)
    rate = (new - old) / dt
    return new[:2], new[2:], rate[:2], rate[2:]


def bodies(theta1: float, hip: np.ndarray, knee: np.ndarray, hip_rate: np.ndarray, knee_rate: np.ndarray, cfg):
    """The five links relative to the hip with theta1 frozen: centres r_k, joint-driven centre
    velocities, masses, own inertias, joint-driven angular speeds; plus knees and feet (R, L)
    and the feet's joint-driven velocities."""
    b = cfg.body
    r = [np.zeros(2)]
    rd = [np.zeros(2)]
    m = [b.m]
    inertia = [b.link1_inertia]  # Link 1: a point mass at H unless body.link1_inertia is set
    omega = [0.0]
    knees, feet, feet_d = [], [], []
    for s in range(2):
        phi = theta1 + hip[s] - math.pi                    # 1.1
        psi = phi - knee[s]                                # 1.2
        w_t = hip_rate[s]
        w_s = hip_rate[s] - knee_rate[s]
        k = b.l1 * e(phi)                                  # 1.3
        f = k + b.l2 * e(psi)
        kd = b.l1 * w_t * de(phi)
        fd = kd + b.l2 * w_s * de(psi)
        r += [k / 2, (k + f) / 2]
        rd += [kd / 2, (kd + fd) / 2]
        m += [b.m1, b.m2]
        inertia += [b.m1 * b.l1 ** 2 / 12, b.m2 * b.l2 ** 2 / 12]
        omega += [w_t, w_s]
        knees.append(k)
        feet.append(f)
        feet_d.append(fd)
    return (np.array(r), np.array(rd), np.array(m), np.array(inertia), np.array(omega), np.array(knees),
            np.array(feet), np.array(feet_d))


def contact_force(contact: bool, anchor: np.ndarray, pos: np.ndarray, vel: np.ndarray, cfg):
    """§4: new contact flag and anchor, the ground force (eqs. 4.2-4.4), and how far the anchor slid."""
    g = cfg.ground
    p = ground(pos[0], cfg)
    anchor = anchor.copy()
    if contact and pos[1] > p:
        contact = False
    elif not contact and pos[1] <= p:
        contact = True
        anchor = pos.copy()
        if g.touchdown == "crossing" and vel[1] < 0:
            # eq. 4.1b: back along the straight path x - v s to where y - vy s reached the ground, at most dt
            back = min((p - pos[1]) / -vel[1], cfg.evaluation.dt)
            anchor = np.array([pos[0] - vel[0] * back, p])
        elif g.touchdown == "crossing":
            anchor = np.array([pos[0], p])
    if not contact:
        return False, anchor, np.zeros(2), 0.0
    fx = -g.k_x * (pos[0] - anchor[0]) - g.b_x * vel[0]
    fy = -g.k_y * (pos[1] - anchor[1]) - g.b_y * vel[1]
    if g.clip_normal:
        fy = max(fy, 0.0)
    slide = 0.0
    if math.isfinite(g.mu):
        limit = g.mu * max(fy, 0.0)
        if abs(fx) > limit:
            fx = math.copysign(limit, fx)
            if g.k_x > 0:
                new_x = pos[0] + (fx + g.b_x * vel[0]) / g.k_x
                slide = abs(new_x - anchor[0])
                anchor[0] = new_x
    return True, anchor, np.array([fx, fy]), slide


def both_feet(state: dict, foot_pos: np.ndarray, foot_vel: list, cfg):
    """`contact_force` for both feet: contacts, anchors (2 x 2), forces (2 x 2) and the slip of the step."""
    contact = list(state["contact"])
    anchor = np.array(state["anchor"], dtype=float)
    force = np.zeros((2, 2))
    slip = 0.0
    for s in range(2):
        contact[s], anchor[s], force[s], slide = contact_force(contact[s], anchor[s], foot_pos[s], foot_vel[s], cfg)
        slip += slide
    return contact, anchor, force, slip


def multibody_step(state: dict, outputs: np.ndarray, cfg) -> dict:
    """One step of docs/model.md §2 (not held), in the order of (2.11)."""
    b, dt = cfg.body, cfg.evaluation.dt
    hip, knee, hip_rate, knee_rate = joints(state, outputs, cfg)
    theta1 = state["theta1"]
    r, rd, m, inertia, omega, knees, feet, feet_d = bodies(theta1, hip, knee, hip_rate, knee_rate, cfg)
    M = m.sum()
    c = (m[:, None] * r).sum(0) / M                                              # 1.4
    cd = (m[:, None] * rd).sum(0) / M
    d = r - c
    dd = rd - cd
    I_C = float((m * (d ** 2).sum(1)).sum() + inertia.sum())                    # 2.4
    h = float(sum(mk * cross(dk, ddk) for mk, dk, ddk in zip(m, d, dd, strict=True)) + (inertia * omega).sum())  # 2.5
    C = np.array(state["C"], dtype=float)
    P = np.array(state["P"], dtype=float)
    L = float(state["L"])
    H = C - c
    theta1_rate = (L - h) / I_C                                                  # 2.6
    hip_vel = P / M - (cd + theta1_rate * np.array([-c[1], c[0]]))               # 2.9
    foot_pos = H + feet
    # 2.10: v_F = dH/dt + theta1' z x r_F + dr_F/dt|0
    contact, anchor, force, slip = both_feet(state, foot_pos, [hip_vel + theta1_rate * np.array([-f[1], f[0]]) + fd
                                                               for f, fd in zip(feet, feet_d, strict=True)], cfg)
    torque = sum(cross(foot_pos[s] - C, force[s]) for s in range(2))             # 2.2 (old C)
    P = P + dt * (force.sum(0) - np.array([0.0, M * b.g]))                       # 2.1
    L = L + dt * torque
    C = C + dt * P / M
    theta1 = theta1 + dt * (L - h) / I_C                                         # 2.6 with the new L
    r_new, *_ = bodies(theta1, hip, knee, hip_rate, knee_rate, cfg)
    c_new = (m[:, None] * r_new).sum(0) / M
    return {"theta1": theta1, "hip": hip, "knee": knee, "H": C - c_new, "C": C, "P": P, "L": L,
            "contact": tuple(contact), "anchor": anchor, "slip": slip}


def simplified_step(state: dict, outputs: np.ndarray, cfg) -> dict:
    """One step of docs/model.md §3 (not held), eqs. 3.1-3.5."""
    b, dt = cfg.body, cfg.evaluation.dt
    hip, knee, hip_rate, knee_rate = joints(state, outputs, cfg)
    theta1 = state["theta1"]
    omega_l1 = float(state["L"])
    v_hip = np.array(state["v"], dtype=float)
    r, _rd, m, _i, _o, knees, feet, feet_d = bodies(theta1, hip, knee, hip_rate, knee_rate, cfg)
    M = m.sum()
    H = np.array(state["H"], dtype=float)
    C = H + (m[:, None] * r).sum(0) / M
    foot_pos = H + feet
    # the rigid body's velocity at the foot: v + omega z x r, plus the joint motion
    contact, anchor, force, slip = both_feet(state, foot_pos, [v_hip + omega_l1 * np.array([-f[1], f[0]]) + fd
                                                               for f, fd in zip(feet, feet_d, strict=True)], cfg)
    if contact[0] or contact[1]:
        a = anchor[0] if contact[0] else anchor[1]
        torque = sum(cross(foot_pos[s] - C, force[s]) for s in range(2))
        omega_l1 += dt * torque / (M * float(((C - a) ** 2).sum()))             # 3.1
    theta1 += dt * omega_l1                                                      # 3.2
    H = H + dt * v_hip                                                           # 3.3 (old v)
    v_hip = v_hip + dt * (force.sum(0) / M - np.array([0.0, b.g]))               # 3.4
    damp = math.exp(-b.damping * dt)                                             # 3.5
    v_hip = v_hip * damp
    omega_l1 *= damp
    return {"theta1": theta1, "hip": hip, "knee": knee, "H": H, "C": C, "P": M * v_hip, "L": omega_l1,
            "v": v_hip, "contact": tuple(contact), "anchor": anchor, "slip": slip}


def cpg_warmup(params: np.ndarray, cfg, steps: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The CPG alone (no feedback) for `steps` explicit Euler steps from cpg.u_initial, written from
    docs/model.md §5 with plain NumPy: tau du/dt = u0 - u + sum_j W_ij y_j - beta v (5.1),
    tau' dv/dt = y - v (5.2), y = max(0, u) (5.3); knees' time constants x cpg.knee_tau_ratio. Returns
    (u, v, y) after the steps. params: the decoded parameter row (cpgwalk.spec.params order)."""
    from cpgwalk.config import NEURONS
    tau, tau_prime, beta, u0 = params[0], params[1], params[2], params[3]
    weights = {"w": params[4], **{f"w{i}": params[4 + i] for i in range(1, 9)}}
    W = np.zeros((8, 8))
    for to, frm, name in cfg.cpg.template:
        W[NEURONS.index(to), NEURONS.index(frm)] += weights[name]
    ratio = np.array([1.0] * 4 + [cfg.cpg.knee_tau_ratio] * 4)
    dt = cfg.evaluation.dt
    u = np.array(cfg.cpg.u_initial, dtype=float)
    v = np.zeros(8)
    y = np.maximum(u, 0.0)
    for _ in range(steps):
        du = (u0 - u + W @ y - beta * v) / (tau * ratio)
        dv = (y - v) / (tau_prime * ratio)
        u, v = u + dt * du, v + dt * dv
        y = np.maximum(u, 0.0)
    return u, v, y


def descriptors(data: dict, cfg, min_swing: float = 0.15) -> dict:
    """The six gait descriptors of docs/analysis.md ("Descriptors") from a trajectory recorded at every
    body step (row 0 the placed body, row k the state after step k), with plain NumPy from the table's
    definitions: hip height's mean over the steps after the hold, the largest |theta1|, the anchors'
    slide per metre (progress floored at 0.1 m), the alternating touchdowns (after >= min_swing s in the
    air, once the foot has landed, left before right within a step), the duty factor (stance, bounces
    merged, both feet's mean) and the speed."""
    dt = cfg.evaluation.dt
    n = len(data["t"]) - 1
    # row k is the state after the step that started at (k - 1) dt; docs/model.md §7 holds the steps that
    # start at step dt <= start.hold
    starts = (np.arange(n + 1) - 1) * dt
    after = starts > cfg.start.hold + 1e-12
    after[0] = False
    hip_above = data["hip_y"] - np.array([ground(x, cfg) for x in data["hip_x"]])
    progress = data["hip_x"][-1] - data["hip_x"][0]
    swing = int(round(min_swing / dt))
    contact = {side: data[f"contact_{side}"][1:] > 0.5 for side in ("left", "right")}
    down = {}
    stance = {}
    for side, c in contact.items():
        air = -np.inf  # before the foot has landed
        touched = np.zeros(n, dtype=bool)
        in_stance = c.copy()
        for k in range(n):
            if c[k]:
                if air >= swing:
                    touched[k] = True
                elif 0 <= air < swing:
                    in_stance[k - int(air):k] = True  # the bounce's steps in the air belong to the stance
                air = 0
            else:
                air = air + 1
        down[side], stance[side] = touched, in_stance
    last, count = None, 0
    for k in range(n):
        for side in ("left", "right"):
            if down[side][k] and side != last:
                count, last = count + 1, side
    return {"hip_height": float(hip_above[after].mean()) if after.any() else float("nan"),
            "tilt_max": float(np.abs(data["theta1"]).max()),
            "slip_per_m": float((data["slip"][-1] - data["slip"][0]) / max(progress, 0.1)),
            "touchdowns": float(count),
            "duty_factor": float(np.mean([stance[s].sum() / n for s in stance])),
            "speed": float(progress / (n * dt))}


def servo_reflex(theta1: float, hip: np.ndarray, knee: np.ndarray, contact: tuple, velocity: float, gains: dict,
                 cfg) -> np.ndarray:
    """Eqs. 5.15-5.17 written out: what the servo reflexes add to the four outputs (hip R, hip L, knee R, knee L)
    of a body with these joints, tilt, contacts and centre-of-mass velocity (m/s), the centre of mass from the
    five links (eq. 1.4 by its masses), the capture point's omega0 from the standing walker's centre of mass."""
    b = cfg.body
    r, _rd, m, _i, _o, _knees, feet, _fd = bodies(theta1, hip, knee, np.zeros(2), np.zeros(2), cfg)
    com = (m[:, None] * r).sum(0) / m.sum()
    standing = (b.m * (b.l1 + b.l2) + 2 * b.m1 * (b.l2 + b.l1 / 2) + 2 * b.m2 * (b.l2 / 2)) / m.sum()
    omega0 = math.sqrt(b.g / standing)
    offsets = np.zeros(4)
    for s, other in ((0, 1), (1, 0)):
        if contact[s]:  # 5.17: a stance hip turns Link 1 towards its target
            offsets[s] += gains["torso_gain"] * (theta1 - gains["torso_target"])
        if not contact[s] and contact[other]:  # leg s swings over the other's foot
            d = com[0] - feet[other][0]
            phi = theta1 + hip[s] - math.pi
            target = gains["swing_target"] + gains["swing_distance"] * d + gains["swing_velocity"] * velocity
            offsets[s] += gains["swing_gain"] * (target - phi)                       # 5.15
            error = d + velocity / omega0 - gains["step_nominal"]                     # 5.16
            beyond = math.copysign(max(abs(error) - gains["step_band"], 0.0), error)
            offsets[s] += gains["step_hip"] * beyond
            offsets[2 + s] -= gains["step_knee"] * abs(beyond)
    return offsets

"""The free body's checks shared by the physics and morphology tests: a configuration with no external
force, and the invariants a free body keeps (centre of mass, angular momentum), computed from the
recorded trajectory independently of the integrator."""

import numpy as np

from cpgwalk import load_config


def angle_of(vec):
    """Angle from the downward vertical, counter-clockwise: e(a) = (sin a, -cos a)."""
    return np.unwrap(np.arctan2(vec[:, 0], -vec[:, 1]))


def link_bodies(r, cfg):
    """Centres, masses, rod angles and inertias of the five links, from recorded point positions."""
    b = cfg.body
    hip = np.stack([r.hip_x, r.hip_y], axis=1)
    centres, masses, angles, inertias = [hip], [b.m], [], []
    for side in ("right", "left"):
        knee = np.stack([r.data[f"knee_{side}_x"], r.data[f"knee_{side}_y"]], axis=1)
        foot = np.stack([r.data[f"foot_{side}_x"], r.data[f"foot_{side}_y"]], axis=1)
        centres += [(hip + knee) / 2, (knee + foot) / 2]
        masses += [b.m1, b.m2]
        angles += [angle_of(knee - hip), angle_of(foot - knee)]
        inertias += [b.m1 * b.l1 ** 2 / 12, b.m2 * b.l2 ** 2 / 12]
    return centres, np.array(masses), angles, inertias


def free_config(**extra):
    # g = 0 and the ground far below: no external force at all
    over = {"body.g": 0.0, "start.hip_height": 100.0, "start.hold": 0.0, "evaluation.duration": 0.6,
            "start.theta1": 0.0}
    over.update(extra)
    return load_config(overrides=over)


def free_body_invariants(r, cfg):
    """(C, L, scale) from a recorded trajectory and the body `cfg` describes: the centre of mass of the
    five links (m), the angular momentum about it by central differences (kg m^2/s: the links' m d x v,
    their own I w, Link 1's inertia about the hip times theta1's rate) and the sum of the magnitudes
    of its terms (its scale)."""
    centres, masses, angles, inertias = link_bodies(r, cfg)
    com = sum(m * c for m, c in zip(masses, centres, strict=True)) / masses.sum()
    dt = cfg.evaluation.dt
    L = np.zeros(len(r.t))
    scale = np.zeros(len(r.t))
    for m, c in zip(masses, centres, strict=True):
        d = c - com
        v = np.gradient(c, dt, axis=0)
        L += m * (d[:, 0] * v[:, 1] - d[:, 1] * v[:, 0])
        scale += m * np.linalg.norm(d, axis=1) * np.linalg.norm(v, axis=1)
    for a, inertia in zip(angles + [r.theta1], inertias + [cfg.body.link1_inertia], strict=True):
        w = np.gradient(a, dt)
        L += inertia * w
        scale += inertia * np.abs(w)
    return com, L, scale

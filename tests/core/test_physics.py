"""Multibody dynamics (docs/model.md §2) against computations independent of the integrator."""

import numpy as np
import pytest
from free_body import free_body_invariants, free_config, link_bodies

from cpgwalk import load_config, networks, simulate


def test_free_body_keeps_centre_of_mass_and_zero_angular_momentum():
    cfg = free_config()
    r = simulate(networks.original_best(), cfg, record_every=1)
    com, L, scale = free_body_invariants(r, cfg)
    # C computed from the recorded points stays put
    assert np.abs(com - com[0]).max() < 1e-12
    inner = slice(2, -2)  # central differences only
    assert scale[inner].max() > 1e-4  # the legs really moved
    assert np.abs(r.theta1 - r.theta1[0]).max() > 1e-3  # and Link 1 counter-rotated
    assert np.abs(L[inner]).max() < 1e-6 * scale[inner].max()


def test_energy_is_conserved_with_frozen_joints_and_no_damping():
    # joints frozen (omega_max ~ 0), spring-only frictionless ground; dropped slightly tilted (it topples after ~0.5 s)
    cfg = load_config(overrides={
        "body.omega_max": 1e-12, "ground.b_x": 0.0, "ground.b_y": 0.0, "ground.k_x": 0.0,
        "ground.mu": float("inf"), "ground.clip_normal": False, "start.hold": 0.0,
        "start.theta1": 0.003, "evaluation.duration": 0.45})
    r = simulate(networks.original_best(), cfg, record_every=1)
    assert not r.fell
    centres, masses, angles, inertias = link_bodies(r, cfg)
    M = masses.sum()
    g = cfg.body.g
    com = sum(m * c for m, c in zip(masses, centres, strict=True)) / M
    dt = cfg.evaluation.dt
    kinetic = np.zeros(len(r.t))
    for m, c in zip(masses, centres, strict=True):
        v = np.gradient(c, dt, axis=0)
        kinetic += 0.5 * m * (v ** 2).sum(axis=1)
    for a, inertia in zip(angles, inertias, strict=True):
        kinetic += 0.5 * inertia * np.gradient(a, dt) ** 2
    energy = kinetic + M * g * com[:, 1]
    flight = (r.contact_right < 0.5) & (r.contact_left < 0.5)
    flight[:3] = flight[-3:] = False
    contacts = np.count_nonzero(np.diff(r.contact_right) > 0) + np.count_nonzero(np.diff(r.contact_left) > 0)
    assert contacts >= 4  # it bounced several times
    assert np.abs(r.theta1 - 0.003).max() > 1e-3  # and rotated
    e = energy[flight]
    # drift bound: 2e-4 of the total over 0.45 s of bouncing (symplectic Euler, dt = 1e-5)
    assert np.abs(e - e[0]).max() < 2e-4 * abs(e[0])


def test_mirror_symmetry():
    # starting the rhythm on the left instead of the right mirrors the whole gait
    base = {"evaluation.duration": 1.0, "start.theta1": 0.0}
    right = load_config(overrides=base)
    left = load_config(overrides={**base, "cpg.u_initial": [0, 0, 0.1, 0, 0, 0, 0, 0]})
    a = simulate(networks.original_best(), right, record_every=100)
    b = simulate(networks.original_best(), left, record_every=100)
    tol = 1e-9
    for x, y in [("hip_right", "hip_left"), ("knee_right", "knee_left"), ("foot_right_x", "foot_left_x"),
                 ("contact_right", "contact_left")]:
        np.testing.assert_allclose(a.data[x], b.data[y], atol=tol)
        np.testing.assert_allclose(a.data[y], b.data[x], atol=tol)
    np.testing.assert_allclose(a.hip_x, b.hip_x, atol=tol)
    np.testing.assert_allclose(a.theta1, b.theta1, atol=tol)


@pytest.mark.parametrize("preset", ["paper", "original"])
def test_non_finite_state_is_a_fall_not_a_crash(preset):
    from cpgwalk.cpg.genome import Network
    # strong mutual excitation: the CPG state overflows
    wild = Network(tau=0.005, tau_prime=0.5, beta=0.0, u0=5.0, w=5.0, weights=(2.0,) * 8, a1=0.0, a2=0.0)
    r = simulate(wild, load_config(preset=preset, overrides={"evaluation.duration": 3.0}))
    assert r.fell and r.fitness == -np.inf and r.t_fall < 3.0

"""The compiled body step against the plain NumPy step of tests/naive.py, on random states."""

import math

import naive
import numpy as np
import pytest
from numba import njit

from cpgwalk import load_config
from cpgwalk.core.step import BodyState, body_advance, body_constants, body_prepare
from cpgwalk.core.terrain import ground_height
from cpgwalk.evaluation.pack import model_arrays

# the state vector of the compiled wrapper
(S_THETA1, S_HIP_R, S_HIP_L, S_KNEE_R, S_KNEE_L, S_HIP_X, S_HIP_Y, S_COM_X, S_COM_Y, S_MOM_X, S_MOM_Y, S_ANG,
 S_VEL_X, S_VEL_Y, S_CONTACT_R, S_CONTACT_L, S_ANCHOR_RX, S_ANCHOR_RY, S_ANCHOR_LX, S_ANCHOR_LY) = range(20)


@njit
def compiled_step(model, ground, s, outputs):
    """One body step through the kernels' own stage functions, in `rollout.run_one`'s order (not held)."""
    b = body_constants(model)
    slope_tan, wavelength = model[30], model[31]
    st = BodyState(s[S_THETA1], s[S_HIP_R], s[S_HIP_L], s[S_KNEE_R], s[S_KNEE_L], s[S_HIP_X], s[S_HIP_Y],
                   s[S_COM_X], s[S_COM_Y], s[S_MOM_X], s[S_MOM_Y], s[S_ANG], s[S_VEL_X], s[S_VEL_Y],
                   s[S_CONTACT_R] != 0.0, s[S_CONTACT_L] != 0.0, s[S_ANCHOR_RX], s[S_ANCHOR_RY], s[S_ANCHOR_LX],
                   s[S_ANCHOR_LY], 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    st, between = body_prepare(b, b.multibody, False, st, outputs[0], outputs[1], outputs[2], outputs[3])
    ground_r = ground_height(between.x_r, slope_tan, wavelength, ground)
    ground_l = ground_height(between.x_l, slope_tan, wavelength, ground)
    st = body_advance(b, b.multibody, False, st, between, ground_r, ground_l, b.ground[7])
    return np.array([st.theta1, st.hip_r, st.hip_l, st.knee_r, st.knee_l, st.hip_x, st.hip_y, st.com_x, st.com_y,
                     st.mom_x, st.mom_y, st.ang, st.vel_x, st.vel_y, 1.0 if st.contact_r else 0.0,
                     1.0 if st.contact_l else 0.0, st.anchor_rx, st.anchor_ry, st.anchor_lx, st.anchor_ly, st.slip])


def _random_state(rng, cfg):
    """A random body near the ground: joints in range, Link 1 tilted, momenta, contacts with anchors
    near the feet (so touchdowns, lift-offs, sticking and sliding all occur)."""
    b = cfg.body
    theta1 = rng.uniform(-0.6, 0.6)
    hip = rng.uniform(*b.hip_range, size=2)
    knee = rng.uniform(*b.knee_range, size=2)
    r, _rd, m, _inertia, _omega, _knees, feet, _feet_d = naive.bodies(theta1, hip, knee, np.zeros(2), np.zeros(2),
                                                                         cfg)
    M = m.sum()
    hip_x = rng.uniform(-0.3, 0.3)
    lowest = min(f[1] for f in feet)
    # the hip placed so that the lowest foot is within +-5 mm of the ground
    hip_y = naive.ground(hip_x, cfg) - lowest + rng.uniform(-0.005, 0.005)
    state = {"theta1": theta1, "hip": hip, "knee": knee, "H": np.array([hip_x, hip_y])}
    state["C"] = state["H"] + (m[:, None] * r).sum(0) / M
    state["P"] = M * rng.normal(0, 0.2, size=2)
    state["L"] = rng.normal(0, 2e-3) if b.dynamics == "multibody" else rng.normal(0, 1.0)
    state["v"] = state["P"] / M
    contact, anchor = [], np.zeros((2, 2))
    for s in range(2):
        foot = state["H"] + feet[s]
        contact.append(bool(rng.random() < 0.6))
        anchor[s] = foot + rng.normal(0, [0.01, 0.001])
    state["contact"] = tuple(contact)
    state["anchor"] = anchor
    return state


def _vector(state):
    s = np.zeros(20)
    s[S_THETA1] = state["theta1"]
    s[S_HIP_R], s[S_HIP_L] = state["hip"]
    s[S_KNEE_R], s[S_KNEE_L] = state["knee"]
    s[S_HIP_X], s[S_HIP_Y] = state["H"]
    s[S_COM_X], s[S_COM_Y] = state["C"]
    s[S_MOM_X], s[S_MOM_Y] = state["P"]
    s[S_ANG] = state["L"]
    s[S_VEL_X], s[S_VEL_Y] = state["v"]
    s[S_CONTACT_R], s[S_CONTACT_L] = (1.0 if c else 0.0 for c in state["contact"])
    s[S_ANCHOR_RX], s[S_ANCHOR_RY] = state["anchor"][0]
    s[S_ANCHOR_LX], s[S_ANCHOR_LY] = state["anchor"][1]
    return s


CASES = {
    "paper": ({}, "paper"),
    "paper, rough slope": ({"terrain.slope": 3.0, "terrain.fourier_a": [0.004], "terrain.fourier_b": [-0.002],
                            "terrain.wavelength": 0.3}, "paper"),
    "paper, ramps": ({"terrain.slope": 1.0, "terrain.ramp_x": [-0.1, 0.15], "terrain.ramp_slope": [4.0, -3.0]},
                     "paper"),
    "paper, mu = 0.4": ({"ground.mu": 0.4}, "paper"),
    "paper, mu = inf": ({"ground.mu": math.inf}, "paper"),
    "paper, Link 1 inertia": ({"body.link1_inertia": 2e-3}, "paper"),
    "paper, another body": ({"body.m": 0.16, "body.m1": 0.018, "body.l1": 0.07, "body.m2": 0.035, "body.l2": 0.12,
                             "body.link1_inertia": 5e-4}, "paper"),
    "paper, touchdown at the first step": ({"ground.touchdown": "first-step"}, "paper"),
    "paper, rough slope, crossing": ({"terrain.slope": 3.0, "terrain.fourier_a": [0.004], "terrain.fourier_b": [0.0],
                                      "terrain.wavelength": 0.3,
                                      "ground.touchdown": "crossing"}, "paper"),
    "original": ({}, "original"),
    "original, crossing": ({"ground.touchdown": "crossing"}, "original"),
}


@pytest.mark.parametrize("case", list(CASES))
def test_compiled_step_matches_the_naive_step(case):
    overrides, preset = CASES[case]
    cfg = load_config(preset=preset, overrides=overrides)
    arrays = model_arrays(cfg)
    step = naive.multibody_step if cfg.body.dynamics == "multibody" else naive.simplified_step
    rng = np.random.default_rng(20261215)
    branches = {"touchdown": 0, "liftoff": 0, "slide": 0}
    worst = {}
    for _ in range(400):
        state = _random_state(rng, cfg)
        outputs = rng.uniform(-1.5, 1.5, size=4)
        want = step(state, outputs, cfg)
        got = compiled_step(*arrays.args(), _vector(state), outputs)
        for s, side in enumerate(("R", "L")):
            branches["touchdown"] += (not state["contact"][s]) and want["contact"][s]
            branches["liftoff"] += state["contact"][s] and not want["contact"][s]
            branches["slide"] += want["contact"][s] and state["contact"][s] and \
                abs(want["anchor"][s][0] - state["anchor"][s][0]) > 0
            assert bool(got[S_CONTACT_R + s]) == want["contact"][s], (case, side)
        compare = {
            "theta1": (got[S_THETA1], want["theta1"]),
            "joints": (got[[S_HIP_R, S_HIP_L, S_KNEE_R, S_KNEE_L]], np.r_[want["hip"], want["knee"]]),
            "hip": (got[[S_HIP_X, S_HIP_Y]], want["H"]),
            "com": (got[[S_COM_X, S_COM_Y]], want["C"]),
            "momentum": (got[[S_MOM_X, S_MOM_Y]], want["P"]),
            "angular": (got[S_ANG], want["L"]),
            "anchor": (got[[S_ANCHOR_RX, S_ANCHOR_RY, S_ANCHOR_LX, S_ANCHOR_LY]], want["anchor"].ravel()),
            "slip": (got[20], want["slip"]),
        }
        for name, (a, b) in compare.items():
            err = float(np.max(np.abs(np.asarray(a) - np.asarray(b)) / (1.0 + np.abs(np.asarray(b)))))
            worst[name] = max(worst.get(name, 0.0), err)
    # relative to max(1, |value|): rounding differences only (the closed forms, fma, incremental rotation)
    assert max(worst.values()) < 1e-11, worst
    # the random states really exercised the contact branches
    assert branches["touchdown"] > 10 and branches["liftoff"] > 10, branches
    if math.isfinite(cfg.ground.mu):
        assert branches["slide"] > 10, branches


def test_the_cpg_warm_up_matches_the_naive_matsuoka_network():
    from cpgwalk import networks
    from cpgwalk.evaluation.simulate import start_state
    cfg = load_config(overrides={"cpg.warmup": 0.5})
    for net in (networks.original_best(), networks.paper_table()):
        state = start_state(net, cfg)
        u, v, y = naive.cpg_warmup(net.to_params(), cfg, round(cfg.cpg.warmup / cfg.evaluation.dt))
        np.testing.assert_allclose(state.cpg[0], u, rtol=1e-9, atol=1e-12)
        np.testing.assert_allclose(state.cpg[1], v, rtol=1e-9, atol=1e-12)
        np.testing.assert_allclose(state.cpg[2], y, rtol=1e-9, atol=1e-12)
        assert np.ptp(u) > 0.01  # the network oscillates: the comparison is not of a resting state


@pytest.mark.parametrize("preset, network", [("original", "original-best"), ("paper", "original-best")])
def test_the_kernels_descriptors_match_the_naive_count_of_a_trajectory(preset, network):
    from cpgwalk import networks, simulate
    cfg = load_config(preset=preset, overrides={"evaluation.duration": 3.0})
    r = simulate(networks.by_name(network), cfg, record_every=1)
    naive_desc = naive.descriptors(r.data, cfg)
    assert r.descriptors["touchdowns"] == naive_desc["touchdowns"] > 0
    for name, value in naive_desc.items():
        assert r.descriptors[name] == pytest.approx(value, rel=1e-9, abs=1e-12), name

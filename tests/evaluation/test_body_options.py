"""The body and controller options of the robust-walking study: Link 1's inertia (body.link1_inertia)
and the tilt feedback a3 of the `tilt` gene layout (eq. 5.7). Off, the paper's results stay bit for bit;
on, the kernels agree with each other and with plain references."""

from __future__ import annotations

import numpy as np
import pytest
from kernels import assert_lanes_equal_scalar

from cpgwalk import evaluate, load_config
from cpgwalk.config import GENE_LAYOUTS
from cpgwalk.core.hostcpg import advance_sensed
from cpgwalk.cpg.genome import decode
from cpgwalk.errors import ConfigError

TILT = {"genome.layout": "tilt"}


def _tilt_genes(paper_genes: np.ndarray, a3_gene: float, on: bool) -> np.ndarray:
    extra = np.tile([a3_gene, 1.0 if on else 0.0], (paper_genes.shape[0], 1))
    return np.hstack([paper_genes, extra])


def test_tilt_layout_is_the_paper_layout_plus_a3():
    assert GENE_LAYOUTS["tilt"][:25] == GENE_LAYOUTS["paper"]
    assert [g.name for g in GENE_LAYOUTS["tilt"][25:]] == ["a3", "a3_on"]
    cfg = load_config(overrides=TILT)
    params = decode(_tilt_genes(np.full((1, 25), 0.5), 0.75, True), cfg)
    assert params[0, 15] == pytest.approx(-2.0 + 0.75 * 4.0)  # tilt_feedback_range [-2, 2]


def test_a3_switched_off_gives_the_paper_results_bit_for_bit():
    paper = load_config(overrides={"evaluation.duration": 2.0})
    tilt = load_config(overrides={**TILT, "evaluation.duration": 2.0})
    genes = np.random.default_rng(5).random((24, 25))
    a = evaluate(genes, paper, threads=2)
    b = evaluate(_tilt_genes(genes, 0.9, on=False), tilt, threads=2)
    assert np.array_equal(a.fitness, b.fitness) and np.array_equal(a.t_end, b.t_end)


def test_lane_kernel_equals_scalar_with_tilt_feedback_and_link1_inertia():
    cfg = load_config(overrides={**TILT, "evaluation.duration": 1.5, "body.link1_inertia": 2e-3})
    genes = np.random.default_rng(8).random((30, 27))
    genes[:, 26] = 1.0  # a3 on
    off = evaluate(np.hstack([genes[:, :26], np.zeros((30, 1))]), cfg, threads=2)
    assert not np.array_equal(evaluate(genes, cfg, threads=2).fitness, off.fitness)  # the tilt path changes gaits
    assert_lanes_equal_scalar(genes, cfg)


def test_tilt_feedback_drives_the_hips_as_eq_5_7_says():
    """The compiled CPG with held feedback against a plain NumPy Matsuoka integration."""
    cfg = load_config(overrides=TILT)
    rng = np.random.default_rng(4)
    genes = rng.random((1, 27))
    genes[0, 21:25] = 1.0
    genes[0, 26] = 1.0
    p = decode(genes, cfg)[0]
    tau, tau_p, beta, u0, w = p[0], p[1], p[2], p[3], p[4]
    a1, a2, a3 = p[13], p[14], p[15]
    from cpgwalk.cpg.genome import weight_matrices
    W = weight_matrices(p[None, :], cfg)[0]
    from cpgwalk.cpg.genome import template_weights
    conn_to, conn_from, conn_w = template_weights(p[None, :], cfg)
    theta1, hips, knees, t_r, t_l = 0.3, (np.pi + 0.2, np.pi - 0.1), (0.4, 0.1), 1.0, 0.0
    phi = [theta1 + h - np.pi for h in hips]
    psi = [phi[0] - knees[0], phi[1] - knees[1]]
    f_rh = a1 * (phi[1] - phi[0] + t_l) + a3 * theta1     # eq. 5.7
    f_lh = a1 * (phi[0] - phi[1] + t_r) + a3 * theta1
    f_rk, f_lk = a2 * t_l * psi[1], a2 * t_r * psi[0]     # eq. 5.6 (the other leg's shank)
    f = np.array([f_rh, -f_rh, f_lh, -f_lh, f_rk, -f_rk, f_lk, -f_lk])
    dt = cfg.evaluation.dt
    ratio = np.where(np.arange(8) < 4, 1.0, cfg.cpg.knee_tau_ratio)
    u = rng.normal(0, 0.5, 8)
    v = np.abs(rng.normal(0, 0.5, 8))
    y = np.maximum(u, 0)
    uu, vv, yy = u.copy(), v.copy(), y.copy()
    for _ in range(50):
        du = (u0 - uu + W @ yy - beta * vv + f) / (tau * ratio)
        dv = (-vv + yy) / (tau_p * ratio)
        uu, vv = uu + dt * du, vv + dt * dv
        yy = np.maximum(uu, 0)
    u2, v2, y2 = u.copy(), v.copy(), y.copy()
    ok = advance_sensed(u2, v2, y2, np.zeros(8), np.zeros(8), dt / (tau * ratio), dt / (tau_p * ratio), beta, u0,
                        a1, a2, a3, 0.0, 0.0, False, conn_to, conn_from, conn_w[0],
                        np.array([theta1, hips[0], hips[1], knees[0], knees[1], 0.0]), t_r, t_l, np.zeros(2), True,
                        np.zeros(0), np.zeros(4), 0.0, 50, np.zeros(8), False, 0.0, 0.0)
    assert ok
    np.testing.assert_allclose(u2, uu, rtol=1e-12, atol=1e-13)
    np.testing.assert_allclose(v2, vv, rtol=1e-12, atol=1e-13)
    assert w == pytest.approx(p[4])


def test_bad_option_values_are_one_line_errors():
    with pytest.raises(ConfigError, match="body.link1_inertia"):
        load_config(overrides={"body.link1_inertia": -1e-3})
    with pytest.raises(ConfigError, match="genome.tilt_feedback_range"):
        load_config(overrides={"genome.tilt_feedback_range": [1.0, -1.0]})
    with pytest.raises(ConfigError, match="start.hip_split"):
        load_config(overrides={"start.hip_split": 4.0})
    with pytest.raises(ConfigError, match="genome.layout"):
        load_config(overrides={"genome.layout": "tilted"})


def test_a_split_start_places_the_legs_apart_as_geometry_and_mujoco_say():
    import math

    import mujoco

    from cpgwalk import mujoco as cm
    from cpgwalk.core.bodyrun import body_start
    from cpgwalk.core.layout import BODY_FIELDS, N_STATE
    from cpgwalk.evaluation.pack import model_arrays
    cfg = load_config(overrides={"start.hip_split": 0.4})
    state = np.zeros(N_STATE)
    body_start(*model_arrays(cfg).args(), state)
    f = {name: state[i] for i, name in enumerate(BODY_FIELDS)}
    b, st = cfg.body, cfg.start
    assert (f["hip_r"], f["hip_l"]) == pytest.approx((math.pi + 0.2, math.pi - 0.2))
    for side, sign in (("r", 1), ("l", -1)):
        phi = st.theta1 + sign * 0.2  # eq. 1.1, straight knees
        assert f[f"foot_{side}x"] == pytest.approx((b.l1 + b.l2) * math.sin(phi), abs=1e-15)
        assert f[f"foot_{side}y"] == pytest.approx(-(b.l1 + b.l2) * math.cos(phi), abs=1e-15)
    # MuJoCo's kinematics of the exported start pose put the feet at the same points
    engine = cm.load(cfg)
    for side in ("r", "l"):
        pos = engine.data.site_xpos[mujoco.mj_name2id(engine.model, mujoco.mjtObj.mjOBJ_SITE, f"foot_{side}")]
        assert pos[0] == pytest.approx(f["hip_x"] + f[f"foot_{side}x"], abs=1e-12)
        assert pos[2] == pytest.approx(f["hip_y"] + f[f"foot_{side}y"], abs=1e-12)


def test_lane_kernel_equals_scalar_from_a_split_start():
    cfg = load_config(overrides={"start.hip_split": 0.4, "evaluation.duration": 1.5})
    genes = np.random.default_rng(9).random((20, 25))
    assert not np.array_equal(evaluate(genes, cfg).fitness,
                              evaluate(genes, cfg.replace(start={"hip_split": 0.0})).fitness)
    assert_lanes_equal_scalar(genes, cfg)

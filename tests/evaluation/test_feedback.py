"""The balance layout's feedback paths — foot placement (eq. 5.8) and touchdown phase reset (eq. 5.9) —
and evaluation.score_after: off, the results stay bit for bit; on, the kernels agree with each other and
with plain references (a NumPy Matsuoka integration, the recorded trajectory)."""

from __future__ import annotations

import numpy as np
import pytest
from kernels import assert_lanes_equal_scalar

from cpgwalk import evaluate, load_config, simulate
from cpgwalk.config import GENE_LAYOUTS
from cpgwalk.core.hostcpg import advance_sensed
from cpgwalk.cpg.genome import P_A4, P_RESET, decode, template_weights, weight_matrices
from cpgwalk.errors import ConfigError

BALANCE = {"genome.layout": "balance"}


def _balance_genes(tilt_genes: np.ndarray, a4: float, a4_on: bool, reset: float, reset_on: bool) -> np.ndarray:
    extra = np.tile([a4, float(a4_on), reset, float(reset_on)], (tilt_genes.shape[0], 1))
    return np.hstack([tilt_genes, extra])


def test_balance_layout_is_tilt_plus_placement_and_reset():
    assert GENE_LAYOUTS["balance"][:27] == GENE_LAYOUTS["tilt"]
    assert [g.name for g in GENE_LAYOUTS["balance"][27:]] == ["a4", "a4_on", "reset", "reset_on"]
    cfg = load_config(overrides=BALANCE)
    p = decode(_balance_genes(np.full((1, 27), 0.5), 0.75, True, 0.25, True), cfg)[0]
    assert p[P_A4] == pytest.approx(-4.0 + 0.75 * 8.0) and p[P_RESET] == pytest.approx(0.25)
    off = decode(_balance_genes(np.full((1, 27), 0.5), 0.75, False, 0.25, False), cfg)[0]
    assert off[P_A4] == 0 and off[P_RESET] == 0


def test_both_paths_switched_off_give_the_tilt_results_bit_for_bit():
    tilt = load_config(overrides={"genome.layout": "tilt", "evaluation.duration": 2.0})
    balance = load_config(overrides={**BALANCE, "evaluation.duration": 2.0})
    genes = np.random.default_rng(5).random((24, 27))
    a = evaluate(genes, tilt, threads=2)
    b = evaluate(_balance_genes(genes, 0.9, False, 0.7, False), balance, threads=2)
    assert np.array_equal(a.fitness, b.fitness) and np.array_equal(a.t_end, b.t_end)
    assert np.array_equal(a.descriptors, b.descriptors, equal_nan=True)


@pytest.mark.parametrize("score_after", [0.0, 0.4])
def test_lane_kernel_equals_scalar_with_both_paths_on(score_after):
    cfg = load_config(overrides={**BALANCE, "evaluation.duration": 1.5, "evaluation.score_after": score_after})
    genes = np.random.default_rng(8).random((30, 31))
    genes[:, [28, 30]] = 1.0  # both on
    off = evaluate(_balance_genes(genes[:, :27], 0.0, False, 0.0, False), cfg, threads=2)
    assert not np.array_equal(evaluate(genes, cfg, threads=2).fitness, off.fitness)  # the paths change gaits
    assert_lanes_equal_scalar(genes, cfg)


def test_placement_and_reset_as_eqs_5_8_and_5_9_say():
    """The compiled CPG with held feedback against a plain NumPy Matsuoka integration: the right foot
    has just touched down (t_r = 1, previously 0), the body moves at v_x."""
    cfg = load_config(overrides=BALANCE)
    rng = np.random.default_rng(4)
    genes = rng.random((1, 31))
    genes[0, 21:25] = 1.0
    genes[0, [26, 28, 30]] = 1.0
    p = decode(genes, cfg)[0]
    tau, tau_p, beta, u0 = p[0], p[1], p[2], p[3]
    a1, a2, a3, a4, k = p[13], p[14], p[15], p[P_A4], p[P_RESET]
    W = weight_matrices(p[None, :], cfg)[0]
    conn_to, conn_from, conn_w = template_weights(p[None, :], cfg)
    theta1, hips, knees, t_r, t_l, v_x = 0.1, (np.pi + 0.2, np.pi - 0.1), (0.4, 0.1), 1.0, 0.0, 0.35
    phi = [theta1 + h - np.pi for h in hips]
    psi = [phi[0] - knees[0], phi[1] - knees[1]]
    f_rh = a1 * (phi[1] - phi[0] + t_l) + a3 * theta1 + a4 * v_x * (1 - t_r)     # eqs. 5.7, 5.8
    f_lh = a1 * (phi[0] - phi[1] + t_r) + a3 * theta1 + a4 * v_x * (1 - t_l)
    f_rk, f_lk = a2 * t_l * psi[1], a2 * t_r * psi[0]
    f = np.array([f_rh, -f_rh, f_lh, -f_lh, f_rk, -f_rk, f_lk, -f_lk])
    dt = cfg.evaluation.dt
    ratio = np.where(np.arange(8) < 4, 1.0, cfg.cpg.knee_tau_ratio)
    u = rng.normal(0, 0.5, 8)
    v = np.abs(rng.normal(0, 0.5, 8))
    uu, vv = u.copy(), v.copy()
    # eq. 5.9 at the right foot's touchdown: right hip to extension, left hip to flexion
    uu[:4] += k * (np.array([0.0, u0, u0, 0.0]) - uu[:4])
    yy = np.maximum(uu, 0)
    for _ in range(50):
        du = (u0 - uu + W @ yy - beta * vv + f) / (tau * ratio)
        dv = (-vv + yy) / (tau_p * ratio)
        uu, vv = uu + dt * du, vv + dt * dv
        yy = np.maximum(uu, 0)
    u2, v2, y2 = u.copy(), v.copy(), np.maximum(u, 0)
    prev = np.zeros(2)
    ok = advance_sensed(u2, v2, y2, np.zeros(8), np.zeros(8), dt / (tau * ratio), dt / (tau_p * ratio), beta, u0,
                        a1, a2, a3, a4, k, True, conn_to, conn_from, conn_w[0],
                        np.array([theta1, hips[0], hips[1], knees[0], knees[1], v_x]), t_r, t_l, prev, True,
                        np.zeros(0), np.zeros(4), 0.0, 50, np.zeros(8), False, 0.0, 0.0)
    assert ok and prev.tolist() == [1.0, 0.0]
    np.testing.assert_allclose(u2, uu, rtol=1e-12, atol=1e-13)
    np.testing.assert_allclose(v2, vv, rtol=1e-12, atol=1e-13)


def test_a_full_reset_puts_the_hip_units_in_the_set_phase_at_every_touchdown():
    cfg = load_config(overrides={**BALANCE, "evaluation.duration": 3.0})
    genes = np.random.default_rng(3).random((64, 31))
    genes[:, 28] = 0.0          # placement off
    genes[:, 29:31] = 1.0       # reset on, strength 1
    r = next(r for r in (simulate(g, cfg, record_every=1) for g in genes)
             if np.count_nonzero(np.diff(r.contact_right) > 0) >= 2)
    onsets = np.flatnonzero(np.diff(r.contact_right) > 0) + 1  # rows where the right foot touches down
    for row in onsets[:5]:
        # the CPG step after the touchdown starts from RH-F = 0, LH-E = 0: one Euler step of
        # dt / tau <= 0.002 keeps their outputs near zero, while the pulled-up units are active
        nxt = row + 1
        assert r.y_RH_F[nxt] < 0.02 * max(r.y_RH_E[nxt], 1e-9) + 1e-3
        assert r.y_LH_E[nxt] < 0.02 * max(r.y_LH_F[nxt], 1e-9) + 1e-3


def test_score_after_counts_the_progress_from_the_settling_time():
    base = {"evaluation.duration": 3.0}
    cfg = load_config(overrides={**base, "evaluation.score_after": 0.8})
    genes = np.random.default_rng(9).random((40, 25))
    scored = evaluate(genes, cfg, threads=2)
    plain = evaluate(genes, load_config(overrides=base), threads=2)
    assert np.array_equal(scored.fell, plain.fell) and np.array_equal(scored.t_end, plain.t_end)
    assert np.array_equal(scored.descriptors, plain.descriptors, equal_nan=True)  # descriptors from placing
    score_row = round((cfg.start.hold + 0.8) / 1e-3)  # recorded every 100 steps of 1e-5 s
    for i in range(len(genes)):
        r = simulate(genes[i], load_config(overrides=base), record_every=100)
        if not r.fell:  # its last recorded row is its end
            assert scored.fitness[i] == r.hip_x[-1] - r.hip_x[score_row], i
        elif r.t_end >= cfg.start.hold + 0.8:  # fell later: its progress from the scoring's start to the fall
            assert scored.fitness[i] == pytest.approx(plain.fitness[i] - (r.hip_x[score_row] - r.hip_x[0]),
                                                      abs=1e-12), i
        else:  # ended before the scoring began
            assert scored.fitness[i] == 0.0, i


def test_bad_values():
    with pytest.raises(ConfigError, match="genome.reset_range"):
        load_config(overrides={"genome.reset_range": [0.0, 2.0]})
    with pytest.raises(ConfigError, match="genome.placement_feedback_range"):
        load_config(overrides={"genome.placement_feedback_range": [1.0, 1.0]})
    with pytest.raises(ConfigError, match="evaluation.score_after"):
        load_config(overrides={"evaluation.score_after": 10.0})
    with pytest.raises(ConfigError, match="evaluation.score_after"):
        load_config(overrides={"evaluation.score_after": -1.0})
    with pytest.raises(ConfigError, match="evaluation.score_after"):
        load_config(preset="original", overrides={"evaluation.score_after": 1.0})
    with pytest.raises(ConfigError, match="evaluation.score_from_touchdown"):
        load_config(overrides={"evaluation.score_from_touchdown": -1})
    with pytest.raises(ConfigError, match="evaluation.score_from_touchdown"):
        load_config(preset="original", overrides={"evaluation.score_from_touchdown": 2})


def test_the_hardware_host_runs_the_reset_and_names_what_it_cannot_sense():
    from cpgwalk.hardware.host import HostCpg, joint_trajectory
    cfg = load_config(overrides=BALANCE)
    genes = np.random.default_rng(2).random((1, 31))
    genes[0, [26, 28, 30]] = 1.0
    params = decode(genes, cfg)[0]
    host = HostCpg(params, cfg)
    assert [x.split(" ")[0] for x in host.unsensed] == ["a3", "a4"]
    no_reset = params.copy()
    no_reset[P_RESET] = 0.0
    a = joint_trajectory(params, cfg, 1.0, 50.0)
    b = joint_trajectory(no_reset, cfg, 1.0, 50.0)
    assert np.all(np.isfinite(a)) and not np.array_equal(a, b)  # the reset acts on the estimated contacts
    assert HostCpg(decode(np.random.default_rng(2).random((1, 25)), load_config())[0], load_config()).unsensed == []


def test_mujoco_and_the_gym_policy_run_the_balance_paths():
    from cpgwalk import mujoco as cm
    cfg = load_config(overrides={**BALANCE, "evaluation.duration": 0.5})
    genes = np.random.default_rng(2).random(31)
    genes[[26, 28, 30]] = 1.0
    off = genes.copy()
    off[[28, 30]] = 0.0
    a, b = cm.run(genes, cfg, record_every=10), cm.run(off, cfg, record_every=10)
    assert np.all(np.isfinite(a.hip_x)) and not np.array_equal(a.hip_x, b.hip_x)


def test_score_from_touchdown_counts_the_progress_from_that_touchdown():
    base = {"evaluation.duration": 2.5}
    cfg = load_config(overrides={**base, "evaluation.score_from_touchdown": 2})
    genes = np.random.default_rng(9).random((60, 25))
    scored = evaluate(genes, cfg, threads=2)
    plain = evaluate(genes, load_config(overrides=base), threads=2)
    steps = plain.descriptors[:, 3]
    assert (steps >= 2).sum() >= 3 and (steps < 2).sum() >= 3
    assert np.all(scored.fitness[steps < 2] == 0.0)  # never reached its second touchdown
    assert_lanes_equal_scalar(genes[:20], cfg)
    checked = 0
    for i in np.flatnonzero((steps >= 2) & ~plain.fell)[:3]:
        r = simulate(genes[i], load_config(overrides=base), record_every=1)
        rows = np.flatnonzero(r.hip_x == r.hip_x[-1] - scored.fitness[i])  # where the scoring began
        assert rows.size, i
        j = rows[-1]
        onset = (r.contact_right[j + 1] > r.contact_right[j]) or (r.contact_left[j + 1] > r.contact_left[j])
        assert onset, i  # the step after it is a touchdown's
        checked += 1
    assert checked >= 1

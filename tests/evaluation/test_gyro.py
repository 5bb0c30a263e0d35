"""The gyro layout (docs/model.md §5, eq. 5.14): the rate of Link 1's tilt into both hips, the rate the
tilt's change over a CPG step. Off, the results equal the balance layout's bit for bit; on, the lane
kernel equals the scalar path, a split run carries the tilt the last CPG step saw, the host CPG follows
a plain NumPy Matsuoka integration with eq. 5.14's rate, and MuJoCo and the hardware host run it."""

from __future__ import annotations

import numpy as np
import pytest
from kernels import assert_lanes_equal_scalar

from cpgwalk import evaluate, load_config, simulate
from cpgwalk.config import GENE_LAYOUTS
from cpgwalk.core.layout import S_TILT_PREV
from cpgwalk.cpg.genome import P_A4, P_A6, P_RESET, decode, weight_matrices
from cpgwalk.evaluation.simulate import continue_from, start_state

GYRO = {"genome.layout": "gyro"}
N_BALANCE = len(GENE_LAYOUTS["balance"])
ON = [26, 28, 30, 32]  # a3, a4, reset and a6 switched on


def _genes(cfg, n: int, seed: int) -> np.ndarray:
    genes = np.random.default_rng(seed).random((n, cfg.n_genes))
    genes[:, ON] = 1.0
    return genes


def test_the_layout_is_balance_plus_a6():
    assert GENE_LAYOUTS["gyro"][:N_BALANCE] == GENE_LAYOUTS["balance"]
    assert [g.name for g in GENE_LAYOUTS["gyro"][N_BALANCE:]] == ["a6", "a6_on"]
    cfg = load_config(overrides=GYRO)
    genes = np.full((1, cfg.n_genes), 0.5)
    genes[0, N_BALANCE:] = 0.75, 1.0
    lo, hi = cfg.genome.gyro_feedback_range
    assert decode(genes, cfg)[0][P_A6] == pytest.approx(lo + 0.75 * (hi - lo))
    genes[0, N_BALANCE + 1] = 0.0
    assert decode(genes, cfg)[0][P_A6] == 0.0


def test_a6_switched_off_gives_the_balance_results_bit_for_bit():
    gyro = load_config(overrides={**GYRO, "evaluation.duration": 2.0})
    balance = load_config(overrides={"genome.layout": "balance", "evaluation.duration": 2.0})
    genes = _genes(gyro, 24, 5)
    off = genes.copy()
    off[:, N_BALANCE + 1] = 0.0
    a, b = evaluate(off, gyro, threads=2), evaluate(off[:, :N_BALANCE], balance, threads=2)
    assert np.array_equal(a.fitness, b.fitness) and np.array_equal(a.t_end, b.t_end)
    assert np.array_equal(a.descriptors, b.descriptors, equal_nan=True)
    assert not np.array_equal(evaluate(genes, gyro, threads=2).fitness, a.fitness)  # on, it changes gaits


@pytest.mark.parametrize("dt", [1e-5, 1e-4])
def test_lane_kernel_equals_scalar_with_the_gyro_on(dt):
    cfg = load_config(overrides={**GYRO, "evaluation.duration": 1.5, "evaluation.dt": dt})
    assert_lanes_equal_scalar(_genes(cfg, 30, 8), cfg)


def test_a_run_split_at_touchdowns_carries_the_last_tilt_bit_for_bit():
    cfg = load_config(overrides={**GYRO, "evaluation.duration": 2.0, "evaluation.dt": 1e-4})
    checked = 0
    for g in _genes(cfg, 40, 14):
        state = start_state(g, cfg)
        assert state.values[S_TILT_PREV] == state.theta1  # the rate starts at 0
        _, after, stopped = continue_from(g, cfg, state, until="right", min_swing=0.05)
        if not stopped:
            continue
        # the last CPG step saw the tilt before the last body step: not the state's own
        assert after.values[S_TILT_PREV] != after.theta1
        rest, _, _ = continue_from(g, cfg, after)
        whole = simulate(g, cfg)
        assert (rest.fitness, rest.fell, rest.t_end) == (whole.fitness, whole.fell, whole.t_end)
        checked += 1
    assert checked >= 3


def test_the_host_cpg_feeds_the_tilt_rate_as_eq_5_14_says():
    """`WarmCpg` (MuJoCo's loop, the Gymnasium policy) against a plain NumPy Matsuoka integration: two
    calls, the first holding its feedback for 30 CPG steps with no rate yet, the second 20 steps with the
    rate (theta1 - theta1') / (30 dt) of the tilt's change since the first."""
    from cpgwalk.evaluation.hostcpg import WarmCpg
    cfg = load_config(overrides=GYRO)
    genes = _genes(cfg, 1, 3)
    p = decode(genes, cfg)[0]
    tau, tau_p, beta, u0 = p[0], p[1], p[2], p[3]
    a1, a2, a3, a4, a6 = p[13], p[14], p[15], p[P_A4], p[P_A6]
    assert a6 != 0.0 and p[P_RESET] != 0.0
    W = weight_matrices(p[None, :], cfg)[0]
    dt = cfg.evaluation.dt
    ratio = np.where(np.arange(8) < 4, 1.0, cfg.cpg.knee_tau_ratio)
    hips, knees, t_r, t_l, v_x = (np.pi + 0.2, np.pi - 0.1), (0.4, 0.1), 0.0, 1.0, 0.3
    cpg = WarmCpg(p, cfg)
    u, v = cpg.u.copy(), cpg.v.copy()
    y = np.maximum(u, 0)
    prev = np.zeros(2)
    for theta1, rate, steps in ((0.10, 0.0, 30), (0.13, (0.13 - 0.10) / (30 * dt), 20)):
        phi = [theta1 + h - np.pi for h in hips]
        psi = [phi[0] - knees[0], phi[1] - knees[1]]
        # eqs. 5.5-5.8 and 5.14; the left foot in stance, the right swinging
        f_rh = a1 * (phi[1] - phi[0] + t_l) + a3 * theta1 + a6 * rate + a4 * v_x * (1 - t_r)
        f_lh = a1 * (phi[0] - phi[1] + t_r) + a3 * theta1 + a6 * rate + a4 * v_x * (1 - t_l)
        f_rk, f_lk = a2 * t_l * psi[1], a2 * t_r * psi[0]
        f = np.array([f_rh, -f_rh, f_lh, -f_lh, f_rk, -f_rk, f_lk, -f_lk])
        if prev[1] == 0.0:  # eq. 5.9 at the left foot's touchdown (the first call): left hip to extension
            u[:4] += p[P_RESET] * (np.array([u0, 0.0, 0.0, u0]) - u[:4])
            y = np.maximum(u, 0)
        prev[:] = t_r, t_l
        for _ in range(steps):
            du = (u0 - u + W @ y - beta * v + f) / (tau * ratio)
            dv = (-v + y) / (tau_p * ratio)
            u, v = u + dt * du, v + dt * dv
            y = np.maximum(u, 0)
        sensed = np.array([theta1, hips[0], hips[1], knees[0], knees[1]])
        assert cpg.advance_sensed(sensed, t_r, t_l, np.zeros(0), np.zeros(4), 0.0, steps, velocity=v_x)
        np.testing.assert_allclose(cpg.u, u, rtol=1e-11, atol=1e-12)
        np.testing.assert_allclose(cpg.v, v, rtol=1e-11, atol=1e-12)


def test_the_kernels_cpg_equals_the_host_cpg_fed_the_recorded_walk():
    """The scalar kernel's CPG (its rate from the tilt rows it keeps) against `WarmCpg` (its rate from the
    tilt it was handed at the last call) given, one CPG step a call, each recorded state of the kernel's
    own walk: the same neuron outputs at every step, and not without the gyro."""
    from cpgwalk.config import NEURONS
    from cpgwalk.evaluation.hostcpg import WarmCpg
    cfg = load_config(overrides={**GYRO, "evaluation.duration": 0.5, "evaluation.dt": 1e-4})
    genes = _genes(cfg, 1, 21)[0]
    d = simulate(genes, cfg, record_every=1).data
    mass = cfg.body.m + 2 * (cfg.body.m1 + cfg.body.m2)
    outputs = np.stack([d["y_" + n.replace("-", "_")] for n in NEURONS], axis=1)
    params = decode(genes[None, :], cfg)[0]
    no_gyro = params.copy()
    no_gyro[P_A6] = 0.0
    host, without = WarmCpg(params, cfg), WarmCpg(no_gyro, cfg)
    np.testing.assert_array_equal(host.y, outputs[0])  # after the same warm-up
    apart = 0.0
    for k in range(len(d["t"]) - 1):
        sensed = np.array([d[name][k] for name in ("theta1", "hip_right", "hip_left", "knee_right", "knee_left")])
        for cpg in (host, without):
            assert cpg.advance_sensed(sensed, d["contact_right"][k], d["contact_left"][k], np.zeros(0), np.zeros(4),
                                      0.0, 1, velocity=d["momentum_x"][k] / mass)
        np.testing.assert_allclose(host.y, outputs[k + 1], rtol=1e-9, atol=1e-12)
        apart = max(apart, float(np.abs(without.y - outputs[k + 1]).max()))
    assert len(d["t"]) > 1000 and apart > 1e-3  # the gyro's feedback moved the outputs


def test_mujoco_runs_the_gyro_and_the_hardware_host_names_it():
    from cpgwalk import mujoco as cm
    from cpgwalk.hardware.host import HostCpg
    cfg = load_config(overrides={**GYRO, "evaluation.duration": 0.5})
    genes = _genes(cfg, 1, 2)[0]
    off = genes.copy()
    off[N_BALANCE + 1] = 0.0
    a, b = cm.run(genes, cfg, record_every=10), cm.run(off, cfg, record_every=10)
    assert np.all(np.isfinite(a.hip_x)) and not np.array_equal(a.hip_x, b.hip_x)
    host = HostCpg(decode(genes[None, :], cfg)[0], cfg)
    assert [x.split(" ")[0] for x in host.unsensed] == ["a3", "a4", "a6"]
    assert "a6" not in " ".join(HostCpg(decode(off[None, :], cfg)[0], cfg).unsensed)

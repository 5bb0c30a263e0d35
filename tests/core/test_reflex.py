"""The reflex layout's servo reflexes (docs/model.md eqs. 5.15-5.17): the compiled formula against the one
written out in tests/naive.py, the lanes against the scalar path, the switches off against the balance layout,
and the host CPG (MuJoCo, Gymnasium) against the kernels."""

import math

import naive
import numpy as np
import pytest
from kernels import assert_lanes_equal_scalar

from cpgwalk import load_config
from cpgwalk.core.body import leg_points
from cpgwalk.core.cpgstep import servo_reflex
from cpgwalk.core.layout import M_CAPTURE_TIME
from cpgwalk.cpg.genome import decode
from cpgwalk.evaluation.hostcpg import WarmCpg
from cpgwalk.evaluation.pack import model_arrays
from cpgwalk.evaluation.simulate import evaluate_params
from cpgwalk.spec.params import P_REFLEX, REFLEX_PARAMS

SWITCHES = ("swing_gain_on", "step_hip_on", "step_knee_on", "torso_gain_on")


def _config(**overrides):
    return load_config(preset="paper", overrides={"genome.layout": "reflex", "evaluation.duration": 1.5,
                                                  **overrides})


def _random_gains(rng, cfg):
    genes = rng.random(cfg.n_genes)
    names = [g.name for g in cfg.genes]
    for name in SWITCHES:
        genes[names.index(name)] = 1.0
    return decode(genes, cfg)[0]


@pytest.mark.parametrize("seed", range(4))
def test_the_compiled_reflex_matches_the_equations_written_out(seed):
    cfg = _config()
    rng = np.random.default_rng(seed)
    b = cfg.body
    capture_time = model_arrays(cfg).model[M_CAPTURE_TIME]
    for _ in range(50):
        p = _random_gains(rng, cfg)
        gains = dict(zip(REFLEX_PARAMS, p[P_REFLEX:P_REFLEX + 10], strict=True))
        theta1 = rng.uniform(-0.5, 0.5)
        hip, knee = rng.uniform(*b.hip_range, size=2), rng.uniform(*b.knee_range, size=2)
        contact = (bool(rng.random() < 0.5), bool(rng.random() < 0.5))
        velocity = rng.normal(0.0, 0.3)
        outputs = rng.uniform(-1.0, 1.0, size=4)
        expected = outputs + naive.servo_reflex(theta1, hip, knee, contact, velocity, gains, cfg)
        # the kernel's inputs: the feet and the centre of mass relative to the hip, as the body state holds them
        r, _rd, m, *_ = naive.bodies(theta1, hip, knee, np.zeros(2), np.zeros(2), cfg)
        com_x = float((m * r[:, 0]).sum() / m.sum())
        foot_rx = leg_points(b.l1, b.l2, theta1, hip[0], knee[0])[2]
        foot_lx = leg_points(b.l1, b.l2, theta1, hip[1], knee[1])[2]
        got = servo_reflex(*outputs, theta1, hip[0], hip[1], float(contact[0]), float(contact[1]), com_x, foot_rx,
                           foot_lx, velocity, tuple(p[P_REFLEX:P_REFLEX + 10]), capture_time)
        np.testing.assert_allclose(got, expected, rtol=1e-12, atol=1e-12)


def test_a_forward_capture_point_swings_the_hip_forward_and_extends_the_knee():
    """Eq. 5.16 worked by hand: right leg swinging, capture point 3 cm past the nominal with a 1 cm band."""
    gains = (0.0, 0.0, 0.0, 0.0, 50.0, 40.0, 0.0, 0.01, 0.0, 0.0)  # step_hip 50/m, step_knee 40/m, band 1 cm
    # d = com_x - foot_lx = 0.01 m, v = 0.2 m/s, 1/omega0 = 0.1 s: xi = 0.03 m, 0.02 beyond the band
    out = servo_reflex(0.0, 0.0, 0.0, 0.0, 0.0, math.pi, math.pi, 0.0, 1.0, 0.01, 0.5, 0.0, 0.2, gains, 0.1)
    np.testing.assert_allclose(out, (50.0 * 0.02, 0.0, -40.0 * 0.02, 0.0), rtol=1e-12, atol=1e-15)
    # the mirror: a backward capture point swings the hip back, and the knee still extends
    out = servo_reflex(0.0, 0.0, 0.0, 0.0, 0.0, math.pi, math.pi, 0.0, 1.0, -0.01, 0.5, 0.0, -0.2, gains, 0.1)
    np.testing.assert_allclose(out, (-50.0 * 0.02, 0.0, -40.0 * 0.02, 0.0), rtol=1e-12, atol=1e-15)


@pytest.mark.parametrize("terrain", [{}, {"terrain.fourier_a": (0.003, 0.001), "terrain.fourier_b": (0.0, 0.002),
                                     "terrain.slope": 2.0}])
def test_the_lanes_run_the_reflexes_as_the_scalar_path_does(terrain):
    cfg = _config(**terrain)
    rng = np.random.default_rng(7)
    genes = rng.random((40, cfg.n_genes))
    assert_lanes_equal_scalar(genes, cfg)
    lanes = evaluate_params(decode(genes, cfg), cfg, threads=1).fitness
    # the reflexes change the gaits: with every switch off, most of the fitnesses move
    names = [g.name for g in cfg.genes]
    off = genes.copy()
    off[:, [names.index(n) for n in SWITCHES]] = 0.0
    assert np.mean(evaluate_params(decode(off, cfg), cfg, threads=1).fitness != lanes) > 0.5


def test_every_reflex_switched_off_is_the_balance_layout_bit_for_bit():
    cfg, balance = _config(), load_config(preset="paper", overrides={"genome.layout": "balance",
                                                                     "evaluation.duration": 1.5})
    names, balance_names = [g.name for g in cfg.genes], [g.name for g in balance.genes]
    genes = np.random.default_rng(3).random((40, cfg.n_genes))
    genes[:, [names.index(n) for n in SWITCHES]] = 0.0
    got = evaluate_params(decode(genes, cfg), cfg, threads=1).fitness
    want = evaluate_params(decode(genes[:, [names.index(n) for n in balance_names]], balance), balance,
                           threads=1).fitness
    np.testing.assert_array_equal(got, want)


def test_the_host_cpg_adds_the_kernels_reflex_from_what_it_senses():
    """WarmCpg (MuJoCo's replay, the Gymnasium policy) computes the centre of mass from the sensed joints and
    tilt (eq. 1.4): its offsets are the kernel's for the same body."""
    cfg = _config()
    rng = np.random.default_rng(11)
    b = cfg.body
    capture_time = model_arrays(cfg).model[M_CAPTURE_TIME]
    for _ in range(20):
        p = _random_gains(rng, cfg)
        cpg = WarmCpg(p, cfg)
        theta1 = rng.uniform(-0.4, 0.4)
        hip, knee = rng.uniform(*b.hip_range, size=2), rng.uniform(*b.knee_range, size=2)
        t_r, t_l = float(rng.random() < 0.5), float(rng.random() < 0.5)
        velocity = rng.normal(0.0, 0.3)
        sensed = np.array([theta1, *hip, *knee])
        assert cpg.advance_sensed(sensed, t_r, t_l, np.zeros(0), np.zeros(4), 0.0, 1, velocity)
        r, _rd, m, *_ = naive.bodies(theta1, hip, knee, np.zeros(2), np.zeros(2), cfg)
        com_x = float((m * r[:, 0]).sum() / m.sum())
        feet = [leg_points(b.l1, b.l2, theta1, hip[s], knee[s])[2] for s in range(2)]
        want = servo_reflex(0.0, 0.0, 0.0, 0.0, theta1, hip[0], hip[1], t_r, t_l, com_x, feet[0], feet[1], velocity,
                            tuple(p[P_REFLEX:P_REFLEX + 10]), capture_time)
        np.testing.assert_allclose(cpg.reflex_offsets, want, rtol=1e-12, atol=1e-12)
        y = cpg.y
        np.testing.assert_allclose(cpg.outputs(), np.array([y[0] - y[1], y[2] - y[3], y[4] - y[5], y[6] - y[7]])
                                   + want, rtol=0, atol=0)


def test_the_host_drives_the_joints_as_the_kernel_did_along_its_recorded_walk():
    """The scalar kernel's walk, recorded every step: `WarmCpg` handed each recorded state (joints, tilt,
    contacts, the centre of mass's velocity) advances the commanded joints one step to the next recorded
    ones, reflexes included, and not without them."""
    from cpgwalk import simulate
    cfg = _config(**{"evaluation.duration": 0.6, "evaluation.dt": 1e-4})
    rng = np.random.default_rng(5)
    names = [g.name for g in cfg.genes]
    genes = rng.random(cfg.n_genes)
    genes[[names.index(n) for n in SWITCHES]] = 1.0
    d = simulate(genes, cfg, record_every=1).data
    params = decode(genes[None, :], cfg)[0]
    off = params.copy()
    off[P_REFLEX:P_REFLEX + 10] = 0.0
    host, without = WarmCpg(params, cfg), WarmCpg(off, cfg)
    b = cfg.body
    mass = b.m + 2 * (b.m1 + b.m2)
    limits = np.array([*b.hip_range, *b.knee_range])
    omega_dt = b.omega_max * cfg.evaluation.dt
    joints = ("hip_right", "hip_left", "knee_right", "knee_left")
    apart = 0.0
    for k in range(len(d["t"]) - 1):
        if d["t"][k] < cfg.start.hold + 1e-9:  # held: the kernel keeps the hip, the host has no hold
            sensed = np.array([d[n][k] for n in ("theta1", *joints)])
            for cpg in (host, without):
                cpg.advance_sensed(sensed, d["contact_right"][k], d["contact_left"][k], np.zeros(0), limits, 0.0, 1,
                                   velocity=d["momentum_x"][k] / mass)
            continue
        sensed = np.array([d[n][k] for n in ("theta1", *joints)])
        for cpg, out in ((host, "with"), (without, "without")):
            commanded = sensed[1:].copy()
            assert cpg.advance_sensed(sensed, d["contact_right"][k], d["contact_left"][k], commanded, limits,
                                      omega_dt, 1, velocity=d["momentum_x"][k] / mass)
            want = np.array([d[n][k + 1] for n in joints])
            if out == "with":
                np.testing.assert_allclose(commanded, want, rtol=0, atol=1e-12)
            else:
                apart = max(apart, float(np.abs(commanded - want).max()))
    assert apart > 1e-6  # the reflexes moved the joints


def test_mujoco_runs_the_reflexes_and_the_hardware_host_names_them():
    from cpgwalk import mujoco as cm
    from cpgwalk.hardware.host import HostCpg
    cfg = _config(**{"evaluation.duration": 0.5})
    names = [g.name for g in cfg.genes]
    genes = np.random.default_rng(2).random(cfg.n_genes)
    genes[[names.index(n) for n in SWITCHES]] = 1.0
    off = genes.copy()
    off[[names.index(n) for n in SWITCHES]] = 0.0
    a, b = cm.run(genes, cfg, record_every=10), cm.run(off, cfg, record_every=10)
    assert np.all(np.isfinite(a.hip_x)) and not np.array_equal(a.hip_x, b.hip_x)
    assert any("servo reflexes" in n for n in HostCpg(decode(genes[None, :], cfg)[0], cfg).unsensed)

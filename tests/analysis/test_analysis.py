"""Gait analysis: the measurements on hand-made trajectories whose answers are worked out by hand,
and `analyze` against single `simulate` runs of the same set-ups."""

import json
import math
import subprocess
import sys

import numpy as np
import pytest

from cpgwalk import analyze, load_config, networks, simulate
from cpgwalk.analysis.gait import measure, orbit_period, return_map_mismatch, stance_slips, stances


def _walk(slide=0.02, theta1=lambda t: 0.1 * np.sin(2 * np.pi * t), duration_ms=6000):
    """A hand-made trajectory sampled every 1 ms: each foot alternately in stance for 0.6 s and in swing
    for 0.4 s (right stances start at k s, left at k + 0.5 s; both feet start in the air); the right
    foot slides forward by exactly `slide` m in each of its stances, the left stays planted; a 5 ms
    bounce (airborne) in the middle of every left stance. Hip at 0.18 m, hips swinging with a 1 s
    period, theta1(t) as given."""
    i = np.arange(duration_ms + 1)
    t = i / 1000.0
    n = i.size
    phase_r = (i % 1000) / 1000.0
    phase_l = ((i - 500) % 1000) / 1000.0
    contact_r = (phase_r < 0.6).astype(float)
    contact_l = (phase_l < 0.6).astype(float)
    contact_l[(phase_l >= 0.3) & (phase_l < 0.305)] = 0.0  # the bounce
    contact_r[0] = contact_l[0] = 0.0
    foot_rx = np.zeros(n)
    spans = stances(t, contact_r)
    x = 0.0
    for k in range(1, n):
        if contact_r[k] and contact_r[k - 1]:
            s, e = next((s, e) for s, e in spans if s <= k <= e)
            x += slide / (e - s)  # e - s loaded intervals in the stance: `slide` in all
        elif not contact_r[k]:
            x += 0.25 / 400  # swinging forward 25 cm in 0.4 s
        foot_rx[k] = x
    foot_lx = np.floor((i - 500) / 1000) * 0.25 + 0.125
    swing_r = np.where(contact_r > 0, 0.0, 0.03 * np.sin(np.pi * np.clip((phase_r - 0.6) / 0.4, 0, 1)))
    swing_l = np.where(contact_l > 0, 0.0, 0.02)
    hip_x = 0.25 * t
    return {
        "t": t, "hip_x": hip_x, "hip_y": np.full(n, 0.18), "theta1": theta1(t),
        "hip_right": np.pi + 0.2 * np.sin(2 * np.pi * t), "hip_left": np.pi - 0.2 * np.sin(2 * np.pi * t),
        "knee_right": np.full(n, 0.3), "knee_left": np.full(n, 0.3),
        "knee_right_x": hip_x, "knee_right_y": np.full(n, 0.09), "knee_left_x": hip_x,
        "knee_left_y": np.full(n, 0.08),
        "foot_right_x": foot_rx, "foot_right_y": swing_r, "foot_left_x": foot_lx, "foot_left_y": swing_l,
        "contact_right": contact_r, "contact_left": contact_l,
    }


def test_a_foot_dragged_a_known_distance():
    data = _walk(slide=0.02)
    t = data["t"]
    spans = stances(t, data["contact_right"])
    slips = stance_slips(data["foot_right_x"], data["contact_right"], spans)
    # right stances start at 1 ms (the landing) and at 1, 2, ..., 6 s; the one at 6 s is cut by the end
    assert len(slips) == 6
    assert np.allclose(slips, 0.02, atol=1e-12)
    left = stances(t, data["contact_left"])
    # the 5 ms bounce is merged into its stance: one stance a second, each 0.6 s long
    assert [round(t[e] - t[s], 3) for s, e in left[1:-1]] == [0.599] * 5
    assert np.allclose(stance_slips(data["foot_left_x"], data["contact_left"], left), 0.0)


def test_measure_on_the_hand_made_walk():
    cfg = load_config()
    g = measure(_walk(slide=0.02), cfg, fell=False, t_end=6.0)
    assert g.distance == pytest.approx(1.5) and g.mean_speed == pytest.approx(0.25)
    assert g.froude == pytest.approx(0.25 ** 2 / (9.81 * 0.19))
    # alternating touchdowns every 0.5 s: left at 0.5, 1.5, ..., 5.5 s, right at 1, ..., 6 s
    assert g.steps == 12
    assert g.step_period == pytest.approx(0.5)
    assert g.step_length == pytest.approx(1.5 / 12)
    assert g.duty_factor == pytest.approx(0.6, abs=0.02)
    # 6 complete right stances slip 2 cm, 6 complete left ones (the landing's included) 0: median 1 cm
    assert g.slip_max == pytest.approx(0.02) and g.slip_median == pytest.approx(0.01)
    # 6 right swings peak at 3 cm, 6 left ones at 2 cm
    assert g.clearance_min == pytest.approx(0.02) and g.clearance_median == pytest.approx(0.025)
    assert g.hip_height_min == pytest.approx(0.18) and g.standing_height == pytest.approx(0.19)
    assert g.theta1_max == pytest.approx(0.1, abs=1e-5) and g.theta1_min == pytest.approx(-0.1, abs=1e-5)
    assert g.knee_height_min == pytest.approx(0.08)
    assert g.upright
    # everything repeats every stride: a period-1 orbit at right touchdown (2, 3, 4, 5, 6 s)
    assert g.section_states == 5 and g.period == 1 and g.return_mismatch[0] < 1e-12


def test_a_period_two_orbit_is_found_as_period_two():
    # theta1 = 0.1 cos(pi t): +-0.1 at alternate right touchdowns; everything else repeats every stride
    g = measure(_walk(theta1=lambda t: 0.1 * np.cos(np.pi * t)), load_config(), fell=False, t_end=6.0)
    assert g.return_mismatch[0] == pytest.approx(0.2) and g.return_mismatch[1] < 1e-12
    assert g.period == 2
    assert orbit_period([0.3, 0.2, 0.1]) is None
    states = np.array([[0.0, 1.0], [0.0, -1.0]] * 4)
    assert return_map_mismatch(states, 3) == pytest.approx([2.0, 0.0, 2.0])


def test_analyze_slopes_equal_single_simulate_runs():
    cfg = load_config(preset="original", overrides={"evaluation.duration": 3.0})
    net = networks.original_best()
    g = analyze(net, cfg, slopes=(-3.0, 4.0))
    assert [row["slope"] for row in g.slopes] == [-3.0, 4.0]
    for row in g.slopes:
        r = simulate(net, cfg.replace(terrain={"slope": row["slope"]}), record_every=1000)
        assert row["fell"] == r.fell and row["distance"] == r.distance
        assert row["walked"] == ((not r.fell) and r.distance >= 0.5)
    plain = simulate(net, cfg, record_every=10)
    assert g.distance == plain.distance and g.fell == plain.fell
    assert math.isfinite(g.slip_median) and g.steps >= 2


def test_analyze_command_json_and_bad_arguments(tmp_path):
    res = subprocess.run([sys.executable, "-m", "cpgwalk", "analyze", "--preset", "original", "--network",
                          "original-best", "--duration", "2", "--no-slopes", "--json"],
                         capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr
    doc = json.loads(res.stdout)
    for key in ("distance", "mean_speed", "froude", "step_period", "step_length", "duty_factor", "slip_median",
                "slip_max", "clearance_median", "hip_height_min", "theta1_min", "theta1_max", "knee_height_min",
                "return_mismatch", "period", "slopes_walked"):
        assert key in doc, key
    bad = subprocess.run([sys.executable, "-m", "cpgwalk", "analyze", str(tmp_path / "nope.json")],
                         capture_output=True, text=True, timeout=300)
    assert bad.returncode == 2 and len(bad.stderr.strip().splitlines()) == 1 and "nope.json" in bad.stderr


def test_floquet_multipliers_of_a_linear_map_are_its_eigenvalues():
    from cpgwalk.analysis.floquet import jacobian, multipliers
    r, angle = 0.9, 0.7
    A = np.array([[r * np.cos(angle), -r * np.sin(angle), 0.0], [r * np.sin(angle), r * np.cos(angle), 0.0],
                  [0.0, 0.0, 0.5]])
    Q = np.linalg.qr(np.random.default_rng(0).normal(size=(3, 3)))[0]
    M = Q @ A @ Q.T  # the same eigenvalues in other coordinates
    values = multipliers(jacobian(lambda x: M @ x + 0.3, np.array([0.1, -0.2, 0.4]), 1e-4))
    assert np.allclose(np.abs(values), [0.9, 0.9, 0.5], atol=1e-9)
    assert np.allclose(sorted(np.angle(values[:2])), [-0.7, 0.7], atol=1e-9)


def test_floquet_multiplier_of_a_damped_oscillator_return_map():
    """x'' + 2 zeta w x' + w^2 x = 0, section x = 0 crossed upward, coordinate x' there: the return map
    is linear, x'_{k+1} = exp(-zeta w T_d) x'_k with T_d = 2 pi / (w sqrt(1 - zeta^2)), in closed form."""
    from scipy.integrate import solve_ivp

    from cpgwalk.analysis.floquet import jacobian, multipliers
    zeta, w = 0.05, 3.0

    def crossing(t, y):
        return y[0]
    crossing.direction = 1
    crossing.terminal = True

    def return_map(v):
        """From x = 0, x' = v > 0 to the next upward crossing of x = 0: the x' there."""
        def rhs(t, y):
            return [y[1], -2 * zeta * w * y[1] - w * w * y[0]]
        half = solve_ivp(rhs, (0, 0.5), [0.0, v[0]], rtol=1e-12, atol=1e-14)  # leave the section first
        sol = solve_ivp(rhs, (0.5, 10), half.y[:, -1], events=crossing, rtol=1e-12, atol=1e-14)
        return np.array([sol.y_events[0][0][1]])
    expected = math.exp(-zeta * w * 2 * math.pi / (w * math.sqrt(1 - zeta ** 2)))
    value = multipliers(jacobian(return_map, np.array([1.0]), 1e-3))
    assert abs(value[0]) == pytest.approx(expected, rel=1e-6)


def test_a_push_is_survived_or_not_as_its_restart_shows():
    from cpgwalk.analysis.floquet import section_state
    from cpgwalk.analysis.pushes import survives
    from cpgwalk.evaluation.simulate import continue_from
    cfg = load_config(preset="original")
    net = networks.original_best()
    x = section_state(net, cfg)
    assert x is not None and x.t >= 4.0 and x.contact_r == 1.0
    horizon = cfg.replace(evaluation={"duration": x.t + 5.0})
    for impulse in (0.0, 0.1, 3.0):
        r, _, _ = continue_from(net, horizon, x.pushed(impulse, cfg))
        assert survives(net, cfg, x, impulse) == (not r.fell)
    assert survives(net, cfg, x, 0.0) and not survives(net, cfg, x, 3.0)  # 3 N s: 12.5 m/s to 0.24 kg


def test_rough_terrain_of_zero_amplitude_is_the_flat_ground_and_the_search_is_monotone():
    from cpgwalk.analysis.pushes import largest_roughness, rough_terrain, walks
    flat = rough_terrain(0.0)
    assert all(a == 0.0 for a in flat["fourier_a"]) and all(b == 0.0 for b in flat["fourier_b"])
    cfg = load_config(preset="original", overrides={"evaluation.duration": 4.0})
    net = networks.original_best()
    amplitude = largest_roughness(net, cfg)
    assert 0.0 <= amplitude <= 0.02
    if amplitude > 0:  # the amplitude found is walked, as a single run of that terrain shows
        assert walks(net, cfg.replace(terrain=rough_terrain(amplitude)))


def _linear_map_states(matrix, n=80, noise=1e-4, seed=3):
    """Section states of a known linear return map s' = m + A (s - m) + noise (the strides' variability)."""
    rng = np.random.default_rng(seed)
    m = np.array([0.18, -0.2, 3.3, 3.0, 0.2, 0.1])
    s = m + rng.normal(0, 0.01, 6)
    states = [s]
    for _ in range(n):
        s = m + matrix @ (s - m) + rng.normal(0, noise, 6)
        states.append(s)
    return np.array(states)


def test_the_least_squares_return_map_recovers_known_multipliers():
    from cpgwalk.analysis.floquet import fit_return_map
    rng = np.random.default_rng(0)
    basis = np.linalg.qr(rng.normal(size=(6, 6)))[0]
    stable = basis @ np.diag([0.7, -0.5, 0.4, 0.3, 0.2, 0.1]) @ basis.T
    fit = fit_return_map(_linear_map_states(stable))
    assert fit.max_modulus == pytest.approx(0.7, abs=0.05) and fit.stable is True
    assert fit.interval[0] <= 0.7 <= fit.interval[1] and fit.interval[1] < 1.0
    unstable = basis @ np.diag([1.15, -0.5, 0.4, 0.3, 0.2, 0.1]) @ basis.T
    fit = fit_return_map(_linear_map_states(unstable, n=40))
    assert fit.max_modulus == pytest.approx(1.15, abs=0.05) and fit.stable is False
    # a map at the edge: the interval spans 1, the answer is unknown, not a guess
    edge = basis @ np.diag([1.0, -0.5, 0.4, 0.3, 0.2, 0.1]) @ basis.T
    assert fit_return_map(_linear_map_states(edge, noise=1e-3)).stable is None
    # converged onto one orbit: stable; too few strides: no answer
    assert fit_return_map(np.tile(_linear_map_states(stable)[:1], (20, 1))).converged_orbit
    assert fit_return_map(_linear_map_states(stable, n=8)) is None


def test_the_analysis_answers_stable_from_the_fit_when_the_finite_differences_do_not_converge():
    cfg = load_config(preset="original")
    a = analyze(networks.original_best(), cfg, slopes=None, pushes=False, roughness=False)
    assert a.fit_pairs >= 12 and a.fit_interval[0] <= a.fit_max_multiplier <= a.fit_interval[1]
    if not a.multipliers_converged:
        assert a.stable is a.fit_stable
    assert any(line.startswith("return map fit") for line in a.lines())
    assert any(line.startswith("stable") for line in a.lines())


def test_the_gait_sensitivity_norm_is_the_h2_norm_of_a_linear_stride_map():
    """For a linear stride map x_k+1 = A x_k, x_0 = B e, g_k = C x_k, the norm over enough strides is the
    system's H2 norm sqrt(trace(C P C^T)), P solving the discrete Lyapunov equation P = A P A^T + B B^T (solved
    here as a linear system, not summed)."""
    from cpgwalk.analysis.pushes import sensitivity_norm
    rng = np.random.default_rng(4)
    a = rng.normal(size=(3, 3))
    a *= 0.8 / np.max(np.abs(np.linalg.eigvals(a)))  # stable: spectral radius 0.8
    b, c = rng.normal(size=(3, 1)), rng.normal(size=(2, 3))
    x, rows = b[:, 0], []
    for _ in range(400):
        rows.append(c @ x)
        x = a @ x
    p = np.linalg.solve(np.eye(9) - np.kron(a, a), (b @ b.T).ravel()).reshape(3, 3)
    scale = np.array([2.0, 0.5])
    by_lyapunov = math.sqrt(np.trace(np.diag(1 / scale) @ c @ p @ c.T @ np.diag(1 / scale)))
    assert sensitivity_norm(np.array(rows), scale) == pytest.approx(by_lyapunov, rel=1e-9)


def test_the_gait_sensitivity_of_a_walker_reads_its_strides_and_is_in_its_linear_range():
    """The stride times are the recorded right touchdowns' (found by `gait.stances` on a record, not by the
    touchdown event the norm uses); the norm from a push of 1e-3 N s is the one from 5e-4 within 10 % at the
    fine step; at a coarse one a stride's time moves by whole steps, the differences do not agree and the
    norm is None."""
    from pathlib import Path

    from cpgwalk.analysis.floquet import section_state
    from cpgwalk.analysis.gait import stances
    from cpgwalk.analysis.pushes import gait_sensitivity, stride_indicators
    from cpgwalk.cpg.genome import load_genome
    cfg = load_config(overrides={"genome.layout": "tilt", "start.hip_split": 0.4, "evaluation.dt": 1e-5,
                                 "evaluation.duration": 20.0})
    net = load_genome(Path(__file__).parent.parent / "data" / "robust-study-seed0-best.json", cfg)
    section = section_state(net, cfg)
    strides = stride_indicators(net, cfg, section, 6)
    r = simulate(net, cfg.replace(evaluation={"duration": section.t + 6.0}), record_every=10)
    t = np.asarray(r.data["t"])
    downs = [t[first] for first, _ in stances(t, r.data["contact_right"], 0.15)[1:] if t[first] >= section.t - 1e-9]
    np.testing.assert_allclose(strides[:, 0], np.diff(downs[:7]), atol=11 * cfg.evaluation.dt)  # the record's rows
    norm = gait_sensitivity(net, cfg, section=section)
    half = gait_sensitivity(net, cfg, section=section, impulse=5e-4)
    assert norm is not None and norm > 0 and half == pytest.approx(norm, rel=0.1)
    coarse = cfg.replace(evaluation={"dt": 1e-3, "fine_dt": 1e-3}, ground={"touchdown": "first-step"})
    assert gait_sensitivity(net, coarse) is None


def test_newton_shooting_finds_a_smooth_maps_fixed_point():
    """A contraction x -> A tanh(x) + b: Newton's fixed point is the one plain iteration converges to (500
    iterations, not Newton), in a few steps, and the Jacobian there is A diag(1 - tanh^2 x*) worked by hand."""
    from cpgwalk.analysis.floquet import newton_fixed_point
    a = np.array([[0.5, -0.3, 0.1], [0.2, 0.4, -0.2], [0.0, 0.3, 0.6]])
    b = np.array([0.3, -0.2, 0.5])

    def step(x):
        return a @ np.tanh(x) + b
    x = np.zeros(3)
    for _ in range(500):
        x = step(x)
    found, residuals, jac = newton_fixed_point(step, np.array([2.0, -1.0, 1.5]), tolerance=1e-10, h=1e-6)
    np.testing.assert_allclose(found, x, atol=1e-9)
    assert residuals[-1] < 1e-10 and len(residuals) <= 6 and residuals[0] > 1.0
    np.testing.assert_allclose(jac, a @ np.diag(1.0 - np.tanh(x) ** 2), atol=1e-7)

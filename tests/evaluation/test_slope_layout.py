"""The slope layout (docs/model.md §5, the sensed slope, eqs. 5.10-5.12): the gradient a walker senses
from its feet at each touchdown, the CPG's parameters scheduled on it and its slope term into the hips.
Neutral, the results equal the balance layout's bit for bit; on, the lane kernel equals the scalar path,
the state carried across a split equals the whole run, and the sensed gradient equals the line through
the recorded feet and, on a plane, the plane's gradient."""

from __future__ import annotations

import math

import numpy as np
import pytest
from kernels import assert_lanes_equal_scalar, feet_line

from cpgwalk import evaluate, load_config, simulate
from cpgwalk.config import GENE_LAYOUTS
from cpgwalk.core.cpgstep import scheduled_value, sensed_gradient, time_factor
from cpgwalk.core.layout import S_GRADIENT
from cpgwalk.cpg.genome import P_A5, P_SLOPE, P_TAU, decode, encode_network
from cpgwalk.evaluation.simulate import continue_from, start_state
from cpgwalk.spec.params import SCHEDULED

SLOPE = {"genome.layout": "slope"}
FAST = {"evaluation.dt": 1e-4}  # the robust preset's search step; the paper's sections otherwise (no [vary])
ROUGH = {"terrain.fourier_a": [0.004], "terrain.fourier_b": [0.002], "terrain.wavelength": 0.5}
N_BALANCE = len(GENE_LAYOUTS["balance"])


def _neutral(balance_genes: np.ndarray) -> np.ndarray:
    """Slope-layout genes that schedule nothing: a5 = 0 and every p1 = 0 (genes at 0.5 of symmetric ranges)."""
    return np.hstack([balance_genes, np.full((balance_genes.shape[0], 10), 0.5)])


def test_the_layout_is_balance_plus_a5_and_nine_schedule_genes():
    layout = GENE_LAYOUTS["slope"]
    assert layout[:N_BALANCE] == GENE_LAYOUTS["balance"]
    assert [g.name for g in layout[N_BALANCE:]] == ["a5", *(f"{n}_slope" for n in SCHEDULED)]
    cfg = load_config(overrides=SLOPE)
    genes = np.full((1, len(layout)), 0.5)
    genes[0, N_BALANCE] = 0.75       # a5 in [-10, 10]
    genes[0, N_BALANCE + 1] = 1.0    # tau's p1 at its top: 0.5 of tau_range per tan 5 deg
    p = decode(genes, cfg)[0]
    assert p[P_A5] == pytest.approx(5.0)
    assert p[P_SLOPE] == pytest.approx(0.5 * (0.5 - 0.005) / math.tan(math.radians(5.0)))
    assert not np.any(p[P_SLOPE + 1:P_SLOPE + 9])
    genes[0, [26, 28, 30]] = 0.0  # a3, a4, reset switched off: their schedules are off too
    genes[0, N_BALANCE + 7:] = 1.0
    off = decode(genes, cfg)[0]
    assert not np.any(off[P_SLOPE + 6:P_SLOPE + 9])


def test_the_schedule_and_the_sensed_gradient_by_hand():
    # eq. 5.11 inside the range, at its ends, and a switched-off path
    assert scheduled_value(1.0, 2.0, 0.1, 0.0, 5.0) == pytest.approx(1.2)
    assert scheduled_value(1.0, 100.0, 0.1, 0.0, 5.0) == 5.0
    assert scheduled_value(1.0, -100.0, 0.1, 0.0, 5.0) == 0.0
    assert scheduled_value(0.0, 0.0, 0.1, 0.5, 5.0) == 0.0
    assert scheduled_value(0.3, 7.0, 0.0, 0.0, 5.0) == 0.3
    assert time_factor(0.2, 1.0, 0.05, 0.005, 0.5) == pytest.approx(0.2 / 0.25)
    # eq. 5.10: the right foot touches down 0.1 m ahead of the left and 0.008 m higher: m = 0.08
    args = (0.05, -0.2, -0.05, -0.208)  # (the feet relative to the hip: x_R, y_R, x_L, y_L)
    assert sensed_gradient(0.0, 1.0, 1.0, 0.0, 1.0, *args, 1.0, 0.03, 0.2) == pytest.approx(0.08)
    assert sensed_gradient(0.02, 1.0, 1.0, 0.0, 1.0, *args, 0.5, 0.03, 0.2) == pytest.approx(0.05)
    assert sensed_gradient(0.02, 1.0, 1.0, 1.0, 1.0, *args, 1.0, 0.03, 0.2) == 0.02   # no touchdown this step
    assert sensed_gradient(0.02, 1.0, 0.0, 0.0, 0.0, *args, 1.0, 0.03, 0.2) == 0.02   # the other foot in the air
    assert sensed_gradient(0.02, 1.0, 1.0, 0.0, 1.0, *args, 1.0, 0.25, 0.2) == 0.02   # feet closer than min_span
    assert sensed_gradient(0.0, 1.0, 1.0, 0.0, 1.0, 0.1, 0.0, -0.1, -0.1, 1.0, 0.03, 0.2) == 0.2  # held at the limit


@pytest.mark.parametrize("terrain", [{"terrain.slope": 4.0}, {"terrain.slope": -3.0}])
def test_neutral_schedule_gives_the_balance_results_bit_for_bit(terrain):
    base = {"evaluation.duration": 2.0, **FAST, **terrain}
    balance = load_config(overrides={**base, "genome.layout": "balance"})
    slope = load_config(overrides={**base, **SLOPE})
    genes = np.random.default_rng(11).random((24, N_BALANCE))
    a = evaluate(genes, balance, threads=2)
    b = evaluate(_neutral(genes), slope, threads=2)
    assert np.array_equal(a.fitness, b.fitness) and np.array_equal(a.t_end, b.t_end)
    assert np.array_equal(a.descriptors, b.descriptors, equal_nan=True)


@pytest.mark.parametrize("terrain", [{"terrain.slope": 4.0}, {"terrain.slope": -4.0},
                                     ROUGH])
def test_lane_kernel_equals_scalar_with_the_schedule_on(terrain):
    cfg = load_config(overrides={"evaluation.duration": 2.0, **FAST, **SLOPE, **terrain})
    genes = np.random.default_rng(12).random((24, cfg.n_genes))
    genes[:, [26, 28, 30]] = 1.0  # every path on
    neutral = evaluate(_neutral(genes[:, :N_BALANCE]), cfg, threads=2)
    assert not np.array_equal(evaluate(genes, cfg, threads=2).fitness, neutral.fitness)  # the schedule acts
    assert_lanes_equal_scalar(genes, cfg)


def _stepping(cfg, seed: int = 13, n: int = 200):
    """The first of n random genomes (all paths on) whose recorded run has three right touchdowns with
    both feet on the ground, and its recorded rollout."""
    genes = np.random.default_rng(seed).random((n, cfg.n_genes))
    genes[:, [26, 28, 30]] = 1.0
    for g in genes:
        r = simulate(g, cfg, record_every=1)
        downs = np.flatnonzero((np.diff(r.contact_right) > 0) & (r.contact_left[1:] > 0)) + 1
        if len(downs) >= 3:
            return g, r
    raise AssertionError("no stepping genome")


def test_the_sensed_gradient_is_the_line_through_the_feet_at_the_last_touchdown():
    """With slope_filter = 1 the state carried after a run holds the gradient through the recorded feet
    at the last touchdown that had the other foot down and the feet min_span apart."""
    cfg = load_config(overrides={"evaluation.duration": 2.0, "evaluation.dt": 1e-4, **SLOPE,
                                                  "terrain.slope": 3.0, "cpg.slope_filter": 1.0,
                                                  "cpg.slope_limit": 1.0, "cpg.slope_min_span": 0.08})
    genes, r = _stepping(cfg)
    _, end, _ = continue_from(genes, cfg, start_state(genes, cfg))
    # the CPG step of row i + 1 sees the contacts of row i against those of row i - 1
    right = (r.contact_right[1:-1] > 0) & (r.contact_right[:-2] == 0)
    left = (r.contact_left[1:-1] > 0) & (r.contact_left[:-2] == 0)
    both = (r.contact_right[1:-1] > 0) & (r.contact_left[1:-1] > 0)
    dx = r.foot_right_x[1:-1] - r.foot_left_x[1:-1]
    rows = np.flatnonzero((right | left) & both & (np.abs(dx) >= cfg.cpg.slope_min_span)) + 1
    assert len(rows) >= 2
    last = rows[-1]
    m = (r.foot_right_y[last] - r.foot_left_y[last]) / (r.foot_right_x[last] - r.foot_left_x[last])
    assert end.values[S_GRADIENT] == pytest.approx(m, rel=1e-9, abs=1e-12)
    # both feet on a 3 degree plane: their line is the plane's, to the feet's sinking (up to ~1 mm over
    # >= 8 cm: 0.0125)
    assert m == pytest.approx(math.tan(math.radians(3.0)), abs=0.0125)


def test_a_run_split_at_touchdowns_carries_the_gradient_bit_for_bit():
    cfg = load_config(overrides={"evaluation.duration": 2.0, "evaluation.dt": 1e-4, **SLOPE, "terrain.slope": -3.0})
    genes = np.random.default_rng(14).random((60, cfg.n_genes))
    genes[:, [26, 28, 30]] = 1.0
    checked = 0
    for g in genes:
        state = start_state(g, cfg)
        for _ in range(3):  # the landing, then the right foot's touchdowns: split at the last one reached
            _, after, stopped = continue_from(g, cfg, state, until="right", min_swing=0.05)
            if not stopped:
                break
            state = after
        if state.values[S_GRADIENT] == 0.0:  # no gradient sensed before the split
            continue
        rest, _, _ = continue_from(g, cfg, state)
        whole = simulate(g, cfg)
        assert (rest.fitness, rest.fell, rest.t_end) == (whole.fitness, whole.fell, whole.t_end)
        checked += 1
    assert checked >= 3


def test_a_network_encodes_with_a_neutral_schedule():
    cfg = load_config(overrides=SLOPE)
    genes = np.random.default_rng(2).random((1, cfg.n_genes))
    genes[0, N_BALANCE + 1:] = 0.5
    genes[0, N_BALANCE] = 0.5
    from cpgwalk.cpg.genome import Network
    net = Network.from_params(decode(genes, cfg)[0])
    again = encode_network(net, cfg)
    assert np.allclose(decode(again[None, :], cfg)[0][:P_TAU + 20], decode(genes, cfg)[0][:P_TAU + 20])


def _walking_genes(cfg, seed: int = 21) -> np.ndarray:
    genes = np.random.default_rng(seed).random(cfg.n_genes)
    genes[[26, 28, 30]] = 1.0
    return genes


def test_the_host_cpg_senses_the_gradient_from_the_joint_angles_and_the_tilt():
    """`WarmCpg` (MuJoCo's loop, the Gymnasium policy): neutral, the balance layout's CPG; at a touchdown
    the gradient of the line through the feet that eq. 1.3 places from the sensed angles."""
    from cpgwalk.evaluation.hostcpg import WarmCpg
    cfg = load_config(overrides={**SLOPE, "cpg.slope_filter": 1.0})
    genes = _walking_genes(cfg)
    theta1, hips, knees = 0.05, (np.pi + 0.3, np.pi - 0.25), (0.2, 0.4)
    sensed = np.array([theta1, hips[0], hips[1], knees[0], knees[1]])
    m = feet_line(cfg.body, theta1, hips, knees)
    cpg = WarmCpg(decode(genes[None, :], cfg)[0], cfg)
    assert cpg.advance_sensed(sensed, 0.0, 1.0, np.zeros(0), np.zeros(4), 0.0, 20)  # left in stance
    assert cpg.gradient == 0.0
    assert cpg.advance_sensed(sensed, 1.0, 1.0, np.zeros(0), np.zeros(4), 0.0, 20)  # the right comes down
    assert cpg.gradient == pytest.approx(m, rel=1e-12)
    # neutral: the balance layout's host CPG, the same outputs
    balance = load_config(overrides={"genome.layout": "balance"})
    neutral = _neutral(genes[None, :N_BALANCE])[0]
    a = WarmCpg(decode(neutral[None, :], load_config(overrides=SLOPE))[0], load_config(overrides=SLOPE))
    c = WarmCpg(decode(genes[None, :N_BALANCE], balance)[0], balance)
    for contacts in ((0.0, 1.0), (1.0, 1.0), (1.0, 0.0)):
        assert a.advance_sensed(sensed, *contacts, np.zeros(0), np.zeros(4), 0.0, 30)
        assert c.advance_sensed(sensed, *contacts, np.zeros(0), np.zeros(4), 0.0, 30)
    assert np.array_equal(a.u, c.u) and np.array_equal(a.v, c.v)


def test_mujoco_runs_the_sensed_slope_and_the_hardware_host_names_it():
    from cpgwalk import mujoco as cm
    from cpgwalk.hardware.host import HostCpg
    cfg = load_config(overrides={**SLOPE, "evaluation.duration": 2.0, "evaluation.dt": 1e-4, "terrain.slope": 3.0})
    genes = np.random.default_rng(13).random((200, cfg.n_genes))
    genes[:, [26, 28, 30]] = 1.0
    upright = [g for g in genes if not simulate(g, cfg).fell][:8]  # feet that come down in MuJoCo too
    differ = 0
    for g in upright:
        a = cm.run(g, cfg, record_every=10)
        b = cm.run(_neutral(g[None, :N_BALANCE])[0], cfg, record_every=10)
        assert np.all(np.isfinite(a.hip_x))
        differ += not np.array_equal(a.hip_x, b.hip_x)  # a gradient was sensed and the schedule acted
        if differ:
            break
    assert differ
    genes = genes[0]
    neutral = _neutral(genes[None, :N_BALANCE])[0]
    host = HostCpg(decode(genes[None, :], cfg)[0], cfg)
    assert [x.split(" ")[0] for x in host.unsensed] == ["a3", "a4", "a5"]
    assert "a5" not in " ".join(HostCpg(decode(neutral[None, :], cfg)[0], cfg).unsensed)

"""A repertoire's switching policy (docs/model.md eqs. 5.18, 5.19: `cpg.switch_dwell`, `cpg.switch_margin`,
the checked switches of the file, `cpg.repertoire_mode = "interpolate"`).

Checked against computations that do not use the switching code: the step a switch is made at is
predicted from the contacts and the feet recorded by runs without it (eq. 5.10 by hand, the touchdowns
counted in NumPy) and the controller's run is the run without the switch up to that step and differs
right after it; a switch the graph does not allow leaves the run bit for bit the driving elite's alone;
the first hops are a breadth-first search written out here, the decision a plain-Python transcription
of eq. 5.18 over random cases, the blend NumPy's `np.interp` per column; a blend that holds still is
the first elite's run continued by the blended parameter row (`continue_from` without a repertoire)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from kernels import state_after_steps

from cpgwalk import load_config, simulate
from cpgwalk.config import Repertoire, write_repertoire
from cpgwalk.config.repertoire import first_hops
from cpgwalk.core.rollout import blend_elites, switch_target
from cpgwalk.cpg.genome import Network, decode, load_genome
from cpgwalk.errors import ConfigError
from cpgwalk.evaluation.simulate import continue_from
from cpgwalk.spec.params import N_PARAMS

DATA = Path(__file__).parent.parent / "data" / "robust-study-seed0-best.json"  # tests/data/README.md
BASE = {"genome.layout": "tilt", "start.hip_split": 0.4, "evaluation.dt": 1e-4, "evaluation.duration": 3.0,
        "cpg.slope_min_span": 0.02, "terrain.slope": 3.0}


def _other(genes: np.ndarray, times: int = 1) -> np.ndarray:
    """An elite near the walker: its tonic input u0 and its time constant tau moved."""
    other = genes.copy()
    for _ in range(times):
        other[1] = min(1.0, other[1] + 0.04)
        other[2] = max(0.0, other[2] - 0.03)
    return other


def _with(tmp_path: Path, cfg, slopes, genes, allowed=None, name: str = "rep.json", **cpg):
    rep = Repertoire(np.array(slopes, dtype=float), np.stack(genes), np.zeros(len(genes)),
                     allowed=None if allowed is None else np.array(allowed, dtype=bool))
    write_repertoire(tmp_path / name, rep)
    return cfg.replace(cpg={"repertoire": str(tmp_path / name), **cpg})


def _touchdowns(d) -> np.ndarray:
    """The body steps whose top sees a foot come down (row i against row i - 1), as eq. 5.9 sees them."""
    r, l_ = d["contact_right"] > 0.5, d["contact_left"] > 0.5
    down = (r[1:] & ~r[:-1]) | (l_[1:] & ~l_[:-1])
    return np.flatnonzero(down) + 1


def _gradients(d, cpg) -> np.ndarray:
    """Eq. 5.10 by hand over a record: the sensed gradient after the top of each step (nan: unmeasured; the
    first measurement whole, eq. 5.13)."""
    g, out = math.nan, np.full(len(d["t"]), math.nan)
    for i in range(len(d["t"])):
        on_r, on_l = d["contact_right"][i] > 0.5, d["contact_left"][i] > 0.5
        was_r, was_l = (d["contact_right"][i - 1] > 0.5, d["contact_left"][i - 1] > 0.5) if i else (False, False)
        dx = d["foot_right_x"][i] - d["foot_left_x"][i]
        if ((on_r and not was_r) or (on_l and not was_l)) and on_r and on_l and abs(dx) >= cpg.slope_min_span:
            m = (d["foot_right_y"][i] - d["foot_left_y"][i]) / dx
            g = m if math.isnan(g) else g + cpg.slope_filter * (m - g)
            g = min(max(g, -cpg.slope_limit), cpg.slope_limit)
        out[i] = g
    return out


def _first_difference(a, b, name: str = "y_RH_F") -> int | None:
    differ = np.flatnonzero(a.data[name] != b.data[name])
    return int(differ[0]) if differ.size else None


@pytest.fixture(scope="module")
def walker():
    cfg = load_config(overrides=BASE)
    return cfg, load_genome(DATA, cfg)


def test_a_margin_delays_the_switch_to_the_touchdown_past_the_band(tmp_path, walker):
    """Flat ground, then 3 deg from 0.4 m on: the filtered gradient climbs over several touchdowns (eq. 5.10)
    and the switch to the 3 deg elite waits until it is past the flat elite's band by the margin: later for
    each wider margin, never for one wider than the slope's half."""
    cfg, g0 = walker
    cfg = cfg.replace(terrain={"slope": 0.0, "ramp_x": (cfg.start.hip_x + 0.4,), "ramp_slope": (3.0,)})
    alone = simulate(g0, cfg, record_every=1)
    g = _gradients(alone.data, cfg.cpg)
    down = set(_touchdowns(alone.data).tolist())
    steps = []
    for margin in (0.0, 0.5, 1.0, 2.5):
        edge = 0.5 * math.tan(math.radians(3.0)) + math.tan(math.radians(margin))  # the flat band, widened
        past = np.flatnonzero(np.nan_to_num(g, nan=-1.0) > edge)
        expected = next((int(k) for k in past if int(k) in down), None)  # a switch only at a touchdown
        rep = _with(tmp_path, cfg, [0.0, 3.0], [g0, _other(g0)], name=f"m{margin}.json", switch_margin=margin)
        controller = simulate(g0, rep, record_every=1)
        first = _first_difference(controller, alone)
        if expected is None:
            assert first is None and controller.fitness == alone.fitness
        else:
            assert first == expected + 1  # loaded at the top of step k: row k + 1 is the first to differ
        steps.append(expected)
    assert steps[0] < steps[1] < steps[2] and steps[3] is None


def test_a_switch_the_graph_does_not_allow_is_not_taken(tmp_path, walker):
    cfg, g0 = walker
    alone = simulate(g0, cfg, record_every=10)
    allowed = _with(tmp_path, cfg, [0.0, 3.0], [g0, _other(g0)], name="all.json")
    refused = _with(tmp_path, cfg, [0.0, 3.0], [g0, _other(g0)], allowed=[[1, 0], [1, 1]], name="no.json")
    ignored = refused.replace(cpg={"switch_graph": False})
    assert _first_difference(simulate(g0, allowed, record_every=10), alone) is not None  # it does switch
    r = simulate(g0, refused, record_every=10)
    assert (r.fitness, r.fell, r.t_end) == (alone.fitness, alone.fell, alone.t_end)
    np.testing.assert_array_equal(r.data["hip_x"], alone.data["hip_x"])
    assert _first_difference(simulate(g0, ignored, record_every=10), alone) is not None


@pytest.mark.parametrize("dwell", [0, 2, 5])
def test_a_chain_of_allowed_switches_waits_out_the_dwell_between_its_hops(tmp_path, walker, dwell):
    """0 -> 2 is not allowed, 0 -> 1 -> 2 is: the controller goes to elite 1 at the first measurement and
    on to 2 at the (dwell + 1)-th touchdown after it, counted in the run of elites 0 and 1 alone (which
    stays at 1)."""
    cfg, g0 = walker
    genes = [g0, _other(g0), _other(g0, 2)]
    slopes = [0.0, 1.0, 2.0]
    chain = [[1, 1, 0], [1, 1, 1], [1, 1, 1]]
    held = _with(tmp_path, cfg, slopes[:2], genes[:2], name="held.json", switch_dwell=dwell)  # stays at 1
    full = _with(tmp_path, cfg, slopes, genes, allowed=chain, name="chain.json", switch_dwell=dwell)
    alone = simulate(g0, cfg, record_every=1)
    at_one = simulate(g0, held, record_every=1)
    k1 = _first_difference(at_one, alone) - 1  # the step of the first switch (0 -> 1)
    g = _gradients(at_one.data, cfg.cpg)
    later = [int(k) for k in _touchdowns(at_one.data) if k > k1]
    expected = later[dwell]  # since the switch: touchdown dwell + 1 is the first allowed
    midpoint = 0.5 * (math.tan(math.radians(1.0)) + math.tan(math.radians(2.0)))
    assert g[k1] > midpoint and g[expected] > midpoint  # elite 2 is wanted from the first measurement on
    controller = simulate(g0, full, record_every=1)
    assert _first_difference(controller, at_one) == expected + 1
    np.testing.assert_array_equal(controller.data["hip_x"][:expected + 1], at_one.data["hip_x"][:expected + 1])


def test_first_hops_are_the_shortest_chains_of_allowed_switches():
    allowed = np.array([[1, 1, 0, 0, 0],   # 0 -> 1
                        [1, 1, 1, 0, 0],   # 1 -> 0, 2
                        [0, 1, 1, 1, 0],   # 2 -> 1, 3
                        [0, 0, 0, 1, 0],   # 3 -> nothing
                        [1, 0, 0, 0, 1]], dtype=bool)  # 4 -> 0; nothing leads to 4
    hops = first_hops(allowed, 5)
    by_hand = [[0, 1, 1, 1, 0],
               [0, 1, 2, 2, 1],
               [1, 1, 2, 3, 2],
               [3, 3, 3, 3, 3],
               [0, 0, 0, 0, 4]]
    np.testing.assert_array_equal(hops, by_hand)
    np.testing.assert_array_equal(first_hops(None, 3), [[0, 1, 2]] * 3)


def _decision_by_hand(gradients, hops, active, g, margin):
    """Eq. 5.18 written out: the nearest elite (first of a tie); kept inside the driving elite's band widened
    by the margin; otherwise the first hop towards it."""
    distances = [abs(x - g) for x in gradients]
    wanted = distances.index(min(distances))
    if wanted == active:
        return active
    low = -math.inf if active == 0 else (gradients[active - 1] + gradients[active]) / 2
    high = math.inf if active == len(gradients) - 1 else (gradients[active] + gradients[active + 1]) / 2
    if margin > 0 and low - margin <= g <= high + margin:
        return active
    return int(hops[active][wanted])


def test_the_switch_decision_is_eq_5_18_over_random_cases():
    rng = np.random.default_rng(3)
    for _ in range(400):
        k = int(rng.integers(1, 7))
        gradients = np.sort(rng.choice(np.linspace(-0.15, 0.15, 31), size=k, replace=False))
        allowed = rng.random((k, k)) < 0.6
        hops = first_hops(allowed, k)
        rows = np.zeros((k, 1 + N_PARAMS + 2 + k))
        rows[:, 0] = gradients
        rows[:, 1 + N_PARAMS + 2:] = hops
        active = int(rng.integers(0, k))
        g = float(rng.uniform(-0.2, 0.2))
        margin = float(rng.choice([0.0, 0.005, 0.02]))
        assert switch_target(rows, active, g, margin, 1 + N_PARAMS + 2) == \
            _decision_by_hand(list(gradients), hops, active, g, margin)


def test_the_blend_is_linear_interpolation_per_column():
    rng = np.random.default_rng(5)
    for k in (1, 2, 4):
        rows = rng.normal(size=(k, 1 + N_PARAMS + 3 + k))
        rows[:, 0] = np.sort(rng.uniform(-0.1, 0.1, size=k))
        rows[:, 1:5] = np.abs(rows[:, 1:5]) + 0.05  # positive time constants
        for g in (-0.2, *rng.uniform(-0.12, 0.12, size=6), rows[0, 0], rows[-1, 0], 0.2):
            params, weights = np.empty(N_PARAMS), np.empty(3)
            blend_elites(rows, float(g), params, weights, np.empty(8), np.empty(8), 1e-4, 0.5)
            want = np.array([np.interp(g, rows[:, 0], rows[:, c]) for c in range(1, 1 + N_PARAMS + 3)])
            np.testing.assert_allclose(np.concatenate([params, weights]), want, rtol=1e-12, atol=1e-12)
            at_elite = np.flatnonzero(rows[:, 0] == g)
            if at_elite.size:  # at an elite's own gradient, its row exactly
                np.testing.assert_array_equal(params, rows[at_elite[0], 1:1 + N_PARAMS])


def test_a_blend_that_holds_still_is_the_blended_row_continued(tmp_path, walker):
    """slope_filter 0: the first measurement (taken whole, eq. 5.13) is the only one, so the blend changes
    once: the first elite's run to that step, then the row blended at that gradient from its state."""
    cfg, g0 = walker
    cfg = cfg.replace(cpg={"slope_filter": 0.0})
    g1 = _other(g0)
    rep = _with(tmp_path, cfg, [0.0, 5.0], [g0, g1], repertoire_mode="interpolate")
    alone = simulate(g0, cfg, record_every=1)
    controller = simulate(g0, rep, record_every=1)
    k = _first_difference(controller, alone) - 1
    g = _gradients(alone.data, cfg.cpg)[k]
    assert 0.0 < g < math.tan(math.radians(5.0)) and math.isnan(_gradients(alone.data, cfg.cpg)[k - 1])
    p0, p1 = decode(g0, cfg)[0], decode(g1, cfg)[0]
    w = g / math.tan(math.radians(5.0))
    blended = p0 + w * (p1 - p0)
    reference, _, _ = continue_from(Network.from_params(blended), cfg, state_after_steps(g0, cfg, k),
                                    record_every=1)
    np.testing.assert_allclose(controller.data["hip_x"][k:], reference.data["hip_x"], rtol=0, atol=1e-9)
    assert controller.fell == reference.fell


def test_the_host_cpg_keeps_the_dwell_and_the_graph(tmp_path, walker):
    """`WarmCpg` (MuJoCo, Gymnasium) makes the kernel's decisions: a disallowed switch refused, a
    switch made only at a touchdown once the dwell is over."""
    from cpgwalk.evaluation.hostcpg import WarmCpg
    cfg, g0 = walker
    theta1, hips, knees = 0.07, (np.pi + 0.3, np.pi - 0.3), (0.0, 0.0)  # straight legs tilted: a 4 deg line
    sensed = np.array([theta1, hips[0], hips[1], knees[0], knees[1]])
    refused = _with(tmp_path, cfg, [0.0, 5.0], [g0, _other(g0)], allowed=[[1, 0], [1, 1]], name="no.json")
    cpg = WarmCpg(decode(g0, cfg)[0], refused)
    cpg.advance_sensed(sensed, 0.0, 1.0, np.zeros(0), np.zeros(4), 0.0, 1)
    cpg.advance_sensed(sensed, 1.0, 1.0, np.zeros(0), np.zeros(4), 0.0, 1)  # a touchdown measures 4 deg
    assert cpg.gradient > math.tan(math.radians(2.5)) and cpg.active == 0
    dwelling = _with(tmp_path, cfg, [0.0, 5.0], [g0, _other(g0)], name="d.json", switch_dwell=1)
    cpg = WarmCpg(decode(g0, cfg)[0], dwelling)
    cpg.advance_sensed(sensed, 0.0, 1.0, np.zeros(0), np.zeros(4), 0.0, 1)  # the left down: no line yet
    cpg.since_switch = 0  # as just after a switch
    cpg.advance_sensed(sensed, 1.0, 1.0, np.zeros(0), np.zeros(4), 0.0, 1)  # touchdown 1: within the dwell
    assert cpg.active == 0
    cpg.advance_sensed(sensed, 1.0, 0.0, np.zeros(0), np.zeros(4), 0.0, 1)
    cpg.advance_sensed(sensed, 1.0, 1.0, np.zeros(0), np.zeros(4), 0.0, 1)  # touchdown 2: switched
    assert cpg.active == 1


@pytest.mark.parametrize("override, words", [
    ({"cpg.switch_margin": -1.0}, "cpg.switch_margin"),
    ({"cpg.switch_margin": 50.0}, "[0, 45)"),
    ({"cpg.switch_dwell": 1.5}, "whole number"),
    ({"cpg.repertoire_mode": "blend"}, "allowed: switch, interpolate"),
])
def test_bad_switching_settings_are_refused_in_one_line(override, words):
    with pytest.raises(ConfigError, match=None) as err:
        load_config(overrides=override)
    assert words in str(err.value) and "\n" not in str(err.value)


def test_a_bad_graph_in_the_file_is_refused_in_one_line(tmp_path, walker):
    cfg, g0 = walker
    rep = _with(tmp_path, cfg, [0.0, 3.0], [g0, g0])
    text = (tmp_path / "rep.json").read_text().replace('"record"', '"switches": [[1, 0]], "record"')
    (tmp_path / "rep.json").write_text(text)
    with pytest.raises(ConfigError, match="switches must be a 2 x 2 list of 0 and 1"):
        simulate(g0, rep)


def test_mujoco_replays_a_refused_switch_as_the_walker_alone(tmp_path, walker):
    """MuJoCo's loop (`WarmCpg`) keeps the graph: a repertoire whose one switch is refused walks in MuJoCo
    exactly as the walker without a repertoire; with the graph ignored it switches and walks otherwise."""
    from cpgwalk import mujoco as cm
    cfg, g0 = walker
    cfg = cfg.replace(evaluation={"duration": 2.0})
    refused = _with(tmp_path, cfg, [0.0, 3.0], [g0, _other(g0)], allowed=[[1, 0], [1, 1]], name="no.json")
    alone = cm.run(g0, cfg, record_every=10)
    kept = cm.run(g0, refused, record_every=10)
    free = cm.run(g0, refused.replace(cpg={"switch_graph": False}), record_every=10)
    np.testing.assert_array_equal(kept.hip_x, alone.hip_x)
    assert not np.array_equal(free.hip_x, alone.hip_x)

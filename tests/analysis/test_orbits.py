"""The stability answer of a long walk and a twin's (analysis.orbits): the rule on sequences whose dynamics
are known by hand (a settling period-2 orbit, the logistic map at r = 4, an irrational rotation, a slow
spiral onto a fixed point), and on real walks against the finite-difference multipliers where those decide."""

import math

import numpy as np
import pytest

from cpgwalk import load_config
from cpgwalk.analysis import orbits


def test_a_sequence_that_settles_onto_a_period_two_orbit_is_one():
    k = np.arange(80)[:, None]
    states = np.hstack([0.1 * (-1.0) ** k + 0.5 ** k, 0.2 + 0.0 * k])  # the transient halves each stride
    period, best, mismatch = orbits.settled(states)
    assert (period, best) == (2, 2) and mismatch == pytest.approx(0.5 ** 40 - 0.5 ** 42, rel=1e-9)
    assert orbits.settled(states[:, :1] + np.sin(k))[0] is None
    # a resolution of the section (a step's change) loosens the tolerance: 4 x 1e-3 takes a 1e-3 wobble
    wobble = np.hstack([0.1 * (-1.0) ** k + 1e-3 * np.cos(2.2 * k), 0.0 * k])
    assert orbits.settled(wobble)[0] is None and orbits.settled(wobble, resolution=1e-3)[0] == 2


def _logistic(x0: float, n: int) -> np.ndarray:
    x = [x0]
    for _ in range(n - 1):
        x.append(4.0 * x[-1] * (1.0 - x[-1]))
    return np.array(x)[:, None]


def test_the_logistic_map_at_r_4_is_chaotic():
    a, b = _logistic(0.3, 60), _logistic(0.3 + 1e-12, 60)
    assert orbits.settled(a)[0] is None
    kind, (first, last) = orbits.twin_kind(a, b)
    assert kind == "chaotic" and last > 1e3 * first


def test_an_irrational_rotation_is_quasi_periodic():
    w = 2 * math.pi * (math.sqrt(5) - 1) / 2
    k = np.arange(80)
    a = np.stack([np.cos(w * k), np.sin(w * k)], axis=1)
    b = np.stack([np.cos(w * k + 1e-9), np.sin(w * k + 1e-9)], axis=1)  # the twin: the same circle, a phase on
    assert orbits.settled(a)[0] is None
    assert not orbits.still_settling(a, orbits.settled(a)[1])
    assert orbits.twin_kind(a, b)[0] == "quasi-periodic"


def test_a_slow_spiral_onto_a_fixed_point_is_a_settling_orbit():
    k = np.arange(80)
    r = 0.9 ** k  # multiplier 0.9: after 40 strides still 1.5e-2 away, far above ORBIT_SETTLED
    a = np.stack([r * np.cos(k), r * np.sin(k)], axis=1)
    period, best, _ = orbits.settled(a)
    assert period is None and orbits.still_settling(a, best)


def test_a_walk_that_falls_has_no_attracting_orbit():
    def walk(cfg):
        return True, 3.2, np.zeros((0, 6)), 0.0
    answer = orbits.orbit_answer(walk, load_config())
    assert (answer.stable, answer.kind, answer.duration) == (False, "falls", 3.2)


def test_what_the_walk_shows_comes_first_then_the_multipliers_then_the_twin():
    """orbit_answer's order on walks made by hand: settled (yes, whatever the multipliers say), unsettled with
    the multipliers' answer, unsettled without one (the twin: a rotation's twin stays beside it)."""
    w = 2 * math.pi * (math.sqrt(5) - 1) / 2
    k = np.arange(80)
    circle = np.stack([np.cos(w * k), np.sin(w * k)], axis=1)
    walks = {0.0: circle, 1e-9: np.stack([np.cos(w * k + 1e-9), np.sin(w * k + 1e-9)], axis=1)}
    cfg = load_config()

    def walk(c):
        return False, 60.0, walks[round(c.start.hip_height - cfg.start.hip_height, 12)], 1e-5

    fixed = np.ones((80, 2))
    answer = orbits.orbit_answer(lambda c: (False, 60.0, fixed, 1e-5), cfg, multipliers=False)
    assert (answer.stable, answer.kind) == (True, "period-1 orbit")
    assert orbits.orbit_answer(walk, cfg, multipliers=True).kind == "unsettled, by the multipliers"
    answer = orbits.orbit_answer(walk, cfg)
    assert (answer.stable, answer.kind) == (False, "quasi-periodic")


def test_a_real_walk_gets_a_yes_or_no():
    """A stepping walker (tests/data/robust-study-seed0-best.json, the time-step study's seed 0: the first
    seed, not one picked) at the fine step: the section walk at the touchdowns' own steps, the resolution a
    step's change, and an answer that is yes or no."""
    from pathlib import Path

    from cpgwalk.analysis import floquet
    from cpgwalk.cpg.genome import load_genome
    cfg = load_config(preset="robust", overrides={"evaluation.dt": 1e-5, "ground.touchdown": "first-step"})
    genes = load_genome(Path(__file__).parent.parent / "data" / "robust-study-seed0-best.json", cfg)
    fell, _, states, resolution = floquet.section_walk(genes, cfg.replace(evaluation={"duration": 20.0}))
    assert not fell and len(states) >= 12 and 0.0 < resolution < 0.01
    answer = orbits.orbit_answer(lambda c: floquet.section_walk(genes, c), cfg)
    assert answer is not None and answer.stable in (True, False)

"""Starting an evaluation from a recorded state continues it bit for bit; pushes change the momentum."""

import numpy as np
import pytest

from cpgwalk import load_config, networks, simulate
from cpgwalk.core.layout import CHANNELS
from cpgwalk.evaluation.simulate import continue_from, start_state


@pytest.mark.parametrize("preset", ["original", "paper"])
def test_restart_from_a_recorded_state_is_bit_for_bit(preset):
    cfg = load_config(preset=preset, overrides={"evaluation.duration": 3.0})
    net = networks.original_best()
    full = simulate(net, cfg, record_every=100)
    s0 = start_state(net, cfg)
    assert s0.step == 0 and s0.hip_y == full.hip_y[0] and s0.theta1 == full.theta1[0]
    # from the start, no stop: simulate itself
    whole, _, event = continue_from(net, cfg, s0, record_every=100)
    assert not event and whole.fitness == full.fitness and whole.t_end == full.t_end
    for ch in CHANNELS:
        assert np.array_equal(whole.data[ch], full.data[ch], equal_nan=True), ch
    # stop at the first right touchdown after a swing, then go on from there
    head, s1, event = continue_from(net, cfg, s0, until="right")
    assert event and 0 < s1.step and s1.contact_r == 1.0
    tail, s2, _ = continue_from(net, cfg, s1, record_every=100)
    assert (tail.fitness, tail.fell, tail.t_end, tail.hip_y_max) == (full.fitness, full.fell, full.t_end,
                                                                      full.hip_y_max)
    first = np.searchsorted(full.t, tail.t[1] - 1e-12)
    for ch in CHANNELS:
        assert np.array_equal(tail.data[ch][1:], full.data[ch][first:first + len(tail.t) - 1], equal_nan=True), ch
    assert s2.step == round(full.t_end / cfg.evaluation.dt)


@pytest.mark.parametrize("preset", ["original", "paper"])
def test_a_push_changes_the_momentum_by_the_impulse(preset):
    cfg = load_config(preset=preset, overrides={"evaluation.duration": 2.0})
    net = networks.original_best()
    _, s1, _ = continue_from(net, cfg, start_state(net, cfg), until="right")
    mass = cfg.body.m + 2 * (cfg.body.m1 + cfg.body.m2)
    pushed = s1.pushed(0.05, cfg)
    assert pushed.mom_x - s1.mom_x == pytest.approx(0.05, rel=1e-12)
    if preset == "original":
        assert pushed.vel_x - s1.vel_x == pytest.approx(0.05 / mass, rel=1e-12)
    # one step later the momenta still differ by the impulse, up to the step's force difference
    one = cfg.replace(evaluation={"duration": (s1.step + 1) * cfg.evaluation.dt})
    _, a, _ = continue_from(net, one, s1)
    _, b, _ = continue_from(net, one, pushed)
    assert b.step == a.step == s1.step + 1
    assert b.mom_x - a.mom_x == pytest.approx(0.05, rel=0.05)

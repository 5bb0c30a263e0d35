"""Where a touchdown fixes the contact's anchor (docs/model.md §4, eqs. 4.1 and 4.1b), against the crossing
worked out by hand for a foot on a straight line, and the consequence for the whole model: with the anchor at
the crossing, the depth of the spring's rest no longer follows the step grid."""

from __future__ import annotations

import numpy as np
import pytest

from cpgwalk import load_config, networks, simulate
from cpgwalk.core.contact import ground_force

KX, KY, BX, BY, MU = 3000.0, 30000.0, 10.0, 100.0, 1.0


def first_contact(y0: float, vx: float, vy: float, dt: float, crossing: bool, ground_y: float = 0.0):
    """A foot from (0, y0) at constant (vx, vy), sampled every dt: the anchor of its first sample at or below
    ground_y, and that sample's time (s)."""
    for k in range(1, 10_000):
        x, y = vx * k * dt, y0 + vy * k * dt
        contact, ax, ay, _, fy, _ = ground_force(False, 0.0, 0.0, x, y, vx, vy, ground_y, KX, 1 / KX, KY, BX, BY,
                                                  MU, True, crossing, dt)
        if contact:
            return ax, ay, k * dt
    raise AssertionError("no touchdown")


@pytest.mark.parametrize("vx, vy", [(0.3, -0.4), (-0.2, -1.5), (0.0, -0.05)])
def test_the_crossing_anchor_is_where_the_straight_path_meets_the_ground(vx, vy):
    dt = 1e-3
    for phase in np.linspace(0.0, 0.999, 37):  # the crossing anywhere within a step
        y0 = -vy * dt * (3 + phase)  # the crossing at t = (3 + phase) dt, by hand: y0 + vy t = 0
        t_cross = y0 / -vy
        ax, ay, _ = first_contact(y0, vx, vy, dt, crossing=True)
        assert ay == 0.0
        assert ax == pytest.approx(vx * t_cross, abs=1e-15 + 1e-12 * abs(vx * t_cross))


def test_the_first_step_anchor_lies_below_the_ground_by_a_sawtooth_of_the_step_grid():
    vx, vy, dt = 0.3, -0.4, 1e-3
    depths = []
    for phase in np.linspace(0.01, 0.99, 37):  # strictly inside the step (at 0 the crossing is a sample)
        y0 = -vy * dt * (3 + phase)
        ax, ay, t = first_contact(y0, vx, vy, dt, crossing=False)
        assert (ax, ay) == pytest.approx((vx * t, y0 + vy * t), abs=1e-15)  # the sample itself (eq. 4.1)
        depths.append(-ay)
    depths = np.array(depths)
    # the depth runs from one step's fall down to 0 as the crossing moves through the step
    assert depths.min() >= 0.0 and depths.max() <= -vy * dt + 1e-15
    assert depths.max() - depths.min() > 0.9 * -vy * dt
    assert np.all(np.diff(depths) <= 1e-15)


def test_a_foot_that_does_not_come_down_crosses_where_it_is_and_one_below_at_the_steps_start_there():
    dt = 1e-3
    # moving up or sideways under a ground that rose: the anchor on the ground, under the foot
    contact, ax, ay, *_ = ground_force(False, 0.0, 0.0, 0.2, -0.001, 0.5, 0.1, 0.0, KX, 1 / KX, KY, BX, BY, MU, True,
                                       True, dt)
    assert contact and (ax, ay) == (0.2, 0.0)
    # deeper than the step's fall: back one whole step along the path
    contact, ax, ay, *_ = ground_force(False, 0.0, 0.0, 0.2, -0.01, 0.5, -1.0, 0.0, KX, 1 / KX, KY, BX, BY, MU, True,
                                       True, dt)
    assert contact and ax == pytest.approx(0.2 - 0.5 * dt, abs=1e-15) and ay == 0.0


def _stand(touchdown: str, drop: float, dt: float) -> float:
    """The hip's height (m) at 0.4 s, 0.2 s after the release, of the `paper` body under the stored network:
    it falls 2 cm onto its feet, from `drop` m higher than the preset's start."""
    cfg = load_config(preset="paper", overrides={
        "ground.touchdown": touchdown, "evaluation.dt": dt, "evaluation.duration": 0.4,
        "start.hip_height": load_config(preset="paper").start.hip_height + drop})
    r = simulate(networks.original_best(), cfg, record_every=1)
    return float(r.hip_y[-1])


def test_with_the_anchor_at_the_crossing_the_landing_no_longer_follows_the_step_grid():
    """The body dropped from heights a fraction of one step's fall apart, at a coarse step (5e-4 s: the feet
    land at ~0.63 m/s, 0.31 mm a step): at the first step below the ground the spring's rest lies where the
    step grid put it, and the hip's height after landing follows the drop height with a sawtooth of about that
    depth; at the crossing the landing is the same whatever the drop."""
    dt = 5e-4
    drops = np.linspace(0.0, 0.0006, 13)  # two steps' fall
    spread = {}
    for touchdown in ("first-step", "crossing"):
        h = np.array([_stand(touchdown, d, dt) for d in drops])
        assert np.all(np.isfinite(h))
        spread[touchdown] = float(np.ptp(h))
    assert spread["first-step"] > 0.15e-3, spread  # about one step's fall (0.31 mm)
    assert spread["crossing"] < 0.3 * spread["first-step"], spread

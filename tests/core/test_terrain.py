"""The ground profile p(x) (docs/model.md §4): the kernels' terms against an independent computation, the
ramps' geometry worked out by hand, and a ramp that physics cannot tell from a plane."""

import math

import naive
import numpy as np
import pytest

from cpgwalk import load_config, networks, simulate
from cpgwalk.errors import ConfigError
from cpgwalk.evaluation.pack import ground_profile

EVERY_TERM = {"terrain.slope": 1.5, "terrain.fourier_a": [0.004, -0.001], "terrain.fourier_b": [0.002, 0.003],
              "terrain.wavelength": 0.7, "terrain.step_x": [0.2, 0.9], "terrain.step_height": [0.01, -0.004],
              "terrain.ramp_x": [-0.4, 0.5, 1.2], "terrain.ramp_slope": [5.0, -2.0, 0.0]}


def test_the_kernels_profile_matches_the_naive_one_with_every_term():
    cfg = load_config(preset="paper", overrides=EVERY_TERM)
    xs = np.linspace(-2.0, 3.0, 1001)
    want = np.array([naive.ground(float(x), cfg) for x in xs])
    np.testing.assert_allclose(ground_profile(cfg, xs), want, rtol=0, atol=1e-14)


def test_a_ramp_is_a_kink_with_the_configured_slope_beyond_it():
    cfg = load_config(preset="paper", overrides={"terrain.slope": 2.0, "terrain.ramp_x": [0.5, 1.5],
                                                "terrain.ramp_slope": [-4.0, 3.0]})
    h = 1e-6
    for x, angle in ((0.0, 2.0), (1.0, -4.0), (2.0, 3.0)):  # the gradient on each piece: tan(its slope)
        y_minus, y_plus = ground_profile(cfg, np.array([x - h, x + h]))
        assert (y_plus - y_minus) / (2 * h) == pytest.approx(math.tan(math.radians(angle)), abs=1e-8)
    for edge in (0.5, 1.5):  # no jump at a ramp
        before, after = ground_profile(cfg, np.array([edge - 1e-12, edge]))
        assert abs(after - before) < 1e-11
    # by hand: 0.5 tan 2° + 1.0 tan(-4°) + 0.5 tan 3° at x = 2
    want = 0.5 * math.tan(math.radians(2.0)) + math.tan(math.radians(-4.0)) + 0.5 * math.tan(math.radians(3.0))
    assert float(ground_profile(cfg, 2.0)) == pytest.approx(want, abs=1e-15)


def test_a_ramp_behind_the_start_walks_as_the_plane_of_its_slope():
    """A ramp to 3° at x = -50 m makes the ground under the walker the 3° plane raised by 50 tan 3°: the
    placing and every force are measured from p(x), so the gait is the plane's (to rounding; the kernels'
    rough-ground variant against its plane variant)."""
    net = networks.original_best()
    base = {"evaluation.duration": 3.0}
    plane = simulate(net, load_config(preset="original", overrides={**base, "terrain.slope": 3.0}), record_every=100)
    ramp = simulate(net, load_config(preset="original", overrides={**base, "terrain.ramp_x": [-50.0],
                                                                   "terrain.ramp_slope": [3.0]}), record_every=100)
    assert ramp.fell == plane.fell
    assert ramp.fitness == pytest.approx(plane.fitness, abs=1e-6)
    lift = 50.0 * math.tan(math.radians(3.0))
    np.testing.assert_allclose(ramp.hip_y - lift, plane.hip_y, atol=1e-6)


@pytest.mark.parametrize(("overrides", "message"), [
    ({"terrain.ramp_x": [0.5, 1.0], "terrain.ramp_slope": [2.0]}, "terrain.ramp_slope has 1 values"),
    ({"terrain.ramp_x": [1.0, 0.5], "terrain.ramp_slope": [2.0, 1.0]}, "terrain.ramp_x = [1.0, 0.5] is invalid"),
    ({"terrain.ramp_x": [1.0], "terrain.ramp_slope": [50.0]}, "terrain.ramp_slope = [50.0] is invalid"),
])
def test_bad_ramps_are_refused_in_one_line(overrides, message):
    with pytest.raises(ConfigError, match=message.replace("[", r"\[").replace("]", r"\]")) as err:
        load_config(preset="paper", overrides=overrides)
    assert "\n" not in str(err.value)

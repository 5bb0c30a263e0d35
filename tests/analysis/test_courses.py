"""Courses whose slope changes along the way: the ground's slope checked by finite differences of the
packed profile p(x), and the sweep against single `simulate` runs of the same ground."""

import json
import math

import numpy as np
import pytest

from cpgwalk import load_config, networks, simulate
from cpgwalk.analysis.courses import COURSE_DISTANCE, COURSE_STARTS, COURSES, Course, course_sweep, course_walked
from cpgwalk.evaluation.pack import ground_profile
from cpgwalk.evaluation.simulate import record_interval


@pytest.mark.parametrize("course", COURSES, ids=lambda c: c.name)
def test_a_course_slope_swings_between_plus_and_minus_its_steepest_from_the_named_start(course):
    cfg = load_config(preset="paper", overrides={"terrain.slope": 0.0})
    x0 = cfg.start.hip_x
    ground = cfg.replace(terrain=course.terrain(x0))
    x = x0 + np.linspace(0.0, 2.0 * course.wavelength, 40001)
    slope = np.gradient(ground_profile(ground, x), x)  # dp/dx, central differences
    steepest = math.tan(math.radians(course.max_slope))
    assert np.max(slope) == pytest.approx(steepest, rel=1e-4) and np.min(slope) == pytest.approx(-steepest, rel=1e-4)
    # worked out by hand: at the start, uphill = +steepest, crest and hollow = 0 (then falling or rising)
    at_start = {"uphill": steepest, "crest": 0.0, "downhill": -steepest, "hollow": 0.0}[course.start]
    assert slope[0] == pytest.approx(at_start, abs=1e-3 * steepest)
    quarter = np.searchsorted(x, x0 + course.wavelength / 4)
    after = {"uphill": 0.0, "crest": -steepest, "downhill": 0.0, "hollow": steepest}[course.start]
    assert slope[quarter] == pytest.approx(after, abs=1e-3 * steepest)
    # half a wavelength on, the slope is the start's reversed
    half = np.searchsorted(x, x0 + course.wavelength / 2)
    assert slope[half] == pytest.approx(-at_start, abs=1e-3 * steepest)


def test_the_courses_cover_every_start_at_each_wavelength_and_steepness():
    assert {(c.start, c.wavelength, c.max_slope) for c in COURSES} == {
        (s, w, m) for s in COURSE_STARTS for w in (1.0, 2.0) for m in (3.0, 5.0)}
    assert course_walked(False, COURSE_DISTANCE) and not course_walked(False, COURSE_DISTANCE - 1e-9)
    assert not course_walked(True, 5.0)


def test_a_flat_course_is_the_flat_ground_and_the_sweep_is_single_runs():
    cfg = load_config(preset="original", overrides={"evaluation.duration": 3.0})
    net = networks.original_best()
    every = record_interval(cfg, 0.01)  # the sweep's recording interval: the distance is read from the record
    flat = simulate(net, cfg, record_every=every)
    level = course_sweep(net, cfg, [Course("uphill", 2.0, max_slope=0.0)])[0]
    assert level["fell"] == flat.fell and level["distance"] == pytest.approx(flat.distance, abs=1e-12)
    rows = course_sweep(net, cfg, COURSES[:2])
    for course, row in zip(COURSES[:2], rows, strict=True):
        single = simulate(net, cfg.replace(terrain=course.terrain(cfg.start.hip_x)), record_every=every)
        assert row["course"] == course.name and row["fell"] == single.fell
        assert row["distance"] == pytest.approx(single.distance, abs=1e-12)
        assert row["walked"] == course_walked(single.fell, single.distance)


def test_analyze_reports_the_courses_and_the_command_can_skip_them(capsys):
    from cpgwalk.cli.main import main
    args = ["analyze", "--network", "original-best", "--preset", "original", "--duration", "2", "--no-slopes",
            "--no-stability", "--no-pushes", "--no-roughness", "--json"]
    assert main(args) == 0
    out = json.loads(capsys.readouterr().out)
    assert [row["course"] for row in out["courses"]] == [c.name for c in COURSES]
    assert out["courses_walked"] == sum(row["walked"] for row in out["courses"])
    assert main(args + ["--no-courses"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["courses"] == [] and out["courses_walked"] == 0
    assert main(args[:-1]) == 0
    assert "courses walked" in capsys.readouterr().out


def test_the_random_battery_is_slope_sequences_of_the_stated_draws():
    """`random_courses`: the packed ground's slope (finite differences of p(x)) is each piece's slope away from
    its changes, a smooth change passes through the slopes between; the pieces and slopes are in range."""
    from cpgwalk.evaluation.courses import SMOOTH_SPAN, random_courses
    battery = random_courses()
    assert len(battery) == 24 and sum(c.smooth for c in battery) == 12
    again = random_courses()
    assert battery == again and random_courses(seed=1) != battery  # the draws are the seed's
    cfg = load_config(preset="paper", overrides={"terrain.slope": 0.0})
    x0 = cfg.start.hip_x
    for course in battery:
        assert all(abs(s) <= 5.0 for s in course.slopes) and len(course.slopes) == len(course.changes) + 1
        pieces = np.diff([0.0, *course.changes])
        assert pieces.min() >= 0.5 - 1e-3 and pieces[1:].max() <= 2.0 + 1e-3 and course.changes[-1] < 5.0
        ground = cfg.replace(terrain=course.terrain(x0))
        d = np.linspace(0.01, 5.0, 2000)
        slope = np.degrees(np.arctan(np.gradient(ground_profile(ground, x0 + d), d)))
        away = np.min(np.abs(d[:, None] - np.array(course.changes)[None, :]), axis=1) > 0.5 * SMOOTH_SPAN + 0.01
        expected = np.array([course.slope_at(v) for v in d])
        np.testing.assert_allclose(slope[away], expected[away], atol=1e-6)
        if course.smooth:  # within a change, between the slopes either side of it
            for k, at in enumerate(course.changes):
                near = np.abs(d - at) < 0.5 * SMOOTH_SPAN - 0.01
                lo, hi = sorted(course.slopes[k:k + 2])
                assert np.all((slope[near] >= lo - 1e-6) & (slope[near] <= hi + 1e-6))

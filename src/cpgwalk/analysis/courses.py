"""Courses walked: `course_sweep` over the sixteen courses of `cpgwalk.evaluation.courses` (ground whose
slope changes along the way, the paper's future work)."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from ..config import Config
from ..evaluation.courses import (  # noqa: F401 (the courses, named here too)
    COURSE_DISTANCE,
    COURSE_SLOPES,
    COURSE_STARTS,
    COURSE_WAVELENGTHS,
    COURSES,
    Course,
    course_walked,
)


def course_sweep(subject, config: Config, courses: Sequence[Course] = COURSES,
                 simulator=None) -> list[dict[str, Any]]:
    """Fall, distance (hip displacement, m) and whether it was walked (`course_walked`), of `subject`
    (Network or genes) on each course in place of the configured ground's Fourier terms, by
    `stats.terrain_sweep`. simulator: what evaluates in place of `simulate` (`gait.Simulator`)."""
    from .stats import terrain_sweep
    runs = terrain_sweep(subject, config, [course.terrain(config.start.hip_x) for course in courses],
                         simulator=simulator)
    return [{"course": course.name, "start": course.start, "wavelength": course.wavelength,
             "max_slope": course.max_slope, "fell": bool(r.fell), "distance": float(r.distance),
             "walked": course_walked(r.fell, r.distance)} for course, r in zip(courses, runs, strict=True)]

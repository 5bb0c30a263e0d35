"""Courses: ground whose slope changes along the way (the paper's future work), built from the model's
own terrain terms. A course is one long-wavelength Fourier term (docs/model.md §4),
p(x) = A sin(2 pi (x - x0) / lambda + phi), x0 the hip's x at placing, whose slope p'(x) swings between
+max_slope and -max_slope degrees every wavelength. Every gait meets the same sixteen courses: two
steepest slopes (the target's 5 degrees and a gentler 3) and two wavelengths, each entered at four phases
(uphill, at a crest, downhill, in a hollow)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

COURSE_SLOPES = (3.0, 5.0)        # deg: the steepest slope along a course; 5: the target's slope range
COURSE_WAVELENGTHS = (2.0, 1.0)   # m: the slope changes sign every half wavelength
COURSE_DISTANCE = 1.0             # m: a course is walked with no fall and this much hip progress, half the
#                                   longer wavelength, so that it meets both an uphill and a downhill part
# deg: where along the profile the walker starts; 0: on the steepest uphill part
COURSE_STARTS = {"uphill": 0.0, "crest": 90.0, "downhill": 180.0, "hollow": 270.0}


@dataclass(frozen=True)
class Course:
    """A profile of one Fourier term whose slope at distance d ahead of the start is
    tan(slope(d)) = tan(max_slope) cos(2 pi d / wavelength + phase), phase = COURSE_STARTS[start]."""

    start: str            # the COURSE_STARTS name of the phase
    wavelength: float     # m
    max_slope: float = 5.0  # deg

    @property
    def name(self) -> str:
        return f"±{self.max_slope:g}° {self.start} {self.wavelength:g} m"

    def terrain(self, start_x: float = 0.0) -> dict[str, Any]:
        """The `[terrain]` values of the course for a walker placed at x = start_x (m): its Fourier term
        (a configured slope and steps stay). A sin(k x + psi) = A sin(psi) cos(k x) + A cos(psi) sin(k x),
        with A k = tan(max_slope), k = 2 pi / lambda and psi = phase - k start_x."""
        k = 2.0 * math.pi / self.wavelength
        amplitude = math.tan(math.radians(self.max_slope)) / k
        phase = math.radians(COURSE_STARTS[self.start]) - k * start_x
        return {"fourier_a": (amplitude * math.sin(phase),), "fourier_b": (amplitude * math.cos(phase),),
                "wavelength": self.wavelength}


COURSES: tuple[Course, ...] = tuple(Course(start, wavelength, steepest) for steepest in COURSE_SLOPES
                                    for wavelength in COURSE_WAVELENGTHS for start in COURSE_STARTS)


def course_walked(fell: bool, distance: float) -> bool:
    """A course is walked with no fall and at least COURSE_DISTANCE m of hip progress."""
    return (not fell) and distance >= COURSE_DISTANCE

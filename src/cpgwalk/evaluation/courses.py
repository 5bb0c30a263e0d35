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

import numpy as np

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


def ramp_terrain(start_x: float, slope: float, ahead: float) -> dict[str, Any]:
    """The `[terrain]` values that turn the ground to `slope` deg beyond start_x + ahead (m): one kink
    (terrain.ramp_x / ramp_slope; the configured slope before it and any Fourier term or step stay)."""
    return {"ramp_x": (float(start_x) + float(ahead),), "ramp_slope": (float(slope),)}


def course_walked(fell: bool, distance: float) -> bool:
    """A course is walked with no fall and at least COURSE_DISTANCE m of hip progress."""
    return (not fell) and distance >= COURSE_DISTANCE


@dataclass(frozen=True)
class SlopeSequence:
    """A course of straight pieces: `slopes` (deg) one after the other, the first from placing, each next
    one from `changes` (m ahead of the start, increasing); `smooth` spreads each change evenly over
    SMOOTH_SPAN m of kinks (SMOOTH_KINKS of them) instead of one kink."""

    name: str
    slopes: tuple[float, ...]
    changes: tuple[float, ...]
    smooth: bool = False

    def terrain(self, start_x: float = 0.0) -> dict[str, Any]:
        """The `[terrain]` values of the course for a walker placed at x = start_x (m): terrain.slope and
        the kinks terrain.ramp_x / ramp_slope (no Fourier term, no step)."""
        xs, slopes = [], []
        for before, after, at in zip(self.slopes[:-1], self.slopes[1:], self.changes, strict=True):
            if self.smooth:
                for k in range(1, SMOOTH_KINKS + 1):
                    xs.append(start_x + at - 0.5 * SMOOTH_SPAN + (k - 0.5) * SMOOTH_SPAN / SMOOTH_KINKS)
                    slopes.append(before + (after - before) * k / SMOOTH_KINKS)
            else:
                xs.append(start_x + at)
                slopes.append(after)
        return {"slope": self.slopes[0], "ramp_x": tuple(xs), "ramp_slope": tuple(slopes), "fourier_a": (),
                "fourier_b": ()}

    def slope_at(self, distance: float) -> float:
        """The slope (deg) of the piece `distance` m ahead of the start (the kinks' middle for a smooth one)."""
        k = int(np.searchsorted(np.asarray(self.changes), distance, side="right"))
        return self.slopes[k]


SMOOTH_SPAN = 0.4    # m: a smooth course's change of slope spread over this
SMOOTH_KINKS = 4     # kinks of a smooth change
RANDOM_SEED = 52     # the random-course battery's generator seed (issue 52's number; not picked by results)


def random_courses(n: int = 24, max_slope: float = 5.0, pieces: tuple[float, float] = (0.5, 2.0),
                   length: float = 5.0, seed: int = RANDOM_SEED) -> tuple[SlopeSequence, ...]:
    """A battery of n courses, half stepped and half smooth: slopes drawn uniformly in +-max_slope (deg, to
    0.1 deg), each piece pieces[0]..pieces[1] m long (uniform), the first change within the first piece's
    length, until `length` m ahead of the start. The same battery for every controller (numpy's PCG64
    seeded by `seed`)."""
    rng = np.random.Generator(np.random.PCG64(seed))
    out = []
    for i in range(n):
        smooth = i >= n // 2
        slopes = [round(float(rng.uniform(-max_slope, max_slope)), 1)]
        changes: list[float] = []
        at = float(rng.uniform(*pieces))
        while at < length:
            changes.append(round(at, 3))
            slopes.append(round(float(rng.uniform(-max_slope, max_slope)), 1))
            at += float(rng.uniform(*pieces))
        out.append(SlopeSequence(f"random {'smooth' if smooth else 'stepped'} {i}", tuple(slopes), tuple(changes),
                                 smooth))
    return tuple(out)

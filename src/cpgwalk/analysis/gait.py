"""What a gait is, measured: distance, speed, steps, stance slip, clearance, posture, periodicity
at touchdown and the slopes it walks. Every quantity is defined in docs/analysis.md.

The measurements are functions of a recorded trajectory (the channels of `Rollout.data`) so
that they can be checked on hand-made trajectories; `cpgwalk.analysis.analyze.analyze` records one
evaluation and runs them all.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

from ..config import Config
from ..evaluation.pack import ground_profile
from ..spec.descriptors import MIN_SWING, SLIP_PROGRESS_FLOOR
from ..spec.target import UPRIGHT_HIP, UPRIGHT_TILT

TRANSIENT = 2.0          # s: touchdowns before this are the start-up, not the gait
PERIOD_TOLERANCE = 0.05  # the return map's mismatch (norm, m and rad) below which an orbit is periodic
MAX_PERIOD = 4           # orbits of period 1..MAX_PERIOD are looked for
RECORD_INTERVAL = 1e-4   # s of body time between the recorded states the measurements read


def stances(t: np.ndarray, contact: np.ndarray, min_swing: float = MIN_SWING) -> list[tuple[int, int]]:
    """(first, last) sample indices of each stance of one foot: the contact spells, with spells
    separated by less than `min_swing` seconds in the air (bounces) merged into one."""
    c = np.asarray(contact) > 0.5
    if not c.any():
        return []
    edges = np.diff(c.astype(np.int8))
    starts = list(np.nonzero(edges == 1)[0] + 1)
    ends = list(np.nonzero(edges == -1)[0])
    if c[0]:
        starts.insert(0, 0)
    if c[-1]:
        ends.append(len(c) - 1)
    merged: list[list[int]] = []
    for s, e in zip(starts, ends, strict=True):
        if merged and t[s] - t[merged[-1][1]] < min_swing:
            merged[-1][1] = e
        else:
            merged.append([s, e])
    return [(s, e) for s, e in merged]


def stance_slips(foot_x: np.ndarray, contact: np.ndarray, spans: Sequence[tuple[int, int]],
                 complete_only: bool = True) -> np.ndarray:
    """How far the loaded foot travels horizontally in each stance (m): |sum over the stance's
    contact spells of x(spell end) - x(spell start)|. The foot's moves in the air during a bounce
    are not counted, and the elastic back-and-forth of the ground spring cancels out. With
    `complete_only`, stances cut by the start or the end of the record are left out."""
    x = np.asarray(foot_x, dtype=float)
    c = np.asarray(contact) > 0.5
    n = len(x)
    out = []
    for s, e in spans:
        if complete_only and (s == 0 or e == n - 1):
            continue
        inside = c[s:e + 1]
        edges = np.diff(inside.astype(np.int8))
        starts = np.r_[0, np.nonzero(edges == 1)[0] + 1] + s
        ends = np.r_[np.nonzero(edges == -1)[0], e - s] + s
        out.append(abs(float((x[ends] - x[starts]).sum())))
    return np.array(out, dtype=float)


def swing_clearances(foot_y_above_ground: np.ndarray, spans: Sequence[tuple[int, int]]) -> np.ndarray:
    """Highest foot point above the ground in each swing between two stances (m)."""
    return np.array([foot_y_above_ground[a + 1:b].max() for (_, a), (b, _) in zip(spans[:-1], spans[1:], strict=True)
                     if b > a + 1], dtype=float)


def return_map_mismatch(states: np.ndarray, max_period: int = MAX_PERIOD) -> list[float]:
    """For p = 1..max_period, the median over k of |s_{k+p} - s_k| of the section states s_k (rows)."""
    out = []
    for p in range(1, max_period + 1):
        if states.shape[0] <= p:
            out.append(math.nan)
            continue
        out.append(float(np.median(np.linalg.norm(states[p:] - states[:-p], axis=1))))
    return out


def orbit_period(mismatch: Sequence[float], tolerance: float = PERIOD_TOLERANCE) -> int | None:
    """The smallest p whose return-map mismatch is below `tolerance`, or None (no periodic orbit)."""
    for p, d in enumerate(mismatch, start=1):
        if d < tolerance:
            return p
    return None


@dataclass
class GaitAnalysis:
    """The measurements of one gait (SI units; angles in rad). See docs/analysis.md."""

    fell: bool
    t_end: float                    # s simulated (the fall time when it fell)
    distance: float                 # m of hip progress
    mean_speed: float               # m/s
    froude: float                   # v^2 / (g * leg length)
    steps: int                      # swing touchdowns, alternating
    step_period: float              # s between alternating touchdowns
    step_length: float              # m: distance / steps
    duty_factor: float              # fraction of the time a foot is in stance (mean of both feet)
    slip_median: float              # m: stance slip, median over the stances of both feet
    slip_max: float                 # m
    clearance_median: float         # m: highest foot point above the ground in a swing, median over swings
    clearance_min: float            # m
    hip_height_min: float           # m above the ground
    hip_height_mean: float          # m
    standing_height: float          # m: l1 + l2, the hip's height on straight legs
    theta1_min: float               # rad
    theta1_max: float               # rad
    knee_height_min: float          # m: the lowest knee above the ground
    upright: bool                   # hip never below UPRIGHT_HIP and |theta1| never above UPRIGHT_TILT
    section_states: int             # right touchdowns after the transient (the Poincaré section)
    return_mismatch: list[float]    # median |s_{k+p} - s_k| for p = 1..MAX_PERIOD
    period: int | None              # orbit period in strides (None: not periodic)
    contraction: float              # median of |s_{k+2} - s_{k+1}| / |s_{k+1} - s_k|: < 1 when the walk converges
    descriptors: dict[str, float] = field(default_factory=dict)  # the gait descriptors, from the trajectory
    slopes: list[dict[str, Any]] = field(default_factory=list)  # slope (deg), fell, distance (m), walked
    section: list[list[float]] = field(default_factory=list)  # the section states (hip height, theta1, joints)
    multipliers: list[list[float]] | None = None  # Floquet multipliers [re, im] of the return map, largest first
    max_multiplier: float | None = None        # at the first finite-difference step
    max_multiplier_check: float | None = None  # at the second step
    multipliers_converged: bool | None = None  # the two agree within 10 %
    # what a 60 s walk shows (a fall; a settled or settling orbit), else the finite differences' answer when
    # converged, else the fit's, else a twin walk's (`orbits.orbit_answer`): its kind and what it measured
    stable: bool | None = None
    orbit: str | None = None                   # "period-p orbit", "settling orbit", "quasi-periodic", ...
    orbit_mismatch: float | None = None
    orbit_separation: list[float] | None = None
    # the return map fitted by least squares to a 40 s walk's section states (`floquet.fit_return_map`)
    fit_pairs: int | None = None
    fit_max_multiplier: float | None = None
    fit_interval: list[float] | None = None    # the largest modulus' 5-95 % bootstrap interval
    fit_stable: bool | None = None             # the interval below 1: yes; above: no; across 1: unknown
    fit_converged_orbit: bool | None = None    # the states had converged onto one periodic orbit
    fit_fell_at: float | None = None           # s: the 40 s walk fell then (no attracting orbit: not stable)
    push_forward: float | None = None          # N s: the largest forward push at the hip survived at every phase
    push_backward: float | None = None         # N s: likewise backward
    roughness: float | None = None             # m: the largest rough-terrain amplitude walked
    gait_sensitivity: float | None = None      # 1/(N s): the gait sensitivity norm of a push (`pushes`)
    # the courses whose slope changes along the way (`courses.COURSES`): name, fell, distance (m), walked
    courses: list[dict[str, Any]] = field(default_factory=list)
    dt: float | None = None                    # s: the step the gait was measured at (evaluation.fine_dt)
    # when the configuration searches at a coarser evaluation.dt: that step, the fall and distance there,
    # and whether they agree with the fine step's (false: the gait depends on the time step)
    search_dt: float | None = None
    search_fell: bool | None = None
    search_distance: float | None = None
    same_at_search_dt: bool | None = None

    @property
    def slopes_walked(self) -> int:
        return sum(1 for row in self.slopes if row["walked"])

    @property
    def courses_walked(self) -> int:
        return sum(1 for row in self.courses if row["walked"])

    def to_dict(self) -> dict[str, Any]:
        """Plain values for JSON (a non-finite number becomes None)."""
        d = asdict(self)
        d["slopes_walked"] = self.slopes_walked
        d["courses_walked"] = self.courses_walked
        return _finite_or_none(d)

    def lines(self) -> list[str]:
        """A human-readable summary, one quantity a line."""
        def f(x: float, unit: str = "", digits: int = 3) -> str:
            return "—" if x is None or (isinstance(x, float) and not math.isfinite(x)) else f"{x:.{digits}f}{unit}"
        out = []
        if self.dt is not None:
            line = f"time step       measured at {self.dt:g} s"
            if self.search_dt is not None:
                there = f"falls at {self.search_dt:g} s" if self.search_fell else \
                    f"{f(self.search_distance, ' m')} without a fall at {self.search_dt:g} s"
                line += (f"; the search's {self.search_dt:g} s gives the same outcome" if self.same_at_search_dt
                         else f"; DEPENDS ON THE TIME STEP: it {there}")
            out.append(line)
        out += [
            f"fell            {'yes, at ' + f(self.t_end, ' s') if self.fell else 'no'}",
            f"distance        {f(self.distance, ' m')}   mean speed {f(self.mean_speed, ' m/s')}   "
            f"Froude {f(self.froude, '', 4)}",
            f"steps           {self.steps}   period {f(self.step_period, ' s')}   length {f(self.step_length, ' m')}   "
            f"duty factor {f(self.duty_factor, '', 2)}",
            f"stance slip     median {f(self.slip_median * 100, ' cm', 2)}   max {f(self.slip_max * 100, ' cm', 2)}",
            f"swing clearance median {f(self.clearance_median * 100, ' cm', 2)}   "
            f"min {f(self.clearance_min * 100, ' cm', 2)}",
            f"hip height      min {f(self.hip_height_min, ' m')}   mean {f(self.hip_height_mean, ' m')}   "
            f"(standing {f(self.standing_height, ' m')})",
            f"theta1          {f(self.theta1_min, '', 2)} … {f(self.theta1_max, ' rad', 2)}   "
            f"lowest knee {f(self.knee_height_min, ' m')}   upright {'yes' if self.upright else 'no'}",
            f"periodicity     {self.section_states} touchdown states; mismatch p=1..{len(self.return_mismatch)}: "
            + ", ".join(f(d, '', 3) for d in self.return_mismatch)
            + f"   period {self.period if self.period else 'none'}   contraction {f(self.contraction, '', 2)}",
        ]
        if self.max_multiplier is not None:
            out.append(f"Floquet         max |multiplier| {f(self.max_multiplier, '', 3)} "
                       f"(check {f(self.max_multiplier_check, '', 3)}, "
                       f"{'converged' if self.multipliers_converged else 'not converged'})")
        if self.fit_pairs is not None:
            fitted = ("the section states converged onto one periodic orbit" if self.fit_converged_orbit else
                      f"max |multiplier| {f(self.fit_max_multiplier, '', 3)} (5-95 % {f(self.fit_interval[0], '', 3)}"
                      f"-{f(self.fit_interval[1], '', 3)})")
            if self.fit_fell_at is not None:
                fitted += f"; the walk fell at {self.fit_fell_at:.2f} s"
            out.append(f"return map fit  {self.fit_pairs} strides of a 40 s walk: {fitted}")
        if self.max_multiplier is not None or self.fit_pairs is not None:
            answer = "unknown" if self.stable is None else "yes" if self.stable else "no"
            if self.orbit is not None:
                answer += f" ({self.orbit}: a 60 s walk's section states, docs/analysis.md)"
            out.append(f"stable          {answer}")
        if self.push_forward is not None:
            out.append(f"pushes survived forward {f(self.push_forward, ' N s')}   "
                       f"backward {f(self.push_backward, ' N s')}")
        if self.gait_sensitivity is not None:
            out.append(f"gait sensitivity norm of a push {f(self.gait_sensitivity, ' /(N s)', 1)}")
        if self.roughness is not None:
            out.append(f"rough terrain   largest amplitude walked {f(self.roughness * 1000, ' mm', 1)}")
        if self.slopes:
            marks = " ".join(f"{row['slope']:+g}°{'✓' if row['walked'] else '✗'}" for row in self.slopes)
            out.append(f"slopes walked   {self.slopes_walked} of {len(self.slopes)}: {marks}")
        if self.courses:
            by_steepness: dict[float, list[dict[str, Any]]] = {}
            for row in self.courses:
                by_steepness.setdefault(row["max_slope"], []).append(row)
            counts = ", ".join(f"±{m:g}° {sum(r['walked'] for r in rows)} of {len(rows)}"
                               for m, rows in sorted(by_steepness.items()))
            out.append(f"courses walked  {self.courses_walked} of {len(self.courses)} (slope changing along the way; "
                       f"{counts})")
            for m, rows in sorted(by_steepness.items()):
                marks = "  ".join(f"{w:g} m: " + " ".join(f"{r['start']}{'✓' if r['walked'] else '✗'}"
                                                          for r in rows if r["wavelength"] == w)
                                  for w in dict.fromkeys(r["wavelength"] for r in rows))
                out.append(f"  ±{m:g}°  {marks}")
        return out


def _finite_or_none(value: Any) -> Any:
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {k: _finite_or_none(v) for k, v in value.items()}
    if isinstance(value, list):
        return [_finite_or_none(v) for v in value]
    return value


def measure(data: Mapping[str, np.ndarray], config: Config, fell: bool, t_end: float) -> GaitAnalysis:
    """All measurements but the slopes, from a recorded trajectory (`Rollout.data` channels)."""
    b = config.body
    t = np.asarray(data["t"])
    ground = {name: ground_profile(config, data[f"{name}_x"]) for name in
              ("hip", "foot_right", "foot_left", "knee_right", "knee_left")}
    hip_h = data["hip_y"] - ground["hip"]
    distance = float(data["hip_x"][-1] - data["hip_x"][0])
    speed = distance / t_end if t_end > 0 else 0.0
    leg = b.l1 + b.l2
    spans = {side: stances(t, data[f"contact_{side}"]) for side in ("right", "left")}
    slips = np.concatenate([stance_slips(data[f"foot_{side}_x"], data[f"contact_{side}"], spans[side])
                            for side in spans])
    clear = np.concatenate([swing_clearances(data[f"foot_{side}_y"] - ground[f"foot_{side}"], spans[side])
                            for side in spans])
    # touchdowns that end a swing, alternating sides, as Rollout.step_period counts them
    touchdowns = []
    for side, sp in spans.items():
        for start, _ in sp[1:]:  # a stance after a swing (the first one is the landing)
            touchdowns.append((float(t[start]), side, start))
    touchdowns.sort()
    alternating, last = [], None
    for td in touchdowns:
        if td[1] != last:
            alternating.append(td)
            last = td[1]
    steps = len(alternating)
    period = float(np.mean(np.diff([a[0] for a in alternating]))) if steps >= 3 else math.nan
    duty = float(np.mean([sum(t[e] - t[s] for s, e in sp) / t[-1] if t[-1] > 0 else 0.0
                          for sp in spans.values()]))
    section = [i for (tt, side, i) in touchdowns if side == "right" and tt >= TRANSIENT]
    states = np.array([[hip_h[i], data["theta1"][i], data["hip_right"][i], data["hip_left"][i],
                        data["knee_right"][i], data["knee_left"][i]] for i in section]).reshape(len(section), 6)
    mismatch = return_map_mismatch(states)
    gaps = np.linalg.norm(np.diff(states, axis=0), axis=1) if len(section) > 1 else np.zeros(0)
    ratios = gaps[1:] / gaps[:-1] if gaps.size > 1 and np.all(gaps[:-1] > 0) else np.zeros(0)
    knees = np.minimum(data["knee_right_y"] - ground["knee_right"], data["knee_left_y"] - ground["knee_left"])
    theta1 = np.asarray(data["theta1"])

    def stat(values: np.ndarray, fn) -> float:
        return float(fn(values)) if values.size else math.nan

    # the gait descriptors (docs/analysis.md, "Descriptors"), as the kernels accumulate them step by step
    after_hold = t > config.start.hold
    slid = float(data["slip"][-1] - data["slip"][0]) if "slip" in data else math.nan
    descriptors = {
        "hip_height": float(hip_h[after_hold].mean()) if after_hold.any() else math.nan,
        "tilt_max": float(np.abs(theta1).max()),
        "slip_per_m": slid / max(distance, SLIP_PROGRESS_FLOOR),
        "touchdowns": float(steps), "duty_factor": duty, "speed": speed,
    }

    return GaitAnalysis(
        fell=bool(fell), t_end=float(t_end), distance=distance, mean_speed=speed,
        froude=speed * speed / (b.g * leg) if b.g > 0 else math.nan,
        steps=steps, step_period=period, step_length=distance / steps if steps else math.nan,
        duty_factor=duty, slip_median=stat(slips, np.median), slip_max=stat(slips, np.max),
        clearance_median=stat(clear, np.median), clearance_min=stat(clear, np.min),
        hip_height_min=float(hip_h.min()), hip_height_mean=float(hip_h.mean()), standing_height=leg,
        theta1_min=float(theta1.min()), theta1_max=float(theta1.max()), knee_height_min=float(knees.min()),
        upright=bool(hip_h.min() >= UPRIGHT_HIP and np.abs(theta1).max() <= UPRIGHT_TILT),
        section_states=len(section), return_mismatch=mismatch, period=orbit_period(mismatch),
        contraction=stat(ratios, np.median), section=states.tolist(), descriptors=descriptors,
    )


# what evaluates a subject under a configuration, recording a row every so many body steps: a Rollout
Simulator = Callable[[Config, int], Any]

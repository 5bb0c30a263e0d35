"""Floquet multipliers of a walker's return map, from finite differences and from a long walk's fit.

The Poincaré section is the state right after a right-foot touchdown (`continue_from(...,
until="right")`). The return map P takes the section state to the next one (p of them for an
orbit of period p). Its Jacobian, by central finite differences in the continuous coordinates
of the full state (body and CPG), has the Floquet multipliers as eigenvalues: all inside the
unit circle = a stable limit cycle. x positions are taken relative to the right foot's anchor
(the map does not change when the whole walk is shifted along flat or sloped ground), and the
discrete state (which feet are in contact) is kept as it is.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from ..config import Config
from ..core.layout import BODY_FIELDS, S_BODY, S_U, S_V, S_Y
from ..evaluation.simulate import EvaluationState, continue_from, parallel_map, record_interval, start_state
from .gait import RECORD_INTERVAL, measure
from .stats import simulator_of

FD_STEP = 1e-4           # central-difference step in every coordinate (rad, m, kg m/s, kg m^2/s, CPG units)
FD_CHECK = 1e-3          # a second step: the multipliers count as converged when both agree within 10 %
SECTION_AFTER = 4.0      # s: the section state is the first right touchdown after this time
FIT_DURATION = 40.0      # s walked for the least-squares fit of the return map (its section states)
FIT_MIN_PAIRS = 12       # successive section-state pairs the fit needs (twice the 6 coordinates)
FIT_BOOTSTRAP = 400      # resamples of the pairs for the largest modulus' interval
FIT_INTERVAL = (5.0, 95.0)  # percent: the interval's ends
ORBIT_TOLERANCE = 1e-9   # m, rad: section states this close are one periodic orbit (no spread left to fit)


def jacobian(step: Callable[[np.ndarray], np.ndarray | None], x0: np.ndarray, h: float = FD_STEP) -> np.ndarray | None:
    """d step / d x at x0 by central differences (None if a perturbed step fails); the 2n perturbed
    steps run in parallel."""
    x0 = np.asarray(x0, dtype=float)
    points = []
    for j in range(x0.size):
        e = np.zeros_like(x0)
        e[j] = h
        points += [x0 + e, x0 - e]
    images = parallel_map(step, points)
    if any(image is None for image in images):
        return None
    return np.array([(images[2 * j] - images[2 * j + 1]) / (2 * h) for j in range(x0.size)]).T


def multipliers(matrix: np.ndarray) -> np.ndarray:
    """Eigenvalues, largest modulus first."""
    values = np.linalg.eigvals(matrix)
    return values[np.argsort(-np.abs(values), kind="stable")]


def coordinate_indices(config: Config, state: EvaluationState) -> list[int]:
    """The state vector's continuous coordinates for this dynamics and contact state."""
    names = ["theta1", "hip_r", "hip_l", "knee_r", "knee_l"]
    if config.body.dynamics == "multibody":
        names += ["com_x", "com_y", "mom_x", "mom_y", "ang"]  # the hip follows from C
    else:
        names += ["hip_x", "hip_y", "vel_x", "vel_y", "ang"]  # C follows from the hip
    names += ["anchor_ry"]
    if state.contact_l:
        names += ["anchor_lx", "anchor_ly"]
    idx = [S_BODY + BODY_FIELDS.index(n) for n in names]
    return idx + list(range(S_U, S_U + 8)) + list(range(S_V, S_V + 8))


def to_coordinates(state: EvaluationState, idx: Sequence[int]) -> np.ndarray:
    v = state.values.copy()
    ref = v[S_BODY + BODY_FIELDS.index("anchor_rx")]
    for name in ("hip_x", "com_x", "anchor_lx"):
        v[S_BODY + BODY_FIELDS.index(name)] -= ref
    return v[list(idx)]


def from_coordinates(template: EvaluationState, idx: Sequence[int], x: np.ndarray) -> EvaluationState:
    v = template.values.copy()
    ref = v[S_BODY + BODY_FIELDS.index("anchor_rx")]
    v[list(idx)] = x
    for name in ("hip_x", "com_x", "anchor_lx"):
        j = S_BODY + BODY_FIELDS.index(name)
        if j in idx:
            v[j] += ref
    v[S_Y:S_Y + 8] = np.maximum(v[S_U:S_U + 8], 0.0)  # the outputs follow the inner states
    return EvaluationState(v, template.dt)


# the section coordinates the orbit's answer compares (the same at every right touchdown, whatever the left
# foot's contact): the body's shape, its height over the right anchor, its momenta, and the CPG's sixteen states
ORBIT_COORDINATES = [S_BODY + BODY_FIELDS.index(n) for n in ("theta1", "hip_r", "hip_l", "knee_r", "knee_l")] + \
    [S_BODY + BODY_FIELDS.index(n) for n in ("mom_x", "mom_y", "ang")] + list(range(S_U, S_U + 8)) + \
    list(range(S_V, S_V + 8))


def section_walk(subject, config: Config, after: float = 2.0) -> tuple[bool, float, np.ndarray, float]:
    """The return map iterated along one walk of evaluation.duration: (fell, t_end, the section state at each
    right touchdown after `after` s, one row of ORBIT_COORDINATES and the hip's height over the right anchor
    each, and the section's resolution). Each state is the evaluation's own at the touchdown's step
    (`continue_from`), so a touchdown is placed to within a step: the resolution is the median change of
    the section state's body part over the one step after it, the size of that placing's error (the body's
    alone: in that step a layout's phase reset moves the CPG's states at once, eq. 5.9, which is no error)."""
    early = config.replace(evaluation={"duration": after})
    r, state, _ = continue_from(subject, early, start_state(subject, config))
    rows: list[np.ndarray] = []
    steps: list[float] = []
    while not r.fell:
        r, state, event = continue_from(subject, config, state, until="right")
        if r.fell or not event:
            break
        rows.append(_orbit_row(state))
        _, later, _ = continue_from(subject, config.replace(evaluation={"duration": state.t + state.dt}), state)
        steps.append(float(np.linalg.norm((_orbit_row(later) - rows[-1])[_BODY_PART])))
    resolution = float(np.median(steps)) if steps else 0.0
    return bool(r.fell), float(r.t_end if r.fell else config.evaluation.duration), np.array(rows), resolution


_BODY_PART = list(range(8)) + [len(ORBIT_COORDINATES)]  # the rows' body coordinates and the hip's height


def _orbit_row(state: EvaluationState) -> np.ndarray:
    v = state.values
    height = v[S_BODY + BODY_FIELDS.index("hip_y")] - v[S_BODY + BODY_FIELDS.index("anchor_ry")]
    return np.append(v[ORBIT_COORDINATES], height)


@dataclass
class Stability:
    """The return map's linearisation at one section state."""

    section_time: float               # s: when the section state was reached
    strides: int                      # right touchdowns per application of the map (the orbit's period)
    multipliers: list[complex]        # largest modulus first, at FD_STEP
    max_modulus: float                # at FD_STEP
    max_modulus_check: float          # at FD_CHECK (nan if that failed)
    converged: bool                   # the two agree within 10 %
    stable: bool                      # converged and all multipliers inside the unit circle


def section_state(subject, config: Config, after: float = SECTION_AFTER) -> EvaluationState | None:
    """The state right after the first right touchdown at or after `after` seconds (None: a fall first)."""
    cfg = config.replace(evaluation={"duration": max(config.evaluation.duration, after + 2.0)})
    early = cfg.replace(evaluation={"duration": after})
    r, state, _ = continue_from(subject, early, start_state(subject, cfg))
    if r.fell:
        return None
    r, state, event = continue_from(subject, cfg, state, until="right")
    return state if event and not r.fell else None


def floquet(subject, config: Config, strides: int = 1, h: float = FD_STEP, h_check: float = FD_CHECK,
            section: EvaluationState | None = None) -> Stability | None:
    """The Floquet multipliers of the `strides`-fold return map at the section state (None when the
    gait falls or stops touching down before or during the finite differences). The time step makes
    the map of the simulated walker piecewise smooth only (a touchdown or a contact flag moves by a
    whole step), so the multipliers are computed at two step sizes and called converged only when
    their largest moduli agree within 10 %. `section`: the section state, if already known."""
    x_state = section if section is not None else section_state(subject, config)
    if x_state is None:
        return None
    step, idx = return_map(subject, config, x_state, strides)
    x0 = to_coordinates(x_state, idx)
    jac = jacobian(step, x0, h)
    if jac is None or not np.all(np.isfinite(jac)):
        return None
    values = multipliers(jac)
    top = float(np.abs(values[0]))
    check = jacobian(step, x0, h_check)
    top_check = float(np.abs(multipliers(check)[0])) if check is not None and np.all(np.isfinite(check)) else np.nan
    converged = bool(abs(top - top_check) <= 0.1 * max(top, top_check))
    return Stability(x_state.t, strides, [complex(v) for v in values], top, top_check, converged,
                     converged and top < 1.0)


def return_map(subject, config: Config, x_state: EvaluationState, strides: int = 1) \
        -> tuple[Callable[[np.ndarray], np.ndarray | None], list[int]]:
    """The `strides`-fold return map at the section state `x_state` in its continuous coordinates (x positions
    relative to the right anchor), and those coordinates' indices: P(x) is None where the walk falls, stops
    touching down or changes its contact pattern (no smooth map there)."""
    cfg = config.replace(evaluation={"duration": x_state.t + 5.0 * strides + 5.0})
    idx = coordinate_indices(config, x_state)

    def step(x: np.ndarray) -> np.ndarray | None:
        state = from_coordinates(x_state, idx, x)
        for _ in range(strides):
            r, state, event = continue_from(subject, cfg, state, until="right")
            if r.fell or not event or bool(state.contact_l) != bool(x_state.contact_l):
                return None
        return to_coordinates(state, idx)
    return step, idx


NEWTON_ITERATIONS = 8    # Newton steps at most
NEWTON_TOLERANCE = 1e-6  # |P(x) - x| (the coordinates' 2-norm) below which x is a fixed point


@dataclass
class FixedPoint:
    """A fixed point of the `strides`-fold return map found by Newton shooting (`fixed_point`)."""

    strides: int
    residuals: list[float]        # |P(x) - x| at each Newton iterate, the last the fixed point's
    multipliers: list[complex]    # the map's Jacobian's eigenvalues there, largest modulus first
    max_modulus: float
    converged: bool               # the last residual below NEWTON_TOLERANCE
    stable: bool | None           # converged and max_modulus < 1 (None where not converged)


def newton_fixed_point(step: Callable[[np.ndarray], np.ndarray | None], x0: np.ndarray,
                       iterations: int = NEWTON_ITERATIONS, tolerance: float = NEWTON_TOLERANCE,
                       h: float = FD_STEP) -> tuple[np.ndarray, list[float], np.ndarray] | None:
    """Newton shooting for x* = step(x*) from x0: x <- x - (J - I)^-1 (step(x) - x), J by central differences
    (`jacobian`), each Newton step halved while it does not lower the residual |step(x) - x| (at most four
    times; then the iteration stops where it is). Returns (the last iterate, the residual at each iterate, J
    there), or None where the map is undefined along the way."""
    x = np.asarray(x0, dtype=np.float64)
    px = step(x)
    if px is None:
        return None
    residuals = [float(np.linalg.norm(px - x))]
    while True:
        jac = jacobian(step, x, h)
        if jac is None or not np.all(np.isfinite(jac)):
            return None
        if residuals[-1] < tolerance or len(residuals) > iterations:
            return x, residuals, jac
        dx = np.linalg.lstsq(jac - np.eye(len(x)), -(px - x), rcond=None)[0]
        for _ in range(5):
            trial = step(x + dx)
            if trial is not None and np.linalg.norm(trial - x - dx) < residuals[-1]:
                x, px = x + dx, trial
                break
            dx = 0.5 * dx
        else:
            return x, residuals, jac  # no step lowers the residual: the map's resolution is reached
        residuals.append(float(np.linalg.norm(px - x)))


def fixed_point(subject, config: Config, strides: int = 1, section: EvaluationState | None = None,
                iterations: int = NEWTON_ITERATIONS, tolerance: float = NEWTON_TOLERANCE,
                h: float = FD_STEP) -> FixedPoint | None:
    """`newton_fixed_point` of the `strides`-fold return map (`return_map`) from the section state, and the
    multipliers of its Jacobian at the last iterate. None where the map is undefined along the way (a fall, a
    changed contact pattern). The simulated map is smooth only where a perturbation moves no touchdown by a
    whole body step: docs/study/round-4.md measures how far that is from enough for Newton's steps."""
    x_state = section if section is not None else section_state(subject, config)
    if x_state is None:
        return None
    step, idx = return_map(subject, config, x_state, strides)
    found = newton_fixed_point(step, to_coordinates(x_state, idx), iterations, tolerance, h)
    if found is None:
        return None
    _, residuals, jac = found
    values = multipliers(jac)
    top = float(np.abs(values[0]))
    converged = residuals[-1] < tolerance
    return FixedPoint(strides, residuals, [complex(v) for v in values], top, converged,
                      (top < 1.0) if converged else None)


@dataclass
class ReturnMapFit:
    """The return map fitted by least squares to recorded section states (`fit_return_map`)."""

    pairs: int                          # successive section-state pairs the fit used
    multipliers: list[complex]          # the fitted map's eigenvalues, largest modulus first
    max_modulus: float
    interval: tuple[float, float]       # the largest modulus' bootstrap interval (FIT_INTERVAL percentiles)
    stable: bool | None                 # interval below 1: True; above 1: False; across 1: None
    converged_orbit: bool               # the states had converged onto one periodic orbit (no spread)
    fell_at: float | None = None        # s: the walk fell within FIT_DURATION (then not stable)


def fit_return_map(states: np.ndarray, bootstrap: int = FIT_BOOTSTRAP, seed: int = 0) -> ReturnMapFit | None:
    """The return map's Jacobian by least squares from recorded section states s_0..s_K, one row each, as
    gait biomechanics estimates Floquet multipliers from recorded strides (Hurmuzlu & Basdogan 1994;
    Dingwell & Kang 2007): s_{k+1} - m = J (s_k - m), m the states' mean, over every pair (s_k, s_{k+1});
    the multipliers are J's eigenvalues. The uncertainty of the largest modulus: its FIT_INTERVAL
    percentiles over `bootstrap` resamples of the pairs (seeded). stable: True when the whole interval lies
    below 1, False when above, None when it spans 1. States that have converged onto one periodic orbit
    (their spread below ORBIT_TOLERANCE) have no variability left to fit: the orbit the record's transient
    decayed onto is stable (multipliers then empty). None with fewer than FIT_MIN_PAIRS pairs."""
    states = np.asarray(states, dtype=float)
    if states.ndim != 2 or len(states) - 1 < FIT_MIN_PAIRS:
        return None
    before, after = states[:-1], states[1:]
    if np.abs(after - before).max() < ORBIT_TOLERANCE:
        return ReturnMapFit(len(before), [], 0.0, (0.0, 0.0), True, True)

    def largest(rows: np.ndarray) -> tuple[float, np.ndarray]:
        m = states.mean(axis=0)
        x, y = before[rows] - m, after[rows] - m
        jac_t, *_ = np.linalg.lstsq(x, y, rcond=None)  # y = x J^T
        values = multipliers(jac_t.T)
        return float(np.abs(values[0])), values

    top, values = largest(np.arange(len(before)))
    rng = np.random.default_rng(seed)
    samples = [largest(rng.integers(0, len(before), len(before)))[0] for _ in range(bootstrap)]
    low, high = (float(v) for v in np.percentile(samples, FIT_INTERVAL))
    stable = True if high < 1.0 else False if low > 1.0 else None
    return ReturnMapFit(len(before), [complex(v) for v in values], top, (low, high), stable, False)


def recorded_fit(subject, config: Config, period: int | None = None,
                 duration: float = FIT_DURATION, simulator=None) -> ReturnMapFit | None:
    """`fit_return_map` of the section states (right touchdowns after the transient: `gait.measure`'s) of a
    `duration` s walk, every `period`-th one for an orbit of that period. A walk that falls within it is on
    no attracting orbit: its fit (of the states before the fall) says stable False, with the fall's time.
    None with too few section states. simulator: what evaluates in place of `simulate` (`gait.Simulator`)."""
    cfg = config.replace(evaluation={"duration": duration})
    r = simulator_of(subject, simulator)(cfg, record_interval(cfg, RECORD_INTERVAL))
    states = np.array(measure(r.data, cfg, r.fell, r.t_end).section)
    fit = fit_return_map(states[::period or 1]) if len(states) else None
    if fit is not None and r.fell:
        fit.stable, fit.fell_at = False, r.t_end
    return fit

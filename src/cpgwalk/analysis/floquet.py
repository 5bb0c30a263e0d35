"""Floquet multipliers of a walker's return map, and the pushes a gait survives.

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
from ..evaluation.simulate import EvaluationState, continue_from, parallel_map, start_state
from ..spec.descriptors import MIN_SWING
from .stats import simulator_of, walked

FD_STEP = 1e-4           # central-difference step in every coordinate (rad, m, kg m/s, kg m^2/s, CPG units)
FD_CHECK = 1e-3          # a second step: the multipliers count as converged when both agree within 10 %
SECTION_AFTER = 4.0      # s: the section state is the first right touchdown after this time
PUSH_PHASES = (0.0, 0.25, 0.5, 0.75)  # fractions of a stride after the right touchdown
PUSH_MAX = 1.0           # N s: the largest impulse tried
PUSH_ITERATIONS = 8      # bisection steps (resolution PUSH_MAX / 2**8 ~ 0.004 N s)
PUSH_HORIZON = 5.0       # s the walker must go on without a fall after the push
ROUGH_WAVELENGTH = 0.5   # m: the rough test terrain's base wavelength...
ROUGH_TERMS = 6          # ... its Fourier terms, amplitude ~ 1/k, phases fixed (seed 0)
ROUGH_MAX = 0.02         # m: the largest amplitude tried
ROUGH_ITERATIONS = 7     # bisection steps (resolution ~0.16 mm)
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


def _coordinate_indices(config: Config, state: EvaluationState) -> list[int]:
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


def _to_coordinates(state: EvaluationState, idx: Sequence[int]) -> np.ndarray:
    v = state.values.copy()
    ref = v[S_BODY + BODY_FIELDS.index("anchor_rx")]
    for name in ("hip_x", "com_x", "anchor_lx"):
        v[S_BODY + BODY_FIELDS.index(name)] -= ref
    return v[list(idx)]


def _from_coordinates(template: EvaluationState, idx: Sequence[int], x: np.ndarray) -> EvaluationState:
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
    cfg = config.replace(evaluation={"duration": x_state.t + 5.0 * strides + 5.0})
    idx = _coordinate_indices(config, x_state)

    def step(x: np.ndarray) -> np.ndarray | None:
        state = _from_coordinates(x_state, idx, x)
        for _ in range(strides):
            r, state, event = continue_from(subject, cfg, state, until="right")
            if r.fell or not event or bool(state.contact_l) != bool(x_state.contact_l):
                return None  # fell, or the contact pattern changed: no smooth map here
        return _to_coordinates(state, idx)

    x0 = _to_coordinates(x_state, idx)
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
    from ..evaluation.simulate import record_interval
    from .gait import RECORD_INTERVAL, measure
    cfg = config.replace(evaluation={"duration": duration})
    r = simulator_of(subject, simulator)(cfg, record_interval(cfg, RECORD_INTERVAL))
    states = np.array(measure(r.data, cfg, r.fell, r.t_end).section)
    fit = fit_return_map(states[::period or 1]) if len(states) else None
    if fit is not None and r.fell:
        fit.stable, fit.fell_at = False, r.t_end
    return fit


def survives(subject, config: Config, state: EvaluationState, impulse: float, horizon: float = PUSH_HORIZON) -> bool:
    """True when the walker pushed by `impulse` (N s) in `state` goes on `horizon` s without a fall."""
    cfg = config.replace(evaluation={"duration": state.t + horizon})
    r, _, _ = continue_from(subject, cfg, state.pushed(impulse, config))
    return not r.fell


def largest_push(subject, config: Config, direction: float, phases: Sequence[float] = PUSH_PHASES,
                 push_max: float = PUSH_MAX, iterations: int = PUSH_ITERATIONS,
                 section: EvaluationState | None = None) -> float | None:
    """The largest impulse (N s, forward for direction +1, backward for -1) that the gait survives at
    every phase of `phases` (fractions of a stride after the section's right touchdown), by bisection;
    0 when even no push is survived for PUSH_HORIZON s, None when there is no section state.
    `section`: the section state, if already known."""
    x_state = section if section is not None else section_state(subject, config)
    if x_state is None:
        return None
    long = config.replace(evaluation={"duration": x_state.t + 10.0})
    _, next_state, event = continue_from(subject, long, x_state, until="right")
    if not event:
        return 0.0
    stride = next_state.t - x_state.t

    def largest_at(phase: float) -> float:
        at = long.replace(evaluation={"duration": x_state.t + phase * stride})
        _, state, _ = continue_from(subject, at, x_state)
        if not survives(subject, config, state, 0.0):
            return 0.0
        if survives(subject, config, state, direction * push_max):
            return push_max
        low, high = 0.0, push_max
        for _ in range(iterations):
            mid = 0.5 * (low + high)
            low, high = (mid, high) if survives(subject, config, state, direction * mid) else (low, mid)
        return low

    return min(parallel_map(largest_at, phases))


def largest_push_through(simulator, config: Config, direction: float, phases: Sequence[float] = PUSH_PHASES,
                         push_max: float = PUSH_MAX, iterations: int = PUSH_ITERATIONS) -> float | None:
    """`largest_push` for a walker known only through `simulator` (`gait.Simulator`): the same section
    (the first right touchdown at or after SECTION_AFTER s, the stride to the next), the same phases,
    bisection and horizon, the impulse landing through the objective's push (objective.push_impulse at
    objective.push_time, `core.step.pushed_body`) in the step after each phase's time."""
    from ..evaluation.simulate import record_interval
    long = config.replace(evaluation={"duration": max(config.evaluation.duration, SECTION_AFTER + 4.0)})
    r = simulator(long, record_interval(long, 1e-4))
    if r.fell and r.t_end < SECTION_AFTER:
        return None
    from .gait import stances
    t = np.asarray(r.data["t"])
    # touchdowns after at least MIN_SWING s in the air, as section_state's continue_from(until="right") stops at
    downs = [float(t[first]) for first, _ in stances(t, r.data["contact_right"], MIN_SWING)[1:]
             if t[first] >= SECTION_AFTER]
    if not downs:
        return None
    if len(downs) < 2:
        return 0.0
    t_x, stride = downs[0], downs[1] - downs[0]

    def survives_at(time: float, impulse: float) -> bool:
        cfg = config.replace(evaluation={"duration": time + PUSH_HORIZON},
                             objective={"push_impulse": impulse, "push_time": time, "push_count": 1})
        return not simulator(cfg, record_interval(cfg, 0.01)).fell

    def largest_at(phase: float) -> float:
        time = t_x + phase * stride
        if not survives_at(time, 0.0):
            return 0.0
        if survives_at(time, direction * push_max):
            return push_max
        low, high = 0.0, push_max
        for _ in range(iterations):
            mid = 0.5 * (low + high)
            low, high = (mid, high) if survives_at(time, direction * mid) else (low, mid)
        return low

    return min(parallel_map(largest_at, phases))


def rough_terrain(amplitude: float, terms: int = ROUGH_TERMS, wavelength: float = ROUGH_WAVELENGTH) -> dict:
    """The rough test terrain of a given amplitude (m): Fourier terms k = 1..terms with amplitudes
    amplitude / k and phases drawn once from seed 0, so every gait meets the same ground."""
    phases = np.random.default_rng(0).uniform(0, 2 * np.pi, terms)
    k = np.arange(1, terms + 1)
    return {"fourier_a": tuple(float(a) for a in amplitude / k * np.cos(phases)),
            "fourier_b": tuple(float(b) for b in amplitude / k * np.sin(phases)), "wavelength": wavelength}


def walks(subject, config: Config, simulator=None) -> bool:
    """`stats.walked`: no fall in the evaluation and at least spec.target.WALKED m of hip progress."""
    from ..evaluation.simulate import record_interval
    r = simulator_of(subject, simulator)(config, record_interval(config, 0.01))
    return walked(r.fell, r.distance)


def largest_roughness(subject, config: Config, amplitude_max: float = ROUGH_MAX,
                      iterations: int = ROUGH_ITERATIONS, simulator=None) -> float:
    """The largest amplitude (m) of `rough_terrain` (in place of any Fourier terms of the configured
    ground; its slope and steps stay) that the gait walks (no fall, >= 0.5 m), by bisection; 0 when
    it walks none of the amplitudes tried."""
    def ok(amplitude: float) -> bool:
        return walks(subject, config.replace(terrain=rough_terrain(amplitude)), simulator)
    if ok(amplitude_max):
        return amplitude_max
    low, high = 0.0, amplitude_max
    for _ in range(iterations):
        mid = 0.5 * (low + high)
        low, high = (mid, high) if ok(mid) else (low, mid)
    return low

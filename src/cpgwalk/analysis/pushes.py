"""The pushes a gait survives and the roughest ground it walks: the largest horizontal impulse at the
hip survived at every phase of a stride after the return map's section (`floquet.section_state`), by
bisection on the evaluation's full state (`largest_push`) or through the objective's push for a walker
known only through a simulator (`largest_push_through`); the largest amplitude of a fixed rough terrain
walked (`largest_roughness`)."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ..config import Config
from ..evaluation.simulate import EvaluationState, continue_from, parallel_map, record_interval
from ..spec.descriptors import MIN_SWING
from .floquet import SECTION_AFTER, section_state
from .gait import stances
from .stats import simulator_of, walked

PUSH_PHASES = (0.0, 0.25, 0.5, 0.75)  # fractions of a stride after the right touchdown
PUSH_MAX = 1.0           # N s: the largest impulse tried
PUSH_ITERATIONS = 8      # bisection steps (resolution PUSH_MAX / 2**8 ~ 0.004 N s)
PUSH_HORIZON = 5.0       # s the walker must go on without a fall after the push
ROUGH_WAVELENGTH = 0.5   # m: the rough test terrain's base wavelength...
ROUGH_TERMS = 6          # ... its Fourier terms, amplitude ~ 1/k, phases fixed (seed 0)
ROUGH_MAX = 0.02         # m: the largest amplitude tried
ROUGH_ITERATIONS = 7     # bisection steps (resolution ~0.16 mm)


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
    long = config.replace(evaluation={"duration": max(config.evaluation.duration, SECTION_AFTER + 4.0)})
    r = simulator(long, record_interval(long, 1e-4))
    if r.fell and r.t_end < SECTION_AFTER:
        return None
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


SENSITIVITY_IMPULSE = 1e-3  # N s: the small push the gait sensitivity norm is taken from (central differences)
SENSITIVITY_STRIDES = 20    # strides after it over which the indicators' responses are summed
SENSITIVITY_AGREE = 0.25    # the norms at the impulse and at half of it agree within this fraction, or none


def sensitivity_norm(responses: np.ndarray, scale: np.ndarray) -> float:
    """The gait sensitivity norm (Hobbelen & Wisse, IEEE T-RO 2007) of the gait indicators' responses to a
    unit disturbance: sqrt(sum over strides k and indicators i of (dg_ik / scale_i)^2), responses (K, I)
    dg/de per stride, each indicator made dimensionless by its nominal value `scale` (I,)."""
    return float(np.sqrt(np.sum((np.asarray(responses) / np.asarray(scale)[None, :]) ** 2)))


def stride_indicators(subject, config: Config, state: EvaluationState, strides: int) -> np.ndarray | None:
    """(strides, 2): each stride's time (s) and the hip's progress over it (m), right touchdown to right
    touchdown from `state` (a section state); None when it falls or stops touching down first."""
    cfg = config.replace(evaluation={"duration": state.t + 2.0 * strides + 5.0})
    out = np.empty((strides, 2))
    for k in range(strides):
        r, nxt, event = continue_from(subject, cfg, state, until="right")
        if r.fell or not event:
            return None
        out[k] = nxt.t - state.t, nxt.hip_x - state.hip_x
        state = nxt
    return out


def gait_sensitivity(subject, config: Config, section: EvaluationState | None = None,
                     impulse: float = SENSITIVITY_IMPULSE, strides: int = SENSITIVITY_STRIDES) -> float | None:
    """The gait sensitivity norm of a push at the hip at the return map's section (`floquet.section_state`):
    the stride time and the stride's hip progress over the `strides` strides after a forward push of
    +-impulse N s, their central differences per N s, each over its nominal value (`sensitivity_norm`;
    1 / (N s)). A cheap predictor of the largest push survived: a small norm means the disturbance dies out
    fast and moves little. The differences are taken again at half the impulse, and the norm is given only
    where the two agree within SENSITIVITY_AGREE (as the multipliers' check: a push that moves a touchdown by
    a whole stride, or a contact pattern, leaves the linear range). None without a section state, when a
    perturbed walk falls within the strides, or when the two do not agree."""
    x_state = section if section is not None else section_state(subject, config)
    if x_state is None:
        return None
    nominal = stride_indicators(subject, config, x_state, strides)
    if nominal is None:
        return None
    norms = []
    for size in (impulse, 0.5 * impulse):
        ahead = stride_indicators(subject, config, x_state.pushed(+size, config), strides)
        behind = stride_indicators(subject, config, x_state.pushed(-size, config), strides)
        if ahead is None or behind is None:
            return None
        norms.append(sensitivity_norm((ahead - behind) / (2.0 * size), nominal.mean(axis=0)))
    return norms[0] if abs(norms[0] - norms[1]) <= SENSITIVITY_AGREE * max(norms) else None

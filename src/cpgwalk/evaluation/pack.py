"""Config -> the flat arrays the compiled core reads (see `cpgwalk.core.layout`)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..config import Config
from ..core import layout as L
from ..core.terrain import Ground, ground_heights
from ..errors import ConfigError
from ..spec.genes import FEEDBACK_PATHS, LAYOUT_PATHS, scheduled_ranges


@dataclass(frozen=True)
class ModelArrays:
    """The constants vector and the terrain record of one configuration."""

    model: np.ndarray
    ground: Ground

    def args(self) -> tuple[np.ndarray, Ground]:
        """The kernels' first two arguments: (model, ground)."""
        return self.model, self.ground


def steps(seconds: float, dt: float) -> int:
    """Whole number of time steps in `seconds` (rounded to the nearest)."""
    return int(round(seconds / dt))


def control_substeps(control_hz: object, step: float, steps_of: str | None = None) -> int:
    """Steps of `step` s in a control interval 1 / control_hz, checked to be a whole number >= 1
    (`steps_of`: how the error names the step; None: evaluation.dt's)."""
    if not (isinstance(control_hz, (int, float)) and control_hz > 0 and math.isfinite(control_hz)):
        raise ConfigError(f"control_hz = {control_hz!r} is invalid: must be > 0 Hz")
    n = round(1.0 / (control_hz * step))
    if n < 1 or abs(n * step * control_hz - 1.0) > 1e-9:
        what = steps_of or f"evaluation.dt = {step} s (e.g. 100, 1000 or {1 / step:g})"
        raise ConfigError(f"control_hz = {control_hz!r} is invalid: 1 / control_hz must be a whole number of {what}")
    return n


def model_arrays(cfg: Config) -> ModelArrays:
    """Pack a configuration for the compiled core."""
    b, gr, te, cpg, st, ev = cfg.body, cfg.ground, cfg.terrain, cfg.cpg, cfg.start, cfg.evaluation
    vec = np.zeros(L.N_MODEL)
    vec[L.M_M], vec[L.M_M1], vec[L.M_L1], vec[L.M_M2], vec[L.M_L2] = b.m, b.m1, b.l1, b.m2, b.l2
    vec[L.M_G], vec[L.M_OMEGA] = b.g, b.omega_max
    vec[L.M_HIP_LO], vec[L.M_HIP_HI] = b.hip_range
    vec[L.M_KNEE_LO], vec[L.M_KNEE_HI] = b.knee_range
    vec[L.M_DYNAMICS] = L.DYN_MULTIBODY if b.dynamics == "multibody" else L.DYN_SIMPLIFIED
    vec[L.M_DAMPING] = b.damping
    vec[L.M_LINK1_INERTIA] = b.link1_inertia
    vec[L.M_KX], vec[L.M_KY], vec[L.M_BX], vec[L.M_BY] = gr.k_x, gr.k_y, gr.b_x, gr.b_y
    vec[L.M_MU] = gr.mu
    vec[L.M_CLIP] = 1.0 if gr.clip_normal else 0.0
    vec[L.M_TOUCHDOWN] = 1.0 if gr.touchdown == "crossing" else 0.0
    vec[L.M_DT] = ev.dt
    vec[L.M_NSTEPS] = steps(ev.duration, ev.dt)
    # held for the steps with step * dt <= hold (the original releases at the first step after it)
    vec[L.M_HOLD_STEPS] = steps(st.hold, ev.dt) if st.hold > 0 else -1
    vec[L.M_WARM_STEPS] = steps(cpg.warmup, ev.dt)
    vec[L.M_HIP_X0], vec[L.M_HIP_HEIGHT], vec[L.M_THETA1] = st.hip_x, st.hip_height, st.theta1
    vec[L.M_HIP_ANGLE0], vec[L.M_KNEE_ANGLE0] = st.hip_angle, st.knee_angle
    vec[L.M_HIP_SPLIT] = st.hip_split
    vec[L.M_FITNESS] = L.FIT_HIP if ev.fitness == "hip" else L.FIT_REARMOST
    vec[L.M_KNEE_FB] = L.KNEE_FB_OTHER if cpg.knee_feedback == "other" else L.KNEE_FB_OWN
    vec[L.M_SLOPE_TAN] = math.tan(math.radians(te.slope))
    vec[L.M_WAVELENGTH] = te.wavelength
    vec[L.M_KNEE_TAU_RATIO] = cpg.knee_tau_ratio
    vec[L.M_U_INIT:L.M_U_INIT + 8] = cpg.u_initial
    ob = cfg.objective
    vec[L.M_MIN_HIP], vec[L.M_MAX_TILT], vec[L.M_SLIP_WEIGHT] = ob.min_hip_height, ob.max_tilt, ob.slip_weight
    # the push lands after the body step that reaches push_time (-1: none)
    vec[L.M_PUSH_STEP] = steps(ob.push_time, ev.dt) if ob.push_impulse != 0.0 else -1
    vec[L.M_PUSH_IMPULSE] = ob.push_impulse
    # a train: objective.push_count pushes objective.push_interval apart (1: the one push)
    vec[L.M_PUSH_INTERVAL] = steps(ob.push_interval, ev.dt) if ob.push_count > 1 else 0
    vec[L.M_PUSH_COUNT] = ob.push_count
    # the model flags of the feedback paths the layout has (the kernels compute a flagged path only where on)
    for path in FEEDBACK_PATHS.values():
        if path.model_flag:
            vec[getattr(L, path.model_flag)] = 1.0 if path.name in LAYOUT_PATHS[cfg.genome.layout] else 0.0
    # the fitness counts from the body step that ends score_after after the hold (0: from placing)
    vec[L.M_SCORE_STEP] = steps(max(st.hold, 0.0) + ev.score_after, ev.dt) if ev.score_after > 0 else 0
    vec[L.M_BODY_GENES] = 1.0 if cfg.genome.body else 0.0
    vec[L.M_SCORE_TOUCHDOWNS] = ev.score_from_touchdown
    vec[L.M_SLOPE_FILTER], vec[L.M_SLOPE_MIN_SPAN], vec[L.M_SLOPE_LIMIT] = (cpg.slope_filter, cpg.slope_min_span,
                                                                            cpg.slope_limit)
    # the capture point's 1 / omega0 = sqrt(h_C / g) (eq. 5.16), h_C the centre of mass's height over the feet of
    # the [body] section's walker standing on straight legs
    # (no gravity: no fall to capture, 0)
    standing = (b.m * (b.l1 + b.l2) + 2.0 * b.m1 * (b.l2 + 0.5 * b.l1) + b.m2 * b.l2) / (b.m + 2.0 * (b.m1 + b.m2))
    vec[L.M_CAPTURE_TIME] = math.sqrt(standing / b.g) if b.g > 0.0 else 0.0
    vec[L.M_SWITCH_DWELL] = cpg.switch_dwell
    vec[L.M_SWITCH_MARGIN] = math.tan(math.radians(cpg.switch_margin))
    vec[L.M_INTERPOLATE] = 1.0 if cpg.repertoire_mode == "interpolate" else 0.0
    for j, (lo, hi) in enumerate(scheduled_ranges(cfg.genome)):
        vec[L.M_SCHEDULE_LO + j], vec[L.M_SCHEDULE_HI + j] = lo, hi
    return ModelArrays(vec, _ground(te))


def ground_profile(cfg: Config, x: np.ndarray) -> np.ndarray:
    """p(x) in metres at the positions x (metres), by the kernels' own `terrain.ground_height`."""
    te = cfg.terrain
    xs = np.asarray(x, dtype=np.float64)
    flat = np.ascontiguousarray(xs.ravel())
    return ground_heights(flat, math.tan(math.radians(te.slope)), float(te.wavelength), _ground(te)).reshape(xs.shape)


def _ground(te) -> Ground:
    """The terrain record of config's Terrain (`core.terrain.Ground`): the ramps' slopes as the changes of
    the gradient at each ramp_x, the first from terrain.slope's."""
    gradients = [math.tan(math.radians(a)) for a in (te.slope, *te.ramp_slope)]
    grades = [after - before for before, after in zip(gradients, gradients[1:], strict=False)]
    f64 = np.float64
    return Ground(np.array(te.fourier_a, dtype=f64), np.array(te.fourier_b, dtype=f64), np.array(te.step_x, dtype=f64),
                  np.array(te.step_height, dtype=f64), np.array(te.ramp_x, dtype=f64), np.array(grades, dtype=f64))

"""A network's CPG run from Python, outside the evaluation kernels: its state after the warm-up,
stepped by the compiled `cpgwalk.core.hostcpg` functions. The real walker's host, the MuJoCo loop
and the Gymnasium policy drive it."""

from __future__ import annotations

import math

import numpy as np

from ..config import BALANCE_LAYOUTS, Config
from ..core.body import com_offset, leg_points
from ..core.cpgstep import came_down, first_gradient, sensed_gradient, servo_reflex
from ..core.hostcpg import advance_sensed, warm_up
from ..core.layout import M_SWITCH_DWELL, M_SWITCH_MARGIN
from ..core.records import individual_body
from ..core.rollout import UNSWITCHED, blend_elites, nearest_elite, reflex_gains, scheduled_parameters, switch_target
from ..cpg.genome import (
    P_A1,
    P_A2,
    P_A3,
    P_A4,
    P_A5,
    P_A6,
    P_BETA,
    P_BODY,
    P_RESET,
    P_TAU,
    P_TAU_PRIME,
    P_U0,
    template_weights,
)
from ..spec.genes import GYRO_LAYOUTS, REFLEX_LAYOUTS, SENSED_LAYOUTS
from ..spec.params import N_PARAMS
from .pack import model_arrays, steps
from .simulate import repertoire_rows


class WarmCpg:
    """The eight neurons of docs/model.md §5 for one parameter row (`cpg.genome.PARAM_NAMES`):
    u, v, y after the 1 s warm-up without feedback, the per-step time constants and the connections."""

    def __init__(self, params: np.ndarray, cfg: Config):
        self.start_params = np.asarray(params, dtype=np.float64).copy()
        self.cfg = cfg
        self.modulation = np.zeros(8)  # a CPG-RL action's (`modulate`); zeros: none
        self._tau_scale = np.ones(4)
        self._use(self.start_params)
        self.knee_other = cfg.cpg.knee_feedback == "other"
        self.balance = cfg.genome.layout in BALANCE_LAYOUTS
        self.sensed = cfg.genome.layout in SENSED_LAYOUTS  # the slope layout: eqs. 5.10-5.12
        self.gyro = cfg.genome.layout in GYRO_LAYOUTS  # the gyro layout: eq. 5.14
        self.reflex = cfg.genome.layout in REFLEX_LAYOUTS  # the reflex layout: eqs. 5.15-5.17
        # a switching controller's elites (cpg.repertoire, eq. 5.13): rows of (tan slope, parameters, weights)
        self.elites = repertoire_rows(cfg)
        self.active = -1  # the elite driving the CPG (-1: none, the parameters given)
        self.interpolate = cfg.cpg.repertoire_mode == "interpolate"  # eq. 5.19 instead of switching
        self.since_switch = UNSWITCHED  # touchdowns since the last switch (eq. 5.18)
        self._model = model_arrays(cfg).model
        # the legs' lengths (m): the genome's own with genome.body
        self.legs = (self.p[P_BODY + 2], self.p[P_BODY + 4]) if cfg.genome.body else (cfg.body.l1, cfg.body.l2)
        # the body's constants as the kernels derive them (the reflexes' centre-of-mass weights, eq. 1.4, and
        # the capture point's 1 / omega0): a repertoire's elites share the body (it refuses genome.body)
        self._constants = individual_body(self._model, self.p)
        # what advance_sensed hands the core: the sensed body and velocity (and the slope term's a5, g)
        self._body = np.zeros(8 if self.sensed else 6)
        self.reset()

    def _use(self, params: np.ndarray) -> None:
        """Run the CPG with this parameter row from now on: its connections and time constants (the
        modulation's scale kept), the neurons' state left as it is."""
        self.p = np.array(params, dtype=np.float64)
        conn_to, conn_from, weights = template_weights(self.p, self.cfg)
        self.connections = (conn_to, conn_from, weights[0])
        dt = self.cfg.evaluation.dt
        ratio = np.where(np.arange(8) < 4, 1.0, self.cfg.cpg.knee_tau_ratio)  # knee units: slower
        self._dt_tau = dt / (self.p[P_TAU] * ratio)
        self._dt_tau_p = dt / (self.p[P_TAU_PRIME] * ratio)
        self.dt_tau, self.dt_tau_p = self._dt_tau.copy(), self._dt_tau_p.copy()
        self.modulate(self.modulation.copy(), self._tau_scale)

    def _start_elites(self) -> None:
        """A repertoire at placing: the elite nearest the gradient 0 drives the CPG (eq. 5.13), or the elites
        blended at 0 (eq. 5.19), as `rollout._advance` starts."""
        self.since_switch = UNSWITCHED
        if self.interpolate:
            self._blend()
        else:
            self.active = nearest_elite(self.elites, 0.0)
            self._use(self.elites[self.active, 1:1 + N_PARAMS])  # its weights: the row's, as the kernel's columns

    def _blend(self) -> None:
        """Eq. 5.19: the parameters of the elites blended at the sensed gradient (unmeasured: at 0)."""
        g = 0.0 if math.isnan(self.gradient) else self.gradient
        params, weights = np.empty(N_PARAMS), np.empty(len(self.connections[2]))
        blend_elites(self.elites, g, params, weights, np.empty(8), np.empty(8), self.cfg.evaluation.dt,
                     self.cfg.cpg.knee_tau_ratio)
        self._use(params)  # the template's weights are the parameter row's own: the blended ones

    def _touchdown(self) -> None:
        """At a touchdown, the switch eq. 5.18 lets the nearest elite make (`rollout.switch_target`), with the
        dwell and margin the kernels read from the model vector."""
        self.since_switch += 1
        if self.since_switch > self._model[M_SWITCH_DWELL] and not math.isnan(self.gradient):
            first_hop = 1 + N_PARAMS + len(self.connections[2])  # the rows' columns, as `_advance` counts them
            k = switch_target(self.elites, self.active, self.gradient, self._model[M_SWITCH_MARGIN], first_hop)
            if k != self.active:
                self.active, self.since_switch = k, 0
                self._use(self.elites[k, 1:1 + N_PARAMS])

    def reset(self) -> None:
        """The CPG at its start (docs/model.md §5), after the warm-up (unmodulated) with the parameters
        given; a repertoire's elite nearest the gradient 0 takes over from there."""
        self.active = -1
        self.modulation = np.zeros(8)
        self._use(self.start_params)
        self.modulate(np.zeros(8), np.ones(4))
        self.u = np.array(self.cfg.cpg.u_initial, dtype=np.float64)
        self.v, self.act, self.fb = np.zeros(8), np.zeros(8), np.zeros(8)
        self.y = np.maximum(self.u, 0.0)
        self.prev_contacts = np.zeros(2)  # the phase reset's: the contacts at the previous call
        self.reflex_offsets = np.zeros(4)  # what the servo reflexes add to the outputs at the last call
        # the gyro layout's: the tilt sensed at the previous call (nan: none yet) and the CPG steps since
        self.tilt_prev, self.steps_since = math.nan, 0
        # the sensed ground gradient (eq. 5.10); a repertoire's starts unmeasured (eq. 5.13)
        self.gradient = 0.0 if self.elites is None else math.nan
        warm_up(self.u, self.v, self.y, self.act, self.fb, self.dt_tau, self.dt_tau_p, self.p[P_BETA],
                self.p[P_U0], *self.connections, steps(self.cfg.cpg.warmup, self.cfg.evaluation.dt))
        if self.elites is not None:
            self._start_elites()

    def modulate(self, modulation: np.ndarray, tau_scale: np.ndarray) -> None:
        """Hold a CPG-RL action's modulation (`cpgwalk.cpg.modulation.modulation_of`: 8 offsets, 4
        time-constant scales) over the next calls; zeros and ones: none."""
        self.modulation[:] = modulation
        self._tau_scale = np.array(tau_scale, dtype=np.float64)
        scale = np.repeat(self._tau_scale, 2)  # a scale of 1 divides exactly
        self._scaled = self._dt_tau / scale, self._dt_tau_p / scale
        self.dt_tau[:], self.dt_tau_p[:] = self._scaled

    def advance_sensed(self, sensed: np.ndarray, t_r: float, t_l: float, commanded: np.ndarray,
                       limits: np.ndarray, omega_dt: float, n_steps: int, velocity: float = 0.0) -> bool:
        """`core.hostcpg.advance_sensed` on this CPG (feedback from a sensed body [theta1, hip_r, hip_l,
        knee_r, knee_l], held for n_steps steps; commanded joints advanced when given). velocity: the
        body's horizontal velocity (m/s), for the balance layout's foot placement. False: the outputs
        stopped being finite."""
        body = self._body
        body[:5] = sensed[:5]
        body[5] = velocity
        if self.sensed or self.elites is not None:  # the gradient from the feet (eqs. 1.3, 5.10)
            touchdown = came_down(t_r, t_l, self.prev_contacts[0], self.prev_contacts[1]) > 0.0
            changed = self._sense(sensed, t_r, t_l)
            if self.elites is not None and self.interpolate and changed:
                self._blend()
            elif self.elites is not None and not self.interpolate and touchdown:
                self._touchdown()
        p = self.p
        values = p[P_BETA], p[P_U0], p[P_A1], p[P_A2], p[P_A3], p[P_A4], p[P_RESET]
        if self.sensed:
            values = self._scheduled()
            body[6], body[7] = p[P_A5], self.gradient
        a6_per_dt, tilt_prev = self._tilt_rate(float(sensed[0]), n_steps)
        modulation = self.modulation
        if self.reflex:  # eqs. 5.15-5.17: the servo reflexes, with the outputs' offsets (held over the call)
            self.reflex_offsets[:] = self._reflex(sensed, float(t_r), float(t_l), float(velocity))
            modulation = self.modulation.copy()
            modulation[4:8] += self.reflex_offsets
        finite = advance_sensed(self.u, self.v, self.y, self.act, self.fb, self.dt_tau, self.dt_tau_p, *values,
                                self.balance, *self.connections, body, t_r, t_l, self.prev_contacts, self.knee_other,
                                commanded, limits, omega_dt, n_steps, modulation, self.gyro, a6_per_dt, tilt_prev)
        if self.elites is not None and not self.balance:  # eq. 5.10's touchdowns need the contacts seen last
            self.prev_contacts[:] = t_r, t_l
        return finite

    def _reflex(self, sensed: np.ndarray, t_r: float, t_l: float, velocity: float) -> tuple[float, ...]:
        """The servo reflexes' offsets of the four outputs (eqs. 5.15-5.17) from the sensed body: the feet and
        the centre of mass relative to the hip from the joint angles and the tilt (eqs. 1.3, 1.4), the velocity
        handed over."""
        theta1, hip_r, hip_l, knee_r, knee_l = (float(x) for x in sensed[:5])
        b = self._constants
        knee_rx, _, foot_rx, *_ = leg_points(b.l1, b.l2, theta1, hip_r, knee_r)
        knee_lx, _, foot_lx, *_ = leg_points(b.l1, b.l2, theta1, hip_l, knee_l)
        com_x = com_offset(b.w_thigh, b.w_shank, knee_rx, knee_lx, foot_rx, foot_lx)
        return servo_reflex(0.0, 0.0, 0.0, 0.0, theta1, hip_r, hip_l, t_r, t_l, com_x, foot_rx, foot_lx, velocity,
                            reflex_gains(self.p), b.reflex[1])

    def _tilt_rate(self, theta1: float, n_steps: int) -> tuple[float, float]:
        """The gyro layout's (a6 / the time since the last call's tilt, that tilt) for eq. 5.14's rate
        (theta1 - theta1') / interval, the kernels' (theta1 - theta1') / dt when the calls are a CPG step
        apart; the first call's rate 0. Then this call's tilt and steps are the next call's."""
        if not self.gyro:
            return 0.0, 0.0
        first = math.isnan(self.tilt_prev)
        tilt_prev = theta1 if first else self.tilt_prev
        a6_per_dt = self.p[P_A6] * (1.0 / ((1 if first else self.steps_since) * self.cfg.evaluation.dt))
        self.tilt_prev, self.steps_since = theta1, n_steps
        return a6_per_dt, tilt_prev

    def _sense(self, sensed: np.ndarray, t_r: float, t_l: float) -> bool:
        """The sensed gradient after this call's contacts (eq. 5.10), from the feet the joint angles and
        the tilt place (eq. 1.3). Returns whether it moved."""
        theta1, hip_r, hip_l, knee_r, knee_l = (float(x) for x in sensed[:5])
        c = self.cfg.cpg
        l1, l2 = self.legs
        _, _, foot_rx, foot_ry, *_ = leg_points(l1, l2, theta1, hip_r, knee_r)
        _, _, foot_lx, foot_ly, *_ = leg_points(l1, l2, theta1, hip_l, knee_l)
        before = self.gradient
        if math.isnan(before):  # a repertoire's first measurement, whole (eq. 5.13)
            now = first_gradient(float(t_r), float(t_l), self.prev_contacts[0], self.prev_contacts[1], foot_rx,
                                 foot_ry, foot_lx, foot_ly, c.slope_min_span, c.slope_limit)
        else:
            now = sensed_gradient(before, float(t_r), float(t_l), self.prev_contacts[0], self.prev_contacts[1],
                                  foot_rx, foot_ry, foot_lx, foot_ly, c.slope_filter, c.slope_min_span, c.slope_limit)
        if math.isnan(now):
            return False
        self.gradient = now
        return now != before

    def _scheduled(self) -> tuple[float, ...]:
        """The slope layout: the time constants scheduled on the sensed gradient into dt_tau, dt_tau_p, and
        (beta, u0, a1, a2, a3, a4, reset) at it (eq. 5.11)."""
        tau_f, tau_p_f, *values = scheduled_parameters(self._model, self.p, self.gradient, 1.0)
        self.dt_tau[:] = self._scaled[0] * tau_f
        self.dt_tau_p[:] = self._scaled[1] * tau_p_f
        return tuple(values)

    def outputs(self) -> np.ndarray:
        """The four unit outputs o = y_F - y_E (eq. 5.4): hip R, hip L, knee R, knee L; with the reflex layout
        plus the servo reflexes' offsets of the last call (eqs. 5.15-5.17)."""
        y = self.y
        out = np.array([y[0] - y[1], y[2] - y[3], y[4] - y[5], y[6] - y[7]])
        return out + self.reflex_offsets if self.reflex else out

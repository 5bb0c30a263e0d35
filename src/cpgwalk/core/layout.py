"""Index names for the flat arrays the compiled core reads and writes, each array declared once as an
ordered table of named fields: an index is its field's place in the table, so a field is added by adding
its line (the indices after it follow).

`model` is one float64 vector of constants (built by `cpgwalk.evaluation.pack.model_arrays`);
recorded trajectories are (rows, N_CHANNELS) arrays with the channels below; a full evaluation state
(`rollout.run_from`) is one N_STATE vector.
"""

from __future__ import annotations


class Fields:
    """An ordered table of named fields of a flat float64 vector: `add` gives a field the next `width`
    slots and returns its first index; `size` is the vector's length, `names` the fields in order."""

    def __init__(self) -> None:
        self.size = 0
        self.names: dict[str, tuple[int, int]] = {}  # name: (first index, width)

    def add(self, name: str, width: int = 1) -> int:
        if name in self.names:
            raise ValueError(f"field {name!r} declared twice")
        first, self.size = self.size, self.size + width
        self.names[name] = (first, width)
        return first


# model vector: the body, the ground and the run's constants (in this order)
MODEL = Fields()
M_M, M_M1, M_L1, M_M2, M_L2 = (MODEL.add(n) for n in ("m", "m1", "l1", "m2", "l2"))
M_G, M_OMEGA = MODEL.add("g"), MODEL.add("omega")
M_HIP_LO, M_HIP_HI, M_KNEE_LO, M_KNEE_HI = (MODEL.add(n) for n in ("hip_lo", "hip_hi", "knee_lo", "knee_hi"))
M_DYNAMICS = MODEL.add("dynamics")      # 0 multibody, 1 simplified
M_DAMPING = MODEL.add("damping")
M_KX, M_KY, M_BX, M_BY, M_MU, M_CLIP = (MODEL.add(n) for n in ("kx", "ky", "bx", "by", "mu", "clip"))
M_DT, M_NSTEPS, M_HOLD_STEPS, M_WARM_STEPS = (MODEL.add(n) for n in ("dt", "nsteps", "hold_steps", "warm_steps"))
M_HIP_X0, M_HIP_HEIGHT, M_THETA1, M_HIP_ANGLE0, M_KNEE_ANGLE0 = (
    MODEL.add(n) for n in ("hip_x0", "hip_height", "theta1", "hip_angle0", "knee_angle0"))
M_FITNESS, M_KNEE_FB, M_SLOPE_TAN, M_WAVELENGTH, M_KNEE_TAU_RATIO = (
    MODEL.add(n) for n in ("fitness", "knee_fb", "slope_tan", "wavelength", "knee_tau_ratio"))
M_U_INIT = MODEL.add("u_init", 8)       # the neurons' initial u
M_MIN_HIP, M_MAX_TILT, M_SLIP_WEIGHT = (  # the objective's constraints and slip penalty
    MODEL.add(n) for n in ("min_hip", "max_tilt", "slip_weight"))
M_LINK1_INERTIA = MODEL.add("link1_inertia")  # body option: Link 1's inertia about the hip (kg m^2)
M_HIP_SPLIT = MODEL.add("hip_split")    # start option: right hip ahead of the left by this (rad)
M_PUSH_STEP, M_PUSH_IMPULSE = MODEL.add("push_step"), MODEL.add("push_impulse")  # a push at the hip after
# this many steps (N s; objective.push_impulse)
M_PUSH_INTERVAL, M_PUSH_COUNT = (  # objective.push_count pushes that many steps apart, alternating in sign
    MODEL.add("push_interval"), MODEL.add("push_count"))
# feedback paths' flags (spec.genes.FeedbackPath.model_flag): on (1.0) or off
M_PLACEMENT, M_RESET = MODEL.add("placement"), MODEL.add("reset")  # the balance layout's (eqs. 5.8, 5.9)
M_SCORE_STEP = MODEL.add("score_step")  # evaluation.score_after: the fitness counts from this body step (0: placing)
M_BODY_GENES = MODEL.add("body_genes")  # genome.body: each individual's body from its parameters (1.0) or the model's
M_SCORE_TOUCHDOWNS = MODEL.add("score_touchdowns")  # evaluation.score_from_touchdown: from this touchdown (0: off)
M_GYRO = MODEL.add("gyro")              # the gyro layout's tilt-rate feedback on (1.0) or off (eq. 5.14)
M_SENSED = MODEL.add("sensed")          # the slope layout's sensed gradient and schedule on (1.0) or off
M_SLOPE_FILTER, M_SLOPE_MIN_SPAN, M_SLOPE_LIMIT = (  # cpg.slope_filter, _min_span (m), _limit (eq. 5.10)
    MODEL.add(n) for n in ("slope_filter", "slope_min_span", "slope_limit"))
M_TOUCHDOWN = MODEL.add("touchdown")    # ground.touchdown: the anchor at the crossing (1.0) or the first step (0.0)
M_REFLEX = MODEL.add("reflex")          # the reflex layout's servo reflexes on (1.0) or off (eqs. 5.15-5.17)
M_CAPTURE_TIME = MODEL.add("capture_time")  # 1 / omega0 = sqrt(h_C / g) of the capture point (s; eq. 5.16)
M_SWITCH_DWELL, M_SWITCH_MARGIN = (  # cpg.switch_dwell (touchdowns), tan(cpg.switch_margin) (eq. 5.18)
    MODEL.add("switch_dwell"), MODEL.add("switch_margin"))
M_INTERPOLATE = MODEL.add("interpolate")  # cpg.repertoire_mode: interpolate (1.0, eq. 5.19) or switch (0.0)
M_SCHEDULE_LO = MODEL.add("schedule_lo", 9)  # the ranges of the scheduled parameters (spec.params.SCHEDULED),
M_SCHEDULE_HI = MODEL.add("schedule_hi", 9)  # which hold them (eq. 5.11)
N_MODEL = MODEL.size

DYN_MULTIBODY, DYN_SIMPLIFIED = 0, 1
FIT_HIP, FIT_REARMOST = 0, 1
KNEE_FB_OTHER, KNEE_FB_OWN = 0, 1

# recorded channels
CHANNELS = (
    "t", "hip_x", "hip_y", "theta1", "hip_right", "hip_left", "knee_right", "knee_left",
    "knee_right_x", "knee_right_y", "knee_left_x", "knee_left_y",
    "foot_right_x", "foot_right_y", "foot_left_x", "foot_left_y",
    "contact_right", "contact_left",
    "y_RH_F", "y_RH_E", "y_LH_F", "y_LH_E", "y_RK_F", "y_RK_E", "y_LK_F", "y_LK_E",
    "com_x", "com_y", "momentum_x", "momentum_y", "angular_momentum",
    "slip",  # m: the feet's anchors' slide under friction so far (BodyState.slip; nan where not modelled)
)
N_CHANNELS = len(CHANNELS)
CH = {name: i for i, name in enumerate(CHANNELS)}

# a full evaluation state (`rollout.run_from`): the body (the fields of `step.BodyState`, contacts
# as 0.0 / 1.0), the CPG's u, v, y, and the evaluation's counters
BODY_FIELDS = (
    "theta1", "hip_r", "hip_l", "knee_r", "knee_l", "hip_x", "hip_y", "com_x", "com_y",
    "mom_x", "mom_y", "ang", "vel_x", "vel_y", "contact_r", "contact_l", "anchor_rx", "anchor_ry", "anchor_lx",
    "anchor_ly", "knee_rx", "knee_ry", "knee_lx", "knee_ly", "foot_rx", "foot_ry", "foot_lx", "foot_ly", "slip",
)
STATE = Fields()
S_BODY = STATE.add("body", len(BODY_FIELDS))  # BODY_FIELDS order
S_U, S_V, S_Y = STATE.add("u", 8), STATE.add("v", 8), STATE.add("y", 8)  # neuron order
S_STEP = STATE.add("step")              # body steps done since placing
S_HIP_X_START = STATE.add("hip_x_start")  # hip x at placing (for the fitness)
S_HIP_Y_MAX = STATE.add("hip_y_max")    # highest hip height so far
S_AIR_R, S_AIR_L = STATE.add("air_r"), STATE.add("air_l")  # steps each foot has been in the air (touchdowns)
S_PREV_R, S_PREV_L = STATE.add("prev_r"), STATE.add("prev_l")  # the contacts the last CPG step saw (eq. 5.9)
S_SCORE_X = STATE.add("score_x")        # hip x the fitness counts from (at placing, or at evaluation.score_after)
S_GRADIENT = STATE.add("gradient")      # the slope layout's sensed ground gradient (eq. 5.10; 0 at placing)
S_TILT_PREV = STATE.add("tilt_prev")    # the tilt the last CPG step saw (the gyro layout's rate, eq. 5.14)
S_ACTIVE = STATE.add("active")          # a repertoire's driving elite (eq. 5.13; -1: not chosen yet)
S_SINCE_SWITCH = STATE.add("since_switch")  # touchdowns since its last switch (eq. 5.18)
N_STATE = STATE.size

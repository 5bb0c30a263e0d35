"""Index names for the flat arrays the compiled core reads and writes.

`model` is one float64 vector of constants (built by `cpgwalk.evaluation.pack.model_arrays`);
recorded trajectories are (rows, N_CHANNELS) arrays with the channels below.
"""

# model vector
M_M, M_M1, M_L1, M_M2, M_L2, M_G, M_OMEGA = 0, 1, 2, 3, 4, 5, 6
M_HIP_LO, M_HIP_HI, M_KNEE_LO, M_KNEE_HI = 7, 8, 9, 10
M_DYNAMICS, M_DAMPING = 11, 12          # dynamics: 0 multibody, 1 simplified
M_KX, M_KY, M_BX, M_BY, M_MU, M_CLIP = 13, 14, 15, 16, 17, 18
M_DT, M_NSTEPS, M_HOLD_STEPS, M_WARM_STEPS = 19, 20, 21, 22
M_HIP_X0, M_HIP_HEIGHT, M_THETA1, M_HIP_ANGLE0, M_KNEE_ANGLE0 = 23, 24, 25, 26, 27
M_FITNESS, M_KNEE_FB, M_SLOPE_TAN, M_WAVELENGTH, M_KNEE_TAU_RATIO = 28, 29, 30, 31, 32
M_U_INIT = 33                           # 8 values: 33..40
M_MIN_HIP, M_MAX_TILT, M_SLIP_WEIGHT = 41, 42, 43  # the objective's constraints and slip penalty
M_LINK1_INERTIA = 44                    # body option: Link 1's inertia about the hip (kg m^2)
M_HIP_SPLIT = 45                        # start option: right hip ahead of the left by this (rad)
M_PUSH_STEP, M_PUSH_IMPULSE = 46, 47          # objective option: a push at the hip after this many steps (N s)
M_PLACEMENT, M_RESET = 48, 49           # feedback paths of the balance layout on (1.0) or off (eqs. 5.8, 5.9)
M_SCORE_STEP = 50                       # evaluation.score_after: the fitness counts from this body step (0: placing)
M_BODY_GENES = 51                       # genome.body: each individual's body from its parameters (1.0) or the model's
M_SCORE_TOUCHDOWNS = 52                 # evaluation.score_from_touchdown: or from this alternating touchdown (0: off)
M_SENSED = 53                           # the slope layout's sensed gradient and schedule on (1.0) or off
M_SLOPE_FILTER, M_SLOPE_MIN_SPAN, M_SLOPE_LIMIT = 54, 55, 56  # cpg.slope_filter, _min_span (m), _limit (eq. 5.10)
M_SCHEDULE_LO = 57                      # 9 values: the ranges of the scheduled parameters (spec.params.SCHEDULED),
M_SCHEDULE_HI = 66                      # which hold them (eq. 5.11)
N_MODEL = 75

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
S_BODY = 0                      # 29 values, BODY_FIELDS order
S_U, S_V, S_Y = 29, 37, 45      # 8 values each, neuron order
S_STEP = 53                     # body steps done since placing
S_HIP_X_START = 54              # hip x at placing (for the fitness)
S_HIP_Y_MAX = 55                # highest hip height so far
S_AIR_R, S_AIR_L = 56, 57       # steps each foot has been in the air (for touchdown events)
S_PREV_R, S_PREV_L = 58, 59     # the contacts the last CPG step saw (the phase reset's touchdowns, eq. 5.9)
S_SCORE_X = 60                  # hip x the fitness counts from (hip x at placing, or at evaluation.score_after)
S_GRADIENT = 61                 # the slope layout's sensed ground gradient (eq. 5.10; 0 at placing)
N_STATE = 62

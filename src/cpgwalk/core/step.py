"""The arithmetic of one time step (docs/model.md §1-§7), as inline functions of scalars and records.

Every kernel that steps the model is built from these, in the same order of stages:
`rollout.run_one` (one individual, scalar, recording; also the GPU's device function),
`lanes` (many individuals in SIMD lanes, one stage a loop over the lanes), `cpgcode` (the
lanes' generated CPG stage) and `hostcpg` (the hardware host). A step is: `write_feedback`
(eqs. 5.5, 5.6) -> `cpg_step` / `neuron_update` (5.1-5.3) -> `unit_outputs` (5.4) ->
`body_prepare` (1.5, 1.3, 1.4, 2.7-2.10) -> p(x) under the feet -> `body_advance` (4.2-4.4,
then 2.1, 2.2, 2.6 / 3.1-3.5) -> `raised_peak` -> `has_fallen` (§7). The body's state between
steps is a `BodyState` record; `Between` carries what the middle of a step needs.

Same functions, same operations in the same order, fused multiply-adds only where written
(`core.fused.fma`, never left to the compiler, with the plain formula and its equation number
beside each): the kernels give the same result bit for bit.

The functions live in one module per stage: `records`, `cpgstep`, `body`, `contact`, `outcome`,
`counters`; this module names them all, for the kernels that build a step from them."""

from ..spec.descriptors import DESCRIPTORS, MIN_SWING, N_DESCRIPTORS, SLIP_PROGRESS_FLOOR  # noqa: F401
from .body import (  # noqa: F401
    body_advance,
    body_prepare,
    com_offset,
    driven_joint,
    ground_torque,
    joint_update,
    leg_points,
    placed_body,
    pushed_body,
    rotate,
    train_pushed,
)
from .contact import (  # noqa: F401
    ground_force,
)
from .counters import (  # noqa: F401
    alternating_touchdowns,
    counted,
    counted_posture,
    counters_start,
    foot_event,
    open_stance,
    posture_terms,
    write_descriptors,
)
from .cpgstep import (  # noqa: F401
    add_tonic_offsets,
    cpg_step,
    cpg_step_scheduled,
    extensor_feedback,
    feedback_terms,
    first_gradient,
    gyro_feedback,
    modulation_flag,
    neuron_update,
    outputs_diverged,
    phase_reset,
    placement_feedback,
    relu,
    reset_hip_units,
    schedule,
    scheduled_value,
    sensed_gradient,
    servo_reflex,
    time_constants,
    time_factor,
    unit_outputs,
    write_feedback,
    write_unit_feedback,
)
from .outcome import (  # noqa: F401
    final_fitness,
    has_fallen,
    raised_peak,
    scored_from,
)
from .records import (  # noqa: F401
    DIVERGED,
    MAX_SPIN,
    PI,
    QUARTER_PI,
    Between,
    Body,
    BodyState,
    GaitCounters,
    body_constants,
    body_constants_of,
    individual_body,
    load_body,
    store_body,
)

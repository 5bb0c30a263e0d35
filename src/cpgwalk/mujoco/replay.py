"""A genome's CPG in closed loop with MuJoCo: the same CPG, warm-up, start and hold as `simulate`,
the body and ground simulated by MuJoCo from `to_mjcf`.

Each MuJoCo step of `timestep` s: the feedback of docs/model.md §5 from MuJoCo's θ₁, joint angles
and foot contacts; timestep / evaluation.dt CPG steps (the compiled `advance_sensed`) that also
advance the servo's commanded angles by eq. 1.5; the velocity actuators get the commanded speed
over the step and the position actuators the commanded angle; one `mujoco.mj_step`.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..config import Config
from ..core.layout import CH, N_CHANNELS
from ..cpg.genome import Network, evolved_config
from ..cpg.modulation import DEFAULT_SCALES, Scales, cpg_observation, modulation_of
from ..errors import ConfigError, CpgwalkError
from ..evaluation.hostcpg import WarmCpg
from ..evaluation.pack import control_substeps, steps
from ..evaluation.simulate import Rollout, prepared, rollout_from_rows
from ..extras import require
from .mjcf import DEFAULT_SERVO, Servo, ground_function, start_qpos, to_mjcf

JOINTS = ("hip_r", "hip_l", "knee_r", "knee_l")  # the CPG units' order
QPOS = {"x": 0, "y": 1, "theta1": 2, "hip_r": 3, "knee_r": 4, "hip_l": 5, "knee_l": 6}  # = dof indices
DIVERGENCE_WARNINGS = ("mjWARN_BADQACC", "mjWARN_BADQVEL", "mjWARN_BADQPOS")  # MuJoCo's "unstable" warnings


class MujocoDiverged(CpgwalkError):
    """MuJoCo's integration diverged (its bad-acceleration, -velocity or -position warning): a numerical
    failure of the engine, not a fall of the walker."""

    def __init__(self, t: float, warning: str):
        self.t = t
        self.warning = warning
        super().__init__(f"MuJoCo's simulation diverged at t = {t:.4f} s, not a fall of the walker "
                         f"(MuJoCo: {warning})")


def mujoco_module() -> Any:
    os.environ.setdefault("MUJOCO_GL", "egl")  # offscreen rendering (video) without a display
    try:
        mujoco = require("mujoco", "MuJoCo")
    except RuntimeError as exc:  # MuJoCo refuses an unknown MUJOCO_GL at import
        raise CpgwalkError(f"MUJOCO_GL = {os.environ.get('MUJOCO_GL')!r} is invalid: egl, osmesa or glfw "
                           f"({exc})") from None
    return mujoco


@dataclass
class Engine:
    """A loaded MuJoCo model of the configured walker (`mujoco.MjModel`, `MjData`) and its ids."""

    model: Any
    data: Any
    foot_geoms: tuple[int, int]
    sites: dict[str, int]


def load(config: Config, timestep: float = 1e-4, servo: Servo = DEFAULT_SERVO, gravity: bool = True,
         ground: bool = True) -> Engine:
    """MuJoCo's model of `config` at placing (qpos of `start_qpos`, at rest). gravity / ground False:
    none (ground False also turns every contact off)."""
    mujoco = mujoco_module()
    model = mujoco.MjModel.from_xml_string(to_mjcf(config, timestep, servo))
    if not gravity:
        model.opt.gravity[:] = 0.0
    if not ground:
        model.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_CONTACT)
    data = mujoco.MjData(model)
    data.qpos[:] = start_qpos(config)
    mujoco.mj_forward(model, data)
    feet = (mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, "foot_r"),
            mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, "foot_l"))
    sites = {name: mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, name)
             for name in ("hip", "knee_r", "knee_l", "foot_r", "foot_l")}
    return Engine(model, data, feet, sites)


def momentum(engine: Engine) -> np.ndarray:
    """(P_x, P_y, L) of the whole walker in cpgwalk's plane: linear momentum (kg m/s) and angular
    momentum about its centre of mass (kg m^2/s, counter-clockwise positive)."""
    mujoco = mujoco_module()
    m, d = engine.model, engine.data
    mujoco.mj_subtreeVel(m, d)
    mass = float(m.body_subtreemass[1])
    v = d.subtree_linvel[1]
    return np.array([mass * v[0], mass * v[2], -d.subtree_angmom[1][1]])


def release_at_rest(engine: Engine) -> None:
    """Set the root's velocities so that P = 0 and L = 0 with the joints' current speeds: the body
    leaves the hold from rest, as in cpgwalk (docs/model.md §2, the hold)."""
    mujoco = mujoco_module()
    m, d = engine.model, engine.data
    d.qvel[0:3] = 0.0
    mujoco.mj_forward(m, d)
    base = momentum(engine)
    columns = []
    for i in range(3):
        d.qvel[0:3] = 0.0
        d.qvel[i] = 1.0
        mujoco.mj_forward(m, d)
        columns.append(momentum(engine) - base)
    d.qvel[0:3] = np.linalg.solve(np.array(columns).T, -base)
    mujoco.mj_forward(m, d)


def _contacts(engine: Engine) -> tuple[float, float]:
    d = engine.data
    right = left = 0.0
    for i in range(d.ncon):
        c = d.contact[i]
        for geom in (c.geom1, c.geom2):
            if geom == engine.foot_geoms[0]:
                right = 1.0
            elif geom == engine.foot_geoms[1]:
                left = 1.0
    return right, left


def run(subject: Any, config: Config, duration: float | None = None, timestep: float = 1e-4,
        record_every: int = 10, servo: Servo = DEFAULT_SERVO, gravity: bool = True, ground: bool = True,
        hold: bool = True, frames: Any = None, policy: Any = None, control_hz: float = 100.0,
        scales: Scales = DEFAULT_SCALES) -> Rollout:
    """Run a `Network` or gene vector under `config` with MuJoCo as the body and ground; returns the
    `Rollout` channels of `simulate` (recorded every `record_every` MuJoCo steps; `t` from placing).
    timestep: MuJoCo's step (s), a whole multiple of evaluation.dt (the CPG's step).
    frames(engine, t): called every recorded row (for video). policy: a CPG-RL policy (observation ->
    action, `cpgwalk.envs.policy.MlpPolicy`) modulating the CPG every 1 / control_hz s (a whole number
    of MuJoCo steps) as `cpgwalk/FiveLinkCPG-v0` does, by `scales`, from MuJoCo's body: θ₁ and its
    rate, the joints, the contacts, the hip's speed over the interval, the CPG's u and v."""
    mujoco = mujoco_module()
    dt = config.evaluation.dt
    n_sub = round(timestep / dt)
    if n_sub < 1 or abs(n_sub * dt - timestep) > 1e-9 * timestep:
        raise ConfigError(f"timestep = {timestep!r} is invalid: must be a whole multiple of evaluation.dt = {dt}")
    if int(record_every) != record_every or record_every < 1:
        raise ConfigError(f"record_every = {record_every!r} is invalid: must be a whole number >= 1")
    duration = config.evaluation.duration if duration is None else duration
    if not duration > 0:
        raise ConfigError(f"duration = {duration!r} is invalid: must be > 0 s")
    if steps(duration, timestep) < 1:
        raise ConfigError(f"timestep = {timestep!r} is invalid: longer than the duration {duration} s")
    control_every = 0 if policy is None else control_substeps(control_hz, timestep, f"MuJoCo steps of {timestep} s")
    modulation, tau_scale = np.zeros(8), np.ones(4)
    cpg = WarmCpg(prepared(subject, config)[0][0], config)  # after its warm-up, as in every evaluation
    if config.genome.body and not isinstance(subject, Network):
        config = evolved_config(subject, config)  # MuJoCo's model of the genome's evolved body
    engine = load(config, timestep, servo, gravity, ground)
    m, d = engine.model, engine.data

    b, st = config.body, config.start
    limits = np.array([*b.hip_range, *b.knee_range])
    commanded = np.array([st.hip_angle + 0.5 * st.hip_split, st.hip_angle - 0.5 * st.hip_split, st.knee_angle,
                          st.knee_angle])
    sensed = np.zeros(5)
    ground_at = ground_function(config)  # p(x), the fall check's ground
    hold_steps = steps(st.hold, timestep) if (hold and st.hold > 0) else -1
    n_steps = steps(duration, timestep)
    pinned = d.qpos[0:3].copy()
    hip_x_start = float(d.qpos[0])
    rows = n_steps // record_every + 1
    rec = np.full((rows, N_CHANNELS), np.nan)
    filled = _record(rec, 0, 0.0, engine, cpg.y)
    if frames is not None:
        frames(engine, 0.0)
    fell, t_end, hip_y_max = False, n_steps * timestep, float(d.qpos[1])
    q = QPOS
    warnings = [d.warning[int(getattr(mujoco.mjtWarning, name))] for name in DIVERGENCE_WARNINGS]
    messages: list[str] = []
    mujoco.set_mju_user_warning(messages.append)  # MuJoCo's own text, instead of its print
    last_theta1, last_x = float(d.qpos[q["theta1"]]), float(d.qpos[q["x"]])
    try:
        for k in range(n_steps):
            held = k <= hold_steps
            sensed[:] = (d.qpos[q["theta1"]], d.qpos[q["hip_r"]] + math.pi, d.qpos[q["hip_l"]] + math.pi,
                         d.qpos[q["knee_r"]], d.qpos[q["knee_l"]])
            t_r, t_l = _contacts(engine)
            if control_every and k % control_every == 0:  # the policy's action for the next interval
                interval = control_every * timestep if k else 0.0
                theta1, x = float(d.qpos[q["theta1"]]), float(d.qpos[q["x"]])
                obs = cpg_observation(theta1, (theta1 - last_theta1) / interval if k else 0.0, sensed[1:5], t_r, t_l,
                                      (x - last_x) / interval if k else 0.0, cpg.u, cpg.v)
                modulation_of(policy(np.nan_to_num(obs, nan=0.0)), scales, modulation, tau_scale)
                cpg.modulate(modulation, tau_scale)
                last_theta1, last_x = theta1, x
            before = commanded.copy()
            velocity = 0.0
            if cpg.balance:  # foot placement: the centre of mass's horizontal velocity
                mujoco.mj_subtreeVel(m, d)
                velocity = float(d.subtree_linvel[1][0])
            if not cpg.advance_sensed(sensed, t_r, t_l, commanded, limits, b.omega_max * dt, n_sub, velocity):
                fell, t_end = True, (k + 1) * timestep
                break
            d.ctrl[0:4] = (commanded - before) / timestep
            d.ctrl[4:6] = commanded[0:2] - math.pi
            d.ctrl[6:8] = commanded[2:4]
            mujoco.mj_step(m, d)
            if warnings[0].number or warnings[1].number or warnings[2].number:
                text = messages[-1].strip() if messages else "unstable"
                raise MujocoDiverged(k * timestep, text.split(". ")[0])
            if held:
                d.qpos[0:3] = pinned
                d.qvel[0:3] = 0.0
                if k == hold_steps:
                    release_at_rest(engine)
            hip_x, hip_y = float(d.qpos[q["x"]]), float(d.qpos[q["y"]])
            hip_y_max = max(hip_y_max, hip_y)
            if (k + 1) % record_every == 0 and filled < rows:
                filled = _record(rec, filled, (k + 1) * timestep, engine, cpg.y)
                if frames is not None:
                    frames(engine, (k + 1) * timestep)
            ground_hip = ground_at(hip_x)
            knee_r, knee_l = d.site_xpos[engine.sites["knee_r"]][2], d.site_xpos[engine.sites["knee_l"]][2]
            if not (hip_y > ground_hip and knee_r > ground_hip and knee_l > ground_hip
                    and np.all(np.isfinite(d.qpos)) and abs(hip_x) < 1e6 and abs(d.qpos[2]) < 1e6):
                fell, t_end = True, (k + 1) * timestep
                break
    finally:
        mujoco.set_mju_user_warning(None)
    if fell and filled < rows:
        filled = _record(rec, filled, t_end, engine, cpg.y)
    fitness = _fitness(config, engine, hip_x_start)
    return rollout_from_rows(config, fitness, fell, t_end, hip_y_max, rec, filled, record_every)


def _fitness(config: Config, engine: Engine, hip_x_start: float) -> float:
    """docs/model.md §7: the hip's progress (7.1), or the rearmost point's x (7.2)."""
    d, s = engine.data, engine.sites
    if not np.all(np.isfinite(d.qpos)):
        return -math.inf
    if config.evaluation.fitness == "hip":
        return float(d.qpos[0]) - hip_x_start
    xs = [d.site_xpos[s[name]][0] for name in ("hip", "knee_r", "knee_l", "foot_r", "foot_l")]
    return max(float(min(xs)), 0.001)


def _record(rec: np.ndarray, row: int, t: float, engine: Engine, y: np.ndarray) -> int:
    """One row of `simulate`'s channels (cpgwalk's plane: MuJoCo's z is y). Returns row + 1."""
    d, s = engine.data, engine.sites
    r = rec[row]
    r[CH["t"]] = t
    r[CH["hip_x"]], r[CH["hip_y"]], r[CH["theta1"]] = d.qpos[0], d.qpos[1], d.qpos[2]
    r[CH["hip_right"]], r[CH["hip_left"]] = d.qpos[QPOS["hip_r"]] + math.pi, d.qpos[QPOS["hip_l"]] + math.pi
    r[CH["knee_right"]], r[CH["knee_left"]] = d.qpos[QPOS["knee_r"]], d.qpos[QPOS["knee_l"]]
    for name, site in (("knee_right", "knee_r"), ("knee_left", "knee_l"), ("foot_right", "foot_r"),
                       ("foot_left", "foot_l")):
        pos = d.site_xpos[s[site]]
        r[CH[f"{name}_x"]], r[CH[f"{name}_y"]] = pos[0], pos[2]
    r[CH["contact_right"]], r[CH["contact_left"]] = _contacts(engine)
    r[CH["y_RH_F"]:CH["y_LK_E"] + 1] = y
    com = d.subtree_com[1]
    r[CH["com_x"]], r[CH["com_y"]] = com[0], com[2]
    r[CH["momentum_x"]], r[CH["momentum_y"]], r[CH["angular_momentum"]] = momentum(engine)
    return row + 1

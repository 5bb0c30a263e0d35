"""The CPG of a network running on the host, advanced by wall-clock intervals (compiled core)."""

from __future__ import annotations

import math

import numpy as np

from ..config import Config
from ..core.hostcpg import advance_joints
from ..cpg.genome import P_A1, P_A2, P_BETA, P_RESET, P_U0, PARAM_NAMES
from ..errors import CpgwalkError
from ..evaluation.hostcpg import WarmCpg
from ..evaluation.pack import steps
from ..spec.genes import FEEDBACK_PATHS, LAYOUT_PATHS


def unsensed_path(name: str, params: np.ndarray) -> str | None:
    """What a host that senses nothing says of a feedback path: its gains that `params` sets, then why it
    cannot run them; None where the host runs the path or none of its gains is set."""
    path = FEEDBACK_PATHS[name]
    set_gains = [q for q in path.parameters if params[PARAM_NAMES.index(q)] != 0.0]
    if not path.unsensed or not set_gains:
        return None
    gains = ", ".join(f"{q} = {params[PARAM_NAMES.index(q)]:.3g}" for q in set_gains[:2])
    more = f" and {len(set_gains) - 2} more of its gains" if len(set_gains) > 2 else ""
    return f"{gains}{more} ({path.unsensed})"


class HostCpg:
    """CPG + joint speeds of one network (parameter vector of `cpgwalk.cpg.genome.PARAM_NAMES`)."""

    CONTACT_TOLERANCE = 0.005  # m: feet this close in height both count as on the ground

    def __init__(self, params: np.ndarray, cfg: Config, speed_scale: float = 1.0, feedback: bool = True):
        self.cfg = cfg
        self.speed_scale = float(speed_scale)
        self.feedback = bool(feedback)
        # the CPG settles alone first, as in every evaluation (docs/model.md §5)
        self.cpg = WarmCpg(params, cfg)
        b = cfg.body
        self.limits = np.array([*b.hip_range, *b.knee_range])
        st = cfg.start
        self.joints = np.array([st.hip_angle + 0.5 * st.hip_split, st.hip_angle - 0.5 * st.hip_split,
                                st.knee_angle, st.knee_angle])
        self.t = 0.0
        p = self.cpg.p
        # the host streams commands and senses nothing: contacts come from the commanded pose (so the
        # phase reset runs on them), Link 1 is taken upright and the velocity is unknown
        # the feedback paths this host cannot sense, where their gains are set (spec.genes.FEEDBACK_PATHS)
        notes = [unsensed_path(name, p) for name in LAYOUT_PATHS[cfg.genome.layout]] if self.feedback else []
        self.unsensed = [note for note in notes if note is not None]
        if self.cpg.elites is not None:  # eq. 5.13 switches on the sensed slope, which stays 0 here
            slopes = np.degrees(np.arctan(self.cpg.elites[:, 0]))
            runs = "the elites blended at 0 deg (cpg.repertoire_mode = interpolate) run" if self.cpg.interpolate \
                else f"the {slopes[self.cpg.active]:+.0f} deg elite, the one nearest 0, runs"
            self.unsensed.append(f"the repertoire of {len(slopes)} elites (cpg.repertoire: no slope is sensed, so "
                                 f"{runs} throughout; no switch, dwell or margin applies)")
        self.advance(0.0)  # compile before any deadline: the first frame must not wait for the JIT

    def initial_pose(self) -> np.ndarray:
        return self.joints.copy()

    def advance(self, seconds: float) -> np.ndarray:
        """Integrate `seconds` of CPG time (whole steps of evaluation.dt); returns the joint angles."""
        n = steps(seconds, self.cfg.evaluation.dt)
        c, b = self.cpg, self.cfg.body
        p = c.p
        ok = advance_joints(c.u, c.v, c.y, c.act, c.fb, c.dt_tau, c.dt_tau_p, p[P_BETA],
                            p[P_U0], p[P_A1], p[P_A2], *c.connections, self.joints, self.limits,
                            b.omega_max * self.cfg.evaluation.dt,
                            b.l1, b.l2, n, self.speed_scale, self.feedback, self.cfg.cpg.knee_feedback == "other",
                            self.CONTACT_TOLERANCE, p[P_RESET] if c.balance else 0.0, c.prev_contacts)
        if not ok:
            raise CpgwalkError("the CPG state is no longer finite: this network diverges")
        self.t += n * self.cfg.evaluation.dt
        return self.joints.copy()


def joint_trajectory(params: np.ndarray, cfg: Config, duration: float, rate: float, speed_scale: float = 1.0,
                     feedback: bool = True) -> np.ndarray:
    """Joint angles (frames, 4) the host sends at `rate` Hz for `duration` s (frame 0: the initial pose)."""
    host = HostCpg(params, cfg, speed_scale, feedback)
    frames = [host.initial_pose()]
    for _ in range(int(round(duration * rate))):
        frames.append(host.advance(1.0 / rate))
    return np.array(frames)


def check_body(genes: np.ndarray, cfg: Config, any_body: bool = False) -> None:
    """A genome of genome.body streams to the configured hardware only when its evolved body is that
    hardware's (within 0.1 %): its gait needs that body. CpgwalkError naming the first difference, unless
    `any_body`."""
    from ..cpg.genome import decoded_body
    body = decoded_body(genes, cfg)
    if body is None or any_body:
        return
    differs = [f"{k} = {v:.4g} (hardware {getattr(cfg.body, k):.4g})" for k, v in body.items()
               if not math.isclose(v, getattr(cfg.body, k), rel_tol=1e-3, abs_tol=1e-9)]
    if differs:
        raise CpgwalkError(f"the genome's evolved body differs from the configured hardware's: {differs[0]}"
                           f"{f' and {len(differs) - 1} more' if len(differs) > 1 else ''}; its gait needs "
                           "that body (pass --any-body to stream it anyway)")

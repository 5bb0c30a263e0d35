"""Switches checked before they are trusted (docs/model.md eq. 5.18): for every ordered pair of a
repertoire's elites (i -> j), the controller on a ramp from slope i to slope j, met at several phases of
the gait, with no switch allowed but the start's into i and i -> j, at the fine step with the objective
off and the target's posture as limits; the switch is allowed where the walker goes on at least `hold` s
after its hip passes the ramp's foot at every phase, its hip PROGRESS m farther on by then (walking on,
not standing). Written into the repertoire's file as its ``switches`` (`cpg.switch_graph` follows them;
a switch they do not allow goes through the nearest chain of allowed ones, or is not taken).

The ramp: slope i from placing, slope j beyond ramp_x = the hip's x at placing + RAMP_AHEAD + p
RAMP_SPREAD / phases for p = 0 .. phases - 1 (a kink, no jump: `terrain.ramp_x`), so that the ramp is met
at points spread over about one stride (two steps) of these walkers. The controller starts as it always
does (the run's best warms the CPG up, the elite nearest 0 deg walks from placing until the first
touchdown measures slope i, then i takes over), and switches to j when the sensed gradient comes nearest
j's: every other switch refused, so that i -> j is the one tried.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..config import Config
from ..cpg.genome import decode
from ..evaluation.courses import ramp_terrain
from ..evaluation.judge import judge_config
from ..evaluation.simulate import elite_rows, parallel_map, record_interval, simulate_switching
from ..spec.target import WALKED

RAMP_AHEAD = 0.5    # m: the ramp's foot ahead of the hip at placing, past the first measurement
RAMP_SPREAD = 0.2   # m: the feet of the phases' ramps spread over this (about one stride)
HOLD = 3.0          # s: a switch is allowed where the walker goes on this long after the ramp's foot
PROGRESS = WALKED / 10.0 * HOLD  # m: and its hip this much farther on by then (0.15: the target's WALKED in 10 s)
RECORD_DT = 1e-2    # s: the hip's x recorded this often to find when it passes the ramp's foot


@dataclass(frozen=True)
class SwitchCheck:
    """allowed: (K, K) bool, i -> j allowed (the diagonal true); held: (K, K, phases) the seconds walked
    on after the ramp's foot (up to a fall or the evaluation's end, 0 where the hip was not PROGRESS m
    farther on `hold` s after it; nan: never reached it); the settings."""

    allowed: np.ndarray
    held: np.ndarray
    phases: int
    hold: float
    duration: float

    @property
    def coverage(self) -> float:
        """The fraction of ordered pairs i != j allowed."""
        k = len(self.allowed)
        return float((self.allowed.sum() - k) / (k * (k - 1))) if k > 1 else 1.0

    @property
    def neighbour_coverage(self) -> float:
        """The fraction of switches between neighbouring slopes (i -> i +- 1) allowed."""
        k = len(self.allowed)
        if k < 2:
            return 1.0
        return float((np.diag(self.allowed, 1).sum() + np.diag(self.allowed, -1).sum()) / (2 * (k - 1)))

    def record(self) -> dict:
        """The check's settings and figures, for the repertoire file's record."""
        return {"phases": self.phases, "hold_s": self.hold, "duration_s": self.duration,
                "ramp_ahead_m": RAMP_AHEAD, "ramp_spread_m": RAMP_SPREAD, "progress_m": round(PROGRESS, 6),
                "coverage": round(self.coverage, 4),
                "neighbour_coverage": round(self.neighbour_coverage, 4),
                "held_min_s": [[None if i == j else _seconds(self.held[i, j].min()) for j in range(len(self.held))]
                               for i in range(len(self.held))]}


def _seconds(x: float) -> float | None:
    return None if not np.isfinite(x) else round(float(x), 3)


def ramp_config(cfg: Config, slope_from: float, slope_to: float, ahead: float) -> Config:
    """The check's ground: `slope_from` deg from placing, `slope_to` beyond the hip's x at placing + ahead (m);
    judged as an elite on its slope is (`judge.judge_config`: the fine step, the objective off, the target's
    posture as limits, no repertoire of its own)."""
    judged = judge_config(cfg, slope_from)
    return judged.replace(terrain=ramp_terrain(judged.start.hip_x, slope_to, ahead))


def check_switches(slopes: np.ndarray, genes: np.ndarray, best: np.ndarray, cfg: Config, phases: int = 4,
                   hold: float = HOLD, duration: float = 20.0, threads: int | None = None) -> SwitchCheck:
    """Each ordered pair of elites (slopes (K,) deg ascending, genes (K, n_genes)) on its ramps (the module's
    docstring), the CPG warmed up by `best`'s genes, under cfg's body and sensing; evaluation.duration =
    `duration` s."""
    slopes = np.asarray(slopes, dtype=np.float64)
    k = len(slopes)
    params = decode(np.asarray(genes), cfg)
    start = decode(best, cfg)[0]
    cases = [(i, j, p) for i in range(k) for j in range(k) if i != j for p in range(phases)]
    gradients = np.tan(np.radians(slopes))
    flat = int(np.argmin(np.abs(gradients)))  # the elite that walks from placing (eq. 5.13 at g = 0)

    def one(case: tuple[int, int, int]) -> float:
        i, j, p = case
        ahead = RAMP_AHEAD + p * RAMP_SPREAD / phases
        ramp = ramp_config(cfg, slopes[i], slopes[j], ahead).replace(evaluation={"duration": duration})
        only = np.eye(k, dtype=bool)
        only[flat, i] = only[i, j] = True  # the start's switch into i, then i -> j
        rows = elite_rows(gradients, params, ramp, only)
        r = simulate_switching(start, rows, ramp, record_every=record_interval(ramp, RECORD_DT))
        hip_x = r.data["hip_x"]
        passed = np.flatnonzero(hip_x >= ramp.terrain.ramp_x[0])
        if not passed.size:
            return np.nan
        t = r.data["t"]
        crossed = passed[0]
        later = np.flatnonzero(t >= t[crossed] + hold - 1e-9)
        if not later.size or hip_x[later[0]] - hip_x[crossed] < PROGRESS:
            return 0.0  # it fell, or stood, before the hold was out
        return float(r.t_end - t[crossed])

    held = np.full((k, k, phases), np.inf)
    for case, seconds in zip(cases, parallel_map(one, cases, threads), strict=True):
        held[case] = seconds
    allowed = np.all(np.nan_to_num(held, nan=-1.0) >= hold - 1e-9, axis=2)
    np.fill_diagonal(allowed, True)
    return SwitchCheck(allowed, held, phases, hold, duration)

"""Over the compiled core: `simulate` one network (scalar, recording), `evaluate_params` a population
(SIMD lanes, local threads)."""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from typing import Any

import numba
import numpy as np

from ..config import ONE_PUSH, Config, read_repertoire
from ..config.repertoire import first_hops
from ..core.cpgcode import cpg_stage
from ..core.lanes import LANES, WARM_SIZE, group_kernel, warm_group
from ..core.layout import (
    BODY_FIELDS,
    CH,
    CHANNELS,
    N_CHANNELS,
    N_STATE,
    S_BODY,
    S_GRADIENT,
    S_STEP,
    S_U,
    S_V,
    S_Y,
)
from ..core.rollout import run_from, run_one, run_switching
from ..core.rollout import start_state as start_state_kernel
from ..cpg.genome import N_PARAMS, Network, decode, template_weights
from ..errors import ConfigError
from ..spec.descriptors import DESCRIPTORS, MIN_SWING, N_DESCRIPTORS
from ..spec.genes import LAYOUT_PATHS, REFLEX_LAYOUTS
from .pack import ground_profile, model_arrays, steps
from .protocol import EvaluationResult


@dataclass(frozen=True)
class Rollout:
    """One simulated evaluation. Trajectory channels (when recorded) are in `data`,
    also readable as attributes, e.g. ``rollout.hip_x``; see `cpgwalk.core.layout.CHANNELS`."""

    fitness: float
    fell: bool
    t_fall: float | None
    t_end: float
    hip_y_start: float
    hip_y_max: float
    data: dict[str, np.ndarray] = field(default_factory=dict, repr=False)
    descriptors: dict[str, float] = field(default_factory=dict)  # the gait descriptors (DESCRIPTORS)

    def __getattr__(self, name: str) -> Any:
        data = object.__getattribute__(self, "data")
        if name in data:
            return data[name]
        raise AttributeError(name)

    @property
    def distance(self) -> float:
        """Hip displacement in x from placing to the end (m); needs a recorded trajectory."""
        return float(self.data["hip_x"][-1] - self.data["hip_x"][0])

    @property
    def mean_speed(self) -> float:
        """distance / t_end (m/s)."""
        return self.distance / self.t_end if self.t_end > 0 else 0.0

    def contact_onsets(self, side: str) -> np.ndarray:
        """Indices of the recorded rows where foot `side` ('right'|'left') touches down (0 -> 1),
        bounces included."""
        c = self.data[f"contact_{side}"] > 0.5
        return np.nonzero(c[1:] & ~c[:-1])[0] + 1

    def touchdowns(self, min_swing: float = MIN_SWING) -> list[tuple[float, str]]:
        """(time, 'right'|'left') of each recorded touchdown that ends a swing: contact onset after
        the foot was airborne at least `min_swing` seconds (ground bounces are shorter)."""
        out = []
        t = self.data["t"]
        for side in ("right", "left"):
            c = self.data[f"contact_{side}"] > 0.5
            offsets = np.nonzero(~c[1:] & c[:-1])[0] + 1
            for i in self.contact_onsets(side):
                before = offsets[offsets < i]
                if before.size and t[i] - t[before[-1]] >= min_swing:
                    out.append((float(t[i]), side))
        return sorted(out)

    @property
    def step_period(self) -> float:
        """Mean time between alternating swing touchdowns (s); nan if fewer than two steps."""
        times = []
        last = None
        for t, side in self.touchdowns():
            if side != last:
                times.append(t)
                last = side
        return float(np.mean(np.diff(times))) if len(times) >= 3 else math.nan


def _params_of(network_or_genes: Network | Any, cfg: Config) -> np.ndarray:
    if isinstance(network_or_genes, Network):
        return network_or_genes.to_params()[None, :]
    return decode(network_or_genes, cfg)


def simulate(network_or_genes: Network | Any, config: Config, record_every: int | None = None) -> Rollout:
    """Simulate one network (a `Network` or a gene vector) under `config`.

    record_every: record the state every this many steps (row 0 is the placed body);
    None records nothing but the summary.
    """
    params, arrays, (conn_to, conn_from, conn_w) = prepared(network_or_genes, config)
    return _recorded(arrays, params[0], conn_to, conn_from, conn_w[0], config, record_every, repertoire_rows(config))


def simulate_switching(start_params: np.ndarray, repertoire: np.ndarray, config: Config,
                       record_every: int | None = None) -> Rollout:
    """`simulate` of a switching controller given in the kernels' form (`elite_rows`; config's own
    cpg.repertoire ignored), warmed up by the parameter row `start_params`."""
    params = np.ascontiguousarray(np.atleast_2d(start_params), dtype=np.float64)
    conn_to, conn_from, conn_w = template_weights(params, config)
    return _recorded(model_arrays(config), params[0], conn_to, conn_from, conn_w[0], config, record_every,
                     np.ascontiguousarray(repertoire, dtype=np.float64))


def _recorded(arrays, params: np.ndarray, conn_to: np.ndarray, conn_from: np.ndarray, conn_w: np.ndarray,
              config: Config, record_every: int | None, repertoire: np.ndarray | None) -> Rollout:
    """One evaluation by `_run`, recorded every `record_every` steps (None: the summary alone), as a Rollout."""
    every = checked_record_every(record_every)
    rows = steps(config.evaluation.duration, config.evaluation.dt) // every + 1 if every else 0
    rec = np.full((rows, N_CHANNELS), np.nan)
    desc = np.empty(N_DESCRIPTORS)
    fitness, fell, t_end, hip_y_max, filled = _run(arrays, params, conn_to, conn_from, conn_w, rec, every, desc,
                                                   repertoire)
    return rollout_from_rows(config, fitness, fell, t_end, hip_y_max, rec, filled, every, desc)


def _run(arrays, params: np.ndarray, conn_to: np.ndarray, conn_from: np.ndarray, conn_w: np.ndarray,
         rec: np.ndarray, every: int, desc: np.ndarray, repertoire: np.ndarray | None):
    """One network's evaluation by the scalar kernel: `run_one`, or `run_switching` with a repertoire."""
    if repertoire is None:
        return run_one(*arrays.args(), params, conn_to, conn_from, conn_w, np.empty((7, 8)), rec, every, desc)
    return run_switching(*arrays.args(), params.copy(), conn_to, conn_from, conn_w.copy(), np.empty((7, 8)), rec,
                         every, desc, repertoire)


def repertoire_rows(config: Config) -> np.ndarray | None:
    """The configuration's repertoire (cpg.repertoire) in the kernels' form, (K, 1 + N_PARAMS + T + K): each
    elite's gradient tan(slope), its parameter row, its T connection weights and its first hops towards each
    elite (`first_hops`: the file's checked switches where cpg.switch_graph, else every switch); None
    without one."""
    repertoire = read_repertoire(config)
    if repertoire is None:
        return None
    allowed = repertoire.allowed if config.cpg.switch_graph else None
    return elite_rows(repertoire.gradients, decode(repertoire.genes, config), config, allowed)


def elite_rows(gradients: np.ndarray, params: np.ndarray, config: Config,
               allowed: np.ndarray | None = None) -> np.ndarray:
    """A repertoire in the kernels' form from its elites' gradients (K,), parameter rows (K, N_PARAMS) and
    allowed switches ((K, K) bool; None: all)."""
    weights = template_weights(params, config)[2]
    hops = first_hops(allowed, len(gradients))
    return np.ascontiguousarray(np.column_stack([gradients, params, weights, hops]), dtype=np.float64)


@dataclass(frozen=True)
class EvaluationState:
    """A full evaluation state: the body (`cpgwalk.core.layout.BODY_FIELDS`, readable as attributes,
    e.g. ``state.theta1``; contacts as 0.0 / 1.0), the CPG's u, v, y, and the counters (body steps
    since placing, the start hip x, the peak hip height, the steps each foot has been in the air).
    `continue_from` carries an evaluation on from it exactly as it would have gone on."""

    values: np.ndarray  # layout.N_STATE float64
    dt: float           # the configuration's time step (s)

    def __getattr__(self, name: str) -> Any:
        if name in BODY_FIELDS:
            return float(object.__getattribute__(self, "values")[S_BODY + BODY_FIELDS.index(name)])
        raise AttributeError(name)

    @property
    def step(self) -> int:
        """Body steps since placing."""
        return int(self.values[S_STEP])

    @property
    def t(self) -> float:
        """Body time since placing (s)."""
        return self.step * self.dt

    @property
    def cpg(self) -> np.ndarray:
        """(3, 8): u, v, y of the eight neurons."""
        return np.stack([self.values[S_U:S_U + 8], self.values[S_V:S_V + 8], self.values[S_Y:S_Y + 8]])

    def pushed(self, impulse: float, config: Config) -> EvaluationState:
        """This state after a horizontal impulse J at the hip (N s, positive forward), as
        `objective.push_impulse` applies it in the kernels (`core.step.pushed_body`). Multibody: the
        linear momentum P_x += J and the angular momentum about C L += (H - C) x (J, 0) =
        -(y_H - y_C) J; simplified: v_x += J / M."""
        v = self.values.copy()
        b = config.body
        mass = b.m + 2.0 * (b.m1 + b.m2)
        i = {name: S_BODY + BODY_FIELDS.index(name) for name in ("mom_x", "vel_x", "ang", "hip_y", "com_y")}
        if b.dynamics == "multibody":
            v[i["mom_x"]] = v[i["mom_x"]] + impulse
            v[i["ang"]] = v[i["ang"]] - (v[i["hip_y"]] - v[i["com_y"]]) * impulse
        else:
            v[i["vel_x"]] = v[i["vel_x"]] + impulse * (1.0 / mass)
            v[i["mom_x"]] = mass * v[i["vel_x"]]
        return EvaluationState(v, self.dt)


def start_state(network_or_genes: Network | Any, config: Config) -> EvaluationState:
    """The state at placing, after the CPG's warm-up: where every evaluation starts its time loop."""
    params, arrays, conn = prepared(network_or_genes, config)
    out = np.empty(N_STATE)
    start_state_kernel(*arrays.args(), params[0], conn[0], conn[1], conn[2][0], np.empty((7, 8)), out)
    if config.cpg.repertoire:  # a switching controller's gradient: unmeasured until a touchdown (eq. 5.13)
        out[S_GRADIENT] = math.nan
    return EvaluationState(out, config.evaluation.dt)


def continue_from(network_or_genes: Network | Any, config: Config, state: EvaluationState,
                  record_every: int | None = None, until: str | None = None,
                  min_swing: float = MIN_SWING) -> tuple[Rollout, EvaluationState, bool]:
    """Carry an evaluation on from `state` to its end (evaluation.duration) or, with `until` =
    "right" | "left", to the step in which that foot touches down after at least `min_swing` s in
    the air. Returns (the rollout from `state` on, whose row 0 is `state`; the state reached; whether
    it stopped at the touchdown). Bit for bit what the uninterrupted evaluation does."""
    params, arrays, conn = prepared(network_or_genes, config)
    if until not in (None, "right", "left"):
        raise ConfigError(f"until = {until!r} is invalid: allowed: right, left (or None)")
    if not isinstance(state, EvaluationState) or state.values.shape != (N_STATE,):
        raise ConfigError(f"state must be an EvaluationState of {N_STATE} values")
    every = checked_record_every(record_every)
    n_steps = steps(config.evaluation.duration, config.evaluation.dt)
    rows = max(0, n_steps - state.step) // every + 2 if every else 0
    rec = np.full((rows, N_CHANNELS), np.nan)
    out = np.empty(N_STATE)
    stop = {None: -1, "right": 0, "left": 1}[until]
    fitness, fell, t_end, hip_y_max, filled, event = run_from(
        *arrays.args(), params[0], conn[0], conn[1], conn[2][0], np.empty((7, 8)),
        np.ascontiguousarray(state.values, dtype=np.float64), rec, every, stop,
        steps(min_swing, config.evaluation.dt), out, _repertoire_or_none(config))
    rollout = rollout_from_rows(config, fitness, fell, t_end, hip_y_max, rec, filled, every)
    return rollout, EvaluationState(out, config.evaluation.dt), bool(event)


def _repertoire_or_none(config: Config) -> np.ndarray:
    rows = repertoire_rows(config)
    return np.empty((0, 8)) if rows is None else rows


def rollout_from_rows(config: Config, fitness: float, fell: bool, t_end: float, hip_y_max: float,
                      rec: np.ndarray, filled: int, every: int, descriptors: np.ndarray | None = None) -> Rollout:
    """A `Rollout` from a kernel's results, its recorded rows and its gait descriptors."""
    data = {name: rec[:filled, CH[name]].copy() for name in CHANNELS} if every else {}
    hip_y_start = config.start.hip_height + float(ground_profile(config, np.array([config.start.hip_x]))[0])
    named = {} if descriptors is None else {n: float(v) for n, v in zip(DESCRIPTORS, descriptors, strict=True)}
    return Rollout(float(fitness), bool(fell), float(t_end) if fell else None, float(t_end), hip_y_start,
                   float(hip_y_max), data, named)


def record_interval(config: Config, seconds: float) -> int:
    """`record_every` for a record about every `seconds` of body time at `config`'s step (at least 1):
    what a measurement records must not depend on the time step."""
    return max(1, round(seconds / config.evaluation.dt))


def checked_record_every(record_every: int | None) -> int:
    """record_every checked (None: 0, record nothing)."""
    if record_every is not None and (int(record_every) != record_every or record_every < 1):
        raise ConfigError(f"record_every = {record_every!r} is invalid: must be a whole number >= 1")
    return int(record_every or 0)


def prepared(network_or_genes: Network | Any, config: Config):
    """One network's (parameters (1, 15), packed model, CPG connections), checked."""
    params = _params_of(network_or_genes, config)
    if params.shape[0] != 1:
        raise ConfigError(f"simulate takes one network, got {params.shape[0]}")
    return params, model_arrays(config), template_weights(params, config)


def max_threads() -> int:
    """Threads available to the compiled evaluator (numba.config.NUMBA_NUM_THREADS)."""
    return int(numba.config.NUMBA_NUM_THREADS)


def check_threads(threads: int | None) -> None:
    """ConfigError unless threads is None (all) or in 1..max_threads()."""
    if threads is not None and not 1 <= int(threads) <= max_threads():
        raise ConfigError(f"threads = {threads!r} is invalid: must be in 1..{max_threads()}")


def parallel_map(fn: Callable[[Any], Any], items: Sequence[Any], threads: int | None = None) -> list[Any]:
    """[fn(item) for item in items] on `threads` threads (default: all): the compiled kernels release
    the GIL, each call is independent, so the results do not depend on the thread count."""
    items = list(items)
    n_threads = int(threads) if threads else max_threads()
    if n_threads == 1 or len(items) < 2:
        return [fn(item) for item in items]
    with ThreadPoolExecutor(max_workers=n_threads) as pool:  # each item to the next free thread
        return list(pool.map(fn, items))


def _groups(n: int, threads: int) -> int:
    """Groups of individuals for the lane kernel: one per thread, smaller ones (but at least
    4 lanes' worth) when that balances the threads better; results do not depend on it."""
    return max(1, min(n // (4 * LANES), 4 * threads)) if n >= 4 * LANES * threads else max(1, min(threads, n))


def _cpg_stage(conn_to: np.ndarray, conn_from: np.ndarray, config: Config):
    """The lane kernel's CPG stage for the configuration's template and layout (`core.cpgcode`)."""
    return cpg_stage(conn_to, conn_from, LAYOUT_PATHS[config.genome.layout])


def warm_states(params: np.ndarray, config: Config, threads: int | None = None) -> np.ndarray:
    """The CPG states after the warm-up (N, lanes.WARM_SIZE) of parameter rows (N, N_PARAMS) under `config`:
    they depend on the CPG settings alone, so one array serves every terrain (`evaluate_params`' warm)."""
    n = params.shape[0]
    conn_to, conn_from, conn_w = template_weights(params, config)
    cpg = _cpg_stage(conn_to, conn_from, config)  # the one evaluate_params uses
    warm = np.empty((n, WARM_SIZE))
    n_threads = int(threads) if threads else max_threads()
    n_groups = _groups(n, n_threads)
    model = model_arrays(config).model
    params = np.ascontiguousarray(params)
    bounds = [(g * n // n_groups, (g + 1) * n // n_groups) for g in range(n_groups)]
    parallel_map(lambda group: warm_group(model, params, cpg, conn_w, *group, warm), bounds, n_threads)
    return warm


def evaluate_params(params: np.ndarray, config: Config, threads: int | None = None,
                    done: np.ndarray | None = None, warm: np.ndarray | None = None) -> EvaluationResult:
    """`evaluate` for already decoded parameter rows (N, N_PARAMS); `done` (N int8) marks finished rows;
    `warm`: the rows' `warm_states` under a configuration with the same CPG settings (None: the
    warm-up runs here)."""
    n = params.shape[0]
    arrays = model_arrays(config)
    conn_to, conn_from, conn_w = template_weights(params, config)
    if config.cpg.repertoire:
        return _evaluate_switching(params, config, threads, arrays, conn_to, conn_from, conn_w)
    cpg = _cpg_stage(conn_to, conn_from, config)
    fitness = np.empty(n)
    fell = np.empty(n, dtype=np.bool_)
    t_end = np.empty(n)
    hip_y_max = np.empty(n)
    desc = np.empty((n, N_DESCRIPTORS))
    if done is None:
        done = np.zeros(n, dtype=np.int8)
    check_threads(threads)
    n_threads = int(threads) if threads else max_threads()
    n_groups = _groups(n, n_threads)
    kernel = group_kernel(config.body.dynamics == "multibody", config.terrain.is_plane, config.genome.body,
                          config.genome.layout in REFLEX_LAYOUTS)
    params = np.ascontiguousarray(params)
    args = (*arrays.args(), params, cpg, conn_w)
    warm_ready = warm is not None
    if warm is None:
        warm = np.empty((n, WARM_SIZE))
    elif warm.shape != (n, WARM_SIZE):
        raise ValueError(f"warm has shape {warm.shape}, expected {(n, WARM_SIZE)}")
    outputs = (fitness, fell, t_end, hip_y_max, desc, done, warm, warm_ready)
    bounds = [(g * n // n_groups, (g + 1) * n // n_groups) for g in range(n_groups)]
    parallel_map(lambda group: kernel(*args, *group, *outputs), bounds, n_threads)
    return EvaluationResult(fitness, fell, t_end, hip_y_max, desc)


def _evaluate_switching(params: np.ndarray, config: Config, threads: int | None, arrays, conn_to: np.ndarray,
                        conn_from: np.ndarray, conn_w: np.ndarray) -> EvaluationResult:
    """`evaluate_params` with a repertoire (cpg.repertoire): each row by the scalar `run_switching`, the rows
    spread over the threads (a switching controller is judged, not searched: the lanes do not run it)."""
    check_threads(threads)
    repertoire = repertoire_rows(config)
    n = params.shape[0]
    desc = np.empty((n, N_DESCRIPTORS))

    def one(i: int):
        return _run(arrays, params[i], conn_to, conn_from, conn_w[i], np.empty((0, N_CHANNELS)), 0, desc[i],
                    repertoire)
    return _results(parallel_map(one, range(n), threads), desc)


def evaluate_switching(start_params: np.ndarray, repertoires: Sequence[np.ndarray], config: Config,
                       threads: int | None = None) -> EvaluationResult:
    """Switching controllers, one a repertoire (each (K, 1 + N_PARAMS + T) as `repertoire_rows` gives,
    K >= 1), every one warmed up by the parameter row `start_params`, evaluated under `config` (its own
    cpg.repertoire ignored) by the scalar `run_switching`, spread over the threads."""
    check_threads(threads)
    arrays = model_arrays(config)
    params = np.ascontiguousarray(np.atleast_2d(start_params), dtype=np.float64)
    conn_to, conn_from, conn_w = template_weights(params, config)
    n = len(repertoires)
    desc = np.empty((n, N_DESCRIPTORS))

    def one(i: int):
        return _run(arrays, params[0], conn_to, conn_from, conn_w[0], np.empty((0, N_CHANNELS)), 0, desc[i],
                    np.ascontiguousarray(repertoires[i], dtype=np.float64))
    return _results(parallel_map(one, range(n), threads), desc)


def _results(results: list, desc: np.ndarray) -> EvaluationResult:
    """An EvaluationResult from the scalar kernel's (fitness, fell, t_end, hip_y_max, rows) of each row."""
    return EvaluationResult(np.array([r[0] for r in results], dtype=np.float64),
                            np.array([r[1] for r in results], dtype=np.bool_),
                            np.array([r[2] for r in results], dtype=np.float64),
                            np.array([r[3] for r in results], dtype=np.float64), desc)


def prepare_kernels(config: Config) -> None:
    """Compile (or load from the cache) the population kernel `evaluate_params` uses under `config`,
    by running one individual for ten steps. Only the variant for the configured dynamics and
    ground kind is compiled: about 20 s the first time on a machine (measured on a 2-core VM);
    later runs load the cached machine code in about a second."""
    # ten steps, with what needs a longer evaluation off (pushes, a late score): none of it picks the variant
    quick = config.without_vary().replace(
        evaluation={"duration": 10 * config.evaluation.dt, "score_after": 0.0, "score_from_touchdown": 0},
        cpg={"warmup": 0.0}, start={"hold": 0.0}, objective={**ONE_PUSH, "push_impulse": 0.0})
    params = np.zeros((1, N_PARAMS))
    params[0, :4] = 0.1  # tau, tau', beta, u0: any finite network
    evaluate_params(params, quick, threads=1)

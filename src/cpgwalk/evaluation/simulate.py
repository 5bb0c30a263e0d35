"""Over the compiled core: `simulate` one network (scalar, recording), `evaluate_params` a population
(SIMD lanes, local threads)."""

from __future__ import annotations

import math
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from typing import Any

import numba
import numpy as np

from ..config import Config
from ..core.cpgcode import cpg_stage
from ..core.lanes import LANES, group_kernel
from ..core.layout import CH, CHANNELS, N_CHANNELS
from ..core.rollout import run_one
from ..cpg.genome import N_PARAMS, Network, decode, template_weights
from ..errors import ConfigError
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

    def touchdowns(self, min_swing: float = 0.15) -> list[tuple[float, str]]:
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
    params = _params_of(network_or_genes, config)
    if params.shape[0] != 1:
        raise ConfigError(f"simulate takes one network, got {params.shape[0]}")
    arrays = model_arrays(config)
    conn_to, conn_from, conn_w = template_weights(params, config)
    n_steps = steps(config.evaluation.duration, config.evaluation.dt)
    if record_every is not None and (int(record_every) != record_every or record_every < 1):
        raise ConfigError(f"record_every = {record_every!r} is invalid: must be a whole number >= 1")
    every = int(record_every or 0)
    rows = n_steps // every + 1 if every else 0
    rec = np.full((rows, N_CHANNELS), np.nan)
    fitness, fell, t_end, hip_y_max, filled = run_one(*arrays.args(), params[0], conn_to, conn_from,
                                                      conn_w[0], np.empty((7, 8)), rec, every)
    data = {name: rec[:filled, CH[name]].copy() for name in CHANNELS} if every else {}
    hip_y_start = config.start.hip_height + float(ground_profile(config, np.array([config.start.hip_x]))[0])
    return Rollout(float(fitness), bool(fell), float(t_end) if fell else None, float(t_end), hip_y_start,
                   float(hip_y_max), data)


def max_threads() -> int:
    """Threads available to the compiled evaluator (numba.config.NUMBA_NUM_THREADS)."""
    return int(numba.config.NUMBA_NUM_THREADS)


def _groups(n: int, threads: int) -> int:
    """Groups of individuals for the lane kernel: one per thread, smaller ones (but at least
    4 lanes' worth) when that balances the threads better; results do not depend on it."""
    return max(1, min(n // (4 * LANES), 4 * threads)) if n >= 4 * LANES * threads else max(1, min(threads, n))


def evaluate_params(params: np.ndarray, config: Config, threads: int | None = None,
                    done: np.ndarray | None = None) -> EvaluationResult:
    """`evaluate` for already decoded parameter rows (N, 15); `done` (N int8) marks finished rows."""
    n = params.shape[0]
    arrays = model_arrays(config)
    conn_to, conn_from, conn_w = template_weights(params, config)
    cpg = cpg_stage(conn_to, conn_from)
    fitness = np.empty(n)
    fell = np.empty(n, dtype=np.bool_)
    t_end = np.empty(n)
    hip_y_max = np.empty(n)
    if done is None:
        done = np.zeros(n, dtype=np.int8)
    if threads is not None and not 1 <= int(threads) <= max_threads():
        raise ConfigError(f"threads = {threads!r} is invalid: must be in 1..{max_threads()}")
    n_threads = int(threads) if threads else max_threads()
    n_groups = _groups(n, n_threads)
    kernel = group_kernel(config.body.dynamics == "multibody",
                          not config.terrain.fourier_a and not config.terrain.step_x)
    params = np.ascontiguousarray(params)
    args = (*arrays.args(), params, cpg, conn_w)
    outputs = (fitness, fell, t_end, hip_y_max, done)
    bounds = [(g * n // n_groups, (g + 1) * n // n_groups) for g in range(n_groups)]
    if n_threads == 1 or n_groups == 1:
        for first, last in bounds:
            kernel(*args, first, last, *outputs)
    else:
        # the kernel releases the GIL: groups run in parallel, each taken by the next free thread
        with ThreadPoolExecutor(max_workers=n_threads) as pool:
            for future in [pool.submit(kernel, *args, first, last, *outputs) for first, last in bounds]:
                future.result()
    return EvaluationResult(fitness, fell, t_end, hip_y_max)


def prepare_kernels(config: Config) -> None:
    """Compile (or load from the cache) the population kernel `evaluate_params` uses under `config`,
    by running one individual for ten steps. Only the variant for the configured dynamics and
    ground kind is compiled: about 20 s the first time on a machine (measured on a 2-core VM);
    later runs load the cached machine code in about a second."""
    quick = config.replace(evaluation={"duration": 10 * config.evaluation.dt}, cpg={"warmup": 0.0})
    params = np.zeros((1, N_PARAMS))
    params[0, :4] = 0.1  # tau, tau', beta, u0: any finite network
    evaluate_params(params, quick, threads=1)

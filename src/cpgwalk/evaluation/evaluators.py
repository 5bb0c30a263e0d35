"""Evaluators: one protocol, ``evaluate(genes, progress=None) -> EvaluationResult``
(`cpgwalk.evaluation.protocol`), and `make_evaluator(backend, config)` to choose one.

`LocalEvaluator` runs the compiled population kernel on this machine's threads. The
kernel releases the GIL, so a caller's `progress(done, total)` callback is polled from
this thread while the evaluation runs. `RayEvaluator` (`cpgwalk.evaluation.ray`) spreads a
population over a Ray cluster, `CudaEvaluator` (`cpgwalk.evaluation.cuda`) over a GPU.
"""

from __future__ import annotations

import threading
from typing import Any

import numpy as np

from ..config import Config
from ..cpg.genome import decode
from ..errors import ConfigError
from ..spec.descriptors import N_DESCRIPTORS
from .protocol import Closing, EvaluationResult, Evaluator, Progress
from .simulate import check_threads, evaluate_params, max_threads

BACKENDS = ("local", "ray", "cuda")


class LocalEvaluator(Closing):
    """The compiled evaluator on local threads (default: all cores)."""

    accepts_warm = True  # evaluate(..., warm=) takes precomputed CPG warm-ups

    def __init__(self, config: Config, threads: int | None = None, poll_seconds: float = 0.25):
        self.config = config
        self.threads = threads or max_threads()
        self.poll_seconds = poll_seconds

    def evaluate(self, genes: np.ndarray, progress: Progress | None = None,
                 warm: np.ndarray | None = None) -> EvaluationResult:
        """warm: the genomes' `simulate.warm_states` (None: computed here)."""
        params = decode(genes, self.config)
        if progress is None:
            return evaluate_params(params, self.config, self.threads, warm=warm)
        done = np.zeros(params.shape[0], dtype=np.int8)
        box: dict[str, object] = {}

        def work() -> None:
            try:
                box["result"] = evaluate_params(params, self.config, self.threads, done, warm)
            except BaseException as exc:  # re-raised in the caller's thread
                box["error"] = exc

        worker = threading.Thread(target=work, daemon=True)
        worker.start()
        while worker.is_alive():
            worker.join(self.poll_seconds)
            progress(int(done.sum()), params.shape[0])
        if "error" in box:
            raise box["error"]  # type: ignore[misc]
        progress(params.shape[0], params.shape[0])
        return box["result"]  # type: ignore[return-value]


class ReusingEvaluator(Closing):
    """Wraps an evaluator: a genome identical to one of the previous call (or repeated within
    this call) is not simulated again. Evaluations are deterministic, so the results are
    exactly those of evaluating everything; in the GA the elite and the unmutated copies
    repeat. Only the previous call's results are kept."""

    def __init__(self, inner: Evaluator):
        self.inner = inner
        self._previous: dict[bytes, np.ndarray] = {}  # fitness, fell, t_end, hip_y_max, descriptors
        self.simulated = 0  # genomes actually simulated, over all calls

    def forget(self) -> None:
        """Drop the kept results (the conditions changed: every genome must be simulated again)."""
        self._previous = {}

    def evaluate(self, genes: np.ndarray, progress: Progress | None = None) -> EvaluationResult:
        genes = np.ascontiguousarray(genes, dtype=np.float64)
        keys = [row.tobytes() for row in genes]
        fresh: dict[bytes, int] = {}
        for i, key in enumerate(keys):
            if key not in self._previous and key not in fresh:
                fresh[key] = i
        known = len(keys) - len(fresh)
        results = dict(self._previous)
        if fresh:
            rows = np.array(list(fresh.values()))
            inner_progress = None if progress is None else (lambda done, _total: progress(known + done, len(keys)))
            res = self.inner.evaluate(genes[rows], inner_progress)
            desc = res.descriptors if res.descriptors is not None else np.full((len(fresh), N_DESCRIPTORS), np.nan)
            for j, key in enumerate(fresh):
                results[key] = np.concatenate([[res.fitness[j], res.fell[j], res.t_end[j], res.hip_y_max[j]],
                                               desc[j]])
            self.simulated += len(fresh)
        elif progress is not None:
            progress(len(keys), len(keys))
        table = np.array([results[key] for key in keys], dtype=np.float64).reshape(len(keys), 4 + N_DESCRIPTORS)
        self._previous = {key: results[key] for key in keys}
        return EvaluationResult(table[:, 0].copy(), table[:, 1].astype(bool), table[:, 2].copy(),
                                table[:, 3].copy(), table[:, 4:].copy())


def make_evaluator(backend: str, config: Config, threads: int | None = None,
                   address: str | None = None) -> Evaluator:
    """The evaluator of a backend: "local" (this machine's `threads`), "ray" (a Ray cluster at
    `address`, or a local Ray started for it; call its `close()`), "cuda" (one GPU thread per
    individual). Ray and CUDA are imported only when chosen. With `objective.slopes` or `.pushes` the
    evaluator scores each genome on every terrain and under every push and combines them
    (`cpgwalk.evaluation.objective`); with `vary.conditions`, under every condition set in force
    (`cpgwalk.evaluation.vary`; its `at(seed, generation)` chooses them)."""
    if backend not in BACKENDS:
        raise ConfigError(f"backend = {backend!r} is invalid: allowed: {', '.join(BACKENDS)}")
    if address is not None and backend != "ray":
        raise ConfigError("--address goes with --backend ray")
    composite = bool(config.vary.conditions or config.objective.slopes or config.objective.pushes
                     or config.objective.survival)
    # on Ray the inner evaluators (a terrain, a condition set each) share one connection, which the
    # composite closes last
    session = None
    if backend == "ray" and composite:
        from .ray import RaySession
        session = RaySession(address)
    if config.vary.conditions:
        from .vary import VaryingEvaluator
        # condition_config turns [vary] off, so the inner evaluators are those of fixed conditions
        return VaryingEvaluator(config, lambda conditions: make_evaluator(backend, conditions, threads, address),
                                session)
    if composite:
        from .objective import ObjectiveEvaluator
        # terrain_configs clears objective.slopes, .pushes and .survival, so the inner evaluators are plain ones
        return ObjectiveEvaluator(config, lambda terrain: make_evaluator(backend, terrain, threads, address),
                                  session)
    if backend == "local":
        check_threads(threads)
        return LocalEvaluator(config, threads)
    if backend == "ray":
        from .ray import RayEvaluator
        return RayEvaluator(config, address)
    from .cuda import CudaEvaluator
    return CudaEvaluator(config)


def evaluate(genes: Any, config: Config, threads: int | None = None, backend: str = "local",
             address: str | None = None) -> EvaluationResult:
    """Evaluate a population of genomes (N, n_genes) in parallel; fitness is maximised.

    The results depend neither on `threads` nor on the local/ray choice (each individual is
    simulated alone, deterministically); see `cpgwalk.evaluation.cuda` for the GPU's agreement.
    """
    with make_evaluator(backend, config, threads, address) as evaluator:
        return evaluator.evaluate(np.asarray(genes, dtype=np.float64))

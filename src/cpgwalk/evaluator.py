"""Evaluators: one protocol, ``evaluate(genes, progress=None) -> EvaluationResult``.

`LocalEvaluator` runs the compiled population kernel on this machine's threads. The
kernel releases the GIL, so a caller's `progress(done, total)` callback is polled from
this thread while the evaluation runs.
"""

from __future__ import annotations

import threading
from collections.abc import Callable
from typing import Protocol

import numpy as np

from .config import Config
from .genome import decode
from .simulate import EvaluationResult, evaluate_params, max_threads

Progress = Callable[[int, int], None]


class Evaluator(Protocol):
    def evaluate(self, genes: np.ndarray, progress: Progress | None = None) -> EvaluationResult: ...


class LocalEvaluator:
    """The compiled evaluator on local threads (default: all cores)."""

    def __init__(self, config: Config, threads: int | None = None, poll_seconds: float = 0.25):
        self.config = config
        self.threads = threads or max_threads()
        self.poll_seconds = poll_seconds

    def evaluate(self, genes: np.ndarray, progress: Progress | None = None) -> EvaluationResult:
        params = decode(genes, self.config)
        if progress is None:
            return evaluate_params(params, self.config, self.threads)
        done = np.zeros(params.shape[0], dtype=np.int8)
        box: dict[str, object] = {}

        def work() -> None:
            try:
                box["result"] = evaluate_params(params, self.config, self.threads, done)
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


class ReusingEvaluator:
    """Wraps an evaluator: a genome identical to one of the previous call (or repeated within
    this call) is not simulated again. Evaluations are deterministic, so the results are
    exactly those of evaluating everything; in the GA the elite and the unmutated copies
    repeat. Only the previous call's results are kept."""

    def __init__(self, inner: Evaluator):
        self.inner = inner
        self._previous: dict[bytes, tuple[float, bool, float, float]] = {}
        self.simulated = 0  # genomes actually simulated, over all calls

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
            for j, key in enumerate(fresh):
                results[key] = (float(res.fitness[j]), bool(res.fell[j]), float(res.t_end[j]),
                                float(res.hip_y_max[j]))
            self.simulated += len(fresh)
        elif progress is not None:
            progress(len(keys), len(keys))
        table = np.array([results[key] for key in keys], dtype=np.float64).reshape(len(keys), 4)
        self._previous = {key: results[key] for key in keys}
        return EvaluationResult(table[:, 0].copy(), table[:, 1].astype(bool), table[:, 2].copy(),
                                table[:, 3].copy())

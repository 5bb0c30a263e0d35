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

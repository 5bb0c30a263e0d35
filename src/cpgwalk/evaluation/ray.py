"""The Ray backend: the population in chunks, each chunk a Ray task that runs the same compiled
evaluator on all threads of its node (extra: ``pip install -e ".[ray]"``).

The configuration goes into the object store once per evaluator; a task whose worker dies is
retried by Ray (max_retries), and since each individual's evaluation is deterministic the
results are identical to the local backend whatever the nodes or the chunk size.
"""

from __future__ import annotations

import os
from typing import Any

import numpy as np

from ..config import Config
from ..errors import CpgwalkError
from ..extras import require
from ..spec.descriptors import N_DESCRIPTORS
from .protocol import Closing, EvaluationResult, Progress

RETRIES = 5


def _ray():
    return require("ray", "--backend ray")


def connect(address: str | None = None, num_cpus: int | None = None) -> bool:
    """Connect to a cluster (`address`: auto or ray://host:port) or start a local Ray.
    Returns True if this call started Ray (and so should shut it down)."""
    ray = _ray()
    if ray.is_initialized():
        return False
    kwargs: dict[str, Any] = {"include_dashboard": False, "log_to_driver": False, "configure_logging": False}
    try:
        if address:
            ray.init(address=address, **kwargs)
        else:
            ray.init(num_cpus=num_cpus or os.cpu_count(), **kwargs)
    except Exception as exc:  # Ray raises several kinds: connection, timeout, value errors
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise CpgwalkError(f"cannot reach the Ray cluster at {address or 'a new local Ray'}: {first}") from None
    return True


def _evaluate_chunk(config: Config, genes: np.ndarray) -> tuple[np.ndarray, ...]:
    from ..cpg.genome import decode
    from .simulate import evaluate_params
    res = evaluate_params(decode(genes, config), config)
    return res.fitness, res.fell, res.t_end, res.hip_y_max, res.descriptors


class RaySession(Closing):
    """A connection to Ray (`connect`) that shuts down on `close()` the Ray it started, if any. Evaluators
    made while it is open (the inner evaluators of several terrains or condition sets, one a configuration,
    made again when the conditions change) find Ray running and leave it running."""

    def __init__(self, address: str | None = None):
        self.started = connect(address)

    def close(self) -> None:
        if self.started:
            _ray().shutdown()
            self.started = False


class RayEvaluator(Closing):
    """`evaluate(genes, progress)` over Ray tasks of `chunk_size` individuals (default: enough
    chunks for every CPU of the cluster twice over)."""

    def __init__(self, config: Config, address: str | None = None, chunk_size: int | None = None):
        ray = _ray()
        self.session = RaySession(address)
        self.config_ref = ray.put(config)
        self.chunk_size = chunk_size
        self.task = ray.remote(max_retries=RETRIES, retry_exceptions=False)(_evaluate_chunk)

    def evaluate(self, genes: np.ndarray, progress: Progress | None = None) -> EvaluationResult:
        ray = _ray()
        genes = np.asarray(genes, dtype=np.float64)
        n = genes.shape[0]
        size = self.chunk_size or max(1, -(-n // max(1, 2 * int(ray.cluster_resources().get("CPU", 1)))))
        bounds = [(lo, min(n, lo + size)) for lo in range(0, n, size)]
        pending = {self.task.remote(self.config_ref, genes[lo:hi]): (lo, hi) for lo, hi in bounds}
        out = [np.empty(n), np.empty(n, dtype=bool), np.empty(n), np.empty(n), np.empty((n, N_DESCRIPTORS))]
        done = 0
        while pending:
            ready, _ = ray.wait(list(pending), num_returns=1)
            for ref in ready:
                lo, hi = pending.pop(ref)
                try:
                    parts = ray.get(ref)
                except Exception as exc:
                    raise CpgwalkError(f"a Ray task failed after {RETRIES} retries: {exc}") from None
                for arr, part in zip(out, parts, strict=True):
                    arr[lo:hi] = part
                done += hi - lo
                if progress is not None:
                    progress(done, n)
        return EvaluationResult(*out)

    def close(self) -> None:
        self.session.close()

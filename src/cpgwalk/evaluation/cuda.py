"""The GPU backend: one CUDA thread per individual runs the whole evaluation, all in one kernel
launch (extra: ``pip install -e ".[cuda]"``, numba-cuda).

The kernel calls the very `cpgwalk.core.rollout.run_one` of the CPU path: numba-cuda compiles
Numba's CPU-jitted functions as device functions when a kernel calls them, and `run_one`
allocates nothing (its CPG state comes in as a scratch row). Under Numba's CUDA simulator
(``NUMBA_ENABLE_CUDASIM=1``), which runs kernels as Python, the kernel calls the Python code of
the same functions instead (`python_twin`).

Agreement with the CPU backend: in the simulator bit for bit. On a GPU the arithmetic differs
in the last bits (the GPU fuses multiply-adds), and the gait is chaotic, so long
evaluations drift apart; short ones agree to rounding.
"""

from __future__ import annotations

import types

import numpy as np

from ..config import Config
from ..core import rollout
from ..core.layout import N_CHANNELS
from ..cpg.genome import decode, template_weights
from ..errors import ConfigError, CpgwalkError
from ..extras import require
from ..spec.descriptors import N_DESCRIPTORS
from .pack import model_arrays
from .protocol import Closing, EvaluationResult, Progress

THREADS_PER_BLOCK = 64


def _cuda():
    return require("numba.cuda", "--backend cuda")


def simulator() -> bool:
    """True when Numba's CUDA simulator is on (NUMBA_ENABLE_CUDASIM=1)."""
    from numba import config
    return bool(getattr(config, "ENABLE_CUDASIM", 0))


def python_twin(func, _done: dict | None = None):
    """`func`'s Python code with every compiled function it calls replaced by its Python code
    too, recursively: the same physics, runnable by the CUDA simulator."""
    done = {} if _done is None else _done
    if func in done:
        return done[func]
    scope = dict(func.__globals__)
    twin = types.FunctionType(func.__code__, scope, func.__name__, func.__defaults__, func.__closure__)
    done[func] = twin
    for name, obj in func.__globals__.items():
        py = getattr(obj, "py_func", None)
        if py is not None:
            scope[name] = python_twin(py, done)
    return twin


_kernels: dict[bool, object] = {}
cuda = None  # numba.cuda, imported on first use; a module global, as the simulator patches it there


def _kernel():
    """The evaluation kernel (compiled once per process, for the GPU or the simulator)."""
    global cuda
    sim = simulator()
    if sim not in _kernels:
        cuda = _cuda()
        run = python_twin(rollout.run_one.py_func) if sim else rollout.run_one

        @cuda.jit
        def evaluate_kernel(model, fourier_a, fourier_b, step_x, step_height, ramp_x, ramp_grade, params, conn_to,
                            conn_from, conn_w, scratch, rec, fitness, fell, t_end, hip_y_max, desc):
            i = cuda.grid(1)
            if i < params.shape[0]:
                ground = (fourier_a, fourier_b, step_x, step_height, ramp_x, ramp_grade)  # core.terrain.Ground's
                f, fl, te, hy, _ = run(model, ground, params[i], conn_to, conn_from, conn_w[i], scratch[i], rec, 0,
                                       desc[i])
                fitness[i] = f
                fell[i] = fl
                t_end[i] = te
                hip_y_max[i] = hy

        _kernels[sim] = evaluate_kernel
    return _kernels[sim]


class CudaEvaluator(Closing):
    """`evaluate(genes, progress)` on the GPU (or the CUDA simulator)."""

    def __init__(self, config: Config):
        if config.cpg.repertoire:
            raise ConfigError(f"cpg.repertoire = {config.cpg.repertoire!r} is invalid with --backend cuda: a "
                              "repertoire's switching controller runs on the CPU (local or ray)")
        cuda = _cuda()
        if not simulator() and not cuda.is_available():
            raise CpgwalkError("--backend cuda: no CUDA GPU is available (numba.cuda.is_available() is False)")
        self.config = config
        self.arrays = model_arrays(config)

    def evaluate(self, genes: np.ndarray, progress: Progress | None = None) -> EvaluationResult:
        cuda = _cuda()
        params = decode(genes, self.config)
        n = params.shape[0]
        conn_to, conn_from, conn_w = template_weights(params, self.config)
        to_dev = cuda.to_device
        args = [to_dev(np.ascontiguousarray(a)) for a in (self.arrays.model, *self.arrays.ground)]
        args += [to_dev(params), to_dev(conn_to), to_dev(conn_from), to_dev(conn_w), to_dev(np.zeros((n, 7, 8))),
                 to_dev(np.zeros((0, N_CHANNELS)))]
        outs = [to_dev(np.zeros(n)), to_dev(np.zeros(n, dtype=np.bool_)), to_dev(np.zeros(n)), to_dev(np.zeros(n)),
                to_dev(np.zeros((n, N_DESCRIPTORS)))]
        blocks = max(1, -(-n // THREADS_PER_BLOCK))
        _kernel()[blocks, THREADS_PER_BLOCK](*args, *outs)
        cuda.synchronize()
        fitness, fell, t_end, hip_y_max, desc = (o.copy_to_host() for o in outs)
        if progress is not None:
            progress(n, n)
        return EvaluationResult(fitness, fell.astype(bool), t_end, hip_y_max, desc)

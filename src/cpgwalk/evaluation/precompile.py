"""Compile the scalar kernels (`simulate`, `start_state`, `continue_from`) in a second process.

The end-of-run analysis of `cpgwalk evolve` runs the scalar kernels, which take ~17 s to compile
the first time on a machine. Numba compiles under one global lock, so a thread could not overlap
that with the population kernel's compilation; a child process can, and it leaves the machine code
in Numba's on-disk cache, where the parent loads it in a second when the analysis starts. The
kernels' types do not depend on the configuration, so one compilation serves every preset.

Run as ``python -m cpgwalk.evaluation.precompile``.
"""

from __future__ import annotations

import os
import subprocess
import sys


def prepare_scalar_kernels() -> None:
    """Compile (or load from the cache) the kernels of `simulate`, `start_state` and `continue_from`
    by running each for a few steps."""
    from ..config import load_config
    from ..cpg import networks
    from .simulate import continue_from, simulate, start_state
    cfg = load_config(preset="paper", overrides={"evaluation.duration": 1e-4, "cpg.warmup": 0.0})
    net = networks.original_best()
    simulate(net, cfg, record_every=1)
    continue_from(net, cfg, start_state(net, cfg), record_every=1, until="right")


class BackgroundCompile:
    """`prepare_scalar_kernels` in a child process, started at once; `wait()` before using the
    kernels. A child that fails costs nothing but the time: the parent then compiles as usual."""

    def __init__(self) -> None:
        env = dict(os.environ, PYTHONWARNINGS="ignore")
        self.process: subprocess.Popen | None = subprocess.Popen(
            [sys.executable, "-m", "cpgwalk.evaluation.precompile"], stdin=subprocess.DEVNULL,
            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env)

    def wait(self) -> None:
        """Block until the child has finished (the cached kernels are then on disk)."""
        if self.process is not None:
            self.process.wait()
            self.process = None

    def stop(self) -> None:
        """End the child if it still runs (a run that stopped early)."""
        if self.process is not None and self.process.poll() is None:
            self.process.kill()
            self.process.wait()
        self.process = None


if __name__ == "__main__":
    prepare_scalar_kernels()

"""CUDA backend throughput: individual-steps per second at populations 10^3 to 10^5, beside the
local CPU backend at the smallest population. Needs a CUDA GPU (not the simulator).

    python benchmarks/gpu.py [--duration 1.0] [--populations 1000 10000 100000]

The workload is the evolved paper-preset walker of bench.py, perturbed slightly, so every
individual runs every step; an individual-step is one body step (the warm-up is not counted).
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from bench import walker_genes, walkers  # benchmarks/bench.py

from cpgwalk import load_config
from cpgwalk.evaluation.cuda import CudaEvaluator
from cpgwalk.evaluation.simulate import evaluate_params, max_threads


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=1.0)
    ap.add_argument("--populations", type=int, nargs="+", default=[1000, 10000, 100000])
    args = ap.parse_args()
    cfg = load_config(overrides={"evaluation.duration": args.duration})
    gpu = CudaEvaluator(cfg)
    print(f"{'backend':8} {'population':>10} {'seconds':>9} {'individual-steps/s':>19}")
    for n in args.populations:
        genes = walker_genes(cfg, n)
        gpu.evaluate(genes[: min(n, 64)])  # compile
        start = time.perf_counter()
        res = gpu.evaluate(genes)
        wall = time.perf_counter() - start
        steps = float(np.round(res.t_end / cfg.evaluation.dt).sum())
        print(f"{'cuda':8} {n:10d} {wall:9.2f} {steps / wall:19.3e}")
    n = args.populations[0]
    params = walkers(cfg, n)
    start = time.perf_counter()
    res = evaluate_params(params, cfg, max_threads())
    wall = time.perf_counter() - start
    print(f"{'local':8} {n:10d} {wall:9.2f} {float(np.round(res.t_end / cfg.evaluation.dt).sum()) / wall:19.3e}")


if __name__ == "__main__":
    main()

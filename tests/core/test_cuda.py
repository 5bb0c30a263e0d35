"""The CUDA backend in Numba's CUDA simulator (NUMBA_ENABLE_CUDASIM=1), against the CPU backend.

The simulator must be switched on before numba.cuda is imported, so the check runs in a fresh
interpreter. Tiny populations and durations: the simulator runs the kernel as Python.
"""

import os
import subprocess
import sys

import pytest

CHECK = r"""
import numpy as np
from cpgwalk import evaluate, load_config
from cpgwalk.evaluation.cuda import CudaEvaluator, simulator
assert simulator()
# at the fine step (1e-5 s) a short run: the simulator takes ~0.5 s per 100 steps of three individuals
for preset, extra in (("paper", {"evaluation.duration": 0.05}), ("original", {"evaluation.duration": 0.04}),
                      ("paper", {"genome.layout": "balance", "evaluation.score_after": 0.03, "genome.body": True,
                                 "evaluation.dt": 1e-4}),
                      ("paper", {"evaluation.dt": 1e-4}), ("original", {"evaluation.dt": 5e-4}),
                      ("paper", {"genome.layout": "slope", "terrain.slope": 3.0, "evaluation.dt": 1e-4,
                                 "cpg.slope_min_span": 0.0}),
                      ("paper", {"genome.layout": "gyro", "evaluation.dt": 1e-4}),
                      ("paper", {"genome.layout": "reflex", "evaluation.dt": 1e-4}),
                      ("paper", {"evaluation.dt": 1e-4, "objective.push_impulse": 0.05, "objective.push_time": 0.03,
                                 "objective.push_count": 3, "objective.push_interval": 0.02})):
    cfg = load_config(preset=preset, overrides={"evaluation.duration": 0.1, "cpg.warmup": 0.005,
                                                "start.hold": 0.02, **extra})
    genes = np.random.default_rng(7).random((3, cfg.n_genes))
    genes[2] = 1.0  # strongly excitatory: a different path through the kernel
    gpu = CudaEvaluator(cfg).evaluate(genes)
    via_api = evaluate(genes, cfg, backend="cuda")
    cpu = evaluate(genes, cfg)
    assert np.array_equal(gpu.fell, cpu.fell), (gpu.fell, cpu.fell)
    finite = np.isfinite(cpu.fitness)
    assert np.array_equal(np.isfinite(gpu.fitness), finite)
    assert np.abs(gpu.fitness[finite] - cpu.fitness[finite]).max() <= 1e-9
    assert np.array_equal(gpu.t_end, cpu.t_end) and np.array_equal(via_api.fitness, gpu.fitness)
    assert np.abs(cpu.fitness[finite]).max() > 0  # something moved
    # the gait descriptors: the simulator runs the CPU kernel's Python code, so they agree to rounding
    assert np.allclose(gpu.descriptors[finite], cpu.descriptors[finite], rtol=1e-9, atol=1e-12, equal_nan=True)
print("ok")
"""


@pytest.mark.slow
def test_cuda_backend_in_the_simulator_matches_the_cpu():
    env = dict(os.environ, NUMBA_ENABLE_CUDASIM="1")
    res = subprocess.run([sys.executable, "-c", CHECK], env=env, capture_output=True, text=True, timeout=600)
    assert res.returncode == 0 and res.stdout.strip().endswith("ok"), res.stderr[-3000:]


def test_no_gpu_is_a_one_line_error(tmp_path):
    # without the simulator and without a GPU, the backend says so in one line
    env = dict(os.environ)
    env.pop("NUMBA_ENABLE_CUDASIM", None)
    code = ("import sys; from cpgwalk.cli import main; "
            "sys.exit(main(['evolve', '--backend', 'cuda', '--population', '4', '--generations', '1', "
            "'--duration', '0.3', '--out', sys.argv[1]]))")
    out = tmp_path / "run"
    res = subprocess.run([sys.executable, "-c", code, str(out)], env=env, capture_output=True, text=True,
                         timeout=300)
    if res.returncode == 0:  # a GPU is present: the backend ran
        return
    lines = [line for line in res.stderr.strip().splitlines() if line.startswith("cpgwalk:")]
    assert res.returncode == 2 and len(lines) == 1 and "cuda" in lines[0].lower(), res.stderr[-2000:]
    assert not out.exists()  # nothing half-written

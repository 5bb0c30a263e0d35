"""A fingerprint of the lane kernel's results, to compare before and after a change of the core.

    python benchmarks/fingerprint.py

70 random genomes (seed 7) under each preset on flat, rough (two Fourier terms) and stepped ground
for 3 s, the `paper` preset with genome.body, and ten walkers of the robust study (a fixture of their own,
benchmarks/fingerprint_walkers.json) for 10 s at 1e-4 and 1e-5 s: fitness, fell,
t_end, hip_y_max and the gait descriptors hashed (SHA-256). Equal hashes: the same results bit for bit.
"""

import hashlib
import json
import sys
from pathlib import Path

import numpy as np

import cpgwalk
from cpgwalk import evaluate, load_config

print(cpgwalk.__file__, file=sys.stderr)
h = hashlib.sha256()
cases = []
for preset in ("paper", "original", "robust"):
    for ground in ({}, {"terrain.fourier_a": [0.003, 0.001], "terrain.fourier_b": [0.002, 0.0],
                        "terrain.wavelength": 1.5},
                   {"terrain.step_x": [0.4], "terrain.step_height": [0.004]}):
        cases.append((preset, {**ground, "evaluation.duration": 3.0}))
cases.append(("paper", {"genome.body": True, "evaluation.duration": 3.0}))
for preset, over in cases:
    cfg = load_config(preset=preset, overrides=over)
    rng = np.random.default_rng(7)
    r = evaluate(rng.random((70, cfg.n_genes)), cfg, threads=2)
    for a in (r.fitness, r.fell, r.t_end, r.hip_y_max, r.descriptors):
        h.update(np.ascontiguousarray(a).tobytes())
    print(preset, over, float(np.nansum(r.fitness)), int(r.fell.sum()), flush=True)
WALKERS = json.loads((Path(__file__).parent / "fingerprint_walkers.json").read_text())["genes"]
for dt in (1e-4, 1e-5):
    cfg = load_config(preset="robust", overrides={"evaluation.dt": dt})
    r = evaluate(np.array(WALKERS), cfg, threads=2)
    for a in (r.fitness, r.fell, r.t_end, r.hip_y_max, r.descriptors):
        h.update(np.ascontiguousarray(a).tobytes())
    print("robust walkers", dt, r.fitness.tolist(), flush=True)
print(h.hexdigest())

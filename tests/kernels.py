"""A check several test modules share: the lane kernel against the scalar path."""

import numpy as np

from cpgwalk import evaluate, simulate


def assert_lanes_equal_scalar(genes: np.ndarray, cfg) -> None:
    """The population kernel's (fitness, fell, t_end) of every genome equal `simulate`'s, bit for bit."""
    lanes = evaluate(genes, cfg, threads=2)
    for i in range(len(genes)):
        r = simulate(genes[i], cfg)
        assert (lanes.fitness[i], lanes.fell[i], lanes.t_end[i]) == (r.fitness, r.fell, r.t_end), i

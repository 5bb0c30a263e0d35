"""Measurements of runs and gaits (no plotting): the paper's statistics, slope sweeps."""

"""Checks several test modules share: the lane kernel against the scalar path; the feet's line placed by
hand; a run killed with SIGKILL and resumed."""

import os
import signal
import subprocess
import sys
import time

import numpy as np

from cpgwalk import evaluate, simulate


def assert_lanes_equal_scalar(genes: np.ndarray, cfg) -> None:
    """The population kernel's (fitness, fell, t_end) of every genome equal `simulate`'s, bit for bit."""
    lanes = evaluate(genes, cfg, threads=2)
    for i in range(len(genes)):
        r = simulate(genes[i], cfg)
        assert (lanes.fitness[i], lanes.fell[i], lanes.t_end[i]) == (r.fitness, r.fell, r.t_end), i


def state_after_steps(genes: np.ndarray, cfg, k: int):
    """The full state of `genes`' own evaluation after k body steps, by the CPG-RL kernel unmodulated (not the
    switching code): where a switch at step k hands over."""
    from cpgwalk.core.layout import N_CHANNELS, S_STEP
    from cpgwalk.core.rollout import run_modulated
    from cpgwalk.evaluation.simulate import prepared, start_state
    params, arrays, (conn_to, conn_from, conn_w) = prepared(genes, cfg)
    state = start_state(genes, cfg)
    at_k = np.empty_like(state.values)
    run_modulated(*arrays.args(), params[0], conn_to, conn_from, conn_w[0], np.empty((7, 8)), state.values.copy(),
                  k, np.zeros(8), np.ones(4), np.empty((0, N_CHANNELS)), 0, 0, at_k)
    assert at_k[S_STEP] == k
    return type(state)(at_k, cfg.evaluation.dt)


def feet_line(body, theta1: float, hips, knees) -> float:
    """The gradient of the line through both feet placed by hand from the angles (eq. 1.3: each foot
    relative to the hip, Link 1 tilted by theta1), (y_R - y_L) / (x_R - x_L): what eq. 5.10 measures."""
    feet = []
    for hip, knee in zip(hips, knees, strict=True):
        phi = theta1 + hip - np.pi
        psi = phi - knee
        feet.append((body.l1 * np.sin(phi) + body.l2 * np.sin(psi), -body.l1 * np.cos(phi) - body.l2 * np.cos(psi)))
    return (feet[0][1] - feet[1][1]) / (feet[0][0] - feet[1][0])


def kill_and_resume(args: list[str], run, rows: int) -> int:
    """Start `cpgwalk evolve ARGS --out RUN` (quiet, no analysis), SIGKILL it once its history.csv has
    more than `rows` lines (the header is one), then `--resume` it to the end (asserted to succeed).
    Returns the generations the history held after the kill."""
    base = [sys.executable, "-m", "cpgwalk", "evolve", "--quiet", "--no-analysis"]
    proc = subprocess.Popen(base + args + ["--out", str(run)], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    deadline = time.time() + 120
    while time.time() < deadline:
        if (run / "history.csv").exists() and len((run / "history.csv").read_text().splitlines()) > rows:
            break
        time.sleep(0.005)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    killed = len((run / "history.csv").read_text().splitlines()) - 1 if (run / "history.csv").exists() else 0
    resumed = subprocess.run(base + ["--resume", "--out", str(run)], capture_output=True, text=True, timeout=300)
    assert resumed.returncode == 0, resumed.stderr
    return killed

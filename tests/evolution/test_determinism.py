import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from cpgwalk import load_config
from cpgwalk.evolution.run import evolve, read_history

TINY = {"ga.population": 16, "ga.generations": 5, "evaluation.duration": 0.6}
OPTIMIZERS = ["ga", "cmaes", "map-elites", "cma-me"]
QD_EMITTERS = {"qd.emitters": 4}  # 16 and 24 split into equal batches


def _strip(history):
    """The history without wall times, as JSON text (so that NaN compares equal to NaN)."""
    return json.dumps([{k: float(v) for k, v in row.items() if k != "wall_seconds"} for row in history])


@pytest.mark.parametrize("optimizer", OPTIMIZERS)
def test_same_seed_same_history_with_one_and_two_threads(tmp_path, optimizer):
    cfg = load_config(overrides={**TINY, **QD_EMITTERS, "ga.optimizer": optimizer})
    a = evolve(cfg, seed=7, out_dir=tmp_path / "a", threads=1)
    b = evolve(cfg, seed=7, out_dir=tmp_path / "b", threads=2)
    c = evolve(cfg, seed=8, out_dir=tmp_path / "c", threads=2)
    assert _strip(a.history) == _strip(b.history)
    assert np.array_equal(a.best_genes, b.best_genes)
    assert _strip(a.history) != _strip(c.history)
    if optimizer in ("map-elites", "cma-me"):
        assert _archives_equal(tmp_path / "a", tmp_path / "b")


def _archives_equal(a, b) -> bool:
    with np.load(a / "archive.npz") as x, np.load(b / "archive.npz") as y:
        return set(x.files) == set(y.files) and all(np.array_equal(x[k], y[k], equal_nan=x[k].dtype.kind == "f")
                                                    for k in x.files)


@pytest.mark.parametrize("optimizer", OPTIMIZERS)
def test_resume_after_kill_equals_uninterrupted(tmp_path, optimizer):
    overrides = {"ga.population": 24, "ga.generations": 6, "evaluation.duration": 1.5, "ga.optimizer": optimizer,
                 **QD_EMITTERS}
    cfg = load_config(overrides=overrides)
    full = evolve(cfg, seed=3, out_dir=tmp_path / "full")
    run = tmp_path / "killed"
    args = [sys.executable, "-m", "cpgwalk", "evolve", "--quiet", "--seed", "3", "--out", str(run)]
    for k, v in overrides.items():
        args += ["--set", f"{k}={v}"]
    proc = subprocess.Popen(args, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    deadline = time.time() + 120
    while time.time() < deadline:  # kill it once some but not all generations are saved
        if (run / "history.csv").exists() and len((run / "history.csv").read_text().splitlines()) >= 3:
            break
        time.sleep(0.01)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    saved = len(read_history(run))
    assert 2 <= saved < 6
    resumed = subprocess.run([sys.executable, "-m", "cpgwalk", "evolve", "--quiet", "--resume", "--out", str(run)],
                             capture_output=True, text=True, timeout=300)
    assert resumed.returncode == 0, resumed.stderr
    assert _strip(read_history(run)) == _strip(full.history)
    best = json.loads((run / "best.json").read_text())
    assert np.array_equal(np.array(best["genes"]), full.best_genes)
    leftovers = [p.name for p in run.iterdir() if p.name.endswith(".tmp")]
    assert not leftovers
    if optimizer in ("map-elites", "cma-me"):
        assert _archives_equal(run, tmp_path / "full")


def test_reusing_evaluator_equals_evaluating_everything():
    from cpgwalk.evaluation.evaluators import LocalEvaluator, ReusingEvaluator
    cfg = load_config(overrides={"evaluation.duration": 0.5})
    rng = np.random.default_rng(11)
    first = rng.random((6, 25))
    second = np.vstack([first[[0, 0, 3]], rng.random((3, 25))])  # repeats of the last call and within the call
    plain = LocalEvaluator(cfg)
    reuse = ReusingEvaluator(LocalEvaluator(cfg))
    for pop in (first, second):
        a, b = plain.evaluate(pop), reuse.evaluate(pop)
        for field in ("fitness", "fell", "t_end", "hip_y_max", "descriptors"):
            assert np.array_equal(getattr(a, field), getattr(b, field), equal_nan=field == "descriptors")
    assert reuse.simulated == 6 + 3

"""Nothing read from a run directory executes code: crafted checkpoints are refused in one line."""

import io
import os
import pickle
import subprocess
import sys

import numpy as np
import pytest

from cpgwalk import load_config
from cpgwalk.evaluation.protocol import EvaluationResult
from cpgwalk.evolution.run import evolve

TINY = {"ga.population": 8, "ga.generations": 3, "evaluation.duration": 0.3, "ga.optimizer": "cmaes"}


class _Payload:
    """Unpickling this runs a shell command that creates a file."""

    def __init__(self, marker):
        self.marker = str(marker)

    def __reduce__(self):
        return (os.system, (f"touch {self.marker}",))


def _resume(run):
    return subprocess.run([sys.executable, "-m", "cpgwalk", "evolve", "--quiet", "--resume", "--out", str(run)],
                          capture_output=True, text=True, timeout=300)


def _rewrite_checkpoint(run, **arrays):
    """The run's checkpoint with some arrays replaced or added (object arrays are pickled by NumPy)."""
    with np.load(run / "checkpoint.npz", allow_pickle=False) as z:
        content = {k: z[k] for k in z.files}
    content.update(arrays)
    buf = io.BytesIO()
    np.savez(buf, **content)
    (run / "checkpoint.npz").write_bytes(buf.getvalue())


@pytest.mark.parametrize("how", ["old-format pickle blob", "object array", "object array in history"])
def test_crafted_checkpoint_is_refused_and_runs_nothing(tmp_path, how):
    cfg = load_config(overrides={**TINY, "ga.generations": 2})
    run = tmp_path / "run"
    evolve(cfg, seed=1, out_dir=run)
    # let the run look unfinished, so that resume reads the optimizer's state
    (run / "config.toml").write_text((run / "config.toml").read_text().replace("generations = 2", "generations = 3"))
    marker = tmp_path / "pwned"
    if how == "old-format pickle blob":
        blob = np.frombuffer(pickle.dumps(_Payload(marker)), dtype=np.uint8)
        with np.load(run / "checkpoint.npz", allow_pickle=False) as z:
            content = {k: z[k] for k in z.files if k != "opt_told"}
        content["opt_pickle"] = blob
        buf = io.BytesIO()
        np.savez(buf, **content)
        (run / "checkpoint.npz").write_bytes(buf.getvalue())
    elif how == "object array":
        _rewrite_checkpoint(run, opt_told=np.array([_Payload(marker)], dtype=object))
    else:
        _rewrite_checkpoint(run, history=np.array([_Payload(marker)], dtype=object))
    res = _resume(run)
    assert res.returncode == 2
    assert not marker.exists()
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("cpgwalk: error:") and "checkpoint" in lines[0], res.stderr
    assert "Traceback" not in res.stderr


def test_no_checkpoint_array_is_an_object_array(tmp_path):
    for optimizer in ("ga", "cmaes"):
        cfg = load_config(overrides={**TINY, "ga.optimizer": optimizer})
        run = tmp_path / optimizer
        evolve(cfg, seed=0, out_dir=run)
        with np.load(run / "checkpoint.npz", allow_pickle=False) as z:
            for k in z.files:
                assert z[k].dtype != object, k


def test_cmaes_resume_replays_to_the_same_state():
    from cpgwalk.config import Ga
    from cpgwalk.evolution.cmaes import CmaEs
    settings = Ga(population=12, generations=10, optimizer="cmaes", cmaes_sigma=0.3)
    rng = np.random.default_rng(5)
    a = CmaEs(6, settings, seed=4)
    for _ in range(4):
        pop = a.ask()
        fit = -((pop - 0.3) ** 2).sum(1) + rng.normal(0, 1e-3, size=12)
        fit[0] = np.nan if rng.random() < 0.5 else -np.inf
        a.tell(EvaluationResult.from_fitness(fit))
    b = CmaEs.from_state_arrays(6, settings, 4, a.state_arrays())
    assert b.generation == a.generation == 4
    assert np.array_equal(a.best_genes, b.best_genes) and a.best_fitness == b.best_fitness
    for _ in range(3):  # and both continue identically
        pa, pb = a.ask(), b.ask()
        assert np.array_equal(pa, pb)
        fit = -((pa - 0.3) ** 2).sum(1)
        a.tell(EvaluationResult.from_fitness(fit))
        b.tell(EvaluationResult.from_fitness(fit))

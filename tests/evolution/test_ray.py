"""The Ray backend and sweeps on a real local Ray (num_cpus=2)."""

import os
import signal
import threading
import time
from pathlib import Path

import numpy as np
import pytest
import ray

from cpgwalk import CpgwalkError, evaluate, load_config
from cpgwalk.evaluation.ray import RayEvaluator, connect
from cpgwalk.evolution.run import evolve, read_history
from cpgwalk.evolution.sweep import load_sweep, sweep

pytestmark = pytest.mark.cluster


@pytest.fixture(scope="module", autouse=True)
def local_ray():
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False, configure_logging=False)
    yield
    ray.shutdown()


def _strip(history):
    return [{k: v for k, v in row.items() if k != "wall_seconds"} for row in history]


def test_ray_backend_equals_local(tmp_path):
    cfg = load_config(overrides={"ga.population": 16, "ga.generations": 3, "evaluation.duration": 1.0})
    local = evolve(cfg, seed=5, out_dir=tmp_path / "local")
    for chunk in (1, 5):
        ev = RayEvaluator(cfg, chunk_size=chunk)
        remote = evolve(cfg, seed=5, out_dir=tmp_path / f"ray{chunk}", evaluator=ev)
        assert str(_strip(remote.history)) == str(_strip(local.history))
        assert np.array_equal(remote.best_genes, local.best_genes)
    genes = np.random.default_rng(0).random((7, 25))
    a, b = evaluate(genes, cfg), evaluate(genes, cfg, backend="ray")
    assert np.array_equal(a.fitness, b.fitness) and np.array_equal(a.fell, b.fell)
    # a body per individual (genome.body) and the balance paths travel with the parameters
    body = load_config(overrides={"evaluation.duration": 1.0, "genome.body": True, "genome.layout": "balance"})
    genes = np.random.default_rng(1).random((7, body.n_genes))
    a, b = evaluate(genes, body), evaluate(genes, body, backend="ray")
    assert np.array_equal(a.fitness, b.fitness) and np.array_equal(a.fell, b.fell)


def test_ray_backend_equals_local_at_a_coarse_step(tmp_path):
    cfg = load_config(overrides={"ga.population": 12, "ga.generations": 2, "evaluation.duration": 2.0,
                                 "evaluation.dt": 1e-4})
    local = evolve(cfg, seed=6, out_dir=tmp_path / "local")
    remote = evolve(cfg, seed=6, out_dir=tmp_path / "ray", evaluator=RayEvaluator(cfg, chunk_size=4))
    assert str(_strip(remote.history)) == str(_strip(local.history))
    assert np.array_equal(remote.best_genes, local.best_genes)
    # best.json judged at the fine step alike
    import json
    a, b = (json.loads((tmp_path / d / "best.json").read_text()) for d in ("local", "ray"))
    assert a["fine_dt"] == b["fine_dt"] and a["fine_dt"]["dt"] == 1e-5


def test_vary_its_battery_and_two_stages_on_ray_equal_the_local_run(tmp_path):
    import json

    from cpgwalk.evaluation.evaluators import make_evaluator
    over = {"ga.population": 12, "ga.generations": 2, "incremental.generations": 2, "evaluation.duration": 1.0,
            "evaluation.dt": 1e-4, "objective.survival": True, "vary.conditions": 2, "vary.slope": [-2.0, 2.0],
            "vary.hold": [0.1, 0.3], "select.battery": "target", "select.candidates": "run",
            "objective.push_time": 0.5, "objective.pushes": [[0.05, 0.5], [-0.05, 0.5]],
            "incremental.objective_pushes": False}
    cfg = load_config(overrides=over)
    local = evolve(cfg, seed=4, out_dir=tmp_path / "local")
    remote = evolve(cfg, seed=4, out_dir=tmp_path / "ray", evaluator_for=lambda c: make_evaluator("ray", c))
    assert str(_strip(remote.history)) == str(_strip(local.history))
    assert np.array_equal(remote.best_genes, local.best_genes)
    a, b = (json.loads((tmp_path / d / "best.json").read_text()) for d in ("local", "ray"))
    assert a["validated"] == b["validated"] and a["genes"] == b["genes"]
    for name in ("seeds.json",):
        assert (tmp_path / "local" / name).read_text() == (tmp_path / "ray" / name).read_text()
    # the objective's pushes in the first stage only (incremental.objective_pushes = false)
    stage1, stage2 = (load_config(path=tmp_path / "local" / s / "config.toml") for s in ("stage1", "stage2"))
    assert len(stage1.objective.pushes) == 2 and stage2.objective.pushes == ()
    # several terrains and pushes alike
    slopes = load_config(overrides={"evaluation.duration": 1.0, "objective.slopes": [-2.0, 0.0, 2.0],
                                    "objective.pushes": [[0.05, 0.3], [-0.05, 0.3]]})
    genes = np.random.default_rng(2).random((6, 25))
    x, y = evaluate(genes, slopes), evaluate(genes, slopes, backend="ray")
    assert np.array_equal(x.fitness, y.fitness) and np.array_equal(x.descriptors, y.descriptors, equal_nan=True)


def test_a_composite_ray_evaluator_keeps_the_ray_it_started_until_it_is_closed():
    from cpgwalk.evaluation.evaluators import make_evaluator
    cfg = load_config(overrides={"evaluation.duration": 0.5, "vary.conditions": 2, "vary.slope": [-1.0, 1.0]})
    genes = np.random.default_rng(5).random((3, 25))
    ray.shutdown()
    try:
        with make_evaluator("ray", cfg) as evaluator:
            first = evaluator.evaluate(genes)
            evaluator.at(0, 1)  # new conditions: new inner evaluators, the same Ray
            assert ray.is_initialized()
            evaluator.evaluate(genes)
            assert ray.is_initialized()
        assert not ray.is_initialized()
        assert np.array_equal(first.fitness, evaluate(genes, cfg).fitness)
    finally:
        ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False, configure_logging=False)


def _worker_pids(name: str) -> list[int]:
    pids = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                cmdline = (entry / "cmdline").read_bytes()
            except OSError:
                continue
            if f"ray::{name}".encode() in cmdline:
                pids.append(int(entry.name))
    return pids


def test_a_killed_worker_is_retried_with_the_same_results():
    cfg = load_config(overrides={"evaluation.duration": 1.0})
    genes = np.random.default_rng(3).random((24, 25))
    expected = evaluate(genes, cfg)
    killed: list[int] = []

    def killer():
        deadline = time.time() + 60
        while time.time() < deadline and not killed:
            pids = _worker_pids("_evaluate_chunk")
            if pids:
                os.kill(pids[0], signal.SIGKILL)
                killed.append(pids[0])
                return
            time.sleep(0.005)

    thread = threading.Thread(target=killer, daemon=True)
    thread.start()
    got = RayEvaluator(cfg, chunk_size=2).evaluate(genes)
    thread.join(5)
    assert killed, "no worker was running a chunk to kill"
    assert np.array_equal(got.fitness, expected.fitness) and np.array_equal(got.fell, expected.fell)


def test_two_by_two_sweep_and_resume(tmp_path):
    spec = tmp_path / "sweep.toml"
    spec.write_text(f'out = "{tmp_path / "runs"}"\nseeds = [0, 1]\npresets = ["paper", "original"]\n'
                    '[set]\n"ga.population" = 8\n"ga.generations" = 2\n"evaluation.duration" = 0.5\n')
    runs, _ = load_sweep(spec)
    assert len(runs) == 4
    summary = sweep(spec)
    assert summary["ran"] == 4 and summary["skipped"] == 0
    for run in runs:
        assert len(read_history(run.out_dir)) == 2
    again = sweep(spec)
    assert again["ran"] == 0 and again["skipped"] == 4


def test_unreachable_cluster_is_a_one_line_error():
    ray.shutdown()
    try:
        started = time.time()
        with pytest.raises(CpgwalkError) as info:
            connect("ray://127.0.0.1:9")
        assert "cannot reach the Ray cluster" in str(info.value) and "\n" not in str(info.value)
        assert time.time() - started < 120
    finally:
        ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False, configure_logging=False)

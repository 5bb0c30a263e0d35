"""[incremental]: two stages in one run directory — the first without [vary], the second from its walkers
under [vary]; the selection between them, the whole run's files, resume after kill -9 in either stage."""

from __future__ import annotations

import json

import numpy as np
import pytest
from kernels import kill_and_resume

from cpgwalk import evaluate, load_config
from cpgwalk.cli import main
from cpgwalk.core.step import DESCRIPTORS
from cpgwalk.errors import ConfigError
from cpgwalk.evaluation.evaluators import make_evaluator
from cpgwalk.evolution.run import evolve, read_history
from cpgwalk.evolution.stages import select_seeds, stage_configs

STAGED = {"ga.population": 16, "ga.generations": 3, "evaluation.duration": 1.0, "ga.optimizer": "map-elites",
          "qd.emitters": 4, "incremental.generations": 3, "vary.conditions": 2, "vary.slope": [-2.0, 2.0],
          "vary.hold": [0.1, 0.3], "incremental.min_distance": 0.02, "incremental.min_touchdowns": 0,
          "objective.min_hip_height": 0.1}


def test_stage_configurations():
    cfg = load_config(overrides=STAGED)
    first, second = stage_configs(cfg)
    assert first.vary.conditions == 0 and first.ga.optimizer == "map-elites" and first.incremental.generations == 0
    assert second.vary == cfg.vary and second.ga.optimizer == "ga" and second.ga.generations == 3
    assert second.incremental.generations == 0


def test_the_second_stage_starts_from_the_walkers_on_flat_ground():
    cfg = load_config(overrides={"evaluation.duration": 2.0, "objective.min_hip_height": 0.1,
                                 "objective.slopes": [-1.0, 1.0], "incremental.min_distance": 0.05,
                                 "incremental.min_touchdowns": 1, "incremental.seeds": 4})
    genes = np.random.default_rng(11).random((80, cfg.n_genes))
    fitness = np.random.default_rng(12).random(80)
    chosen, record = select_seeds(genes, fitness, cfg, lambda c: make_evaluator("local", c))
    # the walkers by hand: flat ground, no objective but the posture limit
    flat = evaluate(genes, load_config(overrides={"evaluation.duration": 2.0, "objective.min_hip_height": 0.1}))
    steps = flat.descriptors[:, DESCRIPTORS.index("touchdowns")]
    slip = flat.descriptors[:, DESCRIPTORS.index("slip_per_m")]
    walkers = np.flatnonzero(~flat.fell & (flat.fitness >= 0.05) & (steps >= 1))
    assert record["walkers"] == walkers.size
    if walkers.size:
        expect = sorted(walkers, key=lambda i: (slip[i], -flat.fitness[i]))[:4]
        assert [c["index"] for c in record["chosen"]] == list(expect)
        assert np.array_equal(chosen, genes[expect])
    # none walks: the fittest of the first stage
    strict = cfg.replace(incremental={"min_distance": 100.0})
    chosen, record = select_seeds(genes, fitness, strict, lambda c: make_evaluator("local", c))
    assert record["walkers"] == 0 and np.array_equal(chosen, genes[np.argsort(-fitness)[:4]])


def test_a_run_of_two_stages_writes_both_and_the_whole(tmp_path):
    cfg = load_config(overrides=STAGED)
    run = evolve(cfg, seed=2, out_dir=tmp_path / "run")
    out = tmp_path / "run"
    first, second = read_history(out / "stage1"), read_history(out / "stage2")
    whole = read_history(out)
    assert len(first) == len(second) == 3 and len(whole) == 6
    assert [r["generation"] for r in whole] == list(range(6))
    assert whole[5]["evaluations"] == first[-1]["evaluations"] + second[-1]["evaluations"]
    assert (out / "stage1" / "archive.npz").exists()
    seeds = json.loads((out / "seeds.json").read_text())
    with np.load(out / "stage2" / "init.npz") as z:
        assert z["genes"].shape[0] == len(seeds["chosen"])
    assert json.loads((out / "best.json").read_text()) == json.loads((out / "stage2" / "best.json").read_text())
    assert np.array_equal(run.best_genes, json.loads((out / "best.json").read_text())["genes"])
    again = evolve(cfg, seed=2, out_dir=tmp_path / "again")
    assert np.array_equal(again.best_genes, run.best_genes)


@pytest.mark.parametrize("kill_after", [1, 4])  # rows of the whole history: in stage 1, in stage 2
def test_resume_after_kill_in_either_stage_equals_uninterrupted(tmp_path, kill_after):
    full = evolve(load_config(overrides=STAGED), seed=5, out_dir=tmp_path / "full")
    run = tmp_path / "killed"
    args = ["--seed", "5"]
    for k, v in STAGED.items():
        args += ["--set", f"{k}={json.dumps(v)}"]
    assert kill_after <= kill_and_resume(args, run, kill_after) < 6
    assert np.array_equal(np.array(json.loads((run / "best.json").read_text())["genes"]), full.best_genes)
    assert [r["best"] for r in read_history(run)] == [r["best"] for r in full.history]


def test_bad_incremental_values(tmp_path, capsys):
    for overrides, name in (({"incremental.optimizer": "map-elites"}, "incremental.optimizer"),
                            ({"incremental.generations": -1}, "incremental.generations"),
                            ({"incremental.seeds": 0}, "incremental.seeds")):
        with pytest.raises(ConfigError, match=name):
            load_config(overrides=overrides)
    cfg = load_config(overrides=STAGED)
    with pytest.raises(ConfigError, match="--init"):
        evolve(cfg, out_dir=tmp_path / "x", initial=np.zeros((1, 25)))
    assert not (tmp_path / "x").exists()
    assert main(["evolve", "--set", "incremental.generations=2", "--set", "vary.conditions=2", "--set",
                 "vary.slope=[0, 1]", "--set", "ga.optimizer=map-elites", "--set", "qd.emitters=5",
                 "--init", str(tmp_path / "missing"), "--out", str(tmp_path / "y")]) == 2
    assert capsys.readouterr().err.count("\n") == 1 and not (tmp_path / "y").exists()


def test_the_final_choice_from_the_whole_run_weighs_stage_1_s_archive_too(tmp_path):
    # select.candidates = run: the same stages, the choice made among stage 2's candidates and every
    # genome of stage 1's archive; a larger set can only count as many of the battery's conditions or more
    from cpgwalk.evolution.qd import load_archive
    base = {**STAGED, "select.battery": "bounds"}
    alone = evolve(load_config(overrides=base), seed=3, out_dir=tmp_path / "population")
    whole = evolve(load_config(overrides={**base, "select.candidates": "run"}), seed=3, out_dir=tmp_path / "run")
    a = json.loads((tmp_path / "population" / "best.json").read_text())["validated"]
    w = json.loads((tmp_path / "run" / "best.json").read_text())["validated"]
    archive = load_archive(tmp_path / "run" / "stage1" / "archive.npz")["genes"]
    assert np.array_equal(np.load(tmp_path / "run" / "stage2" / "checkpoint.npz")["evaluated_population"],
                          np.load(tmp_path / "population" / "stage2" / "checkpoint.npz")["evaluated_population"])
    assert w["candidates"] > a["candidates"] and w["candidates"] >= len(np.unique(archive, axis=0))
    assert w["survived"] >= a["survived"]
    chosen = np.array(json.loads((tmp_path / "run" / "best.json").read_text())["genes"])
    assert np.array_equal(chosen, whole.best_genes)
    assert [r["best"] for r in alone.history] == [r["best"] for r in whole.history]  # only the choice differs
    with pytest.raises(ConfigError, match="select.candidates"):
        load_config(overrides={**STAGED, "select.candidates": "run"})  # without a battery
    with pytest.raises(ConfigError, match="select.candidates"):
        load_config(overrides={**base, "select.candidates": "archive"})

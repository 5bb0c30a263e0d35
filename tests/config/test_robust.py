"""The `robust` preset: round three of the robust-walking study's best candidate (docs/howto/robust.md)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from cpgwalk import analyze, evolve, load_config
from cpgwalk.config import config_to_dict


def test_robust_is_the_paper_preset_plus_the_studys_candidate():
    paper, robust = config_to_dict(load_config(preset="paper")), config_to_dict(load_config(preset="robust"))
    for section in ("body", "ground", "terrain", "cpg", "qd"):
        assert robust[section] == paper[section], section
    assert robust["evaluation"] == {**paper["evaluation"], "dt": 1e-4}  # searched at 1e-4 s, judged at 1e-5 s
    assert robust["evaluation"]["fine_dt"] == 1e-5
    assert robust["genome"] == {**paper["genome"], "layout": "tilt"}
    assert robust["start"] == {**paper["start"], "hip_split": 0.4}
    assert robust["objective"] == {**paper["objective"], "survival": True, "min_hip_height": 0.12, "max_tilt": 0.6}
    assert robust["ga"] == {**paper["ga"], "optimizer": "map-elites", "generations": 150}
    assert robust["incremental"] == {**paper["incremental"], "generations": 60}
    assert robust["vary"] == {**paper["vary"], "conditions": 8, "hold": [0.1, 0.4], "hip_height": [0.2, 0.215],
                              "slope": [-5.0, 5.0], "widen_generations": 40, "widen_from": 0.1}
    assert robust["select"] == {**paper["select"], "battery": "target", "candidates": "run", "gate": True}
    # stage 1's budget: five times round two's 200 x 30 MAP-Elites evaluations
    cfg = load_config(preset="robust")
    assert cfg.ga.population * cfg.ga.generations >= 30_000


SMALL = {"ga.population": 100, "ga.generations": 40, "incremental.generations": 16, "qd.emitters": 5,
         "vary.conditions": 4, "vary.widen_generations": 10}
SEEDS = range(5)


@pytest.mark.slow
def test_small_robust_runs_evolve_upright_walkers_on_most_seeds(tmp_path):
    """The preset's pipeline at a small budget (100 x 40 MAP-Elites, then 16 GA generations under four
    condition sets a generation, at the preset's 1e-4 s, the best chosen among the whole run by the target's
    battery behind the gait gate; 20-85 s a seed here) on seeds 0-4, every one counted: at least 3 of 5 bests
    walk 10 s upright (no fall, >= 0.5 m, hip >= 0.12 m, |theta1| <= 0.6 rad) and at least 2 of 5 also step
    (>= 10 alternating touchdowns, >= 1 m), measured at the fine step with the objective off as `cpgwalk
    analyze` does. The survey of the same seeds (study/robust_preset_survey.py, written to
    study/robust-preset-test-survey.jsonl): 5 upright walkers, 3 of them stepping (seeds 1, 3, 4: 43, 41
    and 49 steps, 2.8-3.2 m); on seeds 0 and 2 no genome of the small run passes the gate and the battery's
    count chooses a creeper (1.5 and 0.6 m, 1 and 3 steps). The same five bests as under the preset's eight
    condition sets, in 212 s against 367 s."""
    upright, stepping = 0, 0
    for seed in SEEDS:
        cfg = load_config(preset="robust", overrides=SMALL)
        result = evolve(cfg, seed=seed, out_dir=tmp_path / f"run{seed}", threads=2)
        best = json.loads((tmp_path / f"run{seed}" / "best.json").read_text())
        assert "validated" in best and best["fine_dt"]["dt"] == 1e-5
        gait = analyze(result.best_genes, cfg.without_objective(), slopes=None, stability=False, pushes=False,
                       roughness=False, courses=False)
        assert gait.dt == 1e-5 and gait.search_dt == 1e-4
        walker = (not gait.fell and gait.distance >= 0.5 and gait.hip_height_min >= 0.12
                  and max(abs(gait.theta1_min), abs(gait.theta1_max)) <= 0.6)
        upright += walker
        stepping += walker and gait.steps >= 10 and gait.distance >= 1.0
        assert np.isfinite(result.best_fitness)
    assert upright >= 3 and stepping >= 2, (upright, stepping)

"""Scoring on several terrains: the combined result equals the separate single-terrain evaluations."""

import numpy as np
import pytest

from cpgwalk import ConfigError, evaluate, evolve, load_config
from cpgwalk.evaluation.objective import LEXICOGRAPHIC_WEIGHT


@pytest.mark.parametrize("how", ["min", "mean", "lexicographic"])
def test_multi_terrain_equals_the_separate_evaluations(how):
    slopes = [-3.0, 0.0, 2.0]
    cfg = load_config(overrides={"evaluation.duration": 1.5, "objective.slopes": slopes, "objective.aggregate": how})
    genes = np.random.default_rng(4).random((40, cfg.n_genes))
    combined = evaluate(genes, cfg, threads=2)
    single = [evaluate(genes, load_config(overrides={"evaluation.duration": 1.5, "terrain.slope": s}), threads=1)
              for s in slopes]
    fit = np.stack([r.fitness for r in single])
    fell = np.stack([r.fell for r in single])
    expected = {"min": fit.min(0), "mean": fit.mean(0),
                "lexicographic": LEXICOGRAPHIC_WEIGHT * (~fell).sum(0) + fit.mean(0)}[how]
    expected = np.where(np.isfinite(fit).all(0), expected, -np.inf)
    assert np.array_equal(combined.fitness, expected)
    assert np.array_equal(combined.fell, fell.any(0))
    assert np.array_equal(combined.t_end, np.stack([r.t_end for r in single]).min(0))
    assert np.array_equal(combined.hip_y_max, np.stack([r.hip_y_max for r in single]).max(0))


def test_objective_is_off_in_both_presets_and_checks_its_values():
    for preset in ("paper", "original"):
        assert load_config(preset=preset).objective.slopes == ()
    with pytest.raises(ConfigError, match="objective.slopes"):
        load_config(overrides={"objective.slopes": [60.0]})
    with pytest.raises(ConfigError, match="objective.aggregate = 'max' is invalid: allowed: min, mean, lexicographic"):
        load_config(overrides={"objective.aggregate": "max"})
    with pytest.raises(ConfigError, match="--backend local or cuda"):
        evaluate(np.full((1, 25), 0.5), load_config(overrides={"objective.slopes": [1.0]}), backend="ray")


def test_evolution_on_several_slopes(tmp_path):
    cfg = load_config(overrides={"ga.population": 16, "ga.generations": 2, "evaluation.duration": 0.5,
                                 "objective.slopes": [-2.0, 2.0]})
    result = evolve(cfg, seed=1, out_dir=tmp_path / "run")
    # the best genome's stored fitness is its combined score, as a fresh evaluation gives it
    again = evaluate(result.best_genes[None, :], cfg)
    assert again.fitness[0] == result.best_fitness
    assert (tmp_path / "run" / "config.toml").read_text().count("slopes = [") == 1

"""The `robust` preset: the paper's body and physics plus the robust-walking study's objective."""

from __future__ import annotations

import numpy as np
import pytest

from cpgwalk import analyze, evolve, load_config
from cpgwalk.config import config_to_dict


def test_robust_is_the_paper_preset_plus_the_studys_options():
    paper, robust = config_to_dict(load_config(preset="paper")), config_to_dict(load_config(preset="robust"))
    for section in ("body", "ground", "terrain", "cpg", "evaluation", "ga"):
        assert robust[section] == paper[section], section
    assert robust["genome"] == {**paper["genome"], "layout": "tilt"}
    assert robust["start"] == {**paper["start"], "hip_split": 0.4}
    assert robust["objective"] == {**paper["objective"], "slopes": [-4.0, -2.0, 0.0, 2.0, 4.0], "aggregate": "mean",
                                   "survival": True, "min_hip_height": 0.12, "max_tilt": 0.6}


@pytest.mark.slow
def test_a_robust_run_evolves_a_gait_that_walks_several_slopes(tmp_path):
    """Seed 9, 200 x 30 (the preset's budget): picked from the study's survey of seeds 0-9
    (docs/howto/objective.md), where it is the seed whose best walks the most slopes (8 of 11; the
    median seed's walks 1). The slopes are measured with the objective off, as `cpgwalk analyze` does."""
    cfg = load_config(preset="robust")
    result = evolve(cfg, seed=9, out_dir=tmp_path / "run", threads=2)
    gait = analyze(result.best_genes, cfg.without_objective(), stability=False, pushes=False, roughness=False)
    assert not gait.fell
    walked = [row["slope"] for row in gait.slopes if row["walked"]]
    assert len(walked) >= 6, walked
    assert max(abs(gait.theta1_min), abs(gait.theta1_max)) <= 0.6 and gait.hip_height_min >= 0.12
    assert np.isfinite(result.best_fitness)

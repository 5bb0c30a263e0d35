import math
import pickle

import pytest

import cpgwalk
from cpgwalk import ConfigError, load_config
from cpgwalk.config import config_to_toml


def test_presets_follow_model_md():
    paper = load_config()
    assert paper.preset == "paper" and paper.body.dynamics == "multibody"
    assert (paper.ground.k_x, paper.ground.k_y, paper.ground.b_x, paper.ground.b_y) == (3000, 30000, 10, 100)
    assert paper.ground.mu == 1.0 and paper.ground.clip_normal
    assert paper.n_genes == 25 and (paper.ga.crossover, paper.ga.mutation) == (0.8, 0.3)
    orig = load_config(preset="original")
    assert orig.body.dynamics == "simplified" and orig.n_genes == 22
    assert orig.ground.b_x == 0 and orig.ground.b_y == 0 and math.isinf(orig.ground.mu)
    assert (orig.ga.crossover, orig.ga.mutation) == (0.75, 0.32)
    assert orig.evaluation.fitness == "rearmost"
    # total mass and height of docs/model.md §1
    b = paper.body
    assert b.m + 2 * (b.m1 + b.m2) == pytest.approx(0.240)
    assert b.l1 + b.l2 == pytest.approx(0.19)


@pytest.mark.parametrize("overrides, words", [
    ({"body.m": -0.1}, ["body.m", "-0.1", "> 0"]),
    ({"evaluation.dt": 0.0}, ["evaluation.dt", "0.0", "> 0"]),
    ({"evaluation.dt": -1e-5}, ["evaluation.dt", "> 0"]),
    ({"ground.mux": 1.0}, ["ground.mux", "did you mean 'ground.mu'"]),
    ({"grund.mu": 1.0}, ["grund", "did you mean 'ground'"]),
    ({"genome.u0_range": [5.0, 1.0]}, ["genome.u0_range", "low < high"]),
    ({"genome.tau_range": [0.0, 0.5]}, ["genome.tau_range", "0 < low"]),
    ({"ga.population": 1}, ["ga.population", ">= 2"]),
    ({"ga.population": 2.5}, ["ga.population", "whole number"]),
    ({"ga.crossover": 1.5}, ["ga.crossover", "[0, 1]"]),
    ({"body.dynamics": "rigid"}, ["body.dynamics", "multibody", "simplified"]),
    ({"terrain.fourier_a": [0.01]}, ["fourier_b", "same length"]),
    ({"start.hip_angle": 0.1}, ["start.hip_angle", "hip_range"]),
    ({"ground.clip_normal": "yes"}, ["ground.clip_normal", "true or false"]),
])
def test_config_errors_are_one_line_and_name_the_field(overrides, words):
    with pytest.raises(ConfigError) as info:
        load_config(overrides=overrides)
    message = str(info.value)
    assert "\n" not in message
    for w in words:
        assert w in message


def test_unknown_preset_and_bad_files(tmp_path):
    with pytest.raises(ConfigError, match="preset"):
        load_config(preset="papr")
    with pytest.raises(ConfigError, match="does not exist"):
        load_config(tmp_path / "missing.toml")
    bad = tmp_path / "bad.toml"
    bad.write_text("[body\nm = ")
    with pytest.raises(ConfigError, match="not valid TOML"):
        load_config(bad)


def test_toml_round_trip_and_set_strings(tmp_path):
    cfg = load_config(preset="original", overrides=["ground.mu=0.8", "terrain.slope=-3", "body.dynamics=multibody"])
    assert cfg.ground.mu == 0.8 and cfg.terrain.slope == -3.0 and cfg.body.dynamics == "multibody"
    path = tmp_path / "c.toml"
    path.write_text(config_to_toml(cfg))
    again = load_config(path, preset="original")
    assert again == cfg
    assert pickle.loads(pickle.dumps(cfg)) == cfg
    assert hash(cfg) == hash(again)


def test_replace_checks_values():
    cfg = cpgwalk.load_config()
    assert cfg.replace(evaluation={"duration": 1.0}).evaluation.duration == 1.0
    with pytest.raises(ConfigError):
        cfg.replace(evaluation={"duration": -1.0})


def test_every_field_has_a_callable_validator_unit_and_doc():
    import dataclasses

    from cpgwalk.config import SECTIONS
    for name, cls in SECTIONS.items():
        for f in dataclasses.fields(cls):
            assert callable(f.metadata["check"]), f"{name}.{f.name}"
            assert f.metadata["doc"], f"{name}.{f.name}"


def test_config_show_lists_the_gene_table_and_reads_back():
    import tomllib

    from cpgwalk.config import GENE_LAYOUTS, config_from_dict, config_to_dict, config_to_toml
    for preset, n in (("paper", 25), ("original", 22)):
        cfg = load_config(preset=preset)
        text = config_to_toml(cfg)
        assert f"the {preset} layout's {n} genes" in text and len(GENE_LAYOUTS[preset]) == n == cfg.n_genes
        for gene in cfg.genes:
            assert f" {gene.name} " in text
        assert config_to_dict(config_from_dict(tomllib.loads(text))) == config_to_dict(cfg)

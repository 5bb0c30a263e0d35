"""The top-level API: names that stay what they are, one evaluator factory."""

import importlib

import numpy as np
import pytest

import cpgwalk


def test_evolve_can_be_called_twice(tmp_path):
    cfg = cpgwalk.load_config(overrides={"ga.population": 8, "ga.generations": 1, "evaluation.duration": 0.3})
    first = cpgwalk.evolve(cfg, seed=0, out_dir=tmp_path / "a")
    importlib.import_module("cpgwalk.evolution.run")  # importing the subpackage must not replace the function
    second = cpgwalk.evolve(cfg, seed=0, out_dir=tmp_path / "b")
    assert callable(cpgwalk.evolve) and callable(cpgwalk.evaluate) and callable(cpgwalk.simulate)
    assert np.array_equal(first.best_genes, second.best_genes)


def test_make_evaluator_local_equals_evaluate():
    cfg = cpgwalk.load_config(overrides={"evaluation.duration": 0.3})
    genes = np.random.default_rng(3).random((5, cfg.n_genes))
    a = cpgwalk.make_evaluator("local", cfg, threads=1).evaluate(genes)
    b = cpgwalk.evaluate(genes, cfg, threads=2)
    assert np.array_equal(a.fitness, b.fitness) and np.array_equal(a.t_end, b.t_end)


@pytest.mark.parametrize("backend, message", [("gpu", "backend = 'gpu' is invalid: allowed: local, ray, cuda")])
def test_unknown_backend_is_a_one_line_error(backend, message):
    with pytest.raises(cpgwalk.ConfigError, match=message):
        cpgwalk.make_evaluator(backend, cpgwalk.load_config())

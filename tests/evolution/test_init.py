"""`cpgwalk evolve --init`: incremental evolution from given genomes and their mutants."""

from __future__ import annotations

import json

import numpy as np
import pytest
from kernels import kill_and_resume

from cpgwalk import load_config, simulate
from cpgwalk.cli import main
from cpgwalk.evolution.ga import seeded_population
from cpgwalk.evolution.run import evolve, initial_genomes


def test_seeded_population_keeps_the_genomes_and_adds_their_mutants():
    given = np.array([[0.5, 0.2, 1.0], [0.1, 0.9, 0.0]])
    pop = seeded_population(given, 7, 0.02, np.random.default_rng(0))
    assert np.array_equal(pop[:2], given)
    for i in range(2, 7):
        parent = given[(i - 2) % 2]
        assert np.all((pop[i] >= 0) & (pop[i] <= 1))
        nonzero = parent > 0
        assert np.all(np.abs(pop[i][nonzero] / parent[nonzero] - 1) < 0.02 * 6)  # within 6 sigma
        assert np.all(pop[i][~nonzero] == 0)  # x (1 + sigma N): a zero gene stays zero
        assert not np.array_equal(pop[i], parent)
    assert np.array_equal(seeded_population(given, 1, 0.02, np.random.default_rng(0)), given[:1])


@pytest.fixture(scope="module")
def start(tmp_path_factory):
    """A tiny GA run whose best genome the others start from."""
    out = tmp_path_factory.mktemp("init") / "start"
    assert main(["evolve", "--population", "12", "--generations", "2", "--duration", "1", "--out", str(out),
                 "--quiet", "--no-analysis", "--seed", "4"]) == 0
    return out


@pytest.mark.parametrize("optimizer", ["ga", "cmaes", "map-elites", "cma-me"])
def test_a_run_started_from_a_genome_evaluates_it_first(start, tmp_path, optimizer):
    cfg = load_config(overrides={"ga.population": 12, "ga.generations": 2, "evaluation.duration": 1.0,
                                 "ga.optimizer": optimizer, "qd.emitters": 4})
    genes = initial_genomes(start, cfg)
    assert genes.shape == (1, 25)
    own = simulate(genes[0], cfg).fitness
    run = evolve(cfg, seed=1, out_dir=tmp_path / "run", initial=genes)
    with np.load(tmp_path / "run" / "init.npz") as z:
        assert np.array_equal(z["genes"], genes)
    if optimizer in ("ga", "map-elites"):  # the genome itself is in the first population
        assert run.history[0]["best"] >= own
    again = evolve(cfg, seed=1, out_dir=tmp_path / "again", initial=genes)
    assert np.array_equal(again.best_genes, run.best_genes)  # reproducible from the seed and the genomes


def test_init_from_an_archive_export_and_bad_sources(start, tmp_path, capsys):
    folder = tmp_path / "genomes"
    folder.mkdir()
    for i in range(3):
        (folder / f"g{i}.json").write_text((start / "best.json").read_text())
    cfg = load_config()
    assert initial_genomes(folder, cfg).shape == (3, 25)
    assert main(["evolve", "--init", str(tmp_path / "missing"), "--out", str(tmp_path / "x")]) == 2
    assert "--init" in capsys.readouterr().err and not (tmp_path / "x").exists()
    assert main(["evolve", "--init", str(start), "--preset", "robust", "--out", str(tmp_path / "y")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "layout" in err and not (tmp_path / "y").exists()
    assert main(["evolve", "--init", str(start), "--resume", "--out", str(start)]) == 2


@pytest.mark.parametrize("optimizer", ["ga", "cmaes"])
def test_resume_of_a_run_started_from_genomes_equals_uninterrupted(start, tmp_path, optimizer):
    overrides = {"ga.population": 24, "ga.generations": 6, "evaluation.duration": 1.5, "ga.optimizer": optimizer}
    cfg = load_config(overrides=overrides)
    full = evolve(cfg, seed=3, out_dir=tmp_path / "full", initial=initial_genomes(start, cfg))
    run = tmp_path / "killed"
    args = ["--seed", "3", "--init", str(start)]
    for k, v in overrides.items():
        args += ["--set", f"{k}={v}"]
    assert 2 <= kill_and_resume(args, run, 2) < 6
    assert np.array_equal(np.array(json.loads((run / "best.json").read_text())["genes"]), full.best_genes)

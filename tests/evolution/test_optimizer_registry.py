"""The recipes of docs/architecture.md, "How to add ...", followed as a user would: a toy optimizer
(uniform random search) registered and run through evolve, resume and the command line; a toy command
group added to the parser; and the layer contracts (import-linter) as a test."""

import json
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from cpgwalk import evaluate, load_config
from cpgwalk.cli import main
from cpgwalk.errors import ConfigError
from cpgwalk.evaluation.protocol import EvaluationResult
from cpgwalk.evolution.run import evolve
from cpgwalk.spec.optimizers import OPTIMIZERS, OptimizerSpec, register_optimizer


class RandomSearch:
    """Uniform random genomes each generation, from one seeded generator; the best so far kept. Its
    checkpoint: the generator's draws replayed (the generations told so far)."""

    name = "random-search"

    def __init__(self, config, seed):
        self.settings = config.ga
        self.n_genes = config.n_genes
        self.rng = np.random.default_rng(seed)
        self._asked = None
        self.generation = 0
        self.best_genes = np.empty(0)
        self.best_fitness = -np.inf

    @classmethod
    def create(cls, config, seed, initial=None):
        return cls(config, seed)

    @classmethod
    def restore(cls, config, seed, arrays):
        search = cls(config, seed)
        for fitness in arrays["told"]:
            search.tell(EvaluationResult.from_fitness(fitness))
        return search

    def ask(self):
        if self._asked is None:
            self._asked = self.rng.random((self.settings.population, self.n_genes))
        return self._asked.copy()

    def tell(self, result):
        population = self.ask()
        fitness = np.where(np.isfinite(result.fitness), result.fitness, -np.inf)
        self._told = [*getattr(self, "_told", []), np.asarray(result.fitness, dtype=float)]
        i = int(np.argmax(fitness))
        if self.best_genes.size == 0 or fitness[i] > self.best_fitness:
            self.best_genes, self.best_fitness = population[i].copy(), float(fitness[i])
        self._asked = None
        self.generation += 1

    def conditions_changed(self, evaluate):
        self.best_fitness = -np.inf
        return 0

    def stop(self):
        return {"generations": True} if self.generation >= self.settings.generations else {}

    def state_arrays(self):
        told = getattr(self, "_told", [])
        return {"told": np.array(told, dtype=float).reshape(len(told), self.settings.population)}

    def candidates(self, last_evaluated):
        return last_evaluated

    def history_columns(self):
        return {}

    def write_files(self, out: Path) -> None:
        pass


@pytest.fixture
def random_search():
    register_optimizer(OptimizerSpec("random-search", RandomSearch, "uniform random genomes", second_stage=True))
    yield
    OPTIMIZERS.pop("random-search")


TINY = {"ga.optimizer": "random-search", "ga.population": 12, "ga.generations": 3, "evaluation.duration": 0.5}


def test_a_registered_optimizer_runs_resumes_and_is_a_choice_everywhere(random_search, tmp_path, capsys):
    cfg = load_config(overrides=TINY)
    run = evolve(cfg, seed=4, out_dir=tmp_path / "run")
    # its best is the best of the genomes it drew, evaluated independently
    draws = np.random.default_rng(4).random((3, 12, cfg.n_genes))
    scores = np.concatenate([evaluate(d, cfg).fitness for d in draws])
    assert run.best_fitness == scores.max()
    assert np.array_equal(run.best_genes, draws.reshape(-1, cfg.n_genes)[int(np.argmax(scores))])
    # resumed from a checkpoint of its own state, to the uninterrupted result
    shutil.copytree(tmp_path / "run", tmp_path / "cut")
    history = (tmp_path / "cut" / "history.csv").read_text().splitlines()
    (tmp_path / "cut" / "history.csv").write_text("\n".join(history[:2]) + "\n")
    with np.load(tmp_path / "run" / "checkpoint.npz") as z:
        arrays = {k: z[k] for k in z.files}
    arrays["opt_told"] = arrays["opt_told"][:1]
    arrays["history"] = np.array(json.dumps(json.loads(str(arrays["history"]))[:1]))
    with open(tmp_path / "cut" / "checkpoint.npz", "wb") as fh:
        np.savez(fh, **arrays)
    resumed = evolve(None, out_dir=tmp_path / "cut", resume=True)
    assert np.array_equal(resumed.best_genes, run.best_genes) and resumed.best_fitness == run.best_fitness
    # a choice of the configuration, the second stage and the command line
    assert load_config(overrides={"incremental.optimizer": "random-search"}).incremental.optimizer == "random-search"
    args = ["evolve", "--optimizer", "random-search", "--population", "12", "--generations", "1", "--duration", "0.5",
            "--out", str(tmp_path / "cli"), "--quiet", "--no-analysis"]
    assert main(args) == 0
    assert json.loads((tmp_path / "cli" / "best.json").read_text())["optimizer"] == "random-search"


def test_an_unregistered_optimizer_is_a_one_line_error_naming_the_registry():
    with pytest.raises(ConfigError) as err:
        load_config(overrides={"ga.optimizer": "random-search"})
    assert "allowed: ga, cmaes, map-elites, cma-me" in str(err.value) and "\n" not in str(err.value)
    with pytest.raises(ConfigError, match="incremental.optimizer"):
        load_config(overrides={"incremental.optimizer": "map-elites"})  # no second stage from given genomes


def test_a_command_group_added_by_the_recipe(monkeypatch, capsys):
    import argparse
    import importlib
    import types

    from cpgwalk.cli.common import add_config_options, resolve_config
    cli_main = importlib.import_module("cpgwalk.cli.main")  # the module (cpgwalk.cli.main is also the function)

    def cmd_steps(args: argparse.Namespace) -> int:
        cfg = resolve_config(args)
        print(round(cfg.evaluation.duration / cfg.evaluation.dt))
        return 0

    def register(sub) -> None:
        p = sub.add_parser("steps", help="body steps of one evaluation")
        add_config_options(p)
        p.set_defaults(handler=cmd_steps)
    monkeypatch.setattr(cli_main, "GROUPS", (*cli_main.GROUPS, types.SimpleNamespace(register=register)))
    assert main(["steps", "--duration", "2", "--dt", "1e-4"]) == 0
    assert capsys.readouterr().out.strip() == "20000"
    assert main(["steps", "--dt", "0"]) == 2
    assert capsys.readouterr().err.startswith("cpgwalk: error: evaluation.dt")


def test_the_layer_contracts_hold():
    root = Path(__file__).resolve().parents[2]
    res = subprocess.run(["lint-imports"], cwd=root, capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stdout[-3000:]
    assert "broken" in res.stdout and "0 broken" in res.stdout

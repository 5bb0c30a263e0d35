"""[vary]: conditions drawn per generation from the seed, evaluated as separate evaluations would be,
the elite evaluated again when they change, resume exact, bad values one line."""

from __future__ import annotations

import json
import re

import numpy as np
import pytest
from kernels import kill_and_resume

from cpgwalk import load_config
from cpgwalk.cli import main
from cpgwalk.cpg.genome import decode
from cpgwalk.errors import ConfigError
from cpgwalk.evaluation.evaluators import LocalEvaluator, make_evaluator
from cpgwalk.evaluation.protocol import EvaluationResult
from cpgwalk.evaluation.simulate import evaluate_params
from cpgwalk.evaluation.vary import VaryingEvaluator, conditions_change, draw_conditions, widen_fraction
from cpgwalk.evolution.run import evolve, read_history

VARY = {"vary.conditions": 3, "vary.slope": [-4.0, 2.0], "vary.hold": [0.1, 0.3], "vary.mu": [0.8, 1.2],
        "vary.mass_scale": [0.9, 1.1], "vary.push_impulse": [-0.02, 0.02], "vary.push_time": [1.0, 1.5],
        "evaluation.duration": 2.0}


def test_conditions_are_a_function_of_seed_and_generation_block():
    cfg = load_config(overrides={**VARY, "vary.every": 2})
    a = draw_conditions(cfg, 5, 4)
    assert a == draw_conditions(cfg, 5, 4) == draw_conditions(cfg, 5, 5)  # same block of 2 generations
    assert a != draw_conditions(cfg, 5, 6) and a != draw_conditions(cfg, 6, 4)
    assert len(a) == 3
    for c in a:
        assert set(c) == {"slope", "hold", "mu", "mass_scale", "push_impulse", "push_time"}
        assert -4 <= c["slope"] <= 2 and 0.1 <= c["hold"] <= 0.3 and 0.8 <= c["mu"] <= 1.2
    # varying one more quantity leaves the others' draws as they were
    more = draw_conditions(load_config(overrides={**VARY, "vary.every": 2, "vary.theta1": [-0.1, 0.1]}), 5, 4)
    assert [{k: v for k, v in c.items() if k != "theta1"} for c in more] == a
    assert not conditions_change(cfg, 0) and not conditions_change(cfg, 3) and conditions_change(cfg, 4)


def test_widening_starts_at_the_configured_value_and_reaches_the_ends():
    cfg = load_config(overrides={**VARY, "vary.conditions": 200, "vary.widen_generations": 10,
                                 "vary.widen_from": 0.1, "vary.rough": [0.0, 0.01]})
    assert widen_fraction(cfg, 0) == 0.1 and widen_fraction(cfg, 5) == pytest.approx(0.55)
    assert widen_fraction(cfg, 10) == widen_fraction(cfg, 30) == 1.0
    first = draw_conditions(cfg, 0, 0)
    # slope widens from terrain.slope = 0 towards -4 and +2; hold from 0.2; roughness from 0
    assert all(-0.4 <= c["slope"] <= 0.2 and 0.19 <= c["hold"] <= 0.21 and c["rough"] <= 0.001 for c in first)
    last = draw_conditions(cfg, 0, 10)
    assert min(c["slope"] for c in last) < -3.5 and max(c["slope"] for c in last) > 1.5
    for c in last:  # the rough ground's harmonics' amplitudes sum to the drawn roughness
        assert sum(abs(x) for x in c["fourier_a"] + c["fourier_b"]) == pytest.approx(c["rough"])


def test_a_varied_evaluation_equals_separate_evaluations_under_the_drawn_conditions():
    cfg = load_config(overrides={**VARY, "vary.aggregate": "mean"})
    genes = np.random.default_rng(2).random((16, cfg.n_genes))
    ev = make_evaluator("local", cfg)
    assert isinstance(ev, VaryingEvaluator)
    ev.at(7, 3)
    got = ev.evaluate(genes)
    drawn = draw_conditions(cfg, 7, 3)
    fitness, fell = [], []
    for c in drawn:  # each condition set written out by hand as plain overrides (the hold in whole steps, as counted)
        plain = load_config(overrides={"evaluation.duration": 2.0, "terrain.slope": c["slope"],
                                       "start.hold": round(c["hold"] / 1e-5) * 1e-5, "ground.mu": c["mu"],
                                       "body.m": 0.1 * c["mass_scale"], "body.m1": 0.01 * c["mass_scale"],
                                       "body.m2": 0.06 * c["mass_scale"], "objective.push_impulse": c["push_impulse"],
                                       "objective.push_time": c["push_time"]})
        r = evaluate_params(decode(genes, plain), plain)
        fitness.append(r.fitness)
        fell.append(r.fell)
    assert np.array_equal(got.fitness, np.mean(fitness, axis=0))
    assert np.array_equal(got.fell, np.any(fell, axis=0))
    for how, expect in (("min", np.min(fitness, axis=0)), ("quantile", np.sort(fitness, axis=0)[1])):
        ev = make_evaluator("local", load_config(overrides={**VARY, "vary.aggregate": how, "vary.quantile": 0.6}))
        ev.at(7, 3)
        assert np.array_equal(ev.evaluate(genes).fitness, expect)


def test_vary_off_is_the_plain_evaluator():
    for preset in ("paper", "original"):
        ev = make_evaluator("local", load_config(preset=preset))
        assert not isinstance(ev, VaryingEvaluator)
    assert isinstance(make_evaluator("local", load_config()), LocalEvaluator)
    assert isinstance(make_evaluator("local", load_config(preset="robust")), VaryingEvaluator)  # round two's


def test_the_elite_is_evaluated_again_when_the_conditions_change(tmp_path):
    cfg = load_config(overrides={**VARY, "ga.population": 12, "ga.generations": 5, "vary.every": 2,
                                 "evaluation.duration": 1.0, "vary.push_time": [0.5, 0.8]})
    run = evolve(cfg, seed=1, out_dir=tmp_path / "run")
    for row in run.history:
        g = int(row["generation"])
        if conditions_change(cfg, g):  # the best so far is the best under the new conditions
            assert row["best_so_far"] == row["best"]
        assert row["evaluations"] == 12 * (g + 1)
    again = evolve(cfg, seed=1, out_dir=tmp_path / "again")
    assert np.array_equal(again.best_genes, run.best_genes)


def test_an_archive_is_rebuilt_under_new_conditions():
    from cpgwalk.core.step import DESCRIPTORS
    from cpgwalk.evolution.qd import QualityDiversity
    cfg = load_config(overrides={"ga.population": 20, "ga.optimizer": "map-elites", "qd.emitters": 4,
                                 "vary.conditions": 1, "vary.slope": [-1.0, 1.0]})
    qd = QualityDiversity(cfg, 0)
    pop = qd.ask()
    rng = np.random.default_rng(1)
    desc = np.column_stack([rng.random((20, 2)), rng.random(20) * 0.9, rng.integers(0, 50, 20), rng.random((20, 2))])
    qd.tell(EvaluationResult.from_fitness(rng.random(20), desc))
    before = qd.elites()
    assert len(before.genes) > 1 and set(map(bytes, before.genes)) <= set(map(bytes, pop))
    new_fitness = np.arange(len(before.genes), dtype=float) - 1.0
    new_fitness[0] = -np.inf  # diverged under the new conditions: dropped
    spent = qd.conditions_changed(lambda genes: EvaluationResult.from_fitness(new_fitness, before.all_descriptors))
    assert spent == len(before.genes)
    after = qd.elites()
    assert len(after.genes) == len(before.genes) - 1
    assert np.array_equal(np.sort(after.fitness), np.sort(new_fitness[1:]))
    assert qd.best_fitness == new_fitness.max() and np.array_equal(qd.best_genes, before.genes[-1])
    assert len(DESCRIPTORS) == before.all_descriptors.shape[1]


@pytest.mark.parametrize("optimizer", ["ga", "cmaes", "map-elites"])
def test_resume_after_kill_with_vary_equals_uninterrupted(tmp_path, optimizer):
    overrides = {"ga.population": 16, "ga.generations": 6, "evaluation.duration": 1.0, "ga.optimizer": optimizer,
                 "qd.emitters": 4,
                 "vary.conditions": 2, "vary.slope": [-3.0, 3.0], "vary.hold": [0.1, 0.3], "vary.every": 2,
                 "vary.widen_generations": 4}
    full = evolve(load_config(overrides=overrides), seed=3, out_dir=tmp_path / "full")
    run = tmp_path / "killed"
    args = ["--seed", "3"]
    for k, v in overrides.items():
        args += ["--set", f"{k}={json.dumps(v) if isinstance(v, list) else v}"]
    assert 3 <= kill_and_resume(args, run, 3) < 6
    assert np.array_equal(np.array(json.loads((run / "best.json").read_text())["genes"]), full.best_genes)
    assert [r["best"] for r in read_history(run)] == [r["best"] for r in full.history]
    if optimizer == "map-elites":  # the archive, rebuilt at generations 2 and 4, is the same
        with np.load(run / "archive.npz") as a, np.load(tmp_path / "full" / "archive.npz") as b:
            assert np.array_equal(a["genes"], b["genes"]) and np.array_equal(a["fitness"], b["fitness"])
        evaluations = [r["evaluations"] for r in full.history]
        assert evaluations[2] - evaluations[1] > 16  # the elites evaluated again


@pytest.mark.parametrize("overrides, names", [
    ({"vary.conditions": 2}, "no range"),
    ({"vary.conditions": -1}, "vary.conditions"),
    ({"vary.slope": [1.0, 2.0]}, "vary.conditions = 0"),
    ({"vary.conditions": 2, "vary.slope": [2.0, 1.0]}, "low <= high"),
    ({"vary.conditions": 2, "vary.slope": [0.0, 50.0]}, "degrees"),
    ({"vary.conditions": 2, "vary.slope": [1.0]}, "[low, high]"),
    ({"vary.conditions": 2, "vary.mu": [-1.0, 1.0]}, "vary.mu"),
    ({"vary.conditions": 2, "vary.mass_scale": [0.0, 1.0]}, "vary.mass_scale"),
    ({"vary.conditions": 2, "vary.hold": [0.1, 0.5], "vary.push_impulse": [0.0, 0.1],
      "vary.push_time": [0.3, 1.0]}, "longest hold"),
    ({"vary.conditions": 2, "vary.hip_split": [0.0, 4.0]}, "hip_range"),
    ({"vary.conditions": 2, "vary.slope": [-1.0, 1.0], "objective.slopes": [0.0, 1.0]}, "objective.slopes"),
    ({"vary.conditions": 2, "vary.slope": [-1.0, 1.0], "vary.aggregate": "max"}, "allowed"),
    ({"vary.conditions": 2, "vary.slope": [-1.0, 1.0], "vary.every": 0}, "vary.every"),
])
def test_bad_vary_values_are_one_line_errors(overrides, names, tmp_path, capsys):
    with pytest.raises(ConfigError) as err:
        load_config(overrides=overrides)
    assert names in str(err.value) and "\n" not in str(err.value)
    args = ["evolve", "--out", str(tmp_path / "run")]
    for k, v in overrides.items():
        args += ["--set", f"{k}={json.dumps(v)}"]
    assert main(args) == 2
    assert names in capsys.readouterr().err and not (tmp_path / "run").exists()


def test_validate_picks_the_genome_that_survives_most_of_the_battery(tmp_path):
    from cpgwalk import evaluate
    over = {"ga.population": 16, "ga.generations": 3, "evaluation.duration": 1.0, "vary.conditions": 2,
            "vary.slope": [-2.0, 2.0], "vary.hold": [0.1, 0.3], "select.battery": "bounds"}
    cfg = load_config(overrides=over)
    run = evolve(cfg, seed=4, out_dir=tmp_path / "run")
    doc = json.loads((tmp_path / "run" / "best.json").read_text())
    assert doc["validated"]["of"] == 5 and np.array_equal(doc["genes"], run.best_genes)
    with np.load(tmp_path / "run" / "checkpoint.npz") as z:
        candidates = z["evaluated_population"]
    plain = {"evaluation.duration": 1.0}
    battery = [plain, {**plain, "terrain.slope": -2.0}, {**plain, "terrain.slope": 2.0},
               {**plain, "start.hold": 0.1}, {**plain, "start.hold": 0.3}]
    results = [evaluate(candidates, load_config(overrides=b)) for b in battery]
    survived = sum(~r.fell for r in results)
    mean = np.mean([r.fitness for r in results], axis=0)
    best = max(range(len(candidates)), key=lambda i: (survived[i], mean[i]))
    assert doc["validated"]["survived"] == survived[best]
    assert doc["validated"]["mean_fitness"] == pytest.approx(mean[best], abs=1e-12)


def test_the_target_battery_is_the_targets_slopes_pushes_and_start_ends():
    from cpgwalk.evolution.select import validation_conditions
    cfg = load_config(preset="robust", overrides={"select.battery": "target", "terrain.slope": 0.0})
    battery = validation_conditions(cfg)
    # written out by hand from the target: flat, then -5..+5 deg but 0, pushes of 0.05 N s either way at
    # 2.0, 2.05, 2.1, 2.15 s (objective.push_time 2 s), the start's hold and height at either end
    expected = ([{}] + [{"slope": float(d)} for d in (-5, -4, -3, -2, -1, 1, 2, 3, 4, 5)]
                + [{"push_impulse": 0.05, "push_time": t} for t in (2.0, 2.05, 2.1, 2.15)]
                + [{"push_impulse": -0.05, "push_time": t} for t in (2.0, 2.05, 2.1, 2.15)]
                + [{"hold": 0.1}, {"hold": 0.4}, {"hip_height": 0.2}, {"hip_height": 0.215}])
    assert len(battery) == 23
    for got, want in zip(battery, expected, strict=True):
        assert got.keys() == want.keys() and all(got[k] == pytest.approx(want[k], abs=1e-12) for k in want)
    no_push = load_config(preset="robust", overrides={"select.battery": "target", "select.push": 0.0})
    assert len(validation_conditions(no_push)) == 15


def test_the_target_battery_counts_the_conditions_walked(tmp_path):
    """vary.battery = target picks the genome that walks (no fall, >= 0.5 m) the most of the battery:
    the stored network of `original` among five random genomes, against each condition evaluated here
    on its own configuration, written out by hand."""
    from cpgwalk import evaluate
    from cpgwalk.cpg import networks
    from cpgwalk.cpg.genome import encode_network
    from cpgwalk.evaluation.evaluators import make_evaluator
    from cpgwalk.evolution.select import validated_choice
    plain = {"evaluation.duration": 5.0, "objective.push_time": 1.0}
    cfg = load_config(preset="original", overrides={**plain, "vary.conditions": 2, "vary.slope": [-2.0, 2.0],
                                                    "select.battery": "target",
                                                    "select.push": 0.02})
    rng = np.random.default_rng(3)
    genes = np.vstack([rng.random((2, cfg.n_genes)), encode_network(networks.original_best(), cfg)[None, :],
                       rng.random((3, cfg.n_genes))])
    index, record = validated_choice(genes, cfg, lambda c: make_evaluator("local", c))
    battery = ([plain] + [{**plain, "terrain.slope": s} for s in (-2.0, -1.0, 1.0, 2.0)]
               + [{**plain, "objective.push_impulse": j, "objective.push_time": t}
                  for j in (0.02, -0.02) for t in (1.0, 1.05, 1.1, 1.15)])
    results = [evaluate(genes, load_config(preset="original", overrides=b)) for b in battery]
    walked = sum((~r.fell) & (r.fitness >= 0.5) for r in results)
    mean = np.mean([r.fitness for r in results], axis=0)
    best = max(range(len(genes)), key=lambda i: (walked[i], mean[i]))
    assert record["of"] == 13 and record["battery"] == "target"
    assert index == best == 2 and record["survived"] == walked[2] >= 5
    assert record["mean_fitness"] == pytest.approx(mean[2], abs=1e-12)


def test_a_removed_option_reads_where_it_ran_as_today_and_is_refused_elsewhere(tmp_path):
    """vary.battery_draws and incremental.neutral_slope (removed by docs/architecture.md's rule): a stored
    config.toml that has them at the value that ran as today's configuration reads as it ran; another value is
    one line naming the commit that had it."""
    old = tmp_path / "config.toml"
    old.write_text("[vary]\nbattery_draws = 0\n[incremental]\nneutral_slope = false\n")
    assert load_config(old) == load_config()
    for over, key in (({"vary.battery_draws": 16}, "vary.battery_draws = 16"),
                      ({"incremental.neutral_slope": True}, "incremental.neutral_slope = True")):
        with pytest.raises(ConfigError, match=re.escape(key) + ".*no longer an option.*commit b431b6e"):
            load_config(overrides=over)


def test_a_stored_config_with_vary_s_old_choice_keys_reads_as_select_with_a_note(tmp_path, capsys):
    """Before [select], [vary] held the choice of best.json: a stored config.toml with those keys reads as the
    [select] values they meant (validate = false: none; true: the battery named, else bounds), one note line."""
    old = tmp_path / "config.toml"
    old.write_text('[vary]\nconditions = 2\nslope = [-1.0, 1.0]\nvalidate = true\nbattery = "target"\n'
                   'validate_from = "population"\nbattery_gate = true\nbattery_push = 0.03\n')
    cfg = load_config(old)
    assert (cfg.select.battery, cfg.select.candidates, cfg.select.gate, cfg.select.push) == (
        "target", "population", True, 0.03)
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "vary.validate" in err and "[select]" in err
    old.write_text("[vary]\nconditions = 2\nslope = [-1.0, 1.0]\nvalidate = false\nbattery = \"bounds\"\n")
    assert load_config(old).select.battery == "none"
    old.write_text("[vary]\nconditions = 2\nslope = [-1.0, 1.0]\nvalidate = true\n")
    assert load_config(old).select.battery == "bounds"


@pytest.mark.parametrize(("over", "names"), [
    ({"select.battery": "target"}, "select.battery = 'target' is invalid with vary.conditions = 0"),
    ({"select.battery": "all"}, "select.battery"),
    ({"select.push": -0.01}, "select.push"),
])
def test_bad_battery_settings_are_one_line_errors(over, names):
    with pytest.raises(ConfigError, match=re.escape(names)):
        load_config(overrides=over)


def test_a_battery_whose_pushes_miss_the_evaluation_is_refused_before_the_run_starts(tmp_path, capsys):
    from cpgwalk import evolve
    over = {"vary.conditions": 2, "vary.slope": [-1.0, 1.0], "select.battery": "target",
            "ga.population": 8, "ga.generations": 1}
    # a configuration that validates on the target's battery, simulated for a shorter time, is valid
    short = load_config(overrides={**over, "evaluation.duration": 1.0})
    for bad, message in ((short, "before evaluation.duration (1.0 s)"),
                         (load_config(overrides={**over, "objective.push_time": 9.9}), "land at 9.9-10.05 s")):
        with pytest.raises(ConfigError, match=re.escape(message)) as info:
            evolve(bad, seed=0, out_dir=tmp_path / "run")
        assert "\n" not in str(info.value) and "objective.push_time" in str(info.value)
        assert not (tmp_path / "run").exists()
    # the command line refuses it before its display starts (one line, exit status 2, nothing written)
    from cpgwalk.cli.main import main
    assert main(["evolve", "--preset", "robust", "--duration", "2", "--out", str(tmp_path / "run")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "before evaluation.duration (2.0 s)" in err and not (tmp_path / "run").exists()
    # no pushes in the battery: nothing to land
    evolve(short.replace(select={"push": 0.0}), seed=0, out_dir=tmp_path / "run")
    assert (tmp_path / "run" / "best.json").exists()


def test_the_gait_gate_ranks_the_walkers_that_pass_it_first():
    """vary.battery_gate: the genomes that pass the gate under the configured conditions (each part
    computed here from an independent evaluation's descriptors) come first, then the battery's count.
    The robust study's seed-0 best (tests/data) among perturbed copies of it and random genomes, at
    the robust preset's search step: some pass the gate, some do not."""
    from pathlib import Path

    from cpgwalk import evaluate
    from cpgwalk.cpg.genome import load_genome
    from cpgwalk.evaluation.evaluators import make_evaluator
    from cpgwalk.evolution.select import GATE, validated_choice
    from cpgwalk.spec.descriptors import DESCRIPTORS
    over = {"select.battery": "target"}
    cfg = load_config(preset="robust", overrides={**over, "select.gate": True})
    best = load_genome(Path(__file__).parent.parent / "data" / "robust-study-seed0-best.json", cfg)
    rng = np.random.default_rng(5)
    genes = np.vstack([rng.random((3, cfg.n_genes)), np.clip(best + rng.normal(0, 0.05, (4, cfg.n_genes)), 0, 1),
                       best[None, :]])
    flat = evaluate(genes, cfg.without_vary())
    d = {n: flat.descriptors[:, DESCRIPTORS.index(n)] for n in DESCRIPTORS}
    passed = np.array([bool(not flat.fell[i] and flat.fitness[i] >= 1.0 and d["touchdowns"][i] >= 10
                            and d["tilt_max"][i] <= 0.6 and d["hip_height"][i] >= 0.12 and d["slip_per_m"][i] <= 0.2)
                       for i in range(len(genes))])
    assert GATE == {"distance": 1.0, "touchdowns": 10, "tilt_max": 0.6, "hip_height": 0.12, "slip_per_m": 0.2}
    assert 0 < passed.sum() < len(genes)  # the test means something: both kinds are there
    sizes = []

    def counting(c):  # the local evaluator, noting how many genomes each battery condition is run on
        inner = make_evaluator("local", c)
        evaluate_inner = inner.evaluate
        inner.evaluate = lambda g, *a, **k: (sizes.append(len(g)), evaluate_inner(g, *a, **k))[1]
        return inner
    index, record = validated_choice(genes, cfg, counting)
    assert record["gate"] == {"passed": True, "candidates_passed": int(passed.sum())} and passed[index]
    # the configured conditions on every genome, the rest of the battery on those that passed alone
    assert sizes == [len(genes)] + [int(passed.sum())] * (record["of"] - 1)
    # among those that pass, the battery's count decides, as without the gate among them alone
    among, alone = validated_choice(genes[passed], load_config(preset="robust", overrides=over),
                                    lambda c: make_evaluator("local", c))
    assert np.array_equal(genes[index], genes[passed][among])
    assert (record["survived"], record["mean_fitness"]) == (alone["survived"], alone["mean_fitness"])
    # none passes: the count decides among them all, as without the gate
    failing = genes[~passed]
    index, record = validated_choice(failing, cfg, lambda c: make_evaluator("local", c))
    assert record["gate"] == {"passed": False, "candidates_passed": 0}
    among, alone = validated_choice(failing, load_config(preset="robust", overrides=over),
                                    lambda c: make_evaluator("local", c))
    assert index == among and record["survived"] == alone["survived"]
    with pytest.raises(ConfigError, match="select.gate"):
        load_config(overrides={"select.gate": True})

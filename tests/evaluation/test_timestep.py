"""The time step as a chosen quantity (docs/model.md, "The time step"): the kernels agree at every
studied step, the model's per-step parts are rates, a search at a coarse step is judged at the fine
one (best.json's fine_dt record, the analysis), [vary] draws the step, and bad steps are refused."""

import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from cpgwalk import evaluate, load_config, networks, simulate
from cpgwalk.analysis.analyze import analyze
from cpgwalk.cli import main
from cpgwalk.core.lanes import LANES
from cpgwalk.errors import ConfigError
from cpgwalk.evaluation.judge import fine_config, plain_config, same_outcome
from cpgwalk.evaluation.simulate import continue_from, start_state
from cpgwalk.evolution.run import evolve, read_history

STEPS = (2e-5, 5e-5, 1e-4, 2e-4, 5e-4)
COARSE = {"evaluation.dt": 1e-4}


def _same(a, b):
    return a == b or (np.isnan(a) and np.isnan(b))


@pytest.mark.parametrize("dt", STEPS)
@pytest.mark.parametrize("preset", ["paper", "original", "robust"])
def test_lanes_equal_scalar_at_every_studied_step(preset, dt):
    cfg = load_config(preset=preset, overrides={"evaluation.duration": 1.0, "cpg.warmup": 0.05, "start.hold": 0.05,
                                                "evaluation.dt": dt, "objective.survival": False}).without_vary()
    # (survival scaling is the evaluator's, not the kernels': off, the posture limits of robust stay on)
    genes = np.random.default_rng(3).random((LANES + 7, cfg.n_genes))
    batch = evaluate(genes, cfg, threads=2)
    assert 0 < batch.fell.sum() < len(genes)
    for i in range(len(genes)):
        one = simulate(genes[i], cfg)
        assert _same(one.fitness, batch.fitness[i]) and one.fell == batch.fell[i] and one.t_end == batch.t_end[i], i
        assert np.array_equal(list(one.descriptors.values()), batch.descriptors[i], equal_nan=True), i


def _diverges_in_one_step(spin: float, dt: float) -> bool:
    """Whether the body, placed (no hold) and given angular momentum `spin` times its starting inertia-ish
    scale, is a diverged state after one step of dt."""
    cfg = load_config(overrides={"evaluation.dt": dt, "evaluation.fine_dt": min(dt, 1e-5), "cpg.warmup": 0.0,
                                 "start.hold": 0.0, "evaluation.duration": 2 * dt, "body.link1_inertia": 1e-3})
    state = start_state(networks.original_best(), cfg)
    from cpgwalk.core.layout import BODY_FIELDS, S_BODY
    values = state.values.copy()
    values[S_BODY + BODY_FIELDS.index("ang")] = spin
    state = type(state)(values, state.dt)
    r, after, _ = continue_from(networks.original_best(), cfg.replace(evaluation={"duration": dt}), state)
    return bool(r.fell and np.isnan(after.theta1))


def test_the_divergence_test_is_a_rate_the_same_at_every_step():
    # the angular momentum (kg m^2/s) at which one step diverges, found by bisection at two steps ten times
    # apart: a per-step threshold (pi/4 a step) would put them ten times apart too
    def threshold(dt: float) -> float:
        lo, hi = 0.0, 100.0
        assert not _diverges_in_one_step(lo, dt) and _diverges_in_one_step(hi, dt)
        for _ in range(40):
            mid = 0.5 * (lo + hi)
            lo, hi = (lo, mid) if _diverges_in_one_step(mid, dt) else (mid, hi)
        return hi
    fine, coarse = threshold(1e-5), threshold(1e-4)
    assert coarse == pytest.approx(fine, rel=1e-6)
    # and it is MAX_SPIN: L / I_C at the threshold, with I_C of the placed body from the rigid-body formula
    # (eq. 2.7: Link 1's inertia plus the four rods about C) computed here by hand
    from cpgwalk.core.step import MAX_SPIN
    b = load_config().body
    mass = b.m + 2 * (b.m1 + b.m2)
    # legs straight down: the point masses' heights below the hip, and C's
    ys = [(b.m, 0.0), (b.m1, -b.l1 / 2), (b.m1, -b.l1 / 2), (b.m2, -b.l1 - b.l2 / 2), (b.m2, -b.l1 - b.l2 / 2)]
    yc = sum(m * y for m, y in ys) / mass
    inertia = 1e-3 + sum(m * (y - yc) ** 2 for m, y in ys) + 2 * (b.m1 * b.l1 ** 2 + b.m2 * b.l2 ** 2) / 12
    assert fine / inertia == pytest.approx(MAX_SPIN, rel=0.02)


def test_the_fine_record_equals_an_independent_simulation(tmp_path):
    cfg = load_config(overrides={**COARSE, "ga.population": 16, "ga.generations": 3, "evaluation.duration": 2.0})
    run = evolve(cfg, seed=2, out_dir=tmp_path / "run")
    best = json.loads((tmp_path / "run" / "best.json").read_text())
    record = best["fine_dt"]
    genes = np.array(best["genes"])
    assert np.array_equal(genes, run.best_genes)
    fine = load_config(overrides={"evaluation.duration": 2.0})  # the same run configuration at 1e-5 s
    independent = simulate(genes, fine)
    assert record["dt"] == 1e-5 and record["search_dt"] == 1e-4
    assert record["fitness"] == independent.fitness and record["fell"] == independent.fell
    assert record["distance"] == independent.fitness  # the paper's fitness is the hip's displacement
    coarse = simulate(genes, cfg)
    assert record["search_fitness"] == coarse.fitness == best["fitness"]
    assert record["same_as_search"] == same_outcome(coarse.fell, coarse.fitness, independent.fell, independent.fitness)


def test_a_run_at_the_fine_step_has_no_fine_record(tmp_path):
    evolve(load_config(overrides={"ga.population": 8, "ga.generations": 1, "evaluation.duration": 0.3}), seed=0,
           out_dir=tmp_path / "run")
    assert "fine_dt" not in json.loads((tmp_path / "run" / "best.json").read_text())


def test_a_quality_diversity_run_chooses_its_best_at_the_fine_step(tmp_path):
    cfg = load_config(overrides={**COARSE, "ga.optimizer": "map-elites", "ga.population": 20, "ga.generations": 3,
                                 "evaluation.duration": 1.5, "qd.emitters": 2})
    evolve(cfg, seed=1, out_dir=tmp_path / "qd")
    best = json.loads((tmp_path / "qd" / "best.json").read_text())
    with np.load(tmp_path / "qd" / "archive.npz") as z:
        genes, fitness = z["genes"], z["fitness"]
    at_fine = evaluate(genes, fine_config(cfg))  # every elite at 1e-5 s, independently
    index = int(np.argmax(at_fine.fitness))
    assert np.array_equal(best["genes"], genes[index]) and best["fitness"] == fitness[index]
    assert best["fine_dt"]["fitness"] == at_fine.fitness[index] and best["fine_choice"]["candidates"] == len(genes)


def test_the_validation_battery_runs_at_the_fine_step(tmp_path):
    over = {**COARSE, "ga.population": 16, "ga.generations": 2, "evaluation.duration": 1.0, "vary.conditions": 2,
            "vary.slope": [-2.0, 2.0], "select.battery": "bounds"}
    run = evolve(load_config(overrides=over), seed=4, out_dir=tmp_path / "run")
    doc = json.loads((tmp_path / "run" / "best.json").read_text())
    with np.load(tmp_path / "run" / "checkpoint.npz") as z:
        candidates = np.unique(np.vstack([run.best_genes[None, :], z["evaluated_population"]]), axis=0)
    battery = [{}, {"terrain.slope": -2.0}, {"terrain.slope": 2.0}]
    results = [evaluate(candidates, load_config(overrides={"evaluation.duration": 1.0, **b})) for b in battery]
    survived = sum(~r.fell for r in results)
    mean = np.mean([r.fitness for r in results], axis=0)
    best = max(range(len(candidates)), key=lambda i: (survived[i], mean[i]))
    assert np.array_equal(doc["genes"], candidates[best]) and doc["validated"]["survived"] == survived[best]
    assert doc["fine_dt"]["dt"] == 1e-5


def _step_dependent_genome():
    """A genome of the paper's layout whose outcome on 3 s of flat ground differs clearly between 2e-4 s and
    1e-5 s (a fall at one step only, or 5 cm more or less): the first of a seeded sample (found by looking,
    both steps simulated here)."""
    coarse = load_config(overrides={"evaluation.duration": 3.0, "evaluation.dt": 2e-4})
    genes = np.random.default_rng(0).random((400, coarse.n_genes))
    a, b = evaluate(genes, coarse), evaluate(genes, fine_config(coarse))
    differ = np.flatnonzero((a.fell != b.fell) | (np.abs(a.fitness - b.fitness) > 0.05))
    assert differ.size, "no step-dependent genome in the sample"
    return genes[differ[0]], coarse


def test_the_analysis_measures_at_the_fine_step_and_flags_a_step_dependent_gait(capsys):
    genes, coarse = _step_dependent_genome()
    result = analyze(genes, coarse, slopes=None, stability=False, pushes=False, roughness=False)
    fine = simulate(genes, fine_config(coarse), record_every=10)
    assert result.dt == 1e-5 and result.search_dt == 2e-4
    assert result.fell == fine.fell and result.distance == pytest.approx(fine.distance, abs=1e-12)
    assert result.same_at_search_dt is False and result.search_fell == simulate(genes, coarse).fell
    assert any("DEPENDS ON THE TIME STEP" in line for line in result.lines())
    # the same gait analysed at the step it runs at has no such line
    plain = analyze(genes, fine_config(coarse), slopes=None, stability=False, pushes=False, roughness=False)
    assert plain.search_dt is None and not any("DEPENDS" in line for line in plain.lines())


def test_the_analysis_record_interval_is_time_not_steps():
    cfg = load_config(overrides={"evaluation.duration": 1.0, "evaluation.dt": 1e-4, "evaluation.fine_dt": 1e-4})
    r = analyze(networks.original_best(), cfg, slopes=None, stability=False, pushes=False, roughness=False)
    fine = analyze(networks.original_best(), load_config(overrides={"evaluation.duration": 1.0}), slopes=None,
                   stability=False, pushes=False, roughness=False)
    assert r.dt == 1e-4 and fine.dt == 1e-5
    assert r.distance == pytest.approx(fine.distance, abs=0.02)  # both from records 1e-4 s apart


@pytest.mark.parametrize("optimizer", ["ga", "map-elites"])
def test_resume_after_kill_at_a_coarse_step_equals_uninterrupted(tmp_path, optimizer):
    overrides = {**COARSE, "ga.population": 20, "ga.generations": 6, "evaluation.duration": 4.0,
                 "ga.optimizer": optimizer, "qd.emitters": 2}
    full = evolve(load_config(overrides=overrides), seed=3, out_dir=tmp_path / "full")
    run = tmp_path / "killed"
    args = [sys.executable, "-m", "cpgwalk", "evolve", "--quiet", "--no-analysis", "--seed", "3", "--out", str(run)]
    for k, v in overrides.items():
        args += ["--set", f"{k}={json.dumps(v)}"]
    proc = subprocess.Popen(args, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    deadline = time.time() + 120
    while time.time() < deadline:
        if (run / "history.csv").exists() and len((run / "history.csv").read_text().splitlines()) >= 3:
            break
        time.sleep(0.005)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    assert 2 <= len(read_history(run)) < 6
    resumed = subprocess.run([sys.executable, "-m", "cpgwalk", "evolve", "--quiet", "--no-analysis", "--resume",
                              "--out", str(run)], capture_output=True, text=True, timeout=300)
    assert resumed.returncode == 0, resumed.stderr
    strip = [{k: v for k, v in r.items() if k != "wall_seconds"} for r in read_history(run)]
    assert json.dumps(strip) == json.dumps([{k: float(v) for k, v in r.items() if k != "wall_seconds"}
                                            for r in full.history])
    assert json.loads((run / "best.json").read_text()) == json.loads((tmp_path / "full" / "best.json").read_text())


def test_vary_draws_the_step_and_evaluates_at_it():
    from cpgwalk.evaluation.evaluators import LocalEvaluator
    from cpgwalk.evaluation.vary import VaryingEvaluator, condition_config, draw_conditions
    cfg = load_config(overrides={"evaluation.duration": 1.0, "evaluation.dt": 5e-5, "vary.conditions": 3,
                                 "vary.dt": [1e-5, 1e-4], "vary.slope": [-1.0, 1.0]})
    sets = draw_conditions(cfg, 7, 0)
    assert all(1e-5 <= c["dt"] <= 1e-4 for c in sets) and len({c["dt"] for c in sets}) == 3
    assert sets == draw_conditions(cfg, 7, 0) and sets != draw_conditions(cfg, 8, 0)
    # the other quantities draw what they drew before vary.dt existed
    without = cfg.replace(vary={"dt": []})
    assert [{k: v for k, v in c.items() if k != "dt"} for c in sets] == draw_conditions(without, 7, 0)
    genes = np.random.default_rng(1).random((12, cfg.n_genes))
    varying = VaryingEvaluator(cfg, lambda c: LocalEvaluator(c))
    varying.at(7, 0)
    combined = varying.evaluate(genes)
    each = [evaluate(genes, condition_config(cfg, c)) for c in sets]  # each at its own step, warm-up included
    assert np.array_equal(combined.fitness, np.mean([r.fitness for r in each], axis=0))


@pytest.mark.parametrize("overrides, words", [
    ({"evaluation.fine_dt": 0.0}, "evaluation.fine_dt"),
    ({"evaluation.fine_dt": -1e-5}, "evaluation.fine_dt"),
    ({"evaluation.fine_dt": 2e-5}, "must be <= evaluation.dt"),
    ({"evaluation.dt": 3e-5}, "whole number of evaluation.dt"),
    ({"evaluation.dt": 1e-4, "evaluation.duration": 1.00005}, "evaluation.duration"),
    ({"evaluation.dt": 1e-4, "evaluation.fine_dt": 3e-5}, "whole number of evaluation.fine_dt"),
    ({"vary.conditions": 2, "vary.dt": [1e-5, 2e-4]}, "coarsest step"),
    ({"vary.conditions": 2, "vary.dt": [5e-6, 1e-4]}, "vary.dt"),
])
def test_bad_time_steps_are_one_line_errors(overrides, words, tmp_path, capsys):
    with pytest.raises(ConfigError) as err:
        load_config(overrides=overrides)
    assert words in str(err.value) and "\n" not in str(err.value)
    args = ["evolve", "--out", str(tmp_path / "run")]
    for k, v in overrides.items():
        args += ["--set", f"{k}={json.dumps(v)}"]
    assert main(args) == 2
    assert words in capsys.readouterr().err and not (tmp_path / "run").exists()


def test_measured_distance_is_the_hips_displacement_with_the_objective_off():
    cfg = load_config(preset="robust")
    plain = plain_config(cfg)
    assert plain.evaluation.fitness == "hip" and not plain.vary.conditions and not plain.objective.survival
    assert plain.objective.min_hip_height == 0.0 and plain.evaluation.dt == cfg.evaluation.dt

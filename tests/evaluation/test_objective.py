"""Scoring on several terrains: the combined result equals the separate single-terrain evaluations."""

import numpy as np
import pytest
from kernels import assert_lanes_equal_scalar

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


def test_evolution_on_several_slopes(tmp_path):
    cfg = load_config(overrides={"ga.population": 16, "ga.generations": 2, "evaluation.duration": 0.5,
                                 "objective.slopes": [-2.0, 2.0]})
    result = evolve(cfg, seed=1, out_dir=tmp_path / "run")
    # the best genome's stored fitness is its combined score, as a fresh evaluation gives it
    again = evaluate(result.best_genes[None, :], cfg)
    assert again.fitness[0] == result.best_fitness
    assert (tmp_path / "run" / "config.toml").read_text().count("slopes = [") == 1


def test_posture_constraints_end_the_evaluation_where_the_trajectory_crosses_them():
    from cpgwalk import networks, simulate
    from cpgwalk.evaluation.pack import ground_profile
    base = load_config(preset="original", overrides={"evaluation.duration": 6.0})
    net = networks.original_best()
    free = simulate(net, base, record_every=1)
    height = free.hip_y - ground_profile(base, free.hip_x)
    dt = base.evaluation.dt
    for key, limit, crossed in (("objective.min_hip_height", 0.18, height <= 0.18),
                                ("objective.max_tilt", 0.5, np.abs(free.theta1) > 0.5)):
        r = simulate(net, base.replace(objective={key.split(".")[1]: limit}), record_every=1)
        first = int(np.argmax(crossed[1:])) + 1  # row i is the state after step i
        assert crossed.any() and r.fell and r.t_fall == pytest.approx(first * dt, abs=dt / 2), key
        assert np.array_equal(r.hip_x, free.hip_x[:first + 1])  # the same walk up to there
    # a limit the walk never reaches changes nothing
    loose = simulate(net, base.replace(objective={"min_hip_height": 0.1, "max_tilt": 1.5}))
    assert (loose.fitness, loose.fell) == (free.fitness, free.fell)


def test_slip_penalty_is_linear_in_its_weight_and_zero_without_friction_limit():
    genes = np.random.default_rng(9).random((24, 25))
    cfg = load_config(overrides={"evaluation.duration": 2.0})
    plain = evaluate(genes, cfg)
    w1 = evaluate(genes, cfg.replace(objective={"slip_weight": 1.0}))
    w3 = evaluate(genes, cfg.replace(objective={"slip_weight": 3.0}))
    ok = np.isfinite(plain.fitness)
    slip = plain.fitness[ok] - w1.fitness[ok]
    assert (slip >= 0).all() and slip.max() > 0.01  # some genomes skate
    assert np.allclose(plain.fitness[ok] - w3.fitness[ok], 3 * slip, rtol=1e-9, atol=1e-12)
    assert np.array_equal(plain.fell, w1.fell)
    sticky = cfg.replace(ground={"mu": float("inf")})
    assert np.array_equal(evaluate(genes, sticky).fitness, evaluate(genes, sticky.replace(
        objective={"slip_weight": 5.0})).fitness)


def test_lane_kernel_equals_scalar_with_the_objective_options_on():
    cfg = load_config(overrides={"evaluation.duration": 2.0, "objective.min_hip_height": 0.08,
                                 "objective.max_tilt": 0.9, "objective.slip_weight": 2.0})
    assert_lanes_equal_scalar(np.random.default_rng(2).random((40, 25)), cfg)


def test_survival_scales_a_falls_fitness_by_the_time_survived():
    from cpgwalk import simulate
    cfg = load_config(overrides={"evaluation.duration": 2.0})
    genes = np.random.default_rng(12).random((24, 25))
    scaled = evaluate(genes, cfg.replace(objective={"survival": True}), threads=2)
    falls = 0
    for i in range(24):
        r = simulate(genes[i], cfg)  # the plain evaluation, one genome at a time
        expected = r.fitness * r.t_end / 2.0 if (r.fell and r.fitness > 0) else r.fitness
        assert scaled.fitness[i] == expected and scaled.fell[i] == r.fell
        falls += r.fell and r.fitness > 0
    assert falls > 0  # the scaling was exercised
    # with slopes too: each terrain scaled, then combined
    both = cfg.replace(objective={"survival": True, "slopes": [-2.0, 2.0], "aggregate": "mean"})
    per_slope = [evaluate(genes, cfg.replace(terrain={"slope": s}, objective={"survival": True}), threads=2)
                 for s in (-2.0, 2.0)]
    np.testing.assert_array_equal(evaluate(genes, both, threads=2).fitness,
                                  (per_slope[0].fitness + per_slope[1].fitness) / 2)


@pytest.mark.parametrize("preset", ["paper", "original"])
def test_a_push_during_the_evaluation_equals_a_restart_with_the_pushed_state(preset):
    from cpgwalk import simulate
    from cpgwalk.cpg import networks
    from cpgwalk.evaluation.simulate import continue_from, start_state
    net = networks.original_best()
    plain = load_config(preset=preset, overrides={"evaluation.duration": 4.0})
    pushed_cfg = plain.replace(objective={"push_impulse": 0.04, "push_time": 1.5})
    with_push = simulate(net, pushed_cfg)
    # the same evaluation, stopped where the push lands, pushed by hand, carried on
    _, at_push, _ = continue_from(net, plain.replace(evaluation={"duration": 1.5}), start_state(net, plain))
    assert at_push.step == 150_000
    rest, _, _ = continue_from(net, plain, at_push.pushed(0.04, plain))
    assert (with_push.fitness, with_push.fell, with_push.t_end) == (rest.fitness, rest.fell, rest.t_end)
    assert with_push.fitness != simulate(net, plain).fitness  # the push changed the gait
    # the lane kernel too
    assert_lanes_equal_scalar(np.random.default_rng(4).random((16, pushed_cfg.n_genes)), pushed_cfg)


def test_a_push_train_equals_a_restart_pushed_by_hand_at_each_push():
    from cpgwalk import simulate
    from cpgwalk.cpg import networks
    from cpgwalk.evaluation.simulate import continue_from, start_state
    net = networks.original_best()
    plain = load_config(preset="original", overrides={"evaluation.duration": 4.0})
    train = plain.replace(objective={"push_impulse": 0.03, "push_time": 1.5, "push_count": 3, "push_interval": 0.6})
    with_train = simulate(net, train)
    # by hand: +0.03 N s at 1.5 s, -0.03 at 2.1 s, +0.03 at 2.7 s, each after the step that reaches its time
    state = start_state(net, plain)
    for time, impulse in ((1.5, 0.03), (2.1, -0.03), (2.7, 0.03)):
        _, state, _ = continue_from(net, plain.replace(evaluation={"duration": time}), state)
        assert state.step == round(time / plain.evaluation.dt)
        state = state.pushed(impulse, plain)
    rest, _, _ = continue_from(net, plain, state)
    assert not rest.fell
    assert (with_train.fitness, with_train.fell, with_train.t_end) == (rest.fitness, rest.fell, rest.t_end)
    # the train is not its first push alone
    assert with_train.fitness != simulate(net, train.replace(objective={"push_count": 1})).fitness

    # the lane kernel too, a four-push train at the search's step: both dynamics, on a plane (the fused body
    # stage) and on rough ground (the separate stages), and a body each (genome.body)
    train4 = {"evaluation.duration": 2.0, "evaluation.dt": 1e-4, "objective.push_impulse": 0.05,
              "objective.push_time": 0.3, "objective.push_count": 4, "objective.push_interval": 0.37}
    rough = {"terrain.fourier_a": [0.003], "terrain.fourier_b": [0.001], "terrain.wavelength": 1.0}
    for preset, extra in (("paper", {}), ("original", rough), ("paper", {**rough, "genome.body": True})):
        coarse = load_config(preset=preset, overrides={**train4, **extra})
        genes = np.random.default_rng(6).random((16, coarse.n_genes))
        assert_lanes_equal_scalar(genes, coarse)
        single = evaluate(genes, coarse.replace(objective={"push_count": 1}), threads=2)
        assert not np.array_equal(single.fitness, evaluate(genes, coarse, threads=2).fitness), preset


def test_a_push_train_is_checked_against_its_push_the_duration_and_vary():
    from cpgwalk.evolution.stages import stage_configs
    for overrides, message in (
            ({"objective.push_count": 3}, "objective.push_count = 3 is invalid: there is no push to repeat"),
            ({"objective.push_count": 0}, "objective.push_count = 0 is invalid"),
            ({"objective.push_impulse": 0.05, "objective.push_count": 9, "objective.push_interval": 1.0},
             "the last push lands at 10 s, which must be before evaluation.duration \\(10.0 s\\)"),
            ({"objective.pushes": [[0.05, 2.0], [-0.05, 3.0]], "objective.push_count": 4,
              "objective.push_interval": 2.5}, "the last push lands at 10.5 s")):
        with pytest.raises(ConfigError, match=message):
            load_config(overrides=overrides)
    train = {"objective.pushes": [[0.05, 2.0], [0.0, 2.0]], "objective.push_count": 3, "objective.push_interval": 1.3}
    varied = {"vary.push_impulse": [-0.05, 0.05], "vary.push_time": [1.0, 4.0]}
    with pytest.raises(ConfigError, match="objective.push_count = 3 is invalid with vary.push_impulse"):
        load_config(preset="robust", overrides={"objective.push_impulse": 0.05, "objective.push_count": 3, **varied})
    cfg = load_config(preset="robust", overrides={**train, **varied, "incremental.objective_pushes": False})
    first, second = stage_configs(cfg)
    assert first.objective.push_count == 3 and second.objective.push_count == 1
    # a drawn push is one push; the objective's [0, t] entry neither pushes nor repeats
    assert cfg.under_conditions({"push_impulse": 0.05, "push_time": 2.0}).objective.push_count == 1
    from cpgwalk.evaluation.objective import terrain_configs
    assert [(c.objective.push_impulse, c.objective.push_count) for c in terrain_configs(first)] == [(0.05, 3),
                                                                                                   (0.0, 1)]


def test_a_push_at_the_hip_turns_the_body_about_its_centre_of_mass():
    from cpgwalk.cpg import networks
    from cpgwalk.evaluation.simulate import continue_from, start_state
    cfg = load_config(overrides={"evaluation.duration": 1.0})
    net = networks.original_best()
    _, s, _ = continue_from(net, cfg, start_state(net, cfg))
    p = s.pushed(0.05, cfg)
    # (H - C) x (J, 0) = -(y_H - y_C) J: the hip above C, a forward push turns the body forward
    assert p.mom_x - s.mom_x == pytest.approx(0.05, rel=1e-12)
    assert p.ang - s.ang == pytest.approx(-(s.hip_y - s.com_y) * 0.05, rel=1e-12)
    assert p.hip_y > p.com_y and p.ang < s.ang


def test_a_push_outside_the_evaluation_is_refused():
    from cpgwalk.errors import ConfigError
    with pytest.raises(ConfigError, match="objective.push_time"):
        load_config(overrides={"objective.push_impulse": 0.05, "objective.push_time": 0.1})  # in the hold
    with pytest.raises(ConfigError, match="objective.push_time"):
        load_config(overrides={"objective.push_impulse": 0.05, "objective.push_time": 12.0})


def test_several_pushes_equal_the_separate_pushed_evaluations_crossed_with_the_slopes():
    pushes, slopes = [(0.05, 0.3), (-0.05, 0.3), (0.0, 0.32)], [-2.0, 2.0]  # random genomes fall by 0.4 s
    base = load_config(overrides={"evaluation.duration": 2.0, "objective.survival": True})
    genes = np.random.default_rng(5).random((32, base.n_genes))
    combined = evaluate(genes, base.replace(objective={"pushes": pushes, "slopes": slopes, "aggregate": "mean"}),
                        threads=2)
    # each (slope, push) its own evaluation with the one push of objective.push_impulse, scaled by survival
    single = [evaluate(genes, base.replace(terrain={"slope": s}, objective={"push_impulse": i, "push_time": t}))
              for s in slopes for i, t in pushes]
    fit = np.stack([r.fitness for r in single])
    assert np.array_equal(combined.fitness, np.where(np.isfinite(fit).all(0), fit.mean(0), -np.inf))
    assert np.array_equal(combined.fell, np.stack([r.fell for r in single]).any(0))
    # the pushes matter: a push of 0.05 N s changes some genome's fitness
    assert not np.array_equal(single[0].fitness, single[2].fitness)


def test_pushes_are_checked_against_the_other_pushes_and_the_times():
    for overrides, message in (
            ({"objective.pushes": [[0.05]]}, "objective.pushes = \\[\\[0.05\\]\\] is invalid: must be a list of "
                                             "\\[impulse, time\\] pairs"),
            ({"objective.pushes": [[0.05, 2.0]], "objective.push_impulse": 0.1}, "choose one"),
            ({"objective.pushes": [[0.05, 0.1]]}, "every push must land after the hold \\(0.2 s\\)"),
            ({"objective.pushes": [[0.05, 20.0]]}, "before evaluation.duration \\(10.0 s\\)")):
        with pytest.raises(ConfigError, match=message):
            load_config(overrides=overrides)
    assert load_config(overrides={"objective.pushes": [[0.0, 0.1]]}).objective.pushes == ((0.0, 0.1),)  # no push


def test_the_second_stage_drops_the_pushes_when_told_and_vary_may_then_push():
    from cpgwalk.evolution.stages import stage_configs
    varied = {"vary.push_impulse": [-0.05, 0.05], "vary.push_time": [1.0, 4.0]}
    robust = {"objective.pushes": [[0.05, 2.0], [-0.05, 2.1]]}
    with pytest.raises(ConfigError, match="invalid with vary.push_impulse or vary.push_time set"):
        load_config(preset="robust", overrides={**robust, **varied})
    cfg = load_config(preset="robust", overrides={**robust, **varied, "incremental.objective_pushes": False})
    first, second = stage_configs(cfg)
    assert first.objective.pushes == ((0.05, 2.0), (-0.05, 2.1)) and second.objective.pushes == ()
    assert second.vary.push_impulse == (-0.05, 0.05)
    kept = stage_configs(load_config(preset="robust", overrides=robust))[1]
    assert kept.objective.pushes == ((0.05, 2.0), (-0.05, 2.1))

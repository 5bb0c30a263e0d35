import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from cpgwalk.config import Ga
from cpgwalk.evaluation.protocol import EvaluationResult
from cpgwalk.evolution.ga import GeneticAlgorithm, mutate, tournament, two_point_crossover


def _exact_tournament(fitness, size, p):
    """P(selected = j) by propagating the distribution of the current index over size-1 rounds."""
    n = len(fitness)
    dist = np.full(n, 1.0 / n)
    move = np.array([[(p / n) if fitness[j] >= fitness[i] else 0.0 for j in range(n)] for i in range(n)])
    T = move + np.diag(1.0 - move.sum(axis=1))
    for _ in range(size - 1):
        dist = dist @ T
    return dist


def test_tournament_frequencies_match_exact_probabilities():
    fitness = np.array([0.1, 0.5, 0.5, -1.0, 2.0, 0.3])
    rng = np.random.default_rng(0)
    draws = 60000
    counts = np.bincount([tournament(fitness, 8, 0.75, rng) for _ in range(draws)], minlength=6)
    expected = _exact_tournament(fitness, 8, 0.75)
    sigma = np.sqrt(expected * (1 - expected) / draws)
    assert np.all(np.abs(counts / draws - expected) < 5 * sigma + 1e-4)
    assert expected.argmax() == 4


@given(st.integers(2, 30), st.integers(0, 2**32 - 1))
@settings(deadline=None, max_examples=50)
def test_two_point_crossover_keeps_every_position(n, seed):
    rng = np.random.default_rng(seed)
    a, b = rng.random(n), rng.random(n)
    ca, cb = two_point_crossover(a, b, rng)
    for j in range(n):
        assert sorted([ca[j], cb[j]]) == sorted([a[j], b[j]])


@given(st.lists(st.floats(0, 1), min_size=1, max_size=30), st.integers(0, 2**32 - 1),
       st.sampled_from(["scale", "one-point"]), st.floats(0, 1))
@settings(deadline=None, max_examples=100)
def test_mutation_stays_in_unit_interval(genes, seed, operator, probability):
    out = mutate(np.array(genes), probability, operator, np.random.default_rng(seed))
    assert out.min() >= 0 and out.max() <= 1
    if operator == "one-point":
        assert np.count_nonzero(out != np.array(genes)) <= 1


def test_best_never_worse_and_converges_on_a_toy_problem():
    target = np.linspace(0.2, 0.8, 10)
    ga = GeneticAlgorithm(10, Ga(population=60, generations=80, mutation_operator="scale"), seed=4)
    best = []
    while not ga.stop():
        pop = ga.ask()
        ga.tell(EvaluationResult.from_fitness(-((pop - target) ** 2).sum(axis=1)))
        best.append(ga.state.best_fitness)
    assert all(b2 >= b1 for b1, b2 in zip(best, best[1:], strict=False))
    assert best[-1] > -2e-3


def test_elitism_keeps_the_best_in_slot_zero():
    ga = GeneticAlgorithm(5, Ga(population=10, generations=3), seed=1)
    pop = ga.ask()
    fit = pop.sum(axis=1)
    ga.tell(EvaluationResult.from_fitness(fit))
    assert np.array_equal(ga.ask()[0], pop[fit.argmax()])


def test_cmaes_converges_on_a_toy_problem_within_bounds():
    from cpgwalk.evolution.cmaes import CmaEs
    target = np.linspace(0.05, 0.95, 10)
    es = CmaEs(10, Ga(population=20, generations=120, optimizer="cmaes", cmaes_sigma=0.3), seed=2)
    best = []
    while not es.stop():
        pop = es.ask()
        assert pop.min() >= 0 and pop.max() <= 1
        es.tell(EvaluationResult.from_fitness(-((pop - target) ** 2).sum(axis=1)))
        best.append(es.best_fitness)
    assert all(b2 >= b1 for b1, b2 in zip(best, best[1:], strict=False))
    assert best[-1] > -1e-6


def test_cmaes_worst_score_for_non_finite_fitness():
    from cpgwalk.evolution.cmaes import CmaEs
    es = CmaEs(5, Ga(population=8, generations=3, optimizer="cmaes"), seed=0)
    pop = es.ask()
    es.tell(EvaluationResult.from_fitness([-np.inf, np.nan, 1.0, 2.0, 0.0, 0.5, -1.0, 0.1]))
    assert es.best_fitness == 2.0 and np.array_equal(es.best_genes, pop[3])

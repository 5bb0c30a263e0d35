"""The policy file: a round trip, the forward pass against a plain loop written out here, no pickle
read, bad files one-line errors, a policy driving the CPG-RL environment, and its recorded episode
against `simulate`'s record."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

import cpgwalk.envs as envs
from cpgwalk import load_config, simulate
from cpgwalk.analysis import pushes as pu
from cpgwalk.analysis.analyze import analyze
from cpgwalk.cli import main
from cpgwalk.cpg import networks
from cpgwalk.envs.policy import MlpPolicy, policy_episode, policy_rollout, policy_simulator
from cpgwalk.errors import ConfigError


def random_policy(rng, sizes=(25, 8, 8, 12), activation="tanh"):
    layers = [(rng.normal(size=(o, i)) * 0.3, rng.normal(size=o) * 0.1)
              for i, o in zip(sizes[:-1], sizes[1:], strict=True)]
    return MlpPolicy(layers, activation, {"env": envs.CPG_ENV_ID, "network": "original-best"})


ZERO_POLICY = MlpPolicy([(np.zeros((12, 25)), np.zeros(12))], meta={"control_hz": 100.0})


def forward_by_hand(layers, activation, x):
    h = list(x)
    for k, (w, b) in enumerate(layers):
        h = [sum(w[i][j] * h[j] for j in range(len(h))) + b[i] for i in range(len(b))]
        if k < len(layers) - 1:
            h = [math.tanh(v) if activation == "tanh" else max(v, 0.0) for v in h]
    return [min(max(v, -1.0), 1.0) for v in h]


@pytest.mark.parametrize("activation", ["tanh", "relu"])
def test_the_round_trip_and_the_forward_pass(tmp_path, activation):
    rng = np.random.default_rng(0)
    policy = random_policy(rng, activation=activation)
    policy.save(tmp_path / "p.npz")
    loaded = MlpPolicy.load(tmp_path / "p.npz")
    assert loaded.meta == policy.meta and loaded.activation == activation
    for x in rng.normal(size=(5, 25)) * 3:
        np.testing.assert_allclose(loaded(x), forward_by_hand(policy.layers, activation, x), rtol=0, atol=1e-12)
    batch = rng.normal(size=(4, 25))
    np.testing.assert_allclose(loaded(batch), np.stack([loaded(x) for x in batch]), rtol=0, atol=1e-12)


def test_bad_policy_files_are_one_line_errors(tmp_path):
    good = random_policy(np.random.default_rng(1))
    good.save(tmp_path / "good.npz")
    fields = dict(np.load(tmp_path / "good.npz"))
    cases = {"missing.npz": None, "text.npz": b"not a zip", "format.npz": {**fields, "format": np.array("other")},
             "nolayer.npz": {k: v for k, v in fields.items() if k != "W1"},
             "shape.npz": {**fields, "W1": np.zeros((8, 3))},
             "pickled.npz": {**fields, "meta": np.array([{"code": 1}], dtype=object)}}
    for name, content in cases.items():
        path = tmp_path / name
        if isinstance(content, bytes):
            path.write_bytes(content)
        elif content is not None:
            np.savez(path, **content)
        with pytest.raises(ConfigError, match=name) as info:
            MlpPolicy.load(path)
        assert "\n" not in str(info.value)


def test_a_policy_drives_the_environment_and_a_zero_policy_is_the_genome():
    env = envs.FiveLinkCpgEnv(network="original-best", preset="original", overrides={"evaluation.duration": 2.0})
    alone = policy_episode(None, env, seed=0)
    assert policy_episode(ZERO_POLICY, env, seed=0)[:3] == alone[:3]
    other = policy_episode(random_policy(np.random.default_rng(2)), env, seed=0)
    assert other[0] != alone[0]


@pytest.mark.parametrize("preset", ["original", "paper"])
def test_a_recorded_episode_of_the_genome_alone_is_simulate_s_record_bit_for_bit(preset):
    cfg = load_config(preset=preset, overrides={"evaluation.duration": 2.0})
    env = envs.FiveLinkCpgEnv(network="original-best", config=cfg)
    every = round(0.001 / cfg.evaluation.dt)
    ref = simulate(networks.original_best(), cfg, record_every=every)
    r = policy_rollout(None, env, record_every=every, seed=0)
    assert (r.fitness, r.fell, r.t_end, r.hip_y_max) == (ref.fitness, ref.fell, ref.t_end, ref.hip_y_max)
    assert set(r.data) == set(ref.data)
    for name in ref.data:
        np.testing.assert_array_equal(r.data[name], ref.data[name])
    assert env.walker.record_every == 0  # recording ends with the episode


def test_the_analysis_through_a_zero_policy_is_the_genome_s_and_the_cli_takes_a_policy(tmp_path, capsys):
    # through the policy's simulator the analysis measures what it measures through simulate's
    cfg = load_config(preset="original")
    net = networks.original_best()
    through_policy = analyze(net, cfg, slopes=(-2, 0, 2), pushes=False, roughness=False,
                             simulator=policy_simulator(ZERO_POLICY, net))
    through_simulate = analyze(net, cfg, slopes=(-2, 0, 2), pushes=False, roughness=False,
                               simulator=lambda c, every: simulate(net, c, record_every=every))
    assert through_policy.to_dict() == through_simulate.to_dict()
    assert through_policy.fit_max_multiplier is not None and through_policy.multipliers is None
    ZERO_POLICY.save(tmp_path / "zero.npz")
    assert main(["analyze", "--network", "original-best", "--preset", "original", "--policy",
                 str(tmp_path / "zero.npz"), "--no-pushes", "--no-roughness", "--no-stability", "--no-slopes",
                 "--no-courses", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["distance"] == through_policy.distance and "with the policy" in out["subject"]
    random_policy(np.random.default_rng(3), sizes=(25, 4, 5)).save(tmp_path / "wrong.npz")
    assert main(["analyze", "--network", "original-best", "--policy", str(tmp_path / "wrong.npz")]) == 2
    assert "gives 5 outputs" in capsys.readouterr().err


def test_pushes_through_the_objective_are_the_state_pushes_within_the_bisection():
    # the same section, phases and bisection as pushes.largest_push, the impulse landing through
    # objective.push_impulse instead of on the state: equal within the bisection's resolution
    cfg = load_config(preset="original")
    net = networks.original_best()
    for direction in (1.0, -1.0):
        on_state = pu.largest_push(net, cfg, direction, phases=(0.0, 0.5), iterations=6)
        through = pu.largest_push_through(lambda c, every: simulate(net, c, record_every=every), cfg, direction,
                                          phases=(0.0, 0.5), iterations=6)
        assert abs(on_state - through) <= pu.PUSH_MAX / 2 ** 6 + 1e-12

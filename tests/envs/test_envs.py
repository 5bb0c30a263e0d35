"""The Gymnasium environment (the real Gymnasium, extra `gym`): the env checker, bounds, determinism,
termination at a fall, and an evolved network as a policy against `simulate`."""

from __future__ import annotations

import warnings

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from vector_envs import assert_vector_env_equals_singles

import cpgwalk.envs as envs
from cpgwalk import load_config, simulate
from cpgwalk.cpg import networks
from cpgwalk.errors import ConfigError


def episode(env, policy, seed=0):
    obs, _ = env.reset(seed=seed)
    rewards, observations = [], [obs]
    while True:
        obs, reward, terminated, truncated, info = env.step(policy(obs))
        rewards.append(reward)
        observations.append(obs)
        if terminated or truncated:
            return np.array(observations), np.array(rewards), terminated, truncated, info


def test_registered_and_passes_the_env_checker():
    env = gymnasium.make(envs.ENV_ID, preset="paper", control_hz=100)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # the checker's warnings too
        check_env(env.unwrapped, skip_render_check=True)
    assert env.observation_space.shape == (len(envs.OBSERVATION),)
    assert env.action_space.shape == (4,)


@pytest.mark.parametrize("preset", ["original", "paper"])
def test_cpg_policy_at_the_physics_rate_reproduces_simulate_bit_for_bit(preset):
    cfg = load_config(preset=preset, overrides={"evaluation.duration": 2.0})
    net = networks.original_best()
    rate = 1.0 / cfg.evaluation.dt
    ref = simulate(net, cfg)
    env = envs.FiveLinkEnv(config=cfg, control_hz=rate)
    obs, rewards, terminated, truncated, info = episode(env, envs.CpgPolicy(net, cfg, control_hz=rate))
    assert info["fitness"] == ref.fitness
    assert terminated == ref.fell and info["t"] == pytest.approx(ref.t_end, abs=1e-12)
    if cfg.evaluation.fitness == "hip":
        assert rewards.sum() == pytest.approx(ref.fitness, abs=1e-12)  # rewards sum to the hip progress


def test_episodes_are_reproducible_and_observations_within_bounds():
    env = envs.FiveLinkEnv(preset="paper", reset_noise=0.05)
    rng = np.random.default_rng(3)
    actions = rng.uniform(-1, 1, (300, 4))

    def run(seed):
        it = iter(actions)
        return episode(env, lambda obs: next(it), seed=seed)

    a, b, c = run(7), run(7), run(8)
    np.testing.assert_array_equal(a[0], b[0])
    np.testing.assert_array_equal(a[1], b[1])
    assert not np.array_equal(a[0][0], c[0][0])  # another seed, another start
    for obs in a[0]:
        assert env.observation_space.contains(obs)


def test_a_fall_terminates_and_the_duration_truncates():
    # both knees folding at once, hips still: the walker drops onto its knees
    env = envs.FiveLinkEnv(preset="paper", control_hz=100)
    obs, rewards, terminated, truncated, info = episode(env, lambda obs: np.array([0.0, 0.0, 1.0, 1.0]))
    assert terminated and not truncated and info["fell"] and info["t"] < 2.0
    short = envs.FiveLinkEnv(preset="paper", overrides={"evaluation.duration": 0.3})
    _, _, terminated, truncated, info = episode(short, lambda obs: np.zeros(4))
    assert truncated and not terminated and info["t"] == pytest.approx(0.3)
    with pytest.raises(RuntimeError, match="reset"):
        short.step(np.zeros(4))


def test_the_vector_env_equals_single_envs_and_autoresets():
    n = 3
    vec = gymnasium.make_vec(envs.ENV_ID, num_envs=n, vectorization_mode="vector_entry_point", preset="paper",
                             overrides={"evaluation.duration": 0.3})
    singles = [envs.FiveLinkEnv(preset="paper", overrides={"evaluation.duration": 0.3}) for _ in range(n)]
    assert_vector_env_equals_singles(vec, singles, 4)  # 0.3 s at 100 Hz: 30 actions end every episode


def test_bad_options_are_one_line_errors():
    with pytest.raises(ConfigError, match="control_hz"):
        envs.FiveLinkEnv(control_hz=300)  # 1/300 s is not a whole number of 1e-5 s steps
    with pytest.raises(ConfigError, match="num_envs"):
        envs.FiveLinkVectorEnv(num_envs=0)
    with pytest.raises(ConfigError, match="reset_noise"):
        envs.FiveLinkEnv(reset_noise=-1.0)

"""stable-baselines3's PPO (the real library, extra `rl`) on the CPG-RL environment: a short run
improves over its start on a trivial task, and its actor exported to a policy file acts as SB3's
deterministic predict does. Marker `rl`: the test install leaves the extra out (it pulls PyTorch); .ci/run
installs it and runs this marker, so CI always runs it."""

from __future__ import annotations

import gymnasium
import numpy as np
import pytest

import cpgwalk.envs as envs
from cpgwalk.envs.policy import MlpPolicy, from_sb3

pytestmark = pytest.mark.rl
PPO = pytest.importorskip("stable_baselines3", reason="the `rl` extra (stable-baselines3) is not installed: "
                          "pip install -e '.[rl]' && pytest -m rl").PPO

TARGET = 0.5  # the trivial task: hold every modulation at 0.5


class HoldTheTarget(gymnasium.Wrapper):
    """The CPG-RL walker with the reward -mean((a - 0.5)^2): what the action should be is known."""

    def step(self, action):
        obs, _, terminated, truncated, info = self.env.step(action)
        a = np.clip(action, -1.0, 1.0)
        return obs, -float(np.mean((a - TARGET) ** 2)), terminated, truncated, info


def mean_reward(act, env, episodes=2):
    total, n = 0.0, 0
    for seed in range(episodes):
        obs, _ = env.reset(seed=100 + seed)
        done = False
        while not done:
            obs, r, terminated, truncated, _ = env.step(act(obs))
            total, n, done = total + r, n + 1, terminated or truncated
    return total / n


def test_a_short_ppo_run_improves_and_its_exported_actor_acts_as_sb3(tmp_path):
    env = HoldTheTarget(envs.FiveLinkCpgEnv(network="original-best", preset="original",
                                            overrides={"evaluation.duration": 0.5}))
    model = PPO("MlpPolicy", env, n_steps=256, batch_size=64, learning_rate=1e-2, seed=0, device="cpu",
                policy_kwargs={"net_arch": [16]})
    before = mean_reward(lambda o: model.predict(o, deterministic=True)[0], env)
    model.learn(total_timesteps=4096)
    after = mean_reward(lambda o: model.predict(o, deterministic=True)[0], env)
    assert before < -0.2 and after > before + 0.1  # the start's mean action is near 0: -0.25

    from_sb3(model, {"env": envs.CPG_ENV_ID}).save(tmp_path / "policy.npz")
    policy = MlpPolicy.load(tmp_path / "policy.npz")
    observations = np.stack([env.reset(seed=s)[0] for s in range(3)] +
                            [env.step(env.action_space.sample())[0] for _ in range(20)])
    np.testing.assert_allclose(policy(observations), np.clip(model.predict(observations, deterministic=True)[0],
                                                                -1, 1), rtol=0, atol=1e-5)
    assert abs(mean_reward(policy, env) - after) < 1e-6

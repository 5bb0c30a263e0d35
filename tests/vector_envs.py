"""A check the Gymnasium environments' tests share: a vector env against single envs step for step."""

from __future__ import annotations

import numpy as np


def assert_vector_env_equals_singles(vec, singles, n_actions: int, steps: int = 30) -> None:
    """`vec` (num_envs = len(singles), episodes short enough to end within `steps` random actions)
    equals the single envs reset with seed + i, step for step, and autoresets the step after an
    episode ends (reward 0)."""
    n = len(singles)
    obs, _ = vec.reset(seed=0)
    for i, env in enumerate(singles):
        np.testing.assert_array_equal(obs[i], env.reset(seed=i)[0])
    rng = np.random.default_rng(0)
    ended = np.zeros(n, dtype=bool)
    for _ in range(steps):
        actions = rng.uniform(-1, 1, (n, n_actions))
        obs, rewards, term, trunc, _ = vec.step(actions)
        for i, env in enumerate(singles):
            if ended[i]:
                continue
            o, r, t1, t2, _ = env.step(actions[i])
            np.testing.assert_array_equal(obs[i], o)
            assert rewards[i] == r and term[i] == t1 and trunc[i] == t2
            ended[i] = t1 or t2
    assert ended.all()  # every episode ended, and the next step started a new one
    obs, rewards, *_ = vec.step(np.zeros((n, n_actions)))
    assert np.all(rewards == 0)

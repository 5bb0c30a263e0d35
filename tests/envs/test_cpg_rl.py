"""`cpgwalk/FiveLinkCPG-v0` (the real Gymnasium): the env checker, a zero action against `simulate`
bit for bit, the modulations against the genome with its parameters changed (an independent
evaluation), per-episode conditions against `simulate` under them, reproducibility from the seed,
the vector env, bad options."""

from __future__ import annotations

import warnings
from pathlib import Path

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from vector_envs import assert_vector_env_equals_singles

import cpgwalk.envs as envs
from cpgwalk import load_config, simulate
from cpgwalk.core.layout import BODY_FIELDS, CH, N_CHANNELS, S_BODY
from cpgwalk.core.rollout import run_from
from cpgwalk.cpg import networks
from cpgwalk.cpg.genome import load_genome
from cpgwalk.errors import ConfigError
from cpgwalk.evaluation.simulate import prepared, start_state
from cpgwalk.spec.params import P_TAU, P_TAU_PRIME, P_U0

ROBUST = Path(__file__).parent.parent / "data" / "robust-study-seed0-best.json"  # tests/data/README.md
ZERO = np.zeros(len(envs.CPG_ACTION))
HIP_X = S_BODY + BODY_FIELDS.index("hip_x")


def episode(env, action=ZERO, seed=0, options=None):
    obs, _ = env.reset(seed=seed, options=options)
    hip_x, observations, rewards = [env.walker.state[HIP_X]], [obs], []
    while True:
        obs, reward, terminated, truncated, info = env.step(action)
        hip_x.append(env.walker.state[HIP_X])
        observations.append(obs)
        rewards.append(reward)
        if terminated or truncated:
            return np.array(hip_x), np.array(observations), np.array(rewards), terminated, info


def test_registered_and_passes_the_env_checker():
    env = gymnasium.make(envs.CPG_ENV_ID, network="original-best", preset="original",
                         overrides={"evaluation.duration": 1.0}, vary={"slope": [-5, 5]})
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # the checker's warnings too
        check_env(env.unwrapped, skip_render_check=True)
    assert env.observation_space.shape == (len(envs.CPG_OBSERVATION),)
    assert env.action_space.shape == (12,)


@pytest.mark.parametrize(("network", "preset", "duration"), [("original-best", "original", 10.0),
                                                              ("original-best", "paper", 2.0),
                                                              (ROBUST, "robust", 10.0)])
def test_a_zero_action_is_simulate_bit_for_bit(network, preset, duration):
    cfg = load_config(preset=preset, overrides={"evaluation.duration": duration})
    subject = networks.by_name(network) if isinstance(network, str) else load_genome(network, cfg)
    env = envs.FiveLinkCpgEnv(network=network, config=cfg, control_hz=100)
    every = env.walker.substeps
    ref = simulate(subject, cfg, record_every=every)
    hip_x, observations, rewards, terminated, info = episode(env)
    assert info["fitness"] == ref.fitness and terminated == ref.fell
    assert info["t"] == pytest.approx(ref.t_end, abs=1e-12)
    whole = len(hip_x) - 1 if ref.fell else len(hip_x)  # a fall ends the last interval early: no row of it
    np.testing.assert_array_equal(hip_x[:whole], ref.data["hip_x"][:whole])  # every control step, to the bit
    np.testing.assert_array_equal(observations[:whole, 2], ref.data["hip_right"][:whole])
    assert rewards.sum() == pytest.approx(hip_x[-1] - hip_x[0], abs=1e-12)


def changed_parameters(cfg, net, u0=0.0, tau_scale=1.0):
    """The hip x every control interval (0.01 s) of `net` from its start after the warm-up, with its
    u0 + u0 and its tau, tau' x tau_scale from placing on: `run_from` with the parameters changed."""
    params, arrays, (conn_to, conn_from, conn_w) = prepared(net, cfg)
    state = start_state(net, cfg).values
    params = params.copy()
    params[0, P_U0] += u0
    params[0, P_TAU] *= tau_scale
    params[0, P_TAU_PRIME] *= tau_scale
    every = round(0.01 / cfg.evaluation.dt)
    rec = np.full((round(cfg.evaluation.duration / cfg.evaluation.dt) // every + 2, N_CHANNELS), np.nan)
    _, fell, _, _, rows, _ = run_from(*arrays.args(), params[0], conn_to, conn_from, conn_w[0], np.empty((7, 8)),
                                      state, rec, every, -1, 0, np.empty(len(state)), np.empty((0, 8)))
    return rec[:rows, CH["hip_x"]], bool(fell)


def test_the_modulations_are_the_genome_with_its_parameters_changed():
    # a tonic offset d on every unit is the genome's u0 + d (eq. 5.1); a time-constant scale s on every
    # unit is its tau and tau' times s: equal but for rounding (the offset is added in another order)
    cfg = load_config(preset="original", overrides={"evaluation.duration": 0.5})
    net = networks.original_best()
    env = envs.FiveLinkCpgEnv(network="original-best", config=cfg, control_hz=100)
    unchanged = episode(env)[0]
    for action, change in ((np.r_[np.full(4, 0.3), np.zeros(8)], {"u0": 0.5 * 0.3}),
                           (np.r_[np.zeros(4), np.full(4, 0.4), np.zeros(4)], {"tau_scale": 2 ** (0.5 * 0.4)})):
        hip_x = episode(env, action)[0]
        reference, _ = changed_parameters(cfg, net, **change)
        np.testing.assert_allclose(hip_x, reference, rtol=0, atol=1e-9)
        assert np.abs(hip_x - unchanged).max() > 1e-4  # and the change shows
    # an output offset of +-2: the joint turns at +-omega_max (eq. 1.5, the output clipped to [-1, 1])
    # while the CPG's output is within (-1, 1), to the end of its range
    wide = envs.FiveLinkCpgEnv(network="original-best", config=cfg, speed_range=2.0)
    hip, knee = cfg.body.hip_range, cfg.body.knee_range
    obs = episode(wide, np.r_[np.zeros(8), 1.0, 0.0, 0.0, -1.0])[1]
    reached = obs[-1]
    assert reached[2] == hip[1] and reached[5] == knee[0]


def test_per_episode_conditions_are_simulate_under_them_and_reproducible_from_the_seed():
    cfg = load_config(preset="original", overrides={"evaluation.duration": 2.0})
    ranges = {"slope": [-5.0, 5.0], "push_impulse": [-0.05, 0.05], "push_time": [0.5, 1.5], "mu": [0.6, 1.0]}
    env = envs.FiveLinkCpgEnv(network="original-best", config=cfg, vary=ranges)
    a, b, c = (episode(env, seed=s) for s in (3, 3, 4))
    drawn = env.walker.conditions  # seed 4's
    np.testing.assert_array_equal(a[0], b[0])
    assert a[4]["conditions"] == b[4]["conditions"] != c[4]["conditions"]
    for name, (lo, hi) in ranges.items():
        assert lo <= drawn[name] <= hi
    ref = simulate(networks.original_best(), cfg.under_conditions(drawn), record_every=env.walker.substeps)
    assert c[4]["fitness"] == ref.fitness
    np.testing.assert_array_equal(c[0], ref.data["hip_x"][:len(c[0])])
    # an episode's conditions given: the draw is skipped
    given = episode(env, options={"conditions": {"slope": 2.0}})
    assert given[4]["conditions"] == {"slope": 2.0}
    assert given[4]["fitness"] == simulate(networks.original_best(), cfg.replace(terrain={"slope": 2.0})).fitness


def test_the_vector_env_equals_single_envs_and_autoresets():
    n = 3
    kwargs = {"network": "original-best", "preset": "original", "overrides": {"evaluation.duration": 0.3},
              "vary": {"slope": [-3, 3]}}
    vec = gymnasium.make_vec(envs.CPG_ENV_ID, num_envs=n, vectorization_mode="vector_entry_point", **kwargs)
    assert_vector_env_equals_singles(vec, [envs.FiveLinkCpgEnv(**kwargs) for _ in range(n)], 12)


def test_bad_options_are_one_line_errors(tmp_path):
    cases = [({"network": "no-such-net"}, "network = 'no-such-net' is invalid"),
             ({"network": str(tmp_path)}, "without best.json"),
             ({"control_hz": 300}, "control_hz"),
             ({"vary": {"gravity": [0, 1]}}, "vary quantity 'gravity' is invalid"),
             ({"vary": {"dt": [1e-5, 1e-4]}}, "vary quantity 'dt' is invalid"),
             ({"vary": {"slope": [5, -5]}}, "slope"),
             ({"vary": "all"}, "vary = 'all' is invalid"),
             ({"tonic_range": -1.0}, "tonic_range"),
             ({"alive_bonus": float("nan")}, "alive_bonus")]
    for kwargs, message in cases:
        with pytest.raises(ConfigError, match=message) as info:
            envs.FiveLinkCpgEnv(preset="original", **kwargs)
        assert "\n" not in str(info.value)
    env = envs.FiveLinkCpgEnv(preset="original")
    with pytest.raises(ConfigError, match="reset option 'slope' is invalid"):
        env.reset(options={"slope": 1.0})
    with pytest.raises(ConfigError, match="condition 'gravity' is invalid"):
        env.reset(options={"conditions": {"gravity": 1.0}})
    with pytest.raises(ConfigError, match="num_envs"):
        envs.FiveLinkCpgVectorEnv(num_envs=0, preset="original")

"""`cpgwalk/FiveLinkCPG-v0`: the walker driven by an evolved CPG that an action modulates (CPG-RL).

The CPG keeps the rhythm; the action, held over each control interval, shifts each unit's tonic
drive, scales its time constants and offsets its output (docs/howto/gym.md, "CPG-RL"). Physics and
CPG run together in the compiled core (`cpgwalk.core.rollout.run_modulated`), the CPG sensing the
body every body step as in every evaluation, so a zero action is the genome's own evaluation:
bit for bit `cpgwalk.simulate` where the control interval divides the evaluation's steps.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from ..config import VARIED, Config, check_conditions
from ..core.layout import BODY_FIELDS, N_CHANNELS, N_STATE, S_BODY, S_HIP_X_START, S_STEP, S_U, S_V
from ..core.rollout import run_modulated, start_state
from ..cpg import networks
from ..cpg.genome import check_genes, evolved_config, genome_preset, load_genome
from ..cpg.modulation import CPG_ACTION, CPG_OBSERVATION, Scales, cpg_observation, modulation_of
from ..errors import ConfigError
from ..evaluation.pack import control_substeps, steps
from ..evaluation.simulate import prepared
from ..evaluation.vary import draw_conditions
from .five_link import BOUND, RATE_BOUND, check_weights, env_config, episode_seeds, step_reward

# the [vary] quantities an episode's conditions may set (the time step stays the environment's)
CONDITIONS = tuple(name for name in VARIED if name != "dt")
_F = {name: S_BODY + BODY_FIELDS.index(name) for name in BODY_FIELDS}
_JOINTS = [_F[k] for k in ("hip_r", "hip_l", "knee_r", "knee_l")]


def network_subject(network: Any, preset: str | None, config: Config | None,
                    overrides: dict[str, Any] | None) -> tuple[Any, Config]:
    """(the network or its genes, the configuration) of `network`: a `Network`, a gene vector, a built-in
    name (`networks.NAMED`), a genome file, or a run directory (its best.json, under its config.toml
    unless preset or config is given). A genome file alone takes the preset it names."""
    if isinstance(network, networks.Network):
        return network, env_config(preset, config, overrides)
    if isinstance(network, (np.ndarray, list, tuple)):  # a gene vector of the configuration's layout
        cfg = env_config(preset, config, overrides)
        genes = check_genes(network, cfg)[0]
        return genes, evolved_config(genes, cfg)
    if isinstance(network, str) and network in networks.NAMED:
        return networks.by_name(network), env_config(preset, config, overrides)
    path = Path(network) if isinstance(network, (str, Path)) else None
    if path is None or not path.exists():
        raise ConfigError(f"network = {network!r} is invalid: allowed: {', '.join(networks.NAMED)}, a genome file "
                          "or a run directory")
    from ..evolution.rundir import genome_file, load_run_config
    path = genome_file(path, "network =")
    if config is None and preset is None and (path.parent / "config.toml").exists():
        config = load_run_config(path.parent)
    cfg = env_config(preset if (preset or config) else genome_preset(path), config, overrides)
    genes = load_genome(path, cfg)
    return genes, evolved_config(genes, cfg)


class _CpgWalker:
    """One walker: the genome, its configuration, the action's scales, an episode's packed model and
    its full state (`layout.N_STATE`)."""

    def __init__(self, network: Any, preset: str | None, config: Config | None, control_hz: float,
                 overrides: dict[str, Any] | None, vary: Any, tonic_range: float, tau_range: float,
                 speed_range: float, forward_weight: float, control_weight: float, alive_bonus: float):
        self.subject, cfg = network_subject(network, preset, config, overrides)
        if cfg.evaluation.score_from_touchdown:
            raise ConfigError(f"evaluation.score_from_touchdown = {cfg.evaluation.score_from_touchdown} is "
                              "invalid here: the environment's fitness counts from placing or score_after (0)")
        if cfg.cpg.repertoire:
            raise ConfigError(f"cpg.repertoire = {cfg.cpg.repertoire!r} is invalid here: the policy modulates one "
                              "genome's CPG, not a switching controller (set cpg.repertoire = \"\")")
        self.ranges = _vary_ranges(cfg, vary)
        self.config = cfg.without_vary()
        self.substeps = control_substeps(control_hz, cfg.evaluation.dt)
        self.n_steps = steps(cfg.evaluation.duration, cfg.evaluation.dt)
        check_weights(forward_weight=forward_weight, control_weight=control_weight, alive_bonus=alive_bonus)
        self.scales = Scales.checked(tonic_range, tau_range, speed_range)
        self.weights = (float(forward_weight), float(control_weight), float(alive_bonus))
        b = self.config.body
        hi = np.full(len(CPG_OBSERVATION), BOUND)
        hi[1], hi[8] = RATE_BOUND, RATE_BOUND
        lo = -hi
        lo[2:4], hi[2:4] = b.hip_range
        lo[4:6], hi[4:6] = b.knee_range
        lo[6:8], hi[6:8] = 0.0, 1.0
        self.observation_space = gym.spaces.Box(lo, hi, dtype=np.float64)
        self.action_space = gym.spaces.Box(-1.0, 1.0, shape=(len(CPG_ACTION),), dtype=np.float64)
        self.state = np.zeros(N_STATE)
        self._next = np.zeros(N_STATE)
        self._scratch = np.empty((7, 8))
        self._modulation = np.zeros(8)
        self._tau_scale = np.ones(4)
        self.conditions: dict[str, Any] = {}
        self.record_every = 0  # body steps between recorded rows (`cpgwalk.envs.policy.policy_rollout`); 0: none
        self.rec = np.zeros((0, N_CHANNELS))
        self.rows = 0
        self.fitness, self.fell = 0.0, False

    def begin(self, rng: np.random.Generator, options: dict | None) -> None:
        """A new episode: its conditions (options["conditions"], else drawn from the ranges), its model,
        the state at placing after the CPG's warm-up."""
        options = dict(options or {})
        unknown = set(options) - {"conditions"}
        if unknown:
            raise ConfigError(f"reset option {sorted(unknown)[0]!r} is invalid: allowed: conditions")
        conditions = options.get("conditions")
        if conditions is None:  # drawn from the ranges, which [vary]'s checks passed
            conditions = self._drawn(rng)
            cfg = self.config.under_conditions(conditions) if conditions else self.config
        else:  # given: checked as [vary] and a search check them
            cfg = check_conditions(self.config, conditions)
        self.conditions = dict(conditions)
        self.episode_config = cfg
        self.params, arrays, (self.conn_to, self.conn_from, conn_w) = prepared(self.subject, cfg)
        self.conn_w = conn_w[0]
        self.arrays = arrays.args()
        start_state(*self.arrays, self.params[0], self.conn_to, self.conn_from, self.conn_w, self._scratch,
                    self.state)
        self._previous = self.state.copy()
        self.rows = 0
        self.fitness, self.fell = 0.0, False
        if self.record_every:
            self.rec = np.full((self.n_steps // self.record_every + 2, N_CHANNELS), np.nan)

    def _drawn(self, rng: np.random.Generator) -> dict[str, Any]:
        if not self.ranges:
            return {}
        cfg = self.config.replace(vary={**self.ranges, "conditions": 1, "every": 1, "widen_generations": 0})
        drawn = draw_conditions(cfg, int(rng.integers(2 ** 62)), 0)[0]
        drawn.pop("dt", None)
        return drawn

    def advance(self, action: Any) -> tuple[bool, bool, float, float]:
        """Run one control interval under `action` (clipped to [-1, 1]). Returns (fell, the evaluation's
        end reached, the fitness of the state reached, the hip's progress in m)."""
        modulation_of(action, self.scales, self._modulation, self._tau_scale)
        x0 = self.state[_F["hip_x"]]
        fitness, fell, done, self.rows = run_modulated(
            *self.arrays, self.params[0], self.conn_to, self.conn_from, self.conn_w, self._scratch, self.state,
            self.substeps, self._modulation, self._tau_scale, self.rec, self.record_every, self.rows, self._next)
        self.fitness, self.fell = float(fitness), bool(fell)
        self._previous = self.state
        self.state, self._next = self._next, self.state
        progress = float(self.state[_F["hip_x"]] - x0)
        return bool(fell), bool(done >= self.n_steps), float(fitness), progress if math.isfinite(progress) else 0.0

    def distance(self) -> float:
        """The hip's progress since placing (m)."""
        return float(self.state[_F["hip_x"]] - self.state[S_HIP_X_START])

    def observe(self, first: bool = False) -> np.ndarray:
        s, p = self.state, self._previous
        elapsed = 0.0 if first else (s[S_STEP] - p[S_STEP]) * self.config.evaluation.dt
        rate = (s[_F["theta1"]] - p[_F["theta1"]]) / elapsed if elapsed > 0 else 0.0
        speed = (s[_F["hip_x"]] - p[_F["hip_x"]]) / elapsed if elapsed > 0 else 0.0
        obs = cpg_observation(s[_F["theta1"]], rate, s[_JOINTS], s[_F["contact_r"]], s[_F["contact_l"]], speed,
                              s[S_U:S_U + 8], s[S_V:S_V + 8])
        return np.clip(np.nan_to_num(obs, nan=0.0), self.observation_space.low, self.observation_space.high)

    def reward(self, progress: float, action: Any, fell: bool) -> float:
        return step_reward(self.weights, progress, np.clip(np.asarray(action, dtype=np.float64).reshape(-1), -1.0, 1.0),
                           fell)

    def info(self, fell: bool, fitness: float) -> dict[str, Any]:
        return {"fitness": float(fitness) if math.isfinite(fitness) else -math.inf,
                "t": float(self.state[S_STEP] * self.config.evaluation.dt), "fell": bool(fell),
                "conditions": dict(self.conditions)}


def _vary_ranges(cfg: Config, vary: Any) -> dict[str, Any]:
    """The ranges an episode's conditions are drawn from: None, none; "config", the configuration's
    [vary] ranges; a dict {quantity: [low, high]} (checked as [vary]'s are)."""
    if vary is None:
        return {}
    if vary == "config":
        return {name: getattr(cfg.vary, name) for name in CONDITIONS if getattr(cfg.vary, name)}
    if not isinstance(vary, dict):
        raise ConfigError(f"vary = {vary!r} is invalid: allowed: None, 'config' or a dict {{quantity: [low, high]}}")
    for name in vary:
        if name not in CONDITIONS:
            raise ConfigError(f"vary quantity {name!r} is invalid: allowed: {', '.join(CONDITIONS)}")
    ranges = {name: list(bounds) if isinstance(bounds, (list, tuple)) else bounds for name, bounds in vary.items()}
    cfg.replace(vary={**ranges, "conditions": 1})  # [vary]'s one-line errors for a bad range
    return ranges


class FiveLinkCpgEnv(gym.Env):
    """`cpgwalk/FiveLinkCPG-v0`: the walker driven by `network`'s CPG (a built-in name, a genome file
    or a run directory), modulated by the action.

    Action (12 values in [-1, 1], `CPG_ACTION` order, held over 1 / control_hz): per unit (hip right,
    hip left, knee right, knee left) a tonic-drive offset tonic_range · a added to both its neurons'
    u0 (eq. 5.1); a time-constant scale 2^(tau_range · a) on its tau and tau'; an offset
    speed_range · a on its output o (eq. 5.4; joint speed omega_max · o, eq. 1.5)
    (`cpgwalk.cpg.modulation`). A zero action is the genome's gait exactly. Observation
    (`CPG_OBSERVATION`): Link 1's tilt θ₁ (rad) and its rate over the last interval (rad/s), the four
    joint angles (rad), the foot contacts (0 / 1), the hip's forward speed over the last interval
    (m/s), the CPG's u and v (8 each). Reward: forward_weight ×
    the hip's progress (m) − control_weight × |a|² + alive_bonus. A fall terminates, the configured
    evaluation.duration truncates. vary: per-episode conditions drawn from ranges ("config": the
    configuration's [vary]; a dict {quantity: [low, high]}); reset(options={"conditions": {...}})
    sets an episode's. info: fitness (eqs. 7.1/7.2 of the state reached), t (s), fell, conditions.
    """

    metadata = {"render_modes": []}

    def __init__(self, network: Any = "original-best", preset: str | None = None, config: Config | None = None,
                 control_hz: float = 100.0, overrides: dict[str, Any] | None = None, vary: Any = None,
                 tonic_range: float = 0.5, tau_range: float = 0.5, speed_range: float = 0.25,
                 forward_weight: float = 1.0, control_weight: float = 0.0, alive_bonus: float = 0.0):
        self.walker = _CpgWalker(network, preset, config, control_hz, overrides, vary, tonic_range, tau_range,
                                 speed_range, forward_weight, control_weight, alive_bonus)
        self.config = self.walker.config
        self.observation_space = self.walker.observation_space
        self.action_space = self.walker.action_space
        self._done = True

    def reset(self, *, seed: int | None = None, options: dict | None = None) -> tuple[np.ndarray, dict]:
        super().reset(seed=seed)
        self.walker.begin(self.np_random, options)
        self._done = False
        return self.walker.observe(first=True), self.walker.info(False, 0.0)

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict]:
        if self._done:
            raise RuntimeError("the episode has ended: call reset()")
        fell, ended, fitness, progress = self.walker.advance(action)
        self._done = fell or ended
        return (self.walker.observe(), self.walker.reward(progress, action, fell), fell, ended and not fell,
                self.walker.info(fell, fitness))


class FiveLinkCpgVectorEnv(VectorEnv):
    """`num_envs` CPG walkers of one network and configuration (their conditions drawn apart, from
    seed + i). Gymnasium's next-step autoreset: the step after an episode ends resets that walker
    (its action ignored, reward 0). info: fitness per walker."""

    metadata = {"render_modes": [], "autoreset_mode": AutoresetMode.NEXT_STEP}

    def __init__(self, num_envs: int = 16, **kwargs: Any):
        if isinstance(num_envs, bool) or not isinstance(num_envs, int) or num_envs < 1:
            raise ConfigError(f"num_envs = {num_envs!r} is invalid: must be a whole number >= 1")
        self.envs = [FiveLinkCpgEnv(**kwargs) for _ in range(num_envs)]
        self.num_envs = num_envs
        self.config = self.envs[0].config
        self.single_observation_space = self.envs[0].observation_space
        self.single_action_space = self.envs[0].action_space
        self.observation_space = batch_space(self.single_observation_space, num_envs)
        self.action_space = batch_space(self.single_action_space, num_envs)
        self._autoreset = np.zeros(num_envs, dtype=bool)

    def reset(self, *, seed: int | list[int] | None = None, options: dict | None = None):
        obs = np.stack([env.reset(seed=s, options=options)[0]
                        for env, s in zip(self.envs, episode_seeds(seed, self.num_envs), strict=True)])
        self._autoreset[:] = False
        return obs, {}

    def step(self, actions: Any):
        a = np.asarray(actions, dtype=np.float64).reshape(self.num_envs, len(CPG_ACTION))
        obs = np.empty((self.num_envs, len(CPG_OBSERVATION)))
        rewards = np.zeros(self.num_envs)
        terminated = np.zeros(self.num_envs, dtype=bool)
        truncated = np.zeros(self.num_envs, dtype=bool)
        fitness = np.zeros(self.num_envs)
        for i, env in enumerate(self.envs):
            if self._autoreset[i]:
                obs[i] = env.reset()[0]
                continue
            obs[i], rewards[i], terminated[i], truncated[i], info = env.step(a[i])
            fitness[i] = info["fitness"]
        self._autoreset = terminated | truncated
        return obs, rewards, terminated, truncated, {"fitness": fitness}

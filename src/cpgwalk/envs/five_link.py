"""The five-link walker as a Gymnasium environment, its vectorised form, and an evolved CPG as a policy.

Physics between two actions runs in the compiled core (`cpgwalk.core.bodyrun`): the same body
steps as `simulate`, with the action as the four unit outputs held over the control interval.
"""

from __future__ import annotations

import math
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from ..config import Config, check_scorable, load_config
from ..core.bodyrun import body_run, body_run_many, body_start
from ..core.layout import BODY_FIELDS, N_STATE, S_BODY, S_STEP
from ..core.terrain import ground_height
from ..errors import ConfigError
from ..evaluation.hostcpg import WarmCpg
from ..evaluation.pack import control_substeps, model_arrays
from ..evaluation.simulate import prepared

BOUND = 1e6        # rad, m: |theta1|, the hip height
RATE_BOUND = 1e8   # rad/s, m/s: rates over a control interval (a diverging step turns Link 1 by < pi/4)
OBSERVATION = ("theta1", "hip_right", "hip_left", "knee_right", "knee_left", "theta1_rate", "hip_right_rate",
               "hip_left_rate", "knee_right_rate", "knee_left_rate", "hip_height", "hip_velocity_x",
               "hip_velocity_y", "contact_right", "contact_left")
_F = {name: S_BODY + BODY_FIELDS.index(name) for name in BODY_FIELDS}
_ANGLES = [_F[k] for k in ("theta1", "hip_r", "hip_l", "knee_r", "knee_l")]


def env_config(preset: str | None, config: Config | None, overrides: dict[str, Any] | None) -> Config:
    """The environment's configuration: `config`, else the preset's; `overrides` as `load_config`'s
    mapping {"section.key": value} on top."""
    if config is None:
        cfg = load_config(preset=preset or "paper", overrides=overrides or {})
    elif preset is not None:
        raise ConfigError("give either preset or config, not both")
    else:
        sections: dict[str, dict[str, Any]] = {}
        for key, value in (overrides or {}).items():
            section, _, name = key.partition(".")
            sections.setdefault(section, {})[name] = value
        cfg = config.replace(**sections) if sections else config
    check_scorable(cfg)  # an episode scores what the hold leaves, as `cpgwalk evolve` checks
    return cfg


def check_no_options(options: dict | None, env: str) -> None:
    """The plain walker's reset takes no options: its conditions are its configuration's."""
    if options:
        raise ConfigError(f"reset options {options!r} are invalid for {env}: its conditions are the "
                          "configuration's (overrides={'terrain.slope': 3.0}, ...); cpgwalk/FiveLinkCPG-v0 takes "
                          "options={'conditions': {...}}")


def clipped_actions(action: Any, shape: tuple[int, ...]) -> np.ndarray:
    """The walker's actions as the joints take them: NaN read as 0, clipped to [-1, 1] (infinities too)."""
    a = np.asarray(action, dtype=np.float64).reshape(shape)
    return np.ascontiguousarray(np.clip(np.nan_to_num(a, nan=0.0), -1.0, 1.0))


def check_weights(**weights: Any) -> None:
    """The reward's weights: finite numbers."""
    for name, value in weights.items():
        if isinstance(value, bool) or not (isinstance(value, (int, float)) and math.isfinite(value)):
            raise ConfigError(f"{name} = {value!r} is invalid: must be a finite number")


def step_reward(weights: tuple[float, float, float], progress: float, action: np.ndarray, fell: bool) -> float:
    """forward_weight x the hip's progress (m) - control_weight x |action|^2 + alive_bonus (not on a
    step that falls); 0 for a non-finite value."""
    forward, control, alive = weights
    r = forward * progress - control * float(np.dot(action, action)) + (0.0 if fell else alive)
    return float(r) if math.isfinite(r) else 0.0


def episode_seeds(seed: int | list[int] | None, n: int) -> list[int | None]:
    """A vector env's reset seeds: None for all, seed + i from one int, or one each."""
    if seed is None:
        return [None] * n
    if isinstance(seed, int):
        return [seed + i for i in range(n)]
    return list(seed)


class _Walkers:
    """What the single and the vectorised environment share: the packed model, the spaces, the
    control interval, observations and rewards from full state vectors."""

    def __init__(self, preset: str | None, config: Config | None, control_hz: float, overrides: dict | None,
                 forward_weight: float, control_weight: float, alive_bonus: float, reset_noise: float):
        cfg = env_config(preset, config, overrides)
        self.config = cfg
        dt = cfg.evaluation.dt
        n = control_substeps(control_hz, dt)
        check_weights(forward_weight=forward_weight, control_weight=control_weight, alive_bonus=alive_bonus)
        if not (isinstance(reset_noise, (int, float)) and math.isfinite(reset_noise) and reset_noise >= 0):
            raise ConfigError(f"reset_noise = {reset_noise!r} is invalid: must be a finite number >= 0 (rad)")
        self.substeps = n
        self.control_dt = n * dt
        self.arrays = model_arrays(cfg).args()
        self.weights = (float(forward_weight), float(control_weight), float(alive_bonus))
        self.reset_noise = float(reset_noise)
        if self.reset_noise > 0 and not cfg.start.hold > 0:
            raise ConfigError(f"reset_noise = {reset_noise!r} needs start.hold > 0 (the hold places the body "
                              "with the perturbed joints)")
        b = cfg.body
        # finite bounds: a state beyond 1e6 in |x|, |y| or |theta1| ends the evaluation as a diverged fall
        hi = np.array([BOUND, 0, 0, 0, 0, RATE_BOUND, 0, 0, 0, 0, BOUND, RATE_BOUND, RATE_BOUND, 0, 0], dtype=float)
        lo = -hi
        lo[1:3], hi[1:3] = b.hip_range
        lo[3:5], hi[3:5] = b.knee_range
        lo[6:10], hi[6:10] = -b.omega_max, b.omega_max
        lo[13:15], hi[13:15] = 0.0, 1.0
        self.single_observation_space = gym.spaces.Box(lo, hi, dtype=np.float64)
        self.single_action_space = gym.spaces.Box(-1.0, 1.0, shape=(4,), dtype=np.float64)
        self.slope_tan = math.tan(math.radians(cfg.terrain.slope))

    def start(self, rng: np.random.Generator) -> np.ndarray:
        state = np.zeros(N_STATE)
        body_start(*self.arrays, state)
        if self.reset_noise > 0:  # the joints' start angles, within their ranges (the hold places the body)
            body = self.config.body
            for name, (lo, hi) in (("hip_r", body.hip_range), ("hip_l", body.hip_range),
                                   ("knee_r", body.knee_range), ("knee_l", body.knee_range)):
                i = _F[name]
                state[i] = min(max(state[i] + rng.uniform(-self.reset_noise, self.reset_noise), lo), hi)
        return state

    def ground(self, x: float) -> float:
        return ground_height(x, self.slope_tan, self.config.terrain.wavelength, self.arrays[1])

    def observe(self, state: np.ndarray, previous: np.ndarray, elapsed: float) -> np.ndarray:
        obs = np.empty(len(OBSERVATION))
        obs[0:5] = state[_ANGLES]
        if elapsed > 0:
            obs[5:10] = (state[_ANGLES] - previous[_ANGLES]) / elapsed
            obs[11] = (state[_F["hip_x"]] - previous[_F["hip_x"]]) / elapsed
            obs[12] = (state[_F["hip_y"]] - previous[_F["hip_y"]]) / elapsed
        else:
            obs[5:10] = 0.0
            obs[11:13] = 0.0
        obs[10] = state[_F["hip_y"]] - self.ground(state[_F["hip_x"]])
        obs[13] = state[_F["contact_r"]]
        obs[14] = state[_F["contact_l"]]
        return np.clip(np.nan_to_num(obs, nan=0.0), self.single_observation_space.low,
                       self.single_observation_space.high)

    def reward(self, state: np.ndarray, previous: np.ndarray, action: np.ndarray, fell: bool) -> float:
        return step_reward(self.weights, state[_F["hip_x"]] - previous[_F["hip_x"]], action, fell)


class FiveLinkEnv(gym.Env):
    """`cpgwalk/FiveLink-v0`: the five-link walker of `preset` (or `config`, with `overrides`).

    Observation (float64, `OBSERVATION` order): θ₁ and the four joint angles (rad), their rates
    over the last control interval (rad/s), the hip's height above the ground (m) and its velocity
    over the last interval (m/s), the two foot contacts (0 / 1). Action: the four unit outputs in
    [−1, 1] (joint speed = ω_max · action, eq. 1.5). Reward per step: forward_weight × the hip's
    progress (m) − control_weight × |action|² + alive_bonus. A fall terminates the episode, the
    configured evaluation.duration truncates it. info: fitness (eqs. 7.1/7.2 of the state reached),
    t (s since placing), fell.
    """

    metadata = {"render_modes": []}

    def __init__(self, preset: str | None = None, config: Config | None = None, control_hz: float = 100.0,
                 overrides: dict[str, Any] | None = None, forward_weight: float = 1.0, control_weight: float = 0.0,
                 alive_bonus: float = 0.0, reset_noise: float = 0.0):
        self.walkers = _Walkers(preset, config, control_hz, overrides, forward_weight, control_weight,
                                alive_bonus, reset_noise)
        self.config = self.walkers.config
        self.observation_space = self.walkers.single_observation_space
        self.action_space = self.walkers.single_action_space
        self.state = np.zeros(N_STATE)
        self._done = True

    def reset(self, *, seed: int | None = None, options: dict | None = None) -> tuple[np.ndarray, dict]:
        check_no_options(options, "cpgwalk/FiveLink-v0")
        super().reset(seed=seed)
        self.state = self.walkers.start(self.np_random)
        self._done = False
        return self.walkers.observe(self.state, self.state, 0.0), self._info(False, 0.0)

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict]:
        if self._done:
            raise RuntimeError("the episode has ended: call reset()")
        a = clipped_actions(action, (4,))
        previous = self.state.copy()
        fell, fitness, ended = body_run(*self.walkers.arrays, self.state, a, self.walkers.substeps)
        elapsed = (self.state[S_STEP] - previous[S_STEP]) * self.config.evaluation.dt
        obs = self.walkers.observe(self.state, previous, elapsed)
        reward = self.walkers.reward(self.state, previous, a, fell)
        self._done = bool(fell or ended)
        return obs, reward, bool(fell), bool(ended and not fell), self._info(fell, fitness)

    def _info(self, fell: bool, fitness: float) -> dict[str, Any]:
        return {"fitness": float(fitness) if fitness is not None else 0.0,
                "t": float(self.state[S_STEP] * self.config.evaluation.dt), "fell": bool(fell)}


class FiveLinkVectorEnv(VectorEnv):
    """`num_envs` walkers of one configuration stepped together by one compiled call per action
    (rows of one state matrix). Gymnasium's next-step autoreset: the step after an episode ends
    resets that walker (its action ignored, reward 0)."""

    metadata = {"render_modes": [], "autoreset_mode": AutoresetMode.NEXT_STEP}

    def __init__(self, num_envs: int = 16, preset: str | None = None, config: Config | None = None,
                 control_hz: float = 100.0, overrides: dict[str, Any] | None = None, forward_weight: float = 1.0,
                 control_weight: float = 0.0, alive_bonus: float = 0.0, reset_noise: float = 0.0):
        if isinstance(num_envs, bool) or not isinstance(num_envs, int) or num_envs < 1:
            raise ConfigError(f"num_envs = {num_envs!r} is invalid: must be a whole number >= 1")
        self.walkers = _Walkers(preset, config, control_hz, overrides, forward_weight, control_weight,
                                alive_bonus, reset_noise)
        self.config = self.walkers.config
        self.num_envs = num_envs
        self.single_observation_space = self.walkers.single_observation_space
        self.single_action_space = self.walkers.single_action_space
        self.observation_space = batch_space(self.single_observation_space, num_envs)
        self.action_space = batch_space(self.single_action_space, num_envs)
        self.states = np.zeros((num_envs, N_STATE))
        self._autoreset = np.zeros(num_envs, dtype=bool)
        self._rngs: list[np.random.Generator] = []

    def reset(self, *, seed: int | list[int] | None = None, options: dict | None = None):
        check_no_options(options, "cpgwalk/FiveLink-v0")
        self._rngs = [np.random.default_rng(s) for s in episode_seeds(seed, self.num_envs)]
        for i in range(self.num_envs):
            self.states[i] = self.walkers.start(self._rngs[i])
        self._autoreset[:] = False
        obs = np.stack([self.walkers.observe(s, s, 0.0) for s in self.states])
        return obs, {}

    def step(self, actions: Any):
        a = clipped_actions(actions, (self.num_envs, 4))
        previous = self.states.copy()
        active = ~self._autoreset
        fell = np.zeros(self.num_envs, dtype=bool)
        fitness = np.zeros(self.num_envs)
        ended = np.zeros(self.num_envs, dtype=bool)
        body_run_many(*self.walkers.arrays, self.states, a, self.walkers.substeps, active, fell, fitness, ended)
        dt = self.config.evaluation.dt
        obs = np.empty((self.num_envs, len(OBSERVATION)))
        rewards = np.zeros(self.num_envs)
        for i in range(self.num_envs):
            if not active[i]:  # the episode ended at the last step: start a new one
                self.states[i] = self.walkers.start(self._rngs[i])
                obs[i] = self.walkers.observe(self.states[i], self.states[i], 0.0)
                continue
            elapsed = (self.states[i, S_STEP] - previous[i, S_STEP]) * dt
            obs[i] = self.walkers.observe(self.states[i], previous[i], elapsed)
            rewards[i] = self.walkers.reward(self.states[i], previous[i], a[i], fell[i])
        terminated = fell & active
        truncated = ended & ~fell & active
        self._autoreset = terminated | truncated
        return obs, rewards, terminated, truncated, {"fitness": fitness}


class CpgPolicy:
    """An evolved network as a policy for `FiveLinkEnv`: the CPG of docs/model.md §5 with its
    warm-up, fed back from the observation (θ₁, joint angles, contacts) and stepped once per
    physics step of the control interval; the action is its four unit outputs (clipped to [−1, 1]).
    At control_hz = 1 / evaluation.dt the episode reproduces `cpgwalk.simulate` bit for bit.

    subject: a `Network` or a gene vector of `config`'s layout. Call `reset()` with the env's."""

    def __init__(self, subject: Any, config: Config, control_hz: float = 100.0):
        self.cpg = WarmCpg(prepared(subject, config)[0][0], config)
        self.substeps = max(1, round(1.0 / (control_hz * config.evaluation.dt)))
        self._no_joints = np.zeros(0)
        self._no_limits = np.zeros(4)

    def reset(self) -> None:
        """The CPG at its start, after the warm-up without feedback."""
        self.cpg.reset()

    def __call__(self, observation: np.ndarray) -> np.ndarray:
        # the balance layout's foot placement takes the observed hip velocity for the body's (eq. 5.8 uses
        # the centre of mass's: the policy's gait then differs slightly from `simulate`'s)
        if not self.cpg.advance_sensed(observation[0:5], float(observation[13]), float(observation[14]),
                                       self._no_joints, self._no_limits, 0.0, self.substeps,
                                       float(observation[11])):
            return np.full(4, np.nan)  # a diverged CPG: the environment ends the episode as a fall
        return np.clip(self.cpg.outputs(), -1.0, 1.0)

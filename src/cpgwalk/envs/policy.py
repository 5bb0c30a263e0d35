"""A trained feed-forward policy as plain arrays (`.npz`), read without executing code (no pickle).

The file (docs/howto/gym.md, "The policy file"): ``format`` = "cpgwalk-policy-1", ``activation``
("tanh" | "relu"), ``n_layers``, the layers' ``W0, b0, W1, b1, ...`` (W_k of shape (out, in), as
PyTorch's Linear holds it), and ``meta``, a JSON text (the environment's id and keyword arguments,
what trained it). The action is the deterministic output a = W_L h_{L-1} + b_L with
h_k = act(W_k h_{k-1} + b_k), h_0 the observation, clipped to [-1, 1]: what stable-baselines3's
``predict(obs, deterministic=True)`` returns for a PPO MlpPolicy with a Box action space.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from ..config import Config
from ..core.layout import S_HIP_Y_MAX, S_STEP
from ..cpg.modulation import Scales
from ..errors import ConfigError, RunDirError
from ..evaluation.simulate import Rollout, checked_record_every, rollout_from_rows
from ..files import atomic_write, read_npz

FORMAT = "cpgwalk-policy-1"
ACTIVATIONS = {"tanh": np.tanh, "relu": lambda x: np.maximum(x, 0.0)}


class MlpPolicy:
    """A multilayer perceptron policy: `layers` [(W, b), ...], `activation` between them, `meta` what
    the file says about the environment it drives."""

    def __init__(self, layers: list[tuple[np.ndarray, np.ndarray]], activation: str = "tanh",
                 meta: dict[str, Any] | None = None):
        if activation not in ACTIVATIONS:
            raise ConfigError(f"activation = {activation!r} is invalid: allowed: {', '.join(ACTIVATIONS)}")
        if not layers:
            raise ConfigError("a policy needs at least one layer")
        for k, (w, b) in enumerate(layers):
            if not all(np.asarray(a).dtype.kind in "fiu" for a in (w, b)):  # no strings, complex, objects
                raise ConfigError(f"layer {k} is invalid: W and b must hold real numbers, got "
                                  f"{np.asarray(w).dtype} and {np.asarray(b).dtype}")
        self.layers = [(np.ascontiguousarray(w, dtype=np.float64), np.ascontiguousarray(b, dtype=np.float64))
                       for w, b in layers]
        for k, (w, b) in enumerate(self.layers):
            if w.ndim != 2 or b.shape != (w.shape[0],) or not (np.isfinite(w).all() and np.isfinite(b).all()):
                raise ConfigError(f"layer {k} is invalid: W must be (out, in), b (out,), all finite")
            if k and w.shape[1] != self.layers[k - 1][0].shape[0]:
                raise ConfigError(f"layer {k} is invalid: takes {w.shape[1]} inputs but layer {k - 1} gives "
                                  f"{self.layers[k - 1][0].shape[0]}")
        self.activation = activation
        self.meta = dict(meta or {})

    @property
    def control_hz(self) -> float:
        """The control rate it was trained at (its meta's; the environment's default otherwise), Hz."""
        return float(self.meta.get("control_hz", 100.0))

    @property
    def scales(self) -> Scales:
        """The action's scales it was trained with (its meta's; the defaults otherwise)."""
        d = Scales()
        return Scales.checked(*(self.meta.get(name, getattr(d, name)) for name in ("tonic_range", "tau_range",
                                                                                   "speed_range")))

    @property
    def n_inputs(self) -> int:
        return self.layers[0][0].shape[1]

    @property
    def n_outputs(self) -> int:
        return self.layers[-1][0].shape[0]

    def __call__(self, observation: Any) -> np.ndarray:
        """The action for one observation (or a batch, one per row), clipped to [-1, 1]."""
        h = np.asarray(observation, dtype=np.float64)
        act = ACTIVATIONS[self.activation]
        for k, (w, b) in enumerate(self.layers):
            h = h @ w.T + b
            if k < len(self.layers) - 1:
                h = act(h)
        return np.clip(h, -1.0, 1.0)

    def save(self, path: str | Path) -> None:
        """Write the policy file (atomically)."""
        arrays: dict[str, np.ndarray] = {"format": np.array(FORMAT), "activation": np.array(self.activation),
                                         "n_layers": np.array(len(self.layers)),
                                         "meta": np.array(json.dumps(self.meta, allow_nan=False))}
        for k, (w, b) in enumerate(self.layers):
            arrays[f"W{k}"], arrays[f"b{k}"] = w, b

        def write(tmp: Path) -> None:
            with open(tmp, "wb") as fh:
                np.savez(fh, **arrays)
        atomic_write(Path(path), write)

    @classmethod
    def load(cls, path: str | Path) -> MlpPolicy:
        """Read a policy file; a bad one is a one-line `ConfigError` naming what is wrong."""
        p = str(path)
        try:
            fields = read_npz(path, "policy file")  # the reader of archives and checkpoints: no pickle
        except RunDirError as exc:
            raise ConfigError(str(exc)) from None
        for name in ("format", "activation", "n_layers", "meta"):
            if name not in fields:
                raise ConfigError(f"policy file {p!r} is invalid: no field {name!r}")
        if str(fields["format"]) != FORMAT:
            raise ConfigError(f"policy file {p!r} has format {str(fields['format'])!r}: allowed: {FORMAT}")
        n = fields["n_layers"]
        if n.shape != () or not np.issubdtype(n.dtype, np.integer) or int(n) < 1:
            raise ConfigError(f"policy file {p!r} is invalid: n_layers must be a whole number >= 1")
        layers = []
        for k in range(int(n)):
            if f"W{k}" not in fields or f"b{k}" not in fields:
                raise ConfigError(f"policy file {p!r} is invalid: no field 'W{k}' or 'b{k}'")
            layers.append((fields[f"W{k}"], fields[f"b{k}"]))
        try:
            meta = json.loads(str(fields["meta"]))
        except json.JSONDecodeError as exc:
            raise ConfigError(f"policy file {p!r} is invalid: meta is not JSON ({exc})") from None
        try:
            return cls(layers, str(fields["activation"]), meta if isinstance(meta, dict) else {})
        except ConfigError as exc:
            raise ConfigError(f"policy file {p!r}: {exc}") from None


def from_sb3(model: Any, meta: dict[str, Any] | None = None) -> MlpPolicy:
    """The deterministic actor of a stable-baselines3 PPO (or A2C) MlpPolicy as an `MlpPolicy`:
    its policy network's Linear layers, then its action net (needs the extra ``rl``)."""
    import torch.nn as nn
    policy = model.policy
    linear = [m for m in policy.mlp_extractor.policy_net if isinstance(m, nn.Linear)] + [policy.action_net]
    names = {nn.Tanh: "tanh", nn.ReLU: "relu"}
    activation = names.get(policy.activation_fn)
    if activation is None:
        raise ConfigError(f"activation {policy.activation_fn.__name__} is not supported: allowed: tanh, relu")
    layers = [(m.weight.detach().cpu().numpy().astype(np.float64), m.bias.detach().cpu().numpy().astype(np.float64))
              for m in linear]
    return MlpPolicy(layers, activation, meta)


ENV_OPTIONS = ("control_hz", "tonic_range", "tau_range", "speed_range")  # what a policy's meta fixes of its env


def policy_simulator(policy: MlpPolicy, subject: Any) -> Callable[[Config, int], Rollout]:
    """A `cpgwalk.analysis.gait.Simulator` of `subject` (a network or genes) driven by `policy`: each
    call one episode of `FiveLinkCpgEnv` under the configuration given, with the control rate and the
    action's scales the policy's meta names (the environment's defaults otherwise), recorded."""
    from .cpg_rl import CPG_ACTION, CPG_OBSERVATION, FiveLinkCpgEnv
    if (policy.n_inputs, policy.n_outputs) != (len(CPG_OBSERVATION), len(CPG_ACTION)):
        raise ConfigError(f"the policy takes {policy.n_inputs} inputs and gives {policy.n_outputs} outputs: "
                          f"cpgwalk/FiveLinkCPG-v0's policy takes {len(CPG_OBSERVATION)} and gives {len(CPG_ACTION)}")
    options = {k: policy.meta[k] for k in ENV_OPTIONS if k in policy.meta}

    def run(config: Config, record_every: int) -> Rollout:
        return policy_rollout(policy, FiveLinkCpgEnv(network=subject, config=config, **options), record_every, 0)
    return run


def policy_rollout(policy: MlpPolicy | None, env: Any, record_every: int | None = None, seed: int | None = None,
                   options: dict | None = None) -> Rollout:
    """One episode of `env` (a `FiveLinkCpgEnv`) under `policy` (None: the genome alone) recorded as
    `cpgwalk.simulate` records it (a row every record_every body steps, row 0 the placed body): a
    `Rollout` the gait analysis measures like any evaluation's."""
    walker = env.walker
    walker.record_every = checked_record_every(record_every)
    try:
        policy_episode(policy, env, seed=seed, options=options)
        every = walker.record_every
    finally:
        walker.record_every = 0
    s = walker.state
    t_end = float(s[S_STEP]) * walker.config.evaluation.dt
    return rollout_from_rows(walker.episode_config, walker.fitness, walker.fell, t_end, float(s[S_HIP_Y_MAX]),
                             walker.rec, walker.rows, every)


def policy_episode(policy: MlpPolicy, env: Any, seed: int | None = None,
                   options: dict | None = None) -> tuple[float, bool, float, dict[str, Any]]:
    """One episode of `env` (a `FiveLinkCpgEnv`) under `policy` (None: the zero action, the genome
    alone). Returns (the hip's progress in m, fell, the return, the last info)."""
    obs, info = env.reset(seed=seed, options=options)
    total = 0.0
    zero = np.zeros(env.action_space.shape)
    while True:
        obs, reward, terminated, truncated, info = env.step(zero if policy is None else policy(obs))
        total += reward
        if terminated or truncated:
            return env.walker.distance(), bool(terminated), total if math.isfinite(total) else 0.0, info

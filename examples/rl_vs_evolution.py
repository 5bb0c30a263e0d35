"""PPO (stable-baselines3) on cpgwalk/FiveLink-v0 against the GA and CMA-ES, at an equal number of
simulated physics steps. docs/howto/gym.md has the results.

    pip install -e ".[rl]"      # stable-baselines3 and PyTorch
    python examples/rl_vs_evolution.py [--preset paper] [--env-steps 1000000] [--seed 0] [--out DIR]

PPO: stable-baselines3's defaults (MlpPolicy, 8 environments at 100 Hz, reward = hip progress per
step, a fall ends the episode). Its physics steps are counted as the environments simulate them.
GA and CMA-ES: population 200 on the same preset, generations until they have simulated as many
body steps (an evaluation that falls early counts only the steps it ran). Each method's best
controller is then run once on flat ground and on the slopes -5..+5 deg.
Writes OUT/curves.csv (method, physics_steps, best_so_far), OUT/rl_vs_evolution.png and prints the table.
"""

from __future__ import annotations

import argparse
import csv
import time
from pathlib import Path

import numpy as np

from cpgwalk import load_config, simulate
from cpgwalk.analysis.stats import WALK_DISTANCE
from cpgwalk.envs import FiveLinkEnv, FiveLinkVectorEnv  # noqa: F401  (registers cpgwalk/FiveLink-v0)
from cpgwalk.evaluation.evaluators import make_evaluator
from cpgwalk.evolution.optimizer import make_optimizer

SLOPES = range(-5, 6)


def evolution(method: str, preset: str, seed: int, budget: float,
              config=None) -> tuple[list[tuple[float, float]], np.ndarray]:
    """`method` on `preset` (or `config`) until it has simulated `budget` physics steps: (the curve of
    (physics steps, best so far), the best genes)."""
    cfg = (config or load_config(preset=preset)).replace(ga={"optimizer": method, "generations": 10_000})
    optimizer = make_optimizer(cfg, seed)
    evaluator = make_evaluator("local", cfg)
    steps, curve = 0.0, []
    while steps < budget:
        genes = optimizer.ask()
        result = evaluator.evaluate(genes)
        optimizer.tell(result)
        steps += float(np.sum(np.round(result.t_end / cfg.evaluation.dt)))
        curve.append((steps, optimizer.best_fitness))
    return curve, optimizer.best_genes


def slopes_walked_by_genome(genes: np.ndarray, preset: str) -> int:
    cfg = load_config(preset=preset)
    n = 0
    for s in SLOPES:
        r = simulate(genes, cfg.replace(terrain={"slope": float(s)}), record_every=1000)
        n += (not r.fell) and r.distance >= WALK_DISTANCE
    return n


def run_policy(model, preset: str, slope: float = 0.0) -> tuple[float, bool, float]:
    env = FiveLinkEnv(config=load_config(preset=preset, overrides={"terrain.slope": slope}))
    obs, _ = env.reset(seed=0)
    while True:
        action, _ = model.predict(obs, deterministic=True)
        obs, _, terminated, truncated, info = env.step(action)
        if terminated or truncated:
            return info["fitness"], info["fell"], info["t"]


def main() -> None:
    from stable_baselines3 import PPO
    from stable_baselines3.common.callbacks import BaseCallback
    from stable_baselines3.common.env_util import make_vec_env

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--preset", default="paper")
    ap.add_argument("--env-steps", type=int, default=1_000_000)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", default=str(Path(__file__).parents[1] / "docs" / "img" / "rl"))
    args = ap.parse_args()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)

    class Curve(BaseCallback):
        """Physics steps simulated and the best episode fitness so far."""

        def __init__(self, substeps: int):
            super().__init__()
            self.substeps, self.physics, self.best, self.points = substeps, 0.0, -np.inf, []

        def _on_step(self) -> bool:
            for info, done in zip(self.locals["infos"], self.locals["dones"], strict=True):
                self.physics += self.substeps  # an interval that ends in a fall counts whole: an upper bound
                if done:
                    self.best = max(self.best, info["fitness"])
                    self.points.append((self.physics, self.best))
            return True

    env = make_vec_env(FiveLinkEnv, n_envs=8, seed=args.seed, env_kwargs={"preset": args.preset})
    substeps = env.get_attr("walkers")[0].substeps
    curve = Curve(substeps)
    started = time.perf_counter()
    model = PPO("MlpPolicy", env, seed=args.seed, verbose=0)
    model.learn(total_timesteps=args.env_steps, callback=curve)
    ppo_wall = time.perf_counter() - started
    budget = curve.physics
    ppo_fit, ppo_fell, ppo_t = run_policy(model, args.preset)
    ppo_slopes = sum((lambda f: (not f[1]) and f[0] >= WALK_DISTANCE)(run_policy(model, args.preset, float(s)))
                     for s in SLOPES)
    rows = [("PPO", budget, ppo_wall, ppo_fit, ppo_fell, ppo_t, ppo_slopes)]
    curves = {"PPO": curve.points}
    for method in ("ga", "cmaes"):
        started = time.perf_counter()
        points, best = evolution(method, args.preset, args.seed, budget)
        wall = time.perf_counter() - started
        r = simulate(best, load_config(preset=args.preset))
        rows.append((method.upper() if method == "ga" else "CMA-ES", points[-1][0], wall, r.fitness, r.fell, r.t_end,
                     slopes_walked_by_genome(best, args.preset)))
        curves[rows[-1][0]] = points
    with open(out / "curves.csv", "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["method", "physics_steps", "best_so_far"])
        for name, points in curves.items():
            w.writerows([name, s, b] for s, b in points)
    print("| method | physics steps | wall (s) | best controller: fitness (m) | fell | t (s) | slopes walked |\n"
          "|---|---|---|---|---|---|---|")
    for name, steps, wall, fit, fell, t, slopes in rows:
        print(f"| {name} | {steps:.3g} | {wall:.0f} | {fit:.3f} | {'yes' if fell else 'no'} | {t:.2f} | {slopes} |")
    try:
        from cpgwalk.viz import new_figure, save_figure
    except ImportError:
        return
    fig = new_figure(6, 4)
    ax = fig.add_subplot(1, 1, 1)
    for name, points in curves.items():
        if points:
            s, b = zip(*points, strict=True)
            ax.plot(s, b, label=name)
    ax.set_xscale("log")
    ax.set_xlabel("physics steps simulated")
    ax.set_ylabel("best fitness so far (m)")
    ax.set_title(f"{args.preset} preset, seed {args.seed}")
    ax.legend()
    save_figure(fig, str(out / "rl_vs_evolution"))


if __name__ == "__main__":
    main()

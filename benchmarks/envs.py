"""The Gymnasium environment: vectorised throughput, and CpgPolicy against simulate at several control rates.

    python benchmarks/envs.py [--seconds 5]

Throughput: FiveLinkVectorEnv of 1, 16, 64, 256 walkers, random actions at 100 Hz, `paper`; physics
steps per second (one thread). Policy: the stored network (`original` and `paper`) and the study's
walkers if given, driven by CpgPolicy at 1e5, 1e4, 1e3 and 100 Hz.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from cpgwalk import load_config, simulate
from cpgwalk.cpg import networks
from cpgwalk.envs import CpgPolicy, FiveLinkEnv, FiveLinkVectorEnv


def throughput(n: int, seconds: float) -> float:
    env = FiveLinkVectorEnv(num_envs=n, preset="paper")
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    env.step(rng.uniform(-1, 1, (n, 4)))  # compiled
    steps, started = 0, time.perf_counter()
    while time.perf_counter() - started < seconds:
        env.step(rng.uniform(-1, 1, (n, 4)))
        steps += n * env.walkers.substeps
    return steps / (time.perf_counter() - started)


def policy_episode(subject, cfg, rate: float) -> tuple[float, bool, float]:
    env = FiveLinkEnv(config=cfg, control_hz=rate)
    policy = CpgPolicy(subject, cfg, control_hz=rate)
    obs, _ = env.reset(seed=0)
    while True:
        obs, _, terminated, truncated, info = env.step(policy(obs))
        if terminated or truncated:
            return info["fitness"], info["fell"], info["t"]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=5.0)
    ap.add_argument("--study", metavar="FILE.jsonl", help="robust_study.py results of the paper preset: "
                    "their best genomes are driven as well")
    ap.add_argument("--seeds", default="1", help="comma list of the --study seeds to use")
    args = ap.parse_args()
    print("| walkers | physics steps / s | env steps / s (100 Hz) |\n|---|---|---|")
    for n in (1, 16, 64, 256):
        rate = throughput(n, args.seconds)
        print(f"| {n} | {rate:.3g} | {rate / 1000:.3g} |", flush=True)
    print("\n| subject | simulate: fitness, fell, t | " + " | ".join(f"CpgPolicy at {r:g} Hz" for r in
                                                                      (1e5, 1e4, 1e3, 100)) + " |")
    print("|---|---|---|---|---|---|")
    subjects = [("original", "stored network", networks.original_best()),
                ("paper", "stored network", networks.original_best())]
    if args.study:
        import json
        wanted = {int(x) for x in args.seeds.split(",")}
        for line in open(args.study):
            row = json.loads(line)
            if row["seed"] in wanted:
                subjects.append(("paper", f"seed {row['seed']} best", np.array(row["genes"])))
    for preset, name, net in subjects:
        cfg = load_config(preset=preset)
        ref = simulate(net, cfg)
        cells = []
        for rate in (1e5, 1e4, 1e3, 100):
            fit, fell, t = policy_episode(net, cfg, rate)
            cells.append(f"{fit:.4f} m, {'fell at ' + format(t, '.2f') + ' s' if fell else 'no fall'}"
                         + (" (bit for bit)" if fit == ref.fitness else ""))
        ended = f"fell at {ref.t_end:.2f} s" if ref.fell else "no fall"
        print(f"| {preset}, {name} | {ref.fitness:.4f} m, {ended} | " + " | ".join(cells) + " |", flush=True)


if __name__ == "__main__":
    main()

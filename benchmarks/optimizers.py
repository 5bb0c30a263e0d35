"""GA against CMA-ES on the paper preset: best fitness against evaluations, several seeds each.

    python benchmarks/optimizers.py [--seeds 5] [--generations 30] [--out docs/img/optimizers]

Writes OUT.csv (optimizer, seed, generation, evaluations, best_so_far), OUT.png (mean and
min-max over seeds against evaluations) and prints a table (final best per seed). Population 200
and 10 s evaluations at dt = 1e-5 for both, as the paper; CMA-ES: population 200, sigma0 0.25.
"""

from __future__ import annotations

import argparse
import csv
import tempfile
import time
from pathlib import Path

import numpy as np

from cpgwalk import load_config
from cpgwalk.evolution.run import evolve


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=5)
    ap.add_argument("--generations", type=int, default=30)
    ap.add_argument("--out", default=str(Path(__file__).parents[1] / "docs" / "img" / "optimizers"))
    args = ap.parse_args()
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for optimizer in ("ga", "cmaes"):
            for seed in range(args.seeds):
                cfg = load_config(overrides={"ga.optimizer": optimizer, "ga.generations": args.generations})
                started = time.perf_counter()
                result = evolve(cfg, seed=seed, out_dir=Path(tmp) / f"{optimizer}-{seed}")
                print(f"{optimizer:6} seed {seed}: best {result.best_fitness:.3f} m "
                      f"({time.perf_counter() - started:.0f} s)", flush=True)
                rows += [{"optimizer": optimizer, "seed": seed, "generation": int(h["generation"]),
                          "evaluations": int(h["evaluations"]), "best_so_far": h["best_so_far"]}
                         for h in result.history]
    with open(f"{args.out}.csv", "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    print("\n| optimizer | " + " | ".join(f"seed {s}" for s in range(args.seeds)) + " | mean |")
    print("|---|" + "---|" * (args.seeds + 1))
    for optimizer in ("ga", "cmaes"):
        final = [max(r["best_so_far"] for r in rows if r["optimizer"] == optimizer and r["seed"] == s)
                 for s in range(args.seeds)]
        print(f"| {optimizer} | " + " | ".join(f"{f:.2f}" for f in final) + f" | {np.mean(final):.2f} |")
    try:
        from cpgwalk.viz import new_figure
    except ImportError:
        return
    fig = new_figure(6, 4)
    ax = fig.add_subplot(1, 1, 1)
    for optimizer, color in (("ga", "black"), ("cmaes", "tab:blue")):
        curves = np.array([[r["best_so_far"] for r in rows if r["optimizer"] == optimizer and r["seed"] == s]
                           for s in range(args.seeds)])
        evals = [r["evaluations"] for r in rows if r["optimizer"] == optimizer and r["seed"] == 0]
        ax.fill_between(evals, curves.min(axis=0), curves.max(axis=0), color=color, alpha=0.15)
        ax.plot(evals, curves.mean(axis=0), color=color, label=f"{optimizer} (mean of {args.seeds} seeds)")
    ax.set(xlabel="evaluations", ylabel="best fitness so far (m)", title="paper preset: GA vs CMA-ES")
    ax.legend()
    fig.tight_layout()
    fig.savefig(f"{args.out}.png", dpi=120)


if __name__ == "__main__":
    main()

"""The `paper` preset's seed survey (docs/results.md): seeds 0-11, default settings, 8 generations each.

    python study/paper_survey.py [--seeds 0 1 ... 11] [--generations 8] [--work /tmp/cpgwalk-paper-survey]
        [--set ground.touchdown=first-step]

Per seed: the first generation whose best walker (no fall in 10 s) goes beyond 0.5 m, the best walker's distance
after the last generation, the best genome's outcome (walks 10 s, or falls at t after d m), how far its hip ever
rose above its start, and the fraction fallen in the first and last generation. Prints a Markdown table and the
count of seeds with a 10 s walker beyond 0.5 m.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from cpgwalk import load_config, simulate
from cpgwalk.cli.common import set_dict
from cpgwalk.evolution.run import evolve


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--seeds", nargs="+", type=int, default=list(range(12)))
    parser.add_argument("--generations", type=int, default=8)
    parser.add_argument("--work", default="/tmp/cpgwalk-paper-survey")
    parser.add_argument("--set", action="append", default=[], metavar="SECTION.KEY=VALUE")
    args = parser.parse_args()
    cfg = load_config(overrides={"ga.generations": args.generations, **set_dict(args.set)})
    print(f"ground.touchdown = {cfg.ground.touchdown}")
    print("| seed | first walker beyond 0.5 m | best walker after the last generation | best genome | rise | "
          "fraction fallen, first → last |")
    print("|---|---|---|---|---|---|")
    walkers = 0
    for seed in args.seeds:
        result = evolve(cfg, seed=seed, out_dir=Path(args.work) / f"seed{seed}", force=True)
        h = result.history
        first = next((int(row["generation"]) for row in h if row["best_walker"] > 0.5), None)
        r = simulate(result.best_genes, cfg, record_every=100)
        walks = not r.fell and r.distance > 0.5
        walkers += walks
        best = "the walker" if walks else (f"falls at {r.t_end:.1f} s ({r.distance:.2f} m)" if r.fell
                                           else f"no fall, {r.distance:.2f} m")
        last = h[-1]["best_walker"]
        found = "none" if first is None else f"generation {first} ({h[first]['best_walker']:.2f} m)"
        print(f"| {seed} | {found} | "
              f"{'none left' if not last > 0 else f'{last:.2f} m'} | {best} | {r.hip_y_max - r.hip_y_start:.2g} m | "
              f"{100 * h[0]['fraction_fallen']:.1f} % → {100 * h[-1]['fraction_fallen']:.1f} % |", flush=True)
    print(f"\n{walkers} of {len(args.seeds)} seeds evolve a 10 s walker beyond 0.5 m in {args.generations} generations")


if __name__ == "__main__":
    main()

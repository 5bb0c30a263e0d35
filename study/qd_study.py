"""Quality diversity against the GA and CMA-ES: upright, planted 10 s walkers found per seed (docs/howto/qd.md).

    python study/qd_study.py [--presets paper robust] [--seeds 0-9] [--optimizers map-elites cma-me ga cmaes]
        [--factor 1] [--out study/qd] [--figure docs/img/qd-coverage]

Per preset, optimizer and seed: one run of 200 x (30 x factor) into a temporary folder; then every
candidate — the archive's elites (quality diversity) or the final population (GA, CMA-ES) — is measured
on flat ground with the objective off (`cpgwalk.analysis.archive.measure_elite`): the real walkers
(no fall, >= 1 m, median stance slip < 1 cm, hip >= 0.12 m, |theta1| <= 0.6 rad) are counted, and the
slopes of -5..+5 deg walked by every walker and by the five fittest candidates; the walker of the most
slopes (then the longest distance) is kept with its genes. Writes OUT.jsonl
(one line a run; rerunning skips the runs already there) and prints the table; --figure STEM draws the
coverage and QD score over the iterations of every quality-diversity row of OUT.jsonl (median and range
over the seeds, per preset, optimizer and budget) into STEM.png and STEM.pdf.
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from pathlib import Path

import numpy as np
from jsonl import read_rows, seed_range

from cpgwalk import load_config
from cpgwalk.analysis.archive import measure_elite
from cpgwalk.evaluation.simulate import parallel_map
from cpgwalk.evolution.qd import QD_OPTIMIZERS
from cpgwalk.evolution.run import evolve

STEPPING = 10  # alternating steps in 10 s on flat ground: a walker that steps, not a shuffle with both feet down


def candidates(run: Path, optimizer: str) -> tuple[np.ndarray, np.ndarray]:
    """(genes, fitness) of the archive's elites, or of the last evaluated population."""
    if optimizer in QD_OPTIMIZERS:
        with np.load(run / "archive.npz") as z:
            return z["genes"].copy(), z["fitness"].copy()
    with np.load(run / "checkpoint.npz") as z:
        genes, fitness = z["evaluated_population"].copy(), z["evaluated_fitness"].copy()
    unique, index = np.unique(genes, axis=0, return_index=True)
    return unique, fitness[index]


# "robust" is the robust preset of round one of the robust-walking study (its definition until round two
# replaced it), spelled out so that every seed of this study runs the same configuration
PRESETS = {"paper": ("paper", {}),
           "robust": ("paper", {"genome.layout": "tilt", "start.hip_split": 0.4,
                                "objective.slopes": [-4.0, -2.0, 0.0, 2.0, 4.0], "objective.aggregate": "mean",
                                "objective.survival": True, "objective.min_hip_height": 0.12,
                                "objective.max_tilt": 0.6})}


def one_run(preset: str, optimizer: str, seed: int, factor: int) -> dict:
    base, overrides = PRESETS[preset]
    cfg = load_config(preset=base, overrides={**overrides, "ga.optimizer": optimizer,
                                              "ga.generations": 30 * factor})
    started = time.perf_counter()
    with tempfile.TemporaryDirectory() as tmp:
        result = evolve(cfg, seed=seed, out_dir=Path(tmp) / "run")
        wall = time.perf_counter() - started
        genes, fitness = candidates(result.out_dir, optimizer)
        last = result.history[-1]
    measured = parallel_map(lambda g: measure_elite(g, cfg), list(genes))
    walkers = [i for i, m in enumerate(measured) if m["walker"]]
    stepping = [i for i in walkers if measured[i]["steps"] >= STEPPING]
    fittest = list(np.argsort(-fitness)[:5])
    chosen = sorted(set(walkers) | {int(j) for j in fittest})
    for i, m in zip(chosen, parallel_map(lambda i: measure_elite(genes[i], cfg, slopes=True), chosen),
                    strict=True):
        measured[i] = m
    slopes = [m.get("slopes", 0) for m in measured]
    best_walker = max(walkers, key=lambda i: (measured[i]["slopes"], measured[i]["distance"])) if walkers else None
    return {"preset": preset, "optimizer": optimizer, "seed": seed, "factor": factor,
            "evaluations": int(last["evaluations"]), "wall_s": round(wall, 1), "candidates": len(genes),
            "walkers": len(walkers), "walker_slopes_max": max((slopes[i] for i in walkers), default=0),
            "stepping_walkers": len(stepping), "stepping_slopes_max": max((slopes[i] for i in stepping), default=0),
            "slopes_max": max(slopes), "best_fitness": float(result.best_fitness),
            "coverage": [r["coverage"] for r in result.history], "qd_score": [r["qd_score"] for r in result.history],
            "best_walker": None if best_walker is None else {**measured[best_walker],
                                                             "genes": [float(g) for g in genes[best_walker]]}}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--presets", nargs="+", default=["paper", "robust"])
    ap.add_argument("--seeds", default="0-9")
    ap.add_argument("--optimizers", nargs="+", default=["map-elites", "cma-me", "ga", "cmaes"])
    ap.add_argument("--factor", type=int, default=1, help="budget: 200 x (30 x factor)")
    ap.add_argument("--out", default=str(Path(__file__).parents[1] / "study" / "qd"))
    ap.add_argument("--figure", metavar="STEM", help="draw the coverage and QD score curves, run nothing")
    args = ap.parse_args()
    if args.figure:
        figure(read_rows(Path(args.out + ".jsonl")), Path(args.figure))
        return
    seeds = seed_range(args.seeds)
    out = Path(args.out + ".jsonl")
    out.parent.mkdir(parents=True, exist_ok=True)
    rows = read_rows(out)
    done = {(r["preset"], r["optimizer"], r["seed"], r["factor"]) for r in rows}
    for preset in args.presets:
        for optimizer in args.optimizers:
            for seed in seeds:
                if (preset, optimizer, seed, args.factor) in done:
                    continue
                row = one_run(preset, optimizer, seed, args.factor)
                rows.append(row)
                with open(out, "a") as fh:
                    fh.write(json.dumps(row) + "\n")
                print(json.dumps({k: v for k, v in row.items() if k not in ("coverage", "qd_score", "best_walker")}),
                      flush=True)
    print(table(rows))


def table(rows: list[dict]) -> str:
    """The how-to's table: per preset, optimizer and budget, over the seeds run."""
    out = ["| preset | optimizer | budget | seeds | seeds with a walker | walkers per seed (median, max) | "
           "seeds with a stepping walker | stepping walkers (median, max) | most slopes: stepping walker / "
           "walker / any | final coverage (median) | wall s (median) |",
           "|---|---|---|---|---|---|---|---|---|---|---|"]
    for preset, optimizer, factor in sorted({(r["preset"], r["optimizer"], r["factor"]) for r in rows}):
        sel = [r for r in rows if (r["preset"], r["optimizer"], r["factor"]) == (preset, optimizer, factor)]
        w = [r["walkers"] for r in sel]
        st = [r.get("stepping_walkers", 0) for r in sel]
        cov = [r["coverage"][-1] for r in sel if r["coverage"][-1] == r["coverage"][-1]]
        label = optimizer if optimizer in QD_OPTIMIZERS else f"{optimizer} (final population)"
        out.append(f"| {preset} | {label} | 200 × {30 * factor} | {len(sel)} | {sum(x > 0 for x in w)} | "
                   f"{np.median(w):g}, {max(w)} | {sum(x > 0 for x in st)} | {np.median(st):g}, {max(st)} | "
                   f"{max(r.get('stepping_slopes_max', 0) for r in sel)} / {max(r['walker_slopes_max'] for r in sel)}"
                   f" / {max(r['slopes_max'] for r in sel)} | {f'{np.median(cov):.2f}' if cov else '—'} | "
                   f"{np.median([r['wall_s'] for r in sel]):.0f} |")
    return "\n".join(out)

def figure(rows: list[dict], stem: Path) -> None:
    """Coverage and QD score against the iteration: per preset, optimizer and budget, the median over the
    seeds (line) and their range (band)."""
    from cpgwalk.viz import new_figure, save_figure

    qd_rows = [r for r in rows if r["optimizer"] in QD_OPTIMIZERS]
    presets = sorted({r["preset"] for r in qd_rows})
    fig = new_figure(5.2 * len(presets), 6.4)
    axes = fig.subplots(2, len(presets), squeeze=False, sharex="col")
    for col, preset in enumerate(presets):
        for key in sorted({(r["optimizer"], r["factor"]) for r in qd_rows if r["preset"] == preset}):
            sel = [r for r in qd_rows if (r["preset"], r["optimizer"], r["factor"]) == (preset, *key)]
            for row, field in enumerate(("coverage", "qd_score")):
                curves = np.array([r[field] for r in sel], dtype=float)
                x = np.arange(1, curves.shape[1] + 1)
                color = "tab:orange" if key[0] == "map-elites" else "tab:blue"
                axes[row, col].plot(x, np.median(curves, axis=0), color=color, linestyle="-" if key[1] == 1 else "--",
                                    label=f"{key[0]}, 200 × {30 * key[1]} ({len(sel)} seeds)")
                axes[row, col].fill_between(x, curves.min(axis=0), curves.max(axis=0), color=color, alpha=0.12,
                                            linewidth=0)
        axes[0, col].set_title(f"{preset}")
        axes[0, col].set_ylabel("coverage (fraction of cells)")
        axes[1, col].set_ylabel("QD score (m)")
        axes[1, col].set_xlabel("iteration (200 genomes each)")
        axes[0, col].legend(fontsize=8)
    fig.tight_layout()
    save_figure(fig, stem)


if __name__ == "__main__":
    main()

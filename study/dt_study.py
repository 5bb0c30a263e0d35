"""The time step's convergence study: which step keeps the outcome of the genomes that matter (docs/model.md,
"The time step").

    python study/dt_study.py [--presets paper robust original] [--dts 1e-5 2e-5 5e-5 1e-4 2e-4 5e-4]
        [--out study/dt] [--work /tmp/cpgwalk-dt-study] [--figure docs/img/dt-study] [--quick]
        [--touchdown first-step|crossing]

Per preset, a few hundred genomes that matter: the stored study bests (study/*.jsonl), and from
evolutions run here at 10^-5 s (cached in --work) the fittest of the final populations and a sample of
the rest (GA runs of `paper` and `original`), the MAP-Elites archive of stage 1 and the final population
of stage 2 (runs of `robust`). Each genome is evaluated at every step on flat ground and on every slope
of -5..+5 deg (objective and [vary] off, fitness the hip's displacement): fall, flat distance, slopes
walked (no fall and >= 0.5 m: `analysis.stats.walked`) and the six gait descriptors. A genome keeps its
outcome at a step when, against 10^-5 s, it falls or not alike on flat ground, its flat distance is
within 2 % (or 1 cm), and it walks the same slopes. Writes OUT.jsonl (one line per preset, genome
source and step: the outcomes of every genome) and OUT-summary.json, prints the table (the fraction
kept per step, of all genomes and of the 10 s walkers, and the largest step that keeps >= 95 %), and
draws STEM.png / STEM.pdf. --touchdown measures every genome with that rule for the contact's anchor
(ground.touchdown, docs/model.md §4; the genomes are the same, evolved under each preset's own rule).
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

from cpgwalk import load_config
from cpgwalk.analysis.stats import walked
from cpgwalk.core.step import DESCRIPTORS
from cpgwalk.cpg import networks
from cpgwalk.cpg.genome import encode_network
from cpgwalk.evaluation.evaluators import evaluate
from cpgwalk.evolution.run import evolve

ROOT = Path(__file__).resolve().parent.parent
REFERENCE = 1e-5  # the step every other is compared with (the paper's)
DTS = (1e-5, 2e-5, 5e-5, 1e-4, 2e-4, 5e-4)
# a step finer than the reference: how often the outcome differs between 10^-5 s and half of it is the floor
# no coarser step can beat (chaotic gaits flip on any perturbation)
FINER = 5e-6
SLOPES = tuple(range(-5, 6))
KEEP = 0.95                     # the fraction of genomes a step must keep the outcome of
# how far below the floor's (FINER's) rank agreement a step may fall. 0.05 is about the noise between
# neighbouring steps (robust: 0.941 at 5e-5 s, 0.949 at 1e-4 s); with 0.03, robust's largest would be 2e-5 s
RANK_MARGIN = 0.05
DISTANCE_TOLERANCE = (0.02, 0.01)  # relative, absolute (m): flat distance kept within the larger
STUDY_BESTS = {"paper": "paper.jsonl", "robust": "qd+vary4+validate.jsonl"}  # round two's robust preset


def measure_config(preset: str, dt: float, slope: float = 0.0, touchdown: str | None = None):
    """The preset's body, ground and start at step `dt` on a plane of `slope` deg, objective and [vary]
    off, fitness the hip's displacement; the touchdown's anchor by `touchdown` (None: the preset's)."""
    cfg = load_config(preset=preset).without_objective().without_vary()
    if touchdown is not None:
        cfg = cfg.replace(ground={"touchdown": touchdown})
    return cfg.replace(evaluation={"dt": dt, "fine_dt": min(dt, cfg.evaluation.fine_dt), "fitness": "hip",
                                   "score_after": 0.0, "score_from_touchdown": 0}, terrain={"slope": float(slope)})


def _evolved(preset: str, seed: int, work: Path, quick: bool) -> dict[str, np.ndarray]:
    """Genomes from one run of `preset` at its own step (cached in work/PRESET-seedSEED.npz)."""
    cache = work / f"{preset}-seed{seed}.npz"
    if cache.exists():
        with np.load(cache) as z:
            return {k: z[k] for k in z.files}
    run = work / f"{preset}-seed{seed}"
    if preset == "robust":
        cfg = load_config(preset="robust", overrides={"ga.generations": 6, "incremental.generations": 6,
                                                       "vary.widen_generations": 4} if quick else None)
        evolve(cfg, seed=seed, out_dir=run, force=True)
        with np.load(run / "stage1" / "archive.npz") as z:
            order = np.argsort(-z["fitness"], kind="stable")
            archive = z["genes"][order[:100]]
        with np.load(run / "stage2" / "checkpoint.npz") as z:
            last, fit = z["evaluated_population"], z["evaluated_fitness"]
        out = {"stage 1 archive": archive, "stage 2 population": _fittest_and_rest(last, fit, 60, 0, seed)}
    else:
        cfg = load_config(preset=preset, overrides={"ga.generations": 3 if quick else 10})
        evolve(cfg, seed=seed, out_dir=run, force=True)
        with np.load(run / "checkpoint.npz") as z:
            last, fit = z["evaluated_population"], z["evaluated_fitness"]
        out = {"GA population": _fittest_and_rest(last, fit, 60, 20, seed)}
    np.savez(cache, **out)
    return out


def _fittest_and_rest(genes: np.ndarray, fitness: np.ndarray, fittest: int, rest: int, seed: int) -> np.ndarray:
    """The `fittest` fittest distinct genomes and `rest` others drawn at random (seeded)."""
    unique, index = np.unique(genes, axis=0, return_index=True)
    order = np.argsort(-np.where(np.isfinite(fitness[index]), fitness[index], -np.inf), kind="stable")
    top, others = unique[order[:fittest]], unique[order[fittest:]]
    pick = np.random.default_rng(seed).permutation(len(others))[:rest]
    return np.vstack([top, others[np.sort(pick)]])


def genome_sets(preset: str, work: Path, seeds: list[int], quick: bool) -> dict[str, np.ndarray]:
    """{source: genes} of the genomes that matter for `preset`."""
    n_genes = load_config(preset=preset).n_genes
    sets: dict[str, np.ndarray] = {}
    if preset in STUDY_BESTS:
        rows = [json.loads(line) for line in open(ROOT / "study" / STUDY_BESTS[preset])]
        sets["study bests"] = np.array([row["genes"] for row in rows if len(row["genes"]) == n_genes])
    else:
        sets["stored network"] = encode_network(networks.original_best(), load_config(preset=preset))[None, :]
    for seed in seeds:
        for source, genes in _evolved(preset, seed, work, quick).items():
            sets[f"{source}, seed {seed}"] = genes
    return sets


def outcomes(genes: np.ndarray, preset: str, dt: float, touchdown: str | None = None) -> dict[str, list]:
    """Fall, flat distance, descriptors (flat) and slopes walked of every genome at step dt."""
    flat = evaluate(genes, measure_config(preset, dt, 0.0, touchdown))
    walks = []
    for slope in SLOPES:
        r = flat if slope == 0 else evaluate(genes, measure_config(preset, dt, slope, touchdown))
        walks.append([walked(bool(f), float(d)) for f, d in zip(r.fell, r.fitness, strict=True)])
    return {"fell": flat.fell.tolist(), "distance": np.round(flat.fitness, 6).tolist(),
            "descriptors": np.round(flat.descriptors, 6).tolist(), "slopes": np.array(walks).T.astype(int).tolist()}


def kept(fine: dict[str, list], coarse: dict[str, list]) -> np.ndarray:
    """Which genomes keep their outcome at the coarse step (fall, flat distance, slopes walked)."""
    d0, d = np.array(fine["distance"]), np.array(coarse["distance"])
    rel, floor = DISTANCE_TOLERANCE
    same_fall = np.array(fine["fell"]) == np.array(coarse["fell"])
    near = np.abs(d - d0) <= np.maximum(rel * np.abs(d0), floor)
    same_slopes = (np.array(fine["slopes"]) == np.array(coarse["slopes"])).all(axis=1)
    return same_fall & near & same_slopes


def _ranks(x: np.ndarray) -> np.ndarray:
    from scipy.stats import rankdata
    return rankdata(x)


def rank_agreement(a: np.ndarray, b: np.ndarray) -> float:
    """Spearman's rank correlation of two samples (what a selection by rank sees of a change of step)."""
    return float(np.corrcoef(_ranks(a), _ranks(b))[0, 1])


def summarise(rows: list[dict], dts: tuple[float, ...]) -> dict[str, dict]:
    """Per preset, `summarise_preset` of its rows."""
    return {preset: summarise_preset([r for r in rows if r["preset"] == preset], dts)
            for preset in dict.fromkeys(r["preset"] for r in rows)}


def summarise_preset(rows: list[dict], dts: tuple[float, ...]) -> dict:
    """Per step, against REFERENCE: the fraction of genomes that keep their outcome (`kept`: all genomes,
    and the 10 s walkers at REFERENCE), the same among the genomes whose outcome is converged at REFERENCE
    (it equals FINER's), Spearman's rank agreement of the flat distance and of the count of slopes walked,
    and the median |change| of each descriptor over the walkers. Two conclusions: the largest step up to
    which every step keeps >= KEEP of the outcomes (the strict test), and the largest up to which the rank
    agreements stay within RANK_MARGIN of FINER's (the floor: how much the reference's own ranking moves
    under a smaller step)."""
    by = {(r["source"], r["dt"]): r for r in rows}
    sources = list(dict.fromkeys(r["source"] for r in rows))
    pooled = {dt: {key: np.concatenate([np.array(by[(source, dt)][key]) for source in sources])
                   for key in ("fell", "distance", "slopes", "descriptors")} for dt in dts}
    fine = pooled[REFERENCE]
    walkers = ~fine["fell"].astype(bool)
    converged = kept(fine, pooled[FINER]) if FINER in dts else np.ones_like(walkers)
    table = []
    for dt in dts:
        k = kept(fine, pooled[dt])
        change = np.nanmedian(np.abs(pooled[dt]["descriptors"][walkers] - fine["descriptors"][walkers]), axis=0)
        table.append({
            "dt": dt, "genomes": int(k.size), "kept": float(k.mean()), "walkers": int(walkers.sum()),
            "walkers_kept": float(k[walkers].mean()) if walkers.any() else float("nan"),
            "converged": int(converged.sum()), "converged_kept": float(k[converged].mean()),
            "rank_distance": rank_agreement(fine["distance"], pooled[dt]["distance"]),
            "rank_slopes": rank_agreement(fine["slopes"].sum(axis=1), pooled[dt]["slopes"].sum(axis=1)),
            "descriptor_change": dict(zip(DESCRIPTORS, np.round(change, 5).tolist(), strict=True))})
    coarser = [t for t in table if t["dt"] >= REFERENCE]
    strict = REFERENCE
    for t in coarser:  # the largest step up to which every step keeps >= KEEP
        if not (t["kept"] >= KEEP and (t["walkers_kept"] >= KEEP or not t["walkers"])):
            break
        strict = t["dt"]
    floor = next((t for t in table if t["dt"] == FINER), None)
    ranked = REFERENCE
    for t in coarser if floor is not None else []:
        if not (t["rank_distance"] >= floor["rank_distance"] - RANK_MARGIN
                and t["rank_slopes"] >= floor["rank_slopes"] - RANK_MARGIN):
            break
        ranked = t["dt"]
    return {"steps": table, "largest_kept": strict, "largest_ranked": ranked}


def figure(summary: dict[str, dict], stem: Path) -> None:
    """(a) the fraction of outcomes kept against REFERENCE (all genomes; dashed: the genomes converged at
    it), (b) the rank agreement of the flat distance (dashed: of the slopes walked), per preset and step."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, (ax_k, ax_r) = plt.subplots(1, 2, figsize=(9.6, 3.8))
    for preset, s in summary.items():
        steps = [t for t in s["steps"] if t["dt"] != REFERENCE]
        dts = [t["dt"] for t in steps]
        line, = ax_k.plot(dts, [100 * t["kept"] for t in steps], "o-", label=preset)
        ax_k.plot(dts, [100 * t["converged_kept"] for t in steps], "s--", color=line.get_color())
        ax_r.plot(dts, [t["rank_distance"] for t in steps], "o-", color=line.get_color(), label=preset)
        ax_r.plot(dts, [t["rank_slopes"] for t in steps], "s--", color=line.get_color())
    ax_k.axhline(100 * KEEP, color="0.5", lw=0.8, ls=":")
    ax_k.set_ylabel("outcome kept against 10⁻⁵ s (%)")
    ax_k.set_ylim(0, 102)
    ax_k.set_title("(a) fall, distance ±2 %, slopes walked; dashed: converged genomes", fontsize=8)
    ax_r.set_ylabel("Spearman rank agreement with 10⁻⁵ s")
    ax_r.set_ylim(0, 1.02)
    ax_r.set_title("(b) flat distance; dashed: slopes walked", fontsize=8)
    for ax in (ax_k, ax_r):
        ax.set_xscale("log")
        ax.axvline(REFERENCE, color="0.7", lw=0.8)
        ax.set_xlabel("time step Δt (s)")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, loc="lower left")
    fig.tight_layout()
    for ext in ("png", "pdf"):
        fig.savefig(f"{stem}.{ext}", dpi=150)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--presets", nargs="+", default=["paper", "robust", "original"])
    parser.add_argument("--dts", nargs="+", type=float, default=[FINER, *DTS])
    parser.add_argument("--seeds", nargs="+", type=int, default=None,
                        help="evolution seeds (default 0 1 2; robust 0 1)")
    parser.add_argument("--out", default=str(ROOT / "study" / "dt"))
    parser.add_argument("--work", default="/tmp/cpgwalk-dt-study")
    parser.add_argument("--figure", default=str(ROOT / "docs" / "img" / "dt-study"))
    parser.add_argument("--quick", action="store_true", help="short evolutions (a check of the script)")
    parser.add_argument("--touchdown", choices=["first-step", "crossing"], default=None,
                        help="the touchdown's anchor for every measurement (default: each preset's)")
    parser.add_argument("--compare", nargs=2, metavar=("FIRST.jsonl", "CROSSING.jsonl"),
                        help="only the figure of two stored runs side by side (the touchdown rules: `paper` and "
                             "`robust`), as --figure")
    parser.add_argument("--summary", action="store_true", help="only the table and figure of the stored OUT.jsonl")
    args = parser.parse_args()
    if args.compare:
        summaries = {}
        for path, rule in zip(args.compare, ("first step", "crossing"), strict=True):
            rows = [json.loads(line) for line in open(path)]
            for preset, s in summarise(rows, tuple(sorted({r["dt"] for r in rows}))).items():
                if preset != "original":
                    summaries[f"{preset}, {rule}"] = s
        figure(summaries, Path(args.figure))
        return
    work = Path(args.work)
    work.mkdir(parents=True, exist_ok=True)
    dts = tuple(sorted(args.dts))
    rows = []
    for preset in ([] if args.summary else args.presets):
        seeds = args.seeds if args.seeds is not None else ([0, 1] if preset == "robust" else [0, 1, 2])
        started = time.perf_counter()
        sets = genome_sets(preset, work, seeds, args.quick)
        print(f"{preset}: {sum(len(g) for g in sets.values())} genomes ({time.perf_counter() - started:.0f} s)",
              flush=True)
        for dt in dts:
            started = time.perf_counter()
            for source, genes in sets.items():
                rows.append({"preset": preset, "source": source, "dt": dt,
                             **outcomes(genes, preset, dt, args.touchdown)})
            print(f"  dt {dt:g}: {time.perf_counter() - started:.1f} s", flush=True)
    out = Path(args.out)
    if rows:
        with open(out.with_suffix(".jsonl"), "w") as fh:
            for row in rows:
                fh.write(json.dumps(row) + "\n")
    else:  # --summary: the stored outcomes
        rows = [json.loads(line) for line in open(out.with_suffix(".jsonl"))]
        dts = tuple(sorted({r["dt"] for r in rows}))
    summary = summarise(rows, dts)
    out.with_name(out.name + "-summary.json").write_text(json.dumps(summary, indent=1) + "\n")
    for preset, s in summary.items():
        print(f"\n{preset}: largest step keeping >= {KEEP:.0%} of the outcomes: {s['largest_kept']:g} s; largest whose "
              f"ranking stays within {RANK_MARGIN} of {FINER:g} s's: {s['largest_ranked']:g} s")
        print(f"{'dt (s)':>8} {'genomes':>8} {'kept':>6} {'walkers':>8} {'kept':>6} {'converged':>10} {'kept':>6} "
              f"{'rank dist':>9} {'rank slopes':>11}  median |change| of the walkers' descriptors")
        for t in s["steps"]:
            change = "  ".join(f"{k} {v:.3g}" for k, v in t["descriptor_change"].items())
            print(f"{t['dt']:8.0e} {t['genomes']:8d} {t['kept']:6.1%} {t['walkers']:8d} {t['walkers_kept']:6.1%} "
                  f"{t['converged']:10d} {t['converged_kept']:6.1%} {t['rank_distance']:9.3f} {t['rank_slopes']:11.3f}"
                  f"  {change}")
    if args.figure:
        figure(summary, Path(args.figure))


if __name__ == "__main__":
    main()

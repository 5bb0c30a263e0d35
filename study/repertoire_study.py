"""Round three's lever 4, measured as an upper bound: does a repertoire of the `robust` preset's own
gaits cover the slopes that no single best walks?

    python study/repertoire_study.py --seeds 0-4 --threads 2 --out study/repertoire

For each seed: `cpgwalk evolve --preset robust` (the run kept under --work), then every genome the
run holds — its best, stage 2's last population, stage 1's MAP-Elites archive — on each slope of
-5..+5 deg at the fine step with the objective off (as `cpgwalk analyze` measures); a slope is
covered when some genome walks it upright (no fall, >= 0.5 m in 10 s, hip >= 0.12 m and
|theta1| <= 0.6 rad, the last two checked on a recorded run of each genome chosen). The repertoire is
a greedy set cover of the covered slopes. Its slope is known to the repertoire (an oracle sensor) and
each slope is walked from the start: no switching between gaits while walking is measured. One row
a seed, appended to OUT/rows.jsonl (a seed already there is skipped).
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

from cpgwalk import evolve, load_config, simulate
from cpgwalk.analysis.gait import measure
from cpgwalk.cpg.genome import load_genome
from cpgwalk.evaluation.evaluators import make_evaluator
from cpgwalk.evaluation.judge import fine_config
from cpgwalk.evaluation.simulate import record_interval
from cpgwalk.evolution.rundir import read_checkpoint
from cpgwalk.evolution.stages import first_stage_genomes
from cpgwalk.spec.target import UPRIGHT_HIP, UPRIGHT_TILT

SLOPES = tuple(range(-5, 6))
WALKED = 0.5  # m


def seeds_of(text: str) -> list[int]:
    if "-" in text:
        lo, hi = text.split("-")
        return list(range(int(lo), int(hi) + 1))
    return [int(s) for s in text.split(",")]


def candidates(run: Path, cfg) -> np.ndarray:
    """The run's genomes: best, stage 2's last population, stage 1's archive (duplicates removed)."""
    best = load_genome(run / "best.json", cfg)[None, :]
    population = read_checkpoint(run / "stage2")["evaluated_population"]
    archive, _ = first_stage_genomes(run / "stage1")
    genes = np.concatenate([best, population, archive])
    _, first = np.unique(genes, axis=0, return_index=True)
    return genes[np.sort(first)]


def upright_walk(genes: np.ndarray, cfg) -> tuple[bool, float]:
    r = simulate(genes, cfg, record_every=record_interval(cfg, 1e-3))
    m = measure(r.data, cfg, r.fell, r.t_end)
    return bool(not r.fell and m.distance >= WALKED and m.hip_height_min >= UPRIGHT_HIP
                and max(abs(m.theta1_min), abs(m.theta1_max)) <= UPRIGHT_TILT), float(m.distance)


def study(seed: int, work: Path, threads: int) -> dict:
    preset = load_config(preset="robust")
    run = work / f"seed{seed}"
    started = time.perf_counter()
    if not (run / "best.json").exists():
        evolve(preset, seed=seed, out_dir=run, force=True, threads=threads)
    evolve_s = time.perf_counter() - started
    judged = fine_config(preset).without_vary().without_objective()
    genes = candidates(run, preset)
    started = time.perf_counter()
    walks = np.zeros((len(genes), len(SLOPES)), dtype=bool)
    for j, slope in enumerate(SLOPES):
        cfg = judged.replace(terrain={"slope": float(slope)})
        with make_evaluator("local", cfg, threads) as ev:
            r = ev.evaluate(genes)
        d = r.descriptors
        # a screen by the kernels' descriptors (mean hip height, largest tilt); the chosen are checked below
        walks[:, j] = (~r.fell) & (r.fitness >= WALKED) & (d[:, 1] <= UPRIGHT_TILT) & (d[:, 0] >= UPRIGHT_HIP)
    screen_s = time.perf_counter() - started
    best_slopes = [int(s) for s, ok in zip(SLOPES, (upright_walk(genes[0], judged.replace(
        terrain={"slope": float(s)}))[0] for s in SLOPES), strict=True) if ok]
    # greedy set cover of the screened slopes, each chosen genome's slopes checked on a recorded run
    left, chosen = set(range(len(SLOPES))), []
    while left:
        gains = [len(left & set(np.nonzero(walks[i])[0])) for i in range(len(genes))]
        i = int(np.argmax(gains))
        if gains[i] == 0:
            break
        confirmed = [j for j in sorted(left & set(np.nonzero(walks[i])[0]))
                     if upright_walk(genes[i], judged.replace(terrain={"slope": float(SLOPES[j])}))[0]]
        walks[i, [j for j in range(len(SLOPES)) if j not in confirmed]] = False
        if confirmed:
            chosen.append({"genome": i, "slopes": [SLOPES[j] for j in confirmed]})
            left -= set(confirmed)
    covered = sorted(s for c in chosen for s in c["slopes"])
    return {"seed": seed, "genomes": len(genes), "best_slopes": best_slopes, "covered": covered,
            "repertoire": chosen, "screened_per_slope": [int(walks[:, j].sum()) for j in range(len(SLOPES))],
            "evolve_s": round(evolve_s, 1), "screen_s": round(screen_s, 1)}


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--seeds", default="0-4")
    p.add_argument("--threads", type=int, default=2)
    p.add_argument("--work", default="/tmp/repertoire-runs", help="where the runs are kept")
    p.add_argument("--out", default="study/repertoire")
    args = p.parse_args()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    rows_path = out / "rows.jsonl"
    done = {json.loads(line)["seed"] for line in rows_path.read_text().splitlines()} if rows_path.exists() else set()
    for seed in seeds_of(args.seeds):
        if seed in done:
            continue
        row = study(seed, Path(args.work), args.threads)
        with open(rows_path, "a") as fh:
            fh.write(json.dumps(row) + "\n")
        print(f"seed {seed}: best walks {len(row['best_slopes'])} slopes, a repertoire of "
              f"{len(row['repertoire'])} of its {row['genomes']} genomes {len(row['covered'])}: {row['covered']}")


if __name__ == "__main__":
    main()

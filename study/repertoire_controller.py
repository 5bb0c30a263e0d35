"""Round three's lever 4 measured: the `robust` preset's best with a repertoire built over its own run
(`cpgwalk repertoire`: multi-task MAP-Elites with the slope as the task), switched on the sensed slope,
against the best alone.

    python study/repertoire_controller.py --seeds 0-4 --threads 2 --min-span 0.02

For each seed: `cpgwalk evolve --preset robust --seed N` into RUNS/seedN (kept; an existing finished run
is reused), a copy RUNS/seedN+repSPAN, `build_repertoire` on the copy, then the controller measured as
`study/robust_study.py` measures a candidate (`cpgwalk analyze` at 1e-5 s: flat, the 11 slopes,
slip, posture, the return map, pushes, the 16 courses; and MuJoCo 10 s on flat ground), under the study's
analysis configuration with cpg.repertoire set. One row a seed, appended to OUT (a seed already there is
skipped). No seed is picked.
"""

from __future__ import annotations

import argparse
import json
import shutil
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
import robust_study as rs  # noqa: E402

from cpgwalk import evolve, load_config  # noqa: E402
from cpgwalk.analysis.analyze import analyze  # noqa: E402
from cpgwalk.cpg.genome import load_genome  # noqa: E402
from cpgwalk.evolution.repertoire import build_repertoire  # noqa: E402

PRESET_ROWS = Path(__file__).parents[1] / "study" / "timestep" / \
    "qd5x+vary8x2+gated-target-validate-run@1e-4.jsonl"


def the_run(runs: Path, seed: int, threads: int) -> Path:
    run = runs / f"seed{seed}"
    if not (run / "best.json").exists() or not (run / "stage2" / "best.json").exists():
        cfg = load_config(preset="robust")
        evolve(cfg, seed=seed, out_dir=run, threads=threads, force=True)
    return run


def measure(genes: np.ndarray, cfg) -> dict:
    a = analyze(genes, cfg, roughness=False)
    d = a.to_dict()
    row = {k: d[k] for k in ("fell", "t_end", "distance", "slopes_walked", "slip_median", "hip_height_min",
                             "theta1_min", "theta1_max", "stable", "max_multiplier", "contraction",
                             "push_forward", "push_backward", "steps", "period")}
    row["slopes"] = [s["slope"] for s in d["slopes"] if not s["fell"] and s["distance"] >= 0.5]
    row["mujoco_10s"], row["mujoco_distance"] = rs.mujoco_run(genes, cfg)
    row["fit_stable"], row["fit_max_multiplier"] = a.fit_stable, a.fit_max_multiplier
    row["courses_walked"], row["courses"] = d["courses_walked"], rs._course_marks(d["courses"])
    row["target"] = rs.meets_target(row)
    row["upright_walker"] = rs.upright_walker(row)
    return row


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--seeds", default="0-4")
    p.add_argument("--runs", default="/tmp/repertoire-runs")
    p.add_argument("--iterations", type=int, default=100)
    p.add_argument("--batch", type=int, default=64)
    p.add_argument("--min-span", type=float, default=0.02)
    p.add_argument("--no-courses", action="store_true", help="choose the controller by the slopes alone")
    p.add_argument("--threads", type=int, default=2)
    p.add_argument("--out", default=str(Path(__file__).parents[1] / "study" / "repertoire" /
                                        "controller.jsonl"))
    args = p.parse_args()
    lo, _, hi = args.seeds.partition("-")
    seeds = list(range(int(lo), int(hi or lo) + 1))
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    def key(r: dict) -> tuple:
        return r["seed"], r["min_span"], r["iterations"], r.get("courses_selection", False)
    done = {key(r) for r in map(json.loads, out.read_text().splitlines())} if out.exists() else set()
    preset = {r["seed"]: r for r in map(json.loads, PRESET_ROWS.read_text().splitlines())}
    for seed in seeds:
        if (seed, args.min_span, args.iterations, not args.no_courses) in done:
            continue
        run = the_run(Path(args.runs), seed, args.threads)
        copy = Path(args.runs) / f"seed{seed}+rep{args.min_span:g}x{args.iterations}{'' if args.no_courses else 'c'}"
        if copy.exists():
            shutil.rmtree(copy)
        shutil.copytree(run, copy)
        started = time.perf_counter()
        built = build_repertoire(copy, iterations=args.iterations, batch=args.batch, threads=args.threads,
                                 min_span=args.min_span, courses=not args.no_courses)
        build_s = time.perf_counter() - started
        analysis = load_config(overrides={**rs.ROBUST_BODY, "cpg.repertoire": str(copy / "repertoire.json"),
                                          "cpg.slope_min_span": args.min_span})
        genes = load_genome(copy / "best.json", analysis)
        same_best = bool(seed in preset and np.array_equal(genes, np.array(preset[seed]["genes"])))
        row = {"seed": seed, "min_span": args.min_span, "iterations": args.iterations, "batch": args.batch,
               "courses_selection": not args.no_courses,
               "elites": built.repertoire.slopes_deg.tolist(), "evaluations": built.evaluations,
               "build_s": round(build_s, 1), "fine_walks": built.walks.tolist(),
               "best_is_preset_row": same_best, **measure(genes, analysis)}
        row["measure_s"] = round(time.perf_counter() - started - build_s, 1)
        with out.open("a") as fh:
            fh.write(json.dumps(row) + "\n")
        print(f"seed {seed}: {len(row['elites'])} elites {row['elites']}, slopes {row['slopes_walked']} "
              f"(preset {preset.get(seed, {}).get('slopes_walked')}), pushes {row['push_forward']}/"
              f"{row['push_backward']}, courses {row['courses_walked']}, MuJoCo {row['mujoco_distance']}, "
              f"{build_s:.0f} + {row['measure_s']:.0f} s", flush=True)


if __name__ == "__main__":
    main()

"""Does a gait still walk in MuJoCo? The transfer table of docs/howto/mujoco.md.

    python study/mujoco_transfer.py [--presets paper original] [--seeds 0-9] [--threads 1]
        [--genes DIR] [--out study/mujoco-transfer]

For the stored network and the best genome of each seed (200 x 30; evolved here unless
DIR/PRESET.jsonl lines with "seed" and "genes" exist, e.g. the robust study's), in each preset:
10 s in cpgwalk and in MuJoCo (`cpgwalk.mujoco.run`, timestep 1e-4 s): fell, distance, and the
slopes of -5..+5 deg walked (no fall and >= 0.5 m). Writes OUT.jsonl and prints the table.
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from pathlib import Path

import numpy as np
from jsonl import read_rows, seed_range

from cpgwalk import load_config, simulate
from cpgwalk import mujoco as cm
from cpgwalk.cpg import networks
from cpgwalk.evolution.run import evolve
from cpgwalk.spec.target import WALKED

SLOPES = range(-5, 6)


def measure(subject, cfg) -> dict:
    """Per engine: fell, distance and slopes walked; for MuJoCo also how many of the 12 runs it
    diverged in (`cm.MujocoDiverged`: counted as not walked, distance nan)."""
    row = {}
    for engine in ("cpgwalk", "mujoco"):
        diverged = 0

        def run(c, engine=engine):
            nonlocal diverged
            if engine == "cpgwalk":
                r = simulate(subject, c, record_every=100)
                return r.fell, r.distance
            try:
                r = cm.run(subject, c, record_every=10)
            except cm.MujocoDiverged:
                diverged += 1
                return True, float("nan")
            return r.fell, r.distance
        fell, distance = run(cfg)
        slopes = 0
        for s in SLOPES:
            f, d = run(cfg.replace(terrain={"slope": float(s)}))
            slopes += (not f) and d >= WALKED
        row[engine] = {"fell": bool(fell), "distance": float(distance), "slopes_walked": int(slopes)}
        if engine == "mujoco":
            row[engine]["diverged_runs"] = diverged
    return row


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--presets", nargs="+", default=["paper", "original"])
    ap.add_argument("--seeds", default="0-9")
    ap.add_argument("--threads", type=int, default=None)
    ap.add_argument("--genes", help="folder with PRESET.jsonl lines {seed, genes} to use instead of evolving")
    ap.add_argument("--out", default=str(Path(__file__).parents[1] / "study" / "mujoco-transfer"))
    args = ap.parse_args()
    seeds = seed_range(args.seeds)
    out = Path(args.out + ".jsonl")
    out.parent.mkdir(parents=True, exist_ok=True)
    rows = read_rows(out)
    done = {(r["preset"], r["subject"]) for r in rows}
    for preset in args.presets:
        evolve_cfg = load_config(preset=preset)
        cfg = evolve_cfg.without_objective()  # the gait is measured without the objective's constraints
        stored = {}
        if args.genes and (Path(args.genes) / f"{preset}.jsonl").exists():
            for line in (Path(args.genes) / f"{preset}.jsonl").read_text().splitlines():
                r = json.loads(line)
                stored[r["seed"]] = np.array(r["genes"])
        subjects = [("original-best", networks.original_best())] + [(f"seed {s}", s) for s in seeds]
        for name, subject in subjects:
            if (preset, name) in done:
                continue
            started = time.perf_counter()
            if isinstance(subject, int):  # a seed: its best genome
                if subject in stored:
                    subject = stored[subject]
                else:
                    with tempfile.TemporaryDirectory() as tmp:
                        subject = evolve(evolve_cfg, seed=subject, out_dir=Path(tmp) / "run",
                                         threads=args.threads).best_genes
            row = {"preset": preset, "subject": name, **measure(subject, cfg),
                   "wall_s": round(time.perf_counter() - started, 1)}
            rows.append(row)
            with open(out, "a") as fh:
                fh.write(json.dumps(row) + "\n")
            print(json.dumps(row), flush=True)
    print("\n| preset | subject | cpgwalk: walks 10 s | distance (m) | slopes walked | "
          "MuJoCo: walks 10 s | distance (m) | slopes walked | MuJoCo diverged (of 12 runs) |\n"
          "|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        a, b = r["cpgwalk"], r["mujoco"]
        print(f"| {r['preset']} | {r['subject']} | {'no' if a['fell'] else 'yes'} | {a['distance']:.2f} | "
              f"{a['slopes_walked']} | {'no' if b['fell'] else 'yes'} | {b['distance']:.2f} | {b['slopes_walked']} | "
              f"{b.get('diverged_runs', 0)} |")


if __name__ == "__main__":
    main()

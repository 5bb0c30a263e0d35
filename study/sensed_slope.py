"""What the slope layout's walkers sense: the gradient each stored study best holds at the end of 10 s on
each slope of the target (-5..+5 deg), at the fine step, against the slope it walked on.

    python study/sensed_slope.py [CANDIDATE] [--out study/timestep]

For each seed of the candidate's rows (OUT/CANDIDATE.jsonl, a slope-layout candidate of robust_study.py):
each slope's outcome (walked: no fall and >= 0.5 m, `analysis.stats.walked`), the sensed gradient at
the end (docs/model.md eq. 5.10, as an angle) and, over the slopes walked, the mean and largest error of
the sensed angle. Writes OUT/CANDIDATE.sensed.json and prints a table.
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

import numpy as np
from robust_study import candidate

from cpgwalk import load_config
from cpgwalk.analysis.stats import walked
from cpgwalk.core.layout import S_GRADIENT
from cpgwalk.evaluation.judge import fine_config
from cpgwalk.evaluation.simulate import continue_from, start_state

SLOPES = tuple(range(-5, 6))


def sensed(genes: np.ndarray, cfg) -> list[dict]:
    rows = []
    for slope in SLOPES:
        c = cfg.replace(terrain={"slope": float(slope)})
        start = start_state(genes, c)
        rollout, end, _ = continue_from(genes, c, start, record_every=1000)
        rows.append({"slope": slope, "walked": walked(rollout.fell, rollout.distance), "fell": bool(rollout.fell),
                     "distance": float(rollout.distance),
                     "sensed_deg": math.degrees(math.atan(end.values[S_GRADIENT]))})
    return rows


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("candidate", nargs="?", default="slope+qd5x+vary8x2+gated-target-validate-run@1e-4")
    ap.add_argument("--out", default=str(Path(__file__).parents[1] / "study" / "timestep"))
    args = ap.parse_args()
    out = Path(args.out)
    cfg = fine_config(load_config(overrides=candidate(args.candidate)[1]))
    if cfg.genome.layout != "slope":
        raise SystemExit(f"{args.candidate} does not sense the slope (genome.layout = {cfg.genome.layout})")
    report = {}
    print(f"{'seed':>4} {'walked':>6}  sensed angle at the end of each slope -5..+5 deg (x: fell)"
          f"{'':6} {'mean err':>8} {'max err':>7}")
    for line in (out / f"{args.candidate}.jsonl").read_text().splitlines():
        row = json.loads(line)
        rows = sensed(np.asarray(row["genes"]), cfg)
        errors = [abs(r["sensed_deg"] - r["slope"]) for r in rows if r["walked"]]
        report[row["seed"]] = {"slopes": rows, "mean_error_deg": float(np.mean(errors)) if errors else None,
                               "max_error_deg": float(np.max(errors)) if errors else None}
        marks = " ".join(f"{r['sensed_deg']:+5.1f}" if not r["fell"] else "    x" for r in rows)
        mean = f"{np.mean(errors):8.2f} {np.max(errors):7.2f}" if errors else f"{'-':>8} {'-':>7}"
        print(f"{row['seed']:4d} {len(errors):6d}  {marks} {mean}")
    record = json.dumps({"candidate": args.candidate, "seeds": report}, indent=1)
    (out / f"{args.candidate}.sensed.json").write_text(record + "\n")


if __name__ == "__main__":
    main()

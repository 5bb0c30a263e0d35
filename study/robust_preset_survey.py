"""The survey behind tests/config/test_robust.py: the `robust` preset at the test's small budget on
several seeds, each best measured as the test measures it (at the fine step, the objective off).

    python study/robust_preset_survey.py [--seeds 0-4] [--out study/robust-preset-test-survey.jsonl]

One JSON line a seed: wall time, fall, distance, steps, median stance slip, lowest hip, largest |theta1|,
the slopes of -5..+5 deg walked, and the validation's record (how many of the battery the choice walks,
of how many candidates, how many passed the gait gate).
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from pathlib import Path

from cpgwalk import analyze, evolve, load_config

sys.path.insert(0, str(Path(__file__).parents[1] / "tests" / "config"))
from test_robust import SMALL  # noqa: E402  (the test's budget, written once)


def survey(seed: int) -> dict:
    cfg = load_config(preset="robust", overrides=SMALL)
    started = time.perf_counter()
    with tempfile.TemporaryDirectory() as tmp:
        result = evolve(cfg, seed=seed, out_dir=Path(tmp) / "run", threads=2)
        validated = json.loads((Path(tmp) / "run" / "best.json").read_text())["validated"]
    wall = time.perf_counter() - started
    g = analyze(result.best_genes, cfg.without_objective(), slopes=tuple(range(-5, 6)), stability=False,
                pushes=False, roughness=False, courses=False)
    return {"seed": seed, "wall_s": round(wall, 1), "fell": g.fell, "distance": round(g.distance, 2),
            "steps": g.steps, "slip": g.slip_median, "hip_min": round(g.hip_height_min, 3),
            "tilt": round(max(abs(g.theta1_min), abs(g.theta1_max)), 2),
            "walked": [row["slope"] for row in g.slopes if row["walked"]],
            "validated": {key: validated.get(key) for key in ("survived", "of", "candidates", "gate")}}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", default="0-4", help="A-B")
    ap.add_argument("--out", default=str(Path(__file__).parents[1] / "study" /
                                         "robust-preset-test-survey.jsonl"))
    args = ap.parse_args()
    lo, hi = (int(x) for x in args.seeds.split("-"))
    rows = [survey(seed) for seed in range(lo, hi + 1)]
    Path(args.out).write_text("".join(json.dumps(row) + "\n" for row in rows))
    for row in rows:
        print(json.dumps(row))


if __name__ == "__main__":
    main()

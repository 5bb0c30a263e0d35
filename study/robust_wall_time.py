"""Wall time of the `robust` preset against round two's, side by side in one session.

    python study/robust_wall_time.py study/timestep/wall-time.jsonl [--seeds 0-2]

Round two's preset (searched at 1e-5 s; MAP-Elites 200 x 30, then 30 GA generations under four condition
sets, the slope widening over 20) and this round's (searched at 1e-4 s and judged at 1e-5 s; 200 x 150, then
60 generations under eight condition sets, widening over 40; `four-conditions@1e-4` the same with four)
and the preset now (`gated`: the same, its best chosen among the whole run by the target's battery behind the
gait gate), alternately on each seed: `evolve` alone on two threads (the end-of-run judging at the fine step included,
no analysis), one JSON row per run appended to the output file. Run it on an idle machine.
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from pathlib import Path

from cpgwalk import evolve, load_config

BOUNDS_BATTERY = {"select.battery": "bounds", "select.candidates": "population", "select.gate": False}
ROUND_TWO = {"evaluation.dt": 1e-5, "ga.generations": 30, "incremental.generations": 30,
             "vary.widen_generations": 20, "vary.conditions": 4, **BOUNDS_BATTERY}
FOUR_CONDITIONS = {"vary.conditions": 4, **BOUNDS_BATTERY}  # the study's qd5x+vary4x2+validate@1e-4
# the time-step round's preset (the study's qd5x+vary8x2+validate@1e-4) and the preset now (its best chosen
# among the whole run by the target's battery behind the gait gate: qd5x+vary8x2+gated-target-validate-run@1e-4)
RUNS = {"round-two": ROUND_TWO, "four-conditions@1e-4": FOUR_CONDITIONS, "round-three": dict(BOUNDS_BATTERY),
        "gated": {}}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("out", help="JSON-lines file the rows are appended to")
    ap.add_argument("--seeds", default="0-2", help="A-B")
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--runs", default=",".join(RUNS), help=f"comma list of {', '.join(RUNS)}")
    args = ap.parse_args()
    lo, hi = (int(x) for x in args.seeds.split("-"))
    with open(args.out, "a") as out:
        for seed in range(lo, hi + 1):
            for name in args.runs.split(","):
                overrides = RUNS[name]
                cfg = load_config(preset="robust", overrides=overrides)
                with tempfile.TemporaryDirectory() as tmp:
                    started = time.perf_counter()
                    result = evolve(cfg, seed=seed, out_dir=Path(tmp) / "run", threads=args.threads)
                    wall = time.perf_counter() - started
                    best = json.loads((Path(tmp) / "run" / "best.json").read_text())
                row = {"preset": name, "seed": seed, "wall_s": round(wall, 1), "best_fitness": result.best_fitness,
                       "fine_dt": best.get("fine_dt")}
                print(json.dumps(row), file=out, flush=True)
                print(f"{name} seed {seed}: {row['wall_s']} s", flush=True)


if __name__ == "__main__":
    main()

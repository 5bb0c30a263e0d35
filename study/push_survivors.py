"""What a `robust` run holds against the target's pushes: of every genome it keeps (stage 1's archive and
stage 2's last population), how many pass the gait gate on flat ground, and of those how many walk on
(no fall, >= 0.5 m) after the run's target battery's push (select.push, 0.05 N s in the preset)
forward, backward, or both, at each of its four phases, at the fine step.

    python study/push_survivors.py RUN [RUN ...] [--out study/push-survivors.jsonl]

RUN: a finished two-stage run of the preset (`cpgwalk evolve --preset robust --seed N --out RUN`).
One JSON line a run.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from cpgwalk import evaluate, load_config
from cpgwalk.config import ONE_PUSH
from cpgwalk.evaluation.judge import fine_config
from cpgwalk.evaluation.vary import condition_config
from cpgwalk.evolution.rundir import read_checkpoint
from cpgwalk.evolution.select import WALKED, gait_gate, validation_conditions
from cpgwalk.evolution.stages import first_stage_genomes


def survivors(run: Path, threads: int) -> dict:
    # the target's pushes alone: a run's objective.pushes (the search's own) off, as in the validation battery
    config = fine_config(load_config(path=run / "config.toml")).replace(objective=ONE_PUSH)
    # the run's own target battery's pushes: +-select.push at each of its phases
    pushes = [c for c in validation_conditions(config) if "push_impulse" in c]
    genes = np.unique(np.vstack([first_stage_genomes(run / "stage1")[0],
                                 read_checkpoint(run / "stage2")["evaluated_population"]]), axis=0)
    passed = gait_gate(evaluate(genes, condition_config(config, {}), threads=threads))
    among = genes[passed]
    walks = {}
    for name, sign in (("forward", 1.0), ("backward", -1.0)):
        ok = np.ones(len(among), dtype=bool)
        for push in (c for c in pushes if sign * c["push_impulse"] > 0):
            r = evaluate(among, condition_config(config, push), threads=threads)
            ok &= ~r.fell & (r.fitness >= WALKED)
        walks[name] = ok
    return {"run": str(run), "genomes": int(len(genes)), "gate": int(passed.sum()),
            "forward": int(walks["forward"].sum()), "backward": int(walks["backward"].sum()),
            "both": int((walks["forward"] & walks["backward"]).sum())}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("runs", nargs="+", type=Path)
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--out", type=Path, default=Path(__file__).parents[1] / "study" / "push-survivors.jsonl")
    args = ap.parse_args()
    for run in args.runs:
        row = survivors(run, args.threads)
        with args.out.open("a") as fh:
            fh.write(json.dumps(row) + "\n")
        print(json.dumps(row), flush=True)


if __name__ == "__main__":
    main()

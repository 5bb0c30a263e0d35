"""Whether a candidate's bests survive pushes at the objective's own push times better than at others:
each stored best of the robust study (study/timestep/CANDIDATE.jsonl) walks 10 s with one push of
+-IMPULSE N s at each of TIMES, at the search's step and at the fine step, the candidate's evolution
settings with every push of its own off; a push is survived with no fall and a positive fitness.

    python study/push_phases.py CANDIDATE [CANDIDATE ...] [--impulse 0.05]

OWN: the times of the four-push objective (objective.pushes of
qd5x+pushes4+vary8x2+push+gated-target-validate-run@1e-4); the others span the next 1.1 s.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
from robust_study import candidate  # noqa: E402

from cpgwalk import evaluate, load_config  # noqa: E402
from cpgwalk.evaluation.judge import fine_config  # noqa: E402

OWN = (2.0, 2.1)
OTHERS = (2.05, 2.15, 2.2, 2.3, 3.0, 3.1)
NO_PUSHES = {"objective.pushes": [], "objective.push_count": 1, "incremental.objective_pushes": True,
             "vary.push_impulse": [], "vary.push_time": []}


def survived(genes: np.ndarray, cfg, impulse: float, times) -> np.ndarray:
    """(genomes,) how many of the pushes (+-impulse at each time) each genome survives."""
    count = np.zeros(len(genes), dtype=int)
    for sign in (1.0, -1.0):
        for t in times:
            r = evaluate(genes, cfg.replace(objective={"push_impulse": sign * impulse, "push_time": t}))
            count += (~r.fell) & (r.fitness > 0.0)
    return count


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("candidates", nargs="+")
    ap.add_argument("--impulse", type=float, default=0.05)
    ap.add_argument("--out", type=Path, default=Path(__file__).parents[1] / "study" / "timestep")
    args = ap.parse_args()
    for name in args.candidates:
        rows = [json.loads(line) for line in (args.out / f"{name}.jsonl").read_text().splitlines()]
        genes = np.array([r["genes"] for r in rows])
        search = load_config(overrides={**candidate(name)[0], **NO_PUSHES}).without_vary()
        for label, cfg in (("search step", search), ("fine step", fine_config(search))):
            own, other = survived(genes, cfg, args.impulse, OWN), survived(genes, cfg, args.impulse, OTHERS)
            print(f"{name} at the {label}: {own.sum()} of {2 * len(OWN) * len(genes)} pushes survived at the "
                  f"objective's times ({own.sum() / (2 * len(OWN) * len(genes)):.2f}), {other.sum()} of "
                  f"{2 * len(OTHERS) * len(genes)} at the others ({other.sum() / (2 * len(OTHERS) * len(genes)):.2f}); "
                  f"per seed {list(zip(own.tolist(), other.tolist(), strict=True))}", flush=True)


if __name__ == "__main__":
    main()

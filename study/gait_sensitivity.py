"""Issue 51's cheap predictor, measured: the gait sensitivity norm of a push (Hobbelen & Wisse 2007;
`cpgwalk.analysis.pushes.gait_sensitivity`, at 1e-5 s) of every stepping walker the study stores with its
bisected pushes — round four's `robust` bests with the crossing touchdown (study/robust/crossing+...jsonl) and
the reflex probe's gaits (study/reflex/probe.jsonl, probe-slopes.jsonl) — against the largest pushes each
survives at every phase (`push_forward`, `push_backward`, stored in the rows). Spearman's rank correlation
over the gaits, by NumPy. One JSON file: study/reflex/gait-sensitivity.json.

    python study/gait_sensitivity.py
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
import robust_study  # noqa: E402

from cpgwalk import load_config  # noqa: E402
from cpgwalk.analysis.pushes import gait_sensitivity  # noqa: E402
from cpgwalk.evaluation.judge import fine_config  # noqa: E402

HERE = Path(__file__).parent
PRESET = "crossing+qd5x+vary8x2+gated-target-validate-run@1e-4"
SOURCES = {"preset": (HERE / "robust" / f"{PRESET}.jsonl", robust_study.candidate(PRESET)[1]),
           "reflex": (HERE / "reflex" / "probe.jsonl", {**robust_study.SPLIT, "genome.layout": "reflex"}),
           "reflex+slopes": (HERE / "reflex" / "probe-slopes.jsonl", {**robust_study.SPLIT, "genome.layout": "reflex"})}


def ranks(x: np.ndarray) -> np.ndarray:
    order = np.argsort(x, kind="stable")
    r = np.empty(len(x))
    r[order] = np.arange(len(x))
    for value in np.unique(x):  # ties: their mean rank
        tied = x == value
        r[tied] = r[tied].mean()
    return r


def spearman(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.corrcoef(ranks(a), ranks(b))[0, 1])


def main() -> None:
    rows = []
    for source, (path, overrides) in SOURCES.items():
        cfg = fine_config(load_config(overrides=overrides))
        for r in map(json.loads, path.read_text().splitlines()):
            if r.get("push_forward") is None or r.get("fell") or (r.get("steps") or 0) < 10:
                continue
            norm = gait_sensitivity(np.array(r["genes"]), cfg)
            rows.append({"source": source, "seed": r["seed"], "gait_sensitivity": norm,
                         "push_forward": r["push_forward"], "push_backward": r["push_backward"]})
            print(rows[-1], flush=True)
    ok = [r for r in rows if r["gait_sensitivity"] is not None]
    g = np.array([r["gait_sensitivity"] for r in ok])
    out = {"gaits": rows, "measured": len(ok),
           "spearman_forward": spearman(g, np.array([r["push_forward"] for r in ok])),
           "spearman_backward": spearman(g, np.array([r["push_backward"] for r in ok])),
           "spearman_smaller": spearman(g, np.array([min(r["push_forward"], r["push_backward"]) for r in ok]))}
    (HERE / "reflex" / "gait-sensitivity.json").write_text(json.dumps(out, indent=1) + "\n")
    print({k: v for k, v in out.items() if k != "gaits"})


if __name__ == "__main__":
    main()

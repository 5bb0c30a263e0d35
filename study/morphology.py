"""Body co-evolution against the CPG alone (docs/howto/morphology.md): the table and the figure.

    python study/morphology.py [--out docs/img/morphology]

Reads the robust-walking study's rows (study/CANDIDATE.jsonl, from `study/robust_study.py
paper paper+body survival+posture survival+posture+body --seeds 0-9`): per pair of candidates, the
study's measures of each seed's best genome; per body candidate, the evolved bodies' values (median
and range over the seeds) beside the paper's; and the bodies side by side as a figure.
"""

from __future__ import annotations

import argparse
import json
import statistics
from pathlib import Path

import numpy as np

from cpgwalk import load_config
from cpgwalk.config import BODY_FIELDS
from cpgwalk.cpg.genome import decoded_body

STUDY = Path(__file__).parents[1] / "study"
PAIRS = (("paper", "paper+body"), ("survival+posture", "survival+posture+body"))


def rows_of(name: str) -> list[dict]:
    path = STUDY / f"{name}.jsonl"
    return [json.loads(x) for x in path.read_text().splitlines()] if path.exists() else []


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=str(Path(__file__).parents[1] / "docs" / "img" / "morphology"))
    args = ap.parse_args()
    cfg = load_config(overrides={"genome.body": True})
    print("| candidate | seeds | fell on flat | median flat distance (m) | median slopes walked | most slopes | "
          "median stance slip (cm) | lowest hip (m) | median max abs theta1 (rad) | walks 10 s in MuJoCo |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for pair in PAIRS:
        for name in pair:
            rows = [r for r in rows_of(name) if r["seed"] < 10]
            if not rows:
                continue
            mj = [r.get("mujoco_10s") for r in rows if r.get("mujoco_10s") is not None]
            slip = [r["slip_median"] for r in rows if r["slip_median"] is not None]
            print(f"| {name} | {len(rows)} | {sum(r['fell'] for r in rows)} | "
                  f"{statistics.median(r['distance'] for r in rows):.2f} | "
                  f"{statistics.median(r['slopes_walked'] for r in rows):g} | "
                  f"{max(r['slopes_walked'] for r in rows)} | "
                  f"{100 * statistics.median(slip):.1f} | {min(r['hip_height_min'] for r in rows):.3f} | "
                  f"{statistics.median(max(abs(r['theta1_min']), abs(r['theta1_max'])) for r in rows):.2f} | "
                  f"{f'{sum(mj)}/{len(mj)}' if mj else '—'} |")
    paper = {name: float(getattr(cfg.body, name)) for name in BODY_FIELDS}
    figure_bodies = []
    print("\n| body value | paper | " + " | ".join(f"{b} (median, range)" for _, b in PAIRS) + " |")
    print("|---|---|" + "---|" * len(PAIRS))
    decoded = {b: [decoded_body(np.array(r["genes"]), cfg) for r in rows_of(b)] for _, b in PAIRS}
    for name in (*BODY_FIELDS, "total mass", "leg length"):
        def value(body: dict, name: str = name) -> float:
            if name == "total mass":
                return body["m"] + 2 * (body["m1"] + body["m2"])
            if name == "leg length":
                return body["l1"] + body["l2"]
            return body[name]
        cells = []
        for _, b in PAIRS:
            vals = [value(x) for x in decoded[b]]
            cells.append(f"{statistics.median(vals):.4g} ({min(vals):.3g}–{max(vals):.3g})" if vals else "—")
        print(f"| {name} | {value(paper):.4g} | " + " | ".join(cells) + " |")
    for _, b in PAIRS:
        for r, body in zip(rows_of(b), decoded[b], strict=True):
            figure_bodies.append((f"{b.split('+')[0][:8]} s{r['seed']}", body))
    if figure_bodies:
        from cpgwalk.viz import save_figure
        from cpgwalk.viz.bodies import bodies_figure
        for path in save_figure(bodies_figure(figure_bodies, paper), args.out):
            print(path)


if __name__ == "__main__":
    main()

"""Issue 51's item 4 measured: is the simulated return map smooth enough for Newton shooting? For each of round
four's `robust` bests (study/robust/crossing+...jsonl, at 1e-5 s with the touchdown at the crossing), at its
section state (the first right touchdown after 4 s), for each difference step h: the largest Floquet
multiplier of the central-difference Jacobian J, and how well J predicts the map's image of random
perturbations of size h and 10 h (the cosine between P(x + v) - P(x) and J v, the smallest of five, and the
largest relative error); then Newton shooting from the section (`floquet.fixed_point`): its residuals.
One JSON file: study/floquet/jacobian-agreement.json.

    python study/jacobian_agreement.py
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
import robust_study  # noqa: E402

from cpgwalk import load_config  # noqa: E402
from cpgwalk.analysis.floquet import (  # noqa: E402
    fixed_point,
    jacobian,
    return_map,
    section_state,
    to_coordinates,
)
from cpgwalk.evaluation.judge import fine_config  # noqa: E402

HERE = Path(__file__).parent
PRESET = "crossing+qd5x+vary8x2+gated-target-validate-run@1e-4"
STEPS = (1e-5, 1e-4)


def main() -> None:
    cfg = fine_config(load_config(overrides=robust_study.candidate(PRESET)[1]))
    rng = np.random.default_rng(51)
    out = []
    for r in map(json.loads, (HERE / "robust" / f"{PRESET}.jsonl").read_text().splitlines()):
        genes = np.array(r["genes"])
        section = section_state(genes, cfg)
        if section is None:
            out.append({"seed": r["seed"], "section": None})
            continue
        step, idx = return_map(genes, cfg, section)
        x = to_coordinates(section, idx)
        px = step(x)
        row = {"seed": r["seed"], "coordinates": len(x), "residual": float(np.linalg.norm(px - x)), "steps": []}
        for h in STEPS:
            jac = jacobian(step, x, h)
            if jac is None:
                row["steps"].append({"h": h, "jacobian": None})
                continue
            agree = []
            for eps in (h, 10 * h):
                cos, err = [], []
                for _ in range(5):
                    v = rng.normal(size=len(x))
                    v *= eps / np.linalg.norm(v)
                    image = step(x + v)
                    if image is None:
                        continue
                    d, pred = image - px, jac @ v
                    cos.append(float(d @ pred / (np.linalg.norm(d) * np.linalg.norm(pred))))
                    err.append(float(np.linalg.norm(d - pred) / np.linalg.norm(d)))
                agree.append({"size": eps, "cosine_min": min(cos) if cos else None,
                              "error_max": max(err) if err else None})
            fp = fixed_point(genes, cfg, section=section, h=h)
            row["steps"].append({"h": h, "max_multiplier": float(np.abs(np.linalg.eigvals(jac)).max()),
                                 "agreement": agree,
                                 "newton_residuals": None if fp is None else fp.residuals,
                                 "newton_converged": None if fp is None else fp.converged})
        out.append(row)
        print(row, flush=True)
    path = HERE / "floquet" / "jacobian-agreement.json"
    path.parent.mkdir(exist_ok=True)
    path.write_text(json.dumps(out, indent=1) + "\n")


if __name__ == "__main__":
    main()

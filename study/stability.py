"""Round four's stability answer (docs/analysis.md, "Stable"; `cpgwalk.analysis.orbits`) for stored study rows.

    python study/stability.py ROWS.jsonl [ROWS.jsonl ...] --overrides '{"genome.layout": "tilt", ...}'

The rows' own `stable` (the finite differences' answer where they converged, else the return map fit's; None
where neither decided) is what `orbits.orbit_answer` takes as the multipliers' answer; the long walk's
section states at the touchdowns' own steps (`floquet.section_walk`, 60 s at 1e-5 s) come first, and a twin
walk decides where nothing else does. Writes ROWS.stability.json beside each file: per seed the answer, its
kind, the section's resolution and mismatch, the twins' separation.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from cpgwalk import load_config
from cpgwalk.analysis import floquet, orbits


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("rows", nargs="+", type=Path)
    ap.add_argument("--overrides", default="{}", help="the analysis' overrides (JSON), on the paper preset")
    args = ap.parse_args()
    cfg = load_config(overrides={**json.loads(args.overrides), "evaluation.dt": 1e-5})
    for path in args.rows:
        out = {}
        for row in map(json.loads, path.read_text().splitlines()):
            genes = np.array(row["genes"])
            answer = orbits.orbit_answer(lambda c, g=genes: floquet.section_walk(g, c), cfg, row.get("stable"))
            out[str(row["seed"])] = None if answer is None else {
                "stable": answer.stable, "kind": answer.kind, "multipliers_said": row.get("stable"),
                "resolution": answer.resolution,
                "mismatch": answer.mismatch if answer.mismatch is not None and np.isfinite(answer.mismatch) else None,
                "separation": list(answer.separation) if answer.separation else None,
                "steps": row.get("steps")}
            print(path.name, row["seed"], out[str(row["seed"])], flush=True)
        path.with_suffix(".stability.json").write_text(json.dumps(out, indent=1) + "\n")


if __name__ == "__main__":
    main()

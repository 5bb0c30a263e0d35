"""Does the return map's finite-difference Jacobian predict a small perturbation's next section state?

    python study/floquet_map.py [--genome GENOME.json] [--preset robust] [--steps 1e-4 1e-5]

The section is the state right after a right touchdown at the fine step (`analysis.floquet`'s); J by central
differences of step h in its coordinates; then six random perturbations d of norm ~h (seeded): the cosine between
the map's actual change P(x0 + d) - P(x0) and J d, under each touchdown rule (ground.touchdown). A map that is
smooth at the scale h gives cosines near 1. Prints one line per rule and step.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from cpgwalk import load_config
from cpgwalk.analysis import floquet as F
from cpgwalk.evaluation.simulate import continue_from

ROOT = Path(__file__).resolve().parent.parent


def cosines(genes: np.ndarray, preset: str, touchdown: str, h: float, n: int = 6) -> tuple[float, list[float]]:
    """(the largest multiplier's modulus, the n cosines) at step h under the touchdown rule."""
    cfg = load_config(preset=preset, overrides={"evaluation.dt": 1e-5, "ground.touchdown": touchdown})
    cfg = cfg.without_objective().without_vary()
    x_state = F.section_state(genes, cfg)
    run = cfg.replace(evaluation={"duration": x_state.t + 10.0})
    idx = F.coordinate_indices(cfg, x_state)

    def step(x: np.ndarray) -> np.ndarray | None:
        state = F.from_coordinates(x_state, idx, x)
        r, state, event = continue_from(genes, run, state, until="right")
        if r.fell or not event or bool(state.contact_l) != bool(x_state.contact_l):
            return None
        return F.to_coordinates(state, idx)
    x0 = F.to_coordinates(x_state, idx)
    p0 = step(x0)
    jac = F.jacobian(step, x0, h)
    rng = np.random.default_rng(0)
    out = []
    for _ in range(n):
        d = rng.normal(size=x0.size)
        d *= h * np.sqrt(x0.size) / 3 / np.linalg.norm(d)
        actual, predicted = step(x0 + d) - p0, jac @ d
        out.append(float(actual @ predicted / np.linalg.norm(actual) / np.linalg.norm(predicted)))
    return float(np.abs(F.multipliers(jac)[0])), out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--genome", default=str(ROOT / "tests" / "data" / "robust-study-seed0-best.json"))
    parser.add_argument("--preset", default="robust")
    parser.add_argument("--steps", nargs="+", type=float, default=[1e-4, 1e-5])
    args = parser.parse_args()
    genes = np.array(json.loads(Path(args.genome).read_text())["genes"])
    for touchdown in ("first-step", "crossing"):
        for h in args.steps:
            top, cos = cosines(genes, args.preset, touchdown, h)
            print(f"{touchdown:>10}  h {h:g}  largest |multiplier| {top:.3g}  cosines "
                  + " ".join(f"{c:+.3f}" for c in cos), flush=True)


if __name__ == "__main__":
    main()

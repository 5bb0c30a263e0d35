"""Issue 51's item 4, a probe not kept in the package: does a section at the touchdown's own instant make the
return map smooth? The state of the touchdown's step and the one before it are interpolated to where the right
foot crosses the ground (its height over the ground linear between them; contacts, anchors and counters the
later state's), and the return map is taken between such states. Prints, for the study's seed-0 walker
(tests/data/robust-study-seed0-best.json) at 1e-5 s, the largest multiplier of the central-difference
Jacobian at h = 1e-5 and 1e-4 and the cosine between the map's image of random perturbations and the
Jacobian's prediction (docs/study/round-4.md, "The return map, linearised").

    python study/smooth_section_probe.py
"""

from pathlib import Path

import numpy as np

from cpgwalk import load_config
from cpgwalk.analysis.floquet import coordinate_indices, from_coordinates, jacobian, section_state, to_coordinates
from cpgwalk.core.layout import BODY_FIELDS, S_BODY, S_U, S_Y
from cpgwalk.cpg.genome import load_genome
from cpgwalk.evaluation.pack import ground_profile
from cpgwalk.evaluation.simulate import EvaluationState, continue_from

F = {n: S_BODY + i for i, n in enumerate(BODY_FIELDS)}
KEPT = ("contact_r", "contact_l", "anchor_rx", "anchor_ry", "anchor_lx", "anchor_ly", "slip")  # the later state's
CONTINUOUS = [F[n] for n in BODY_FIELDS if n not in KEPT] + list(range(S_U, S_U + 16))
cfg = load_config(overrides={"genome.layout": "tilt", "start.hip_split": 0.4, "evaluation.dt": 1e-5,
                             "evaluation.duration": 20.0})
net = load_genome(Path(__file__).parents[1] / "tests" / "data" / "robust-study-seed0-best.json", cfg)


def height(st: EvaluationState) -> float:
    """The right foot's height over the ground (m)."""
    v = st.values
    x = v[F["hip_x"]] + v[F["foot_rx"]]
    return v[F["hip_y"]] + v[F["foot_ry"]] - float(ground_profile(cfg, np.array([x]))[0])


def crossing(state: EvaluationState) -> EvaluationState | None:
    """The state at the next right touchdown's crossing, interpolated between its step and the one before."""
    long = cfg.replace(evaluation={"duration": state.t + 5.0})
    r, post, event = continue_from(net, long, state, until="right")
    if r.fell or not event:
        return None
    _, pre, _ = continue_from(net, cfg.replace(evaluation={"duration": (post.step - 1) * post.dt}), state)
    s = height(pre) / (height(pre) - height(post))
    out = post.values.copy()
    out[CONTINUOUS] = pre.values[CONTINUOUS] + s * (post.values[CONTINUOUS] - pre.values[CONTINUOUS])
    out[S_Y:S_Y + 8] = np.maximum(out[S_U:S_U + 8], 0.0)
    return EvaluationState(out, post.dt)


def main() -> None:
    sec = crossing(section_state(net, cfg))
    idx = coordinate_indices(cfg, sec)

    def step(x: np.ndarray) -> np.ndarray | None:
        st = crossing(from_coordinates(sec, idx, x))
        if st is None or bool(st.contact_l) != bool(sec.contact_l):
            return None
        return to_coordinates(st, idx)
    x = to_coordinates(sec, idx)
    px = step(x)
    print("residual |P(x) - x|", np.linalg.norm(px - x))
    rng = np.random.default_rng(1)
    for h in (1e-5, 1e-4):
        jac = jacobian(step, x, h)
        out = []
        for eps in (h, 10 * h):
            cosines = []
            for _ in range(3):
                v = rng.normal(size=len(x))
                v *= eps / np.linalg.norm(v)
                d, pred = step(x + v) - px, jac @ v
                cosines.append(round(float(d @ pred / np.linalg.norm(d) / np.linalg.norm(pred)), 3))
            out.append((eps, cosines))
        print("h", h, "largest multiplier", round(float(np.abs(np.linalg.eigvals(jac)).max()), 3),
              "cosines (size, [3 draws])", out)


if __name__ == "__main__":
    main()

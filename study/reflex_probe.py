"""Round four's probe of the servo reflexes (docs/model.md eqs. 5.15-5.17): can they give round three's walkers
the pushes the target asks for?

    python study/reflex_probe.py [--seeds 0-9] [--generations 60] [--slopes] [--slip] [--out study/reflex]

For each seed, round three's best genome of the `robust` pipeline with the crossing touchdown
(study/robust/crossing+qd5x+vary8x2+gated-target-validate-run@1e-4.jsonl, the tilt layout) is put into the
reflex layout with every reflex, foot placement and the phase reset off: the same gait, bit for bit (checked).
CMA-ES (pycma) then searches the ten reflex genes alone, every reflex switched on, at the search step 1e-4 s;
the two best of every fifth generation are re-scored at 1e-5 s, and that score chooses the probe's best (the
coarse step's score alone is exploited). A candidate scores the pushes it survives: forward and backward 0.05
and 0.07 N s at eight phases of the base gait's stride after its first right touchdown after 4 s, 32 pushes,
each survived when the walker goes on 5 s without a fall (the posture limits counting as one). A stepping walk
on flat ground is required (>= 1 m in 10 s, >= 10 alternating touchdowns). With --slopes each of the eleven
slopes -5..+5 deg walked (>= 1 m in 10 s, no fall) counts as a push does (rows in probe-slopes.jsonl, else
probe.jsonl). With --slip the flat walk must also stay as planted as the base gait, its slide per metre of
progress (the kernels' `slip_per_m` descriptor, which counts the start's drop too: 0.03-0.19 for the bases)
at most SLIP_MORE above the base's, or the candidate scores as one that falls (rows in probe-slopes-slip.jsonl
with --slopes). The best is then judged as every study row is (`robust_study.judge`:
at 1e-5 s, the pushes at the four phases of the analysis, the slopes, stability, MuJoCo) beside the base
genome's row. One JSON line per seed.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import cma
import numpy as np

from cpgwalk import load_config, simulate
from cpgwalk.analysis.gait import stances
from cpgwalk.cpg.genome import decode
from cpgwalk.evaluation.simulate import evaluate_params, record_interval
from cpgwalk.spec.descriptors import DESCRIPTORS
from cpgwalk.spec.params import REFLEX_PARAMS

sys.path.insert(0, str(Path(__file__).parent))
import robust_study  # noqa: E402  (the study's judge and its round-three rows)

ROUND_THREE = Path(__file__).parent / "robust" / "crossing+qd5x+vary8x2+gated-target-validate-run@1e-4.jsonl"
SPLIT = {"start.hip_split": 0.4}
POSTURE = {"objective.min_hip_height": 0.12, "objective.max_tilt": 0.6}  # a bad posture is a fall
SEARCH = {**SPLIT, **POSTURE, "evaluation.dt": 1e-4}
REFLEX = {"genome.layout": "reflex"}
PUSHES = (0.05, 0.07)  # N s, forward and backward
PHASES = np.arange(8) / 8.0
MIN_STEPS = 10  # alternating touchdowns of the flat walk: a stepping gait, not a shuffle
FINE_EACH = 2  # the best this many of every FINE_EVERY-th generation re-scored at the fine step, which chooses
FINE_EVERY = 5  # the probe's best
HORIZON = 5.0  # s after the push
SLIP_MORE = 0.05  # m slid a metre of progress (--slip) above the base gait's: about 0.5 cm more a 9 cm step
SWITCHES = ("swing_gain_on", "step_hip_on", "step_knee_on", "torso_gain_on")


def reflex_genes(tilt_genes: np.ndarray, tilt_cfg, reflex_cfg) -> tuple[np.ndarray, list[int]]:
    """The reflex layout's genes of a tilt genome, every added path off, and the columns of the ten reflex values."""
    tilt_names = [g.name for g in tilt_cfg.genes]
    genes = np.zeros(reflex_cfg.n_genes)
    values = []
    for col, gene in enumerate(reflex_cfg.genes):
        if gene.name in tilt_names:
            genes[col] = tilt_genes[tilt_names.index(gene.name)]
        elif gene.kind == "value":
            genes[col] = 0.5
            if gene.parameter in REFLEX_PARAMS:
                values.append(col)
    return genes, values


def section(genes: np.ndarray, cfg) -> tuple[float, float] | None:
    """(the first right touchdown after 4 s, the stride to the next) of a genome's walk (s)."""
    long = cfg.replace(evaluation={"duration": 10.0})
    r = simulate(genes, long, record_every=record_interval(long, 1e-3))
    t = np.asarray(r.data["t"])
    downs = [float(t[first]) for first, _ in stances(t, r.data["contact_right"], 0.15)[1:] if t[first] >= 4.0]
    return (downs[0], downs[1] - downs[0]) if len(downs) >= 2 else None


def conditions(cfg, t0: float, stride: float, slopes: bool = False) -> list:
    """Flat ground for 10 s, then each push at each phase (its walk ending HORIZON s after it), then (slopes)
    each slope of -5..+5 deg for 10 s."""
    out = [cfg.replace(evaluation={"duration": 10.0})]
    if slopes:
        out += [cfg.replace(evaluation={"duration": 10.0}, terrain={"slope": float(a)}) for a in range(-5, 6)]
    for impulse in PUSHES:
        for direction in (1.0, -1.0):
            for phase in PHASES:
                when = t0 + phase * stride
                out.append(cfg.replace(evaluation={"duration": when + HORIZON},
                                       objective={"push_impulse": direction * impulse, "push_time": when}))
    return out


def scores(genes: np.ndarray, cfgs: list, threads: int, slip: float = np.inf) -> np.ndarray:
    """Pushes survived (and slopes walked), plus the flat walk's distance up to 1 m; -1 where the flat walk
    falls or is short, or slides more than `slip` m a metre of progress."""
    params = decode(genes, cfgs[0])
    flat = evaluate_params(params, cfgs[0], threads=threads)
    survived = np.zeros(len(genes))
    for cfg in cfgs[1:]:
        r = evaluate_params(params, cfg, threads=threads)
        pushed = cfg.objective.push_impulse != 0.0
        survived += ~r.fell & (True if pushed else r.fitness >= 1.0)
    steps = flat.descriptors[:, DESCRIPTORS.index("touchdowns")]
    walks = ~flat.fell & (flat.fitness >= 1.0) & (steps >= MIN_STEPS)  # (fitness: the hip's progress, m)
    walks &= flat.descriptors[:, DESCRIPTORS.index("slip_per_m")] <= slip
    return np.where(walks, survived + np.minimum(flat.fitness, 1.0) * 0.5, -1.0)


def probe(seed: int, row: dict, generations: int, threads: int, slopes: bool = False, slip: bool = False) -> dict:
    tilt_cfg = load_config(overrides={**SEARCH, "genome.layout": "tilt"})
    cfg = load_config(overrides={**SEARCH, **REFLEX})
    base, values = reflex_genes(np.array(row["genes"]), tilt_cfg, cfg)
    # the same gait, bit for bit, with every added path off
    same = evaluate_params(decode(np.array(row["genes"])[None], tilt_cfg), tilt_cfg).fitness[0]
    assert evaluate_params(decode(base[None], cfg), cfg).fitness[0] == same
    when = section(base, cfg)
    started = time.perf_counter()
    if when is None:
        return {"seed": seed, "section": None}
    cfgs = conditions(cfg, *when, slopes)
    fine = [c.replace(evaluation={"dt": 1e-5}) for c in cfgs]
    names = [g.name for g in cfg.genes]
    start = base.copy()
    start[[names.index(n) for n in SWITCHES]] = 1.0
    x0 = start[values].copy()
    x0[[values.index(names.index(n)) for n in ("swing_gain", "step_hip", "step_knee", "torso_gain")]] = 0.02
    es = cma.CMAEvolutionStrategy(x0, 0.15, {"bounds": [0.0, 1.0], "popsize": 16, "seed": seed + 1,
                                             "verbose": -9})
    gate = np.inf
    if slip:  # as planted as the base gait, at each step
        gate = float(evaluate_params(decode(base[None], cfg), cfgs[0]).descriptors[0, DESCRIPTORS.index("slip_per_m")])
        gate_fine = float(evaluate_params(decode(base[None], cfg), fine[0]).descriptors[0,
                                                                                       DESCRIPTORS.index("slip_per_m")])
    gates = (gate + SLIP_MORE, gate_fine + SLIP_MORE) if slip else (np.inf, np.inf)
    base_score = float(scores(base[None], cfgs, threads, gates[0])[0])
    base_fine = float(scores(base[None], fine, threads, gates[1])[0])
    best, best_fine, best_score = base.copy(), base_fine, base_score
    for generation in range(generations):
        xs = np.clip(np.array(es.ask()), 0.0, 1.0)
        genes = np.repeat(start[None], len(xs), axis=0)
        genes[:, values] = xs
        s = scores(genes, cfgs, threads, gates[0])
        es.tell(list(xs), list(-s))
        if generation % FINE_EVERY != FINE_EVERY - 1:
            continue
        top = np.argsort(-s)[:FINE_EACH]  # the search's step is coarse: the fine step chooses
        s_fine = scores(genes[top], fine, threads, gates[1])
        k = int(np.argmax(s_fine))
        if s_fine[k] > best_fine:
            best, best_fine, best_score = genes[top[k]].copy(), float(s_fine[k]), float(s[top[k]])
    search_s = time.perf_counter() - started
    judged = robust_study.judge(best, load_config(overrides={**SPLIT, **REFLEX}))
    return {"seed": seed, "section": list(when), "slip_gate": list(gates) if slip else None,
            "search_score_base": base_score, "search_score": best_score,
            "fine_score_base": base_fine, "fine_score": best_fine,
            "of": len(cfgs) - 1, "search_s": round(search_s, 1), "genes": [float(g) for g in best],
            **{k: v for k, v in judged.items() if k != "genes"},
            "base": {k: row[k] for k in ("distance", "slopes_walked", "stable", "push_forward", "push_backward",
                                         "mujoco_10s", "steps")}}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", default="0-9")
    ap.add_argument("--generations", type=int, default=60)
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--slopes", action="store_true", help="the slopes -5..+5 deg in the search's score too")
    ap.add_argument("--slip", action="store_true",
                    help=f"the flat walk as planted as the base's: slide <= {SLIP_MORE} m a metre more")
    ap.add_argument("--out", default=str(Path(__file__).parent / "reflex"))
    args = ap.parse_args()
    lo, hi = (int(x) for x in args.seeds.split("-"))
    rows = {r["seed"]: r for r in map(json.loads, ROUND_THREE.read_text().splitlines())}
    out = Path(args.out) / ("probe" + ("-slopes" if args.slopes else "") + ("-slip" if args.slip else "") + ".jsonl")
    out.parent.mkdir(parents=True, exist_ok=True)
    done = {json.loads(x)["seed"] for x in out.read_text().splitlines()} if out.exists() else set()
    for seed in range(lo, hi + 1):
        if seed in done or seed not in rows:
            continue
        result = probe(seed, rows[seed], args.generations, args.threads, args.slopes, args.slip)
        with open(out, "a") as fh:
            fh.write(json.dumps(result) + "\n")
        print(f"seed {seed}: fine score {result.get('fine_score_base')} -> {result.get('fine_score')} "
              f"(search step {result.get('search_score_base')} -> {result.get('search_score')}) of "
              f"{result.get('of')}; judged push fwd {result.get('push_forward')} bwd {result.get('push_backward')} "
              f"(base {rows[seed]['push_forward']} / {rows[seed]['push_backward']}), slopes "
              f"{result.get('slopes_walked')}, stable {result.get('stable')}, mujoco {result.get('mujoco_10s')}",
              flush=True)


if __name__ == "__main__":
    main()

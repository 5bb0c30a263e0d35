"""Speed of the compiled evaluator: ns per individual-step and seconds per generation.

    python benchmarks/bench.py            # both presets, 1 thread and all threads
    python benchmarks/bench.py --quick    # shorter

Then the cost of one 10 s evaluation as the user sees it, at each preset's own time step and at 1e-4 s
(core-milliseconds per evaluation and evaluations per second per core, one thread, walkers).
Then random genomes (seed 0) of the paper and robust presets (10 s, the robust preset's posture
constraints on, on flat ground), ns per body step with the warm-up included; last, genome.body: the
paper walkers each with its own body (the paper's, perturbed by up to 2 %) against one shared body;
before it, the feedback layouts on the same gaits (tilt, balance, slope, gyro) and a repertoire's switching
controller (the scalar path).

An individual-step is one body step (CPG + joints + body + ground) of one individual;
the 1 s CPG warm-up (CPG-only steps) is included in the time but not in the step count,
so the figures are a conservative cost per body step. CPGWALK_VECTOR_WIDTH=256 compares
against 256-bit vectors on an AVX-512 CPU (see cpgwalk.core.simd). The workload is a population of
walkers perturbed slightly (preset original: the stored network; preset paper: an
evolved 10 s walker shipped beside this script), so nearly every individual runs every step.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from cpgwalk import load_config, networks
from cpgwalk.core.simd import wide_vectors_in_use
from cpgwalk.cpg.genome import decode, encode_network, load_genome
from cpgwalk.evaluation.simulate import evaluate_params, max_threads

WALKER = Path(__file__).with_name("paper-walker.json")  # cpgwalk evolve --seed 1 --generations 8 (10 s walker)


def walker_genes(cfg, n, seed=0):
    """n genomes near a walker: the shipped paper walker or the stored network, perturbed slightly."""
    if cfg.preset == "paper":
        base = load_genome(WALKER, cfg)
    else:
        base = encode_network(networks.original_best(), cfg)
    rng = np.random.default_rng(seed)
    return np.clip(base + rng.normal(0, 0.002, (n, base.size)) * (base > 0) * (base < 1), 0, 1)


def random_workload(cfg, n, seed=0):
    """n uniform genomes (seed) and the configuration they are timed under: cfg's, on flat ground and
    without survival scaling (the random-genome workload; most fall early)."""
    return (np.random.default_rng(seed).random((n, cfg.n_genes)),
            cfg.replace(objective={"slopes": [], "survival": False}))


def walkers(cfg, n, seed=0):
    return decode(walker_genes(cfg, n, seed), cfg)


def measure(cfg, params, threads, repeat):
    """Best wall time of `repeat` evaluations (the fastest run is the least disturbed one)."""
    evaluate_params(params[:2], cfg.replace(evaluation={"duration": 0.01}), threads)  # compile / warm
    wall = float("inf")
    for _ in range(repeat):
        start = time.perf_counter()
        res = evaluate_params(params, cfg, threads)
        wall = min(wall, time.perf_counter() - start)
    body_steps = float(np.round(res.t_end / cfg.evaluation.dt).sum())
    return wall, body_steps, res


STUDY_BESTS = Path(__file__).resolve().parent.parent / "study" / "qd+vary4+validate.jsonl"


def preset_walkers(cfg, n, seed=0):
    """n genomes near walkers of the preset: the paper walker, the stored network, or (robust) round two's
    study bests in turn, perturbed slightly."""
    if cfg.preset != "robust":
        return walker_genes(cfg, n, seed)
    import json
    bests = np.array([json.loads(line)["genes"] for line in open(STUDY_BESTS)])
    base = bests[np.arange(n) % len(bests)]
    rng = np.random.default_rng(seed)
    return np.clip(base + rng.normal(0, 0.002, base.shape) * (base > 0) * (base < 1), 0, 1)


def at_each_step(duration: float, population: int, repeat: int) -> None:
    """The cost of one evaluation as the user sees it, at each preset's own step and at 1e-4 s: core-
    milliseconds per 10 s evaluation of a walker (one thread; an evaluation that falls counts as the
    fraction it ran) and 10 s evaluations per second per core."""
    print(f"\n{'at the step':11} {'dt (s)':>8} {'ns/ind-step':>12} {'ms per 10 s evaluation':>23} "
          f"{'10 s evaluations/s/core':>24} {'walked':>7}")
    for preset in ("paper", "original", "robust"):
        base = load_config(preset=preset).without_vary()
        for dt in dict.fromkeys((base.evaluation.dt, 1e-4)):
            cfg = base.replace(evaluation={"duration": duration, "dt": dt, "fine_dt": min(dt, 1e-5)},
                               objective={"survival": False})
            params = decode(preset_walkers(cfg, population), cfg)
            wall, steps, res = measure(cfg, params, 1, repeat)
            evaluations = steps * dt / 10.0  # 10 s evaluations' worth of body time
            print(f"{preset:11} {dt:8.0e} {wall / steps * 1e9:12.1f} {1e3 * wall / evaluations:23.1f} "
                  f"{evaluations / wall:24.1f} {int((~res.fell).sum()):4d}/{population:<3d}")


def layouts(duration: float, population: int, repeat: int) -> None:
    """The cost of the feedback layouts on the same gaits: round two's study bests (tilt, 27 genes) under the
    robust preset at 1e-4 s on a 3 degree slope, as they are (tilt), with the balance paths switched off
    (balance) and with the slope layout's schedule neutral (p1 = 0: the same gaits, the extra arithmetic) and
    perturbed (each schedule gene 0.5 +- 0.05: the gradient acts), and with the gyro layout's tilt rate off and
    on (a6 = +-0.05 s/rad at random: the same gaits, the rate acting). One thread."""
    print(f"\n{'layout (robust, +3 deg)':24} {'ns/ind-step':>12} {'walked':>7}")
    base = load_config(preset="robust", overrides={"terrain.slope": 3.0}).without_vary()
    tilt = preset_walkers(base, population)
    off = np.tile([0.5, 0.0, 0.5, 0.0], (population, 1))  # a4, its switch, the reset, its switch
    neutral = np.full((population, 10), 0.5)              # a5 = 0, every p1 = 0
    perturbed = np.clip(neutral + np.random.default_rng(1).normal(0, 0.05, neutral.shape), 0, 1)
    gyro_off = np.tile([0.5, 0.0], (population, 1))          # a6 and its switch
    gyro_on = np.column_stack([np.random.default_rng(2).uniform(0.45, 0.55, population), np.ones(population)])
    for name, layout, genes in (("tilt", "tilt", tilt), ("balance (paths off)", "balance", np.hstack([tilt, off])),
                                ("slope (neutral)", "slope", np.hstack([tilt, off, neutral])),
                                ("slope (scheduled)", "slope", np.hstack([tilt, off, perturbed])),
                                ("gyro (paths off)", "gyro", np.hstack([tilt, off, gyro_off])),
                                ("gyro (a6 on)", "gyro", np.hstack([tilt, off, gyro_on]))):
        cfg = base.replace(genome={"layout": layout}, evaluation={"duration": duration},
                           objective={"survival": False})
        wall, steps, res = measure(cfg, decode(genes, cfg), 1, repeat)
        print(f"{name:24} {wall / steps * 1e9:12.1f} {int((~res.fell).sum()):4d}/{population:<3d}")
    # a repertoire (cpg.repertoire) runs the scalar path: one elite (it never switches: the scalar path and
    # the sensing) and eleven (the study bests at -5..+5 deg in turn: it switches as the sensed slope says)
    import tempfile

    from cpgwalk.config import Repertoire, write_repertoire
    cfg = base.replace(evaluation={"duration": duration}, objective={"survival": False})
    with tempfile.TemporaryDirectory() as tmp:
        for name, slopes in (("tilt, repertoire of 1", [0.0]), ("tilt, repertoire of 11", list(range(-5, 6)))):
            path = Path(tmp) / f"{len(slopes)}.json"
            elites = tilt[np.arange(len(slopes)) % len(tilt)]
            write_repertoire(path, Repertoire(np.array(slopes, dtype=float), elites, np.zeros(len(slopes))))
            rep = cfg.replace(cpg={"repertoire": str(path)})
            wall, steps, res = measure(rep, decode(tilt, rep), 1, repeat)
            print(f"{name:24} {wall / steps * 1e9:12.1f} {int((~res.fell).sum()):4d}/{population:<3d}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="2 s evaluations instead of 10 s")
    ap.add_argument("--population", type=int, default=200)
    ap.add_argument("--repeat", type=int, default=3, help="best of this many runs per row (default 3)")
    args = ap.parse_args()
    duration = 2.0 if args.quick else 10.0
    width = 512 if wide_vectors_in_use() else 256
    print(f"threads available: {max_threads()}; evaluation {duration} s at dt = 1e-5; population {args.population}; "
          f"vectors up to {width} bit; best of {args.repeat}")
    print(f"{'preset':10} {'threads':>7} {'ns/ind-step':>12} {'ns/ind-step/thread':>19} {'walked':>7} "
          f"{'s/generation (all walk 10 s)':>29}")
    for preset in ("paper", "original"):
        cfg = load_config(preset=preset, overrides={"evaluation.duration": duration})
        for threads in sorted({1, max_threads()}):
            n = args.population
            params = walkers(cfg, n)
            wall, steps, res = measure(cfg, params, threads, args.repeat)
            ns = wall / steps * 1e9
            per_gen = ns * 1e-9 * 200 * 1e6  # 200 individuals x 1e6 steps
            print(f"{preset:10} {threads:7d} {ns:12.1f} {ns * threads:19.1f} {int((~res.fell).sum()):4d}/{n:<3d} "
                  f"{per_gen:29.1f}")
    # random genomes, as quality diversity and the first generations evaluate them: most fall early, so the
    # 1 s CPG warm-up (counted in the time, not in the steps) weighs more per body step
    print(f"\n{'random genomes':14} {'threads':>7} {'ns/body step':>13} {'body steps/genome':>18} {'s/200':>7}")
    for preset in ("paper", "robust"):
        genes, cfg = random_workload(load_config(preset=preset), args.population)
        params = decode(genes, cfg)
        for threads in sorted({1, max_threads()}):
            wall, steps, _ = measure(cfg, params, threads, args.repeat)
            print(f"{preset:14} {threads:7d} {wall / steps * 1e9:13.1f} {steps / args.population:18.0f} "
                  f"{wall * 200 / args.population:7.2f}")
    at_each_step(duration, args.population, args.repeat)
    layouts(duration, args.population, args.repeat)
    # genome.body: the paper walkers, each with its own body (the paper's lengths and masses, perturbed by up to
    # 2 %), against the same walkers with one shared body: the cost of a body per lane
    print(f"\n{'a body per lane':16} {'threads':>7} {'ns/ind-step':>12} {'shared body':>12} {'walked':>7}")
    shared = load_config(overrides={"evaluation.duration": duration})
    own = shared.replace(genome={"body": True})
    genes = walker_genes(shared, args.population)
    body = np.array([own.body.m, own.body.m1, own.body.l1, own.body.m2, own.body.l2, own.body.link1_inertia])
    ranges = np.array([getattr(own.genome, f"body_{n}_range") for n in ("m", "m1", "l1", "m2", "l2",
                                                                         "link1_inertia")])
    wiggle = 1 + np.random.default_rng(1).uniform(-0.02, 0.02, (args.population, 6))
    body_genes = ((body * wiggle) - ranges[:, 0]) / (ranges[:, 1] - ranges[:, 0])
    params_own = decode(np.hstack([genes, np.clip(body_genes, 0, 1)]), own)
    params_shared = decode(genes, shared)
    for threads in sorted({1, max_threads()}):
        wall_own, steps_own, res = measure(own, params_own, threads, args.repeat)
        wall_shared, steps_shared, _ = measure(shared, params_shared, threads, args.repeat)
        print(f"{'paper':16} {threads:7d} {wall_own / steps_own * 1e9:12.1f} "
              f"{wall_shared / steps_shared * 1e9:12.1f} {int((~res.fell).sum()):4d}/{args.population:<3d}")


if __name__ == "__main__":
    main()

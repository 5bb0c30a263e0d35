"""Paired comparison of the population kernel of several versions of cpgwalk, in the same processes.

    python benchmarks/kernel_ab.py 322fd22 HEAD                  # before / after, git revisions
    python benchmarks/kernel_ab.py HEAD /path/to/cpgwalk-copy    # or a folder holding a cpgwalk package
    python benchmarks/kernel_ab.py 322fd22 HEAD --processes 16 --presets original,paper
    python benchmarks/kernel_ab.py 611c31b HEAD --workload random --presets paper,robust

On this project's VMs the same compiled code runs up to 10-20 % faster or slower from one process to
the next (where its code, stack and buffers land), and the machine's speed drifts within minutes: two
`bench.py` runs cannot tell 5 % apart. So every version is loaded into each process as a renamed copy
of its package (`cpgwalk_ab0`, `cpgwalk_ab1`, ...; from `git archive` for a revision), they run the same
workload in turn, the order rotated every round, and each process reports each version's median time
relative to the first version's (the paired ratio). The processes alternate between running the
kernel on the main thread and on a worker thread (as `threads >= 2` does: a worker's stack and heap lie
elsewhere, and measured ratios differ between the two). Printed: per version and preset, the median
and range of the per-process ratios, per mode and pooled.

The workload is one of `bench.py`'s, on one thread: `--workload walkers` (the default), 200 walkers (the
preset's, perturbed slightly) for `--duration` s, the warm-up cut to 0.01 s so that the body step
dominates; `--workload random`, its 200 random genomes (seed 0, the preset's evaluation, flat ground, no
survival scaling; most fall early, the 1 s warm-up included). Every version must give the same fitness.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent


def _copy_package(source: str, index: int, folder: Path) -> str:
    """The package of `source` (a git revision, or a folder holding cpgwalk/__init__.py, or a package
    folder itself) as `cpgwalk_ab<index>` in folder; returns the name."""
    name = f"cpgwalk_ab{index}"
    target = folder / name
    path = Path(source)
    if (path / "cpgwalk" / "__init__.py").exists():
        path = path / "cpgwalk"
    if (path / "__init__.py").exists():
        shutil.copytree(path, target, ignore=shutil.ignore_patterns("__pycache__"))
    else:
        archive = subprocess.run(["git", "-C", str(ROOT), "archive", source, "src/cpgwalk"], capture_output=True)
        if archive.returncode:
            sys.exit(f"version {source!r} is neither a git revision nor a folder with a cpgwalk package")
        unpack = folder / f"unpack{index}"
        unpack.mkdir()
        subprocess.run(["tar", "-x", "-C", str(unpack)], input=archive.stdout, check=True)
        shutil.move(str(unpack / "src" / "cpgwalk"), target)
    for py in target.rglob("*.py"):
        py.write_text(re.sub(r"\bcpgwalk(?=[. ])", name, py.read_text()))
    return name


def _worker(names: list[str], presets: list[str], rounds: int, duration: float, in_thread: bool,
            workload: str) -> dict:
    """One process's paired ratios: {preset: {name: median of time / the first name's time}}."""
    import importlib
    from concurrent.futures import ThreadPoolExecutor

    sys.path.insert(0, str(Path(__file__).parent))
    from bench import random_workload, walker_genes

    import cpgwalk

    pool = ThreadPoolExecutor(1)

    def run(fn, *args):
        return pool.submit(fn, *args).result() if in_thread else fn(*args)

    mods = {n: importlib.import_module(n) for n in names}
    result = {}
    for preset in presets:
        if workload == "random":
            genes, _ = random_workload(cpgwalk.load_config(preset=preset), 200)
        else:
            genes = walker_genes(cpgwalk.load_config(preset=preset, overrides={"evaluation.duration": duration}), 200)
        setup = {}
        for n, mod in mods.items():
            if workload == "random":
                _, cfg = random_workload(mod.load_config(preset=preset), 0)
            else:
                cfg = mod.load_config(preset=preset, overrides={"evaluation.duration": duration, "cpg.warmup": 0.01})
            params = mod.cpg.genome.decode(genes, cfg)
            evaluate = mod.evaluation.simulate.evaluate_params
            run(evaluate, params[:2], cfg.replace(evaluation={"duration": 0.01}), 1)  # compile / load
            setup[n] = (evaluate, params, cfg)
        times = {n: [] for n in names}
        fitness = {}
        for r in range(rounds):
            order = names[r % len(names):] + names[:r % len(names)]
            for n in (order[::-1] if r % 2 else order):
                evaluate, params, cfg = setup[n]
                start = time.perf_counter()
                out = run(evaluate, params, cfg, 1)
                times[n].append(time.perf_counter() - start)
                fitness[n] = out.fitness
        for n in names:
            if not np.array_equal(fitness[n], fitness[names[0]]):
                sys.exit(f"{n} gives other fitness values than {names[0]} on {preset}")
        steps = float(np.round(out.t_end / cfg.evaluation.dt).sum())
        ref = np.array(times[names[0]])
        result[preset] = {n: {"ratio": float(np.median(np.array(times[n]) / ref)),
                              "ns": float(np.median(times[n]) / steps * 1e9)} for n in names}
    return result


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("versions", nargs="+",
                        help="git revisions or folders with a cpgwalk package; the first is the reference")
    parser.add_argument("--presets", default="original,paper")
    parser.add_argument("--processes", type=int, default=8, help="processes, half on the main thread, half on a worker")
    parser.add_argument("--rounds", type=int, default=6, help="rounds of every version in each process")
    parser.add_argument("--duration", type=float, default=1.0, help="simulated seconds per evaluation")
    parser.add_argument("--workload", choices=("walkers", "random"), default="walkers")
    parser.add_argument("--worker", help=argparse.SUPPRESS)
    args = parser.parse_args()
    presets = args.presets.split(",")
    if args.worker:
        names, mode = json.loads(args.worker)
        print(json.dumps(_worker(names, presets, args.rounds, args.duration, mode == "worker", args.workload)))
        return
    if len(args.versions) < 2:
        sys.exit("versions: give at least two to compare")
    with tempfile.TemporaryDirectory(prefix="cpgwalk-ab-") as tmp:
        folder = Path(tmp)
        names = [_copy_package(v, i, folder) for i, v in enumerate(args.versions)]
        env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(folder), os.environ.get("PYTHONPATH", "")]),
               "CPGWALK_KERNEL_DIR": str(folder / "kernels")}
        ratios: dict = {}
        for p in range(args.processes):
            mode = "worker" if p % 2 else "main"
            out = subprocess.run([sys.executable, __file__, *args.versions, "--presets", args.presets,
                                  "--rounds", str(args.rounds), "--duration", str(args.duration),
                                  "--workload", args.workload,
                                  "--worker", json.dumps([names, mode])], capture_output=True, text=True, env=env)
            if out.returncode:
                sys.exit(out.stderr.strip().splitlines()[-1] if out.stderr.strip() else f"process {p} failed")
            for preset, by_name in json.loads(out.stdout.strip().splitlines()[-1]).items():
                for n, v in by_name.items():
                    ratios.setdefault((preset, n, mode), []).append(v["ratio"])
            print(f"process {p + 1}/{args.processes} ({mode} thread) done", file=sys.stderr, flush=True)
    what = "200 random genomes" if args.workload == "random" else f"200 walkers x {args.duration} s"
    print(f"paired time ratios to {args.versions[0]} (median over processes, range), {what}, one thread")
    for preset in presets:
        for i, version in enumerate(args.versions[1:], start=1):
            n = names[i]
            cells = []
            for mode in ("main", "worker"):
                r = ratios.get((preset, n, mode), [])
                if r:
                    cells.append(f"{mode} {np.median(r):.3f} ({min(r):.3f}-{max(r):.3f}, {len(r)})")
            pooled = ratios.get((preset, n, "main"), []) + ratios.get((preset, n, "worker"), [])
            print(f"  {preset:9} {version:>12}: pooled {np.median(pooled):.3f} | " + " | ".join(cells))
        for i in range(1, len(names)):  # the later versions against each other, paired within each process
            for j in range(i + 1, len(names)):
                paired = [b / a for mode in ("main", "worker")
                          for a, b in zip(ratios.get((preset, names[i], mode), []),
                                          ratios.get((preset, names[j], mode), []), strict=True)]
                print(f"  {preset:9} {args.versions[j]:>12} / {args.versions[i]}: pooled {np.median(paired):.3f} "
                      f"({min(paired):.3f}-{max(paired):.3f})")


if __name__ == "__main__":
    main()

"""The course study's controllers in MuJoCo on the random battery (`random_courses()`: slope sequences, which
MuJoCo's export builds as straight pieces; the sixteen Fourier courses it cannot): for each seed's run with
its repertoire (as `study/course_study.py` left it, its switches checked), each controller named by
--variants (`course_study.VARIANTS`) drives MuJoCo's walker for 10 s on each course; walked as in the
study (no fall, >= 1.5 m). One row a seed, appended to OUT (a seed already there is skipped).

    python study/course_mujoco.py --seeds 0-9 --variants alone,switch
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))
import course_study as cs  # noqa: E402

from cpgwalk import mujoco as cm  # noqa: E402
from cpgwalk.config import read_repertoire  # noqa: E402
from cpgwalk.cpg.genome import load_genome  # noqa: E402
from cpgwalk.evaluation.judge import judge_config  # noqa: E402
from cpgwalk.evaluation.simulate import parallel_map  # noqa: E402
from cpgwalk.evolution.rundir import load_run_config  # noqa: E402


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--seeds", default="0-9")
    p.add_argument("--runs", default="/tmp/rep-runs")
    p.add_argument("--suffix", default="+rep0.02x100c")
    p.add_argument("--variants", default="alone,switch")
    p.add_argument("--threads", type=int, default=1, help="MuJoCo's warning hook is global: 1 is safe")
    p.add_argument("--out", default=str(Path(__file__).parent / "courses" / "mujoco.jsonl"))
    args = p.parse_args()
    lo, _, hi = args.seeds.partition("-")
    out = Path(args.out)
    done = {json.loads(line)["seed"] for line in out.read_text().splitlines()} if out.exists() else set()
    for seed in range(int(lo), int(hi or lo) + 1):
        run = Path(args.runs) / f"seed{seed}{args.suffix}"
        if seed in done or not (run / "repertoire.json").exists():
            continue
        stored = load_run_config(run)
        if read_repertoire(stored).allowed is None:  # its switches not checked yet (course_study does it)
            continue
        started = time.perf_counter()
        base = judge_config(stored.replace(cpg={"repertoire": ""}), 0.0).replace(
            evaluation={"dt": stored.evaluation.dt})
        genes = load_genome(run / "best.json", base)
        row = {"seed": seed, "walked": {}}
        for name in args.variants.split(","):
            cfg = cs.variant_config(base, stored.cpg.repertoire, cs.VARIANTS[name])

            def one(course, cfg=cfg, genes=genes) -> bool:
                try:
                    r = cm.run(genes, cfg.replace(terrain=course.terrain(cfg.start.hip_x)), record_every=100)
                except cm.MujocoDiverged:
                    return False
                return bool(not r.fell and r.distance >= cs.RANDOM_WALKED)
            row["walked"][name] = parallel_map(one, cs.BATTERY, args.threads)
        row["seconds"] = round(time.perf_counter() - started, 1)
        with out.open("a") as fh:
            fh.write(json.dumps(row) + "\n")
        print(f"seed {seed}: " + "; ".join(f"{n} {sum(w)}/24" for n, w in row["walked"].items()), flush=True)


if __name__ == "__main__":
    main()

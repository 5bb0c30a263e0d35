"""Issue 52's study: one controller while the slope changes under it. For each seed's `robust` run with
its repertoire (built by `study/repertoire_controller.py --seeds 0-9 --min-span 0.02`, kept under
--runs), the switches are checked (`cpgwalk repertoire RUN --check-switches`: the graph written into the
run's repertoire.json), then five controllers are judged at the fine step (1e-5 s; the objective off,
the target's posture as limits, 10 s) on the 11 slopes -5..+5 deg, the sixteen courses
(`cpgwalk.evaluation.courses.COURSES`) and the random battery (`random_courses()`: 24 courses, 12
stepped and 12 smooth, slopes drawn in +-5 deg every 0.5-2 m):

- alone:        the run's best, no repertoire;
- switch:       round three's switching (every switch allowed, no dwell, no margin);
- graph:        switching through the checked switches (`cpg.switch_graph`);
- graph+dwell:  the graph, `cpg.switch_dwell` 2 touchdowns and `cpg.switch_margin` 1 deg;
- interpolate:  the elites blended over the sensed slope (eq. 5.19).

With --course-tasks the repertoire is built here first, with course tasks (`cpgwalk repertoire RUN
--course-tasks --min-span 0.02`), from the seed's run into RUNS/seedN+SUFFIX.

A slope is walked with no fall and >= 0.5 m, a course of the sixteen with >= 1 m, a random course with
>= 1.5 m (each meets a change of slope within 2 m). For every course a controller fails, the row keeps
where: the hip's distance from the start at the end, the slope there and before it, the distance past the
last change, the elite driving and the touchdowns since its last switch (the end state's). MuJoCo 10 s
on each of the 11 slopes (planes: MuJoCo's export has no ramps or Fourier terms) for alone and
graph+dwell. One row a seed, appended to OUT (a seed already there is skipped).

    python study/course_study.py --seeds 0-9 --runs /tmp/rep-runs --threads 2
"""

from __future__ import annotations

import argparse
import json
import shutil
import time
from pathlib import Path

import numpy as np

from cpgwalk.config import read_repertoire
from cpgwalk.core.layout import S_ACTIVE, S_SINCE_SWITCH
from cpgwalk.cpg.genome import load_genome
from cpgwalk.evaluation.courses import COURSE_DISTANCE, COURSES, random_courses
from cpgwalk.evaluation.judge import judge_config
from cpgwalk.evaluation.simulate import continue_from, parallel_map, start_state
from cpgwalk.evolution.repertoire import build_repertoire, recheck_switches
from cpgwalk.evolution.rundir import load_run_config

SLOPES = tuple(float(s) for s in range(-5, 6))
SLOPE_WALKED, RANDOM_WALKED = 0.5, 1.5  # m
VARIANTS = {
    "alone": None,
    "switch": {"switch_graph": False},
    "graph": {},
    "graph+dwell": {"switch_dwell": 2, "switch_margin": 1.0},
    "interpolate": {"repertoire_mode": "interpolate"},
}
BATTERY = random_courses()


def variant_config(base, repertoire: str, cpg: dict | None):
    if cpg is None:
        return base.replace(cpg={"repertoire": ""})
    return base.replace(cpg={"repertoire": repertoire, "switch_graph": True, "switch_dwell": 0,
                             "switch_margin": 0.0, "repertoire_mode": "switch", **cpg})


def grounds(flat) -> list[tuple[str, dict, float, object]]:
    """(name, terrain, metres that count as walked, the course or None)."""
    out = [(f"slope {s:+g}", {"slope": s}, SLOPE_WALKED, None) for s in SLOPES]
    out += [(c.name, c.terrain(flat.start.hip_x), COURSE_DISTANCE, c) for c in COURSES]
    out += [(c.name, c.terrain(flat.start.hip_x), RANDOM_WALKED, c) for c in BATTERY]
    return out


def judge(genes, cfg, threads: int) -> list[dict]:
    cases = grounds(cfg)

    def one(case):
        name, terrain, need, course = case
        c = cfg.replace(terrain=terrain)
        rollout, end, _ = continue_from(genes, c, start_state(genes, c))
        walked = bool(not rollout.fell and rollout.fitness >= need)
        row = {"ground": name, "walked": walked, "distance": round(float(rollout.fitness), 3)}
        if not walked:
            row["t_end"] = round(float(rollout.t_end), 3)
            row["active"] = int(end.values[S_ACTIVE])
            row["since_switch"] = int(min(end.values[S_SINCE_SWITCH], 10**6))
            if course is not None and hasattr(course, "changes"):
                d = float(rollout.fitness)
                past = [x for x in course.changes if x <= d]
                row["slope_here"] = course.slope_at(d)
                row["slope_before"] = course.slopes[len(past) - 1] if past else None
                row["past_change_m"] = round(d - past[-1], 3) if past else None
        return row
    return parallel_map(one, cases, threads)


def mujoco_slopes(genes, cfg) -> list[bool | None]:
    try:
        from cpgwalk import mujoco as cm
    except ImportError:
        return [None] * len(SLOPES)
    out = []
    for s in SLOPES:
        try:
            r = cm.run(genes, cfg.replace(terrain={"slope": s}), record_every=10)
            out.append(bool(not r.fell and r.distance >= SLOPE_WALKED))
        except cm.MujocoDiverged:
            out.append(False)
    return out


def summary(rows: list[dict]) -> dict:
    def count(prefix: str) -> int:
        return sum(r["walked"] for r in rows if r["ground"].startswith(prefix))
    return {"slopes": count("slope "), "courses3": count("±3°"), "courses5": count("±5°"),
            "random_stepped": count("random stepped"), "random_smooth": count("random smooth")}


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--seeds", default="0-9")
    p.add_argument("--runs", default="/tmp/rep-runs")
    p.add_argument("--suffix", default="+rep0.02x100c", help="the repertoire copy's suffix (repertoire_controller)")
    p.add_argument("--threads", type=int, default=2)
    p.add_argument("--no-mujoco", action="store_true")
    p.add_argument("--course-tasks", action="store_true",
                   help="build the repertoire with course tasks (cpgwalk repertoire --course-tasks) into "
                        "RUNS/seedN+SUFFIX from RUNS/seedN first")
    p.add_argument("--out", default=str(Path(__file__).parent / "courses" / "rows.jsonl"))
    args = p.parse_args()
    lo, _, hi = args.seeds.partition("-")
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    done = {json.loads(line)["seed"] for line in out.read_text().splitlines()} if out.exists() else set()
    for seed in range(int(lo), int(hi or lo) + 1):
        run = Path(args.runs) / f"seed{seed}{args.suffix}"
        if seed in done:
            continue
        started = time.perf_counter()
        build_s = None
        if args.course_tasks and not (run / "repertoire.json").exists():  # built here, from the seed's run
            base_run = Path(args.runs) / f"seed{seed}"
            if not (base_run / "best.json").exists():
                continue
            if run.exists():
                shutil.rmtree(run)
            shutil.copytree(base_run, run)
            build_repertoire(run, min_span=0.02, threads=args.threads, course_tasks=True, check_switches=False)
            build_s = round(time.perf_counter() - started, 1)
        if not (run / "repertoire.json").exists():
            continue
        check = recheck_switches(run, threads=args.threads)
        check_s = time.perf_counter() - started
        stored = load_run_config(run)
        rep = read_repertoire(stored)
        base = judge_config(stored.replace(cpg={"repertoire": ""}), 0.0)
        genes = load_genome(run / "best.json", base)
        row = {"seed": seed, "elites": rep.slopes_deg.tolist(), "switch_coverage": round(check.coverage, 3),
               "neighbour_coverage": round(check.neighbour_coverage, 3),
               "refused": [[int(i), int(j)] for i, j in zip(*np.nonzero(~check.allowed), strict=True)],
               "check_s": round(check_s, 1), "build_s": build_s, "tasks": rep.record.get("tasks", "slopes"),
               "variants": {}}
        for name, cpg in VARIANTS.items():
            cfg = variant_config(base, stored.cpg.repertoire, cpg)
            rows = judge(genes, cfg, args.threads)
            row["variants"][name] = {**summary(rows), "failed": [r for r in rows if not r["walked"]]}
        if not args.no_mujoco:
            row["mujoco_slopes"] = {name: mujoco_slopes(genes, variant_config(base, stored.cpg.repertoire,
                                                                              VARIANTS[name]).replace(
                evaluation={"dt": stored.evaluation.dt}))
                for name in ("alone", "graph+dwell")}
        row["seconds"] = round(time.perf_counter() - started, 1)
        with out.open("a") as fh:
            fh.write(json.dumps(row) + "\n")
        v = row["variants"]
        print(f"seed {seed}: {len(row['elites'])} elites, switches {check.coverage:.0%}; " + "; ".join(
            f"{n} {s['slopes']}/11 {s['courses3']}+{s['courses5']}/16 {s['random_stepped']}+{s['random_smooth']}/24"
            for n, s in v.items()) + f"; {row['seconds']:.0f} s", flush=True)


if __name__ == "__main__":
    main()

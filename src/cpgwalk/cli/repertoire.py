"""`cpgwalk repertoire`: a finished run's repertoire of gaits, one a slope, by multi-task MAP-Elites, written
into the run directory as its switching controller (`cpgwalk.evolution.repertoire`)."""

from __future__ import annotations

import argparse
import sys


def _slopes(text: str) -> tuple[int, int]:
    from ..errors import ConfigError
    try:
        lo, hi = (int(x) for x in text.split(":"))
    except ValueError:
        raise ConfigError(f"--slopes {text!r} is invalid: expected LO:HI in whole degrees, e.g. -5:5") from None
    if lo > hi:
        raise ConfigError(f"--slopes {text!r} is invalid: LO {lo} is above HI {hi}; expected LO:HI, e.g. -5:5")
    return lo, hi


def register(sub: argparse._SubParsersAction) -> None:
    """Add this module's command, with its handler."""
    rep = sub.add_parser("repertoire", help="a run's repertoire of gaits, one a slope, switched on the sensed slope",
                         description="Multi-task MAP-Elites (pyribs) with the slope as the task, started from every "
                                     "genome RUN_DIR holds; each task's elite judged at the fine step on its slope; "
                                     "written as RUN_DIR/repertoire.json and named in RUN_DIR/config.toml "
                                     "(cpg.repertoire), so that simulate, analyze, show, mujoco and hardware on "
                                     "RUN_DIR run the switching controller (docs/howto/robust.md).")
    rep.add_argument("run_dir", metavar="RUN_DIR")
    rep.add_argument("--slopes", default="-5:5", metavar="LO:HI",
                     help="the tasks: every whole degree from LO to HI, 0 among them (default -5:5)")
    rep.add_argument("--iterations", type=int, default=100, help="MT-ME iterations after the start (default 100)")
    rep.add_argument("--batch", type=int, default=64, help="mutants an iteration (default 64)")
    rep.add_argument("--min-span", type=float, default=None, metavar="M",
                     help="cpg.slope_min_span for the controller's sensing (m; default: the run's, 0.05): a "
                          "touchdown measures the slope when the feet are at least this far apart")
    rep.add_argument("--judge-top", type=int, default=8, metavar="N",
                     help="each task's N fittest genomes at the search step are judged at the fine step, the one "
                          "that walks its slope farthest kept (default 8)")
    rep.add_argument("--no-courses", action="store_true",
                     help="choose the controller by the task slopes alone, not also by the sixteen courses whose "
                          "slope changes along the way")
    rep.add_argument("--course-tasks", action="store_true",
                     help="search each task on a course that enters its slope from a neighbouring task's (at a kink "
                          "0.3-0.6 m ahead, drawn each iteration) instead of on its slope alone")
    rep.add_argument("--no-switch-check", action="store_true",
                     help="do not check the switches between the kept elites (every switch is then allowed)")
    rep.add_argument("--check-switches", action="store_true",
                     help="only check the switches of RUN_DIR's repertoire again and write the allowed ones")
    rep.add_argument("--threads", type=int, default=None, help="threads (default: all cores)")
    rep.add_argument("--quiet", action="store_true", help="no progress line")
    rep.set_defaults(handler=cmd_repertoire)


def cmd_repertoire(args: argparse.Namespace) -> int:
    from ..evaluation.simulate import check_threads
    from ..evolution.repertoire import build_repertoire

    check_threads(args.threads)
    if args.check_switches:
        from ..evolution.repertoire import recheck_switches
        _print_switches(args.run_dir, recheck_switches(args.run_dir, threads=args.threads))
        return 0

    def progress(i: int, n: int, coverage: float) -> None:
        if not args.quiet:
            print(f"\riteration {i}/{n}  tasks filled {coverage:.0%}", end="", file=sys.stderr, flush=True)
    built = build_repertoire(args.run_dir, _slopes(args.slopes), args.iterations, args.batch, threads=args.threads,
                             min_span=args.min_span, judge_top=args.judge_top,
                             courses=not args.no_courses, check_switches=not args.no_switch_check,
                             course_tasks=args.course_tasks,
                             progress=progress)
    if not args.quiet:
        print(file=sys.stderr)
    rec = built.repertoire.record
    print(f"{args.run_dir}/repertoire.json: {len(built.repertoire.slopes_deg)} elites of {len(built.tasks)} tasks "
          f"({built.evaluations} evaluations at dt = {rec['search_dt']:g} s, judged at {rec['judge_dt']:g} s, "
          f"{built.seconds:.0f} s)")
    print(f"{'slope':>6} {'search fitness':>15} {'fine-step m':>12} {'kept':>5}")
    for slope, fit, dist, walks in zip(built.tasks, rec["task_fitness"], rec["fine_distance"], rec["walks"],
                                       strict=True):
        kept = "yes" if slope in built.repertoire.slopes_deg else "no"
        fit_s = "-" if fit is None else f"{fit:.3f}"
        dist_s = "-" if dist is None else f"{dist:.3f}" + ("" if walks else " (falls)")
        print(f"{slope:>+6.0f} {fit_s:>15} {dist_s:>12} {kept:>5}")
    if built.switches is not None:
        _print_switches(args.run_dir, built.switches)
    return 0


def _print_switches(run_dir: str, switches) -> None:
    """The switch graph's coverage and the disallowed switches (`cpgwalk.evolution.switches`)."""
    print(f"{run_dir}/repertoire.json: switches checked on ramps at {switches.phases} phases ({switches.hold:g} s "
          f"after each): {switches.coverage:.0%} of the ordered pairs allowed, {switches.neighbour_coverage:.0%} "
          "of those between neighbours")
    k = len(switches.allowed)
    refused = [(i, j) for i in range(k) for j in range(k) if not switches.allowed[i, j]]
    if refused:
        print("not allowed (elite i -> j, by index): " + ", ".join(f"{i}->{j}" for i, j in refused))

"""What a gait or a run is: `analyze`, `report`, `plot`, `reproduce`."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from ..errors import ConfigError
from .common import (
    add_policy_option,
    add_subject,
    load_policy,
    resolve_subject,
)


def register(sub: argparse._SubParsersAction) -> None:
    """Add this module's commands, each with its handler."""
    an = sub.add_parser("analyze", help="measure a gait: slip, posture, clearance, periodicity, the slopes and "
                        "courses it walks",
                        description="Record one evaluation and measure it (docs/analysis.md): distance, speed, "
                                    "Froude number, steps, duty factor, stance slip, swing clearance, posture, the "
                                    "return map at right touchdown, the slopes of -5..+5 deg it walks and the courses "
                                    "whose slope changes along the way.")
    add_subject(an)
    an.add_argument("--no-slopes", action="store_true", help="skip the slope runs")
    an.add_argument("--no-stability", action="store_true", help="skip the Floquet multipliers")
    an.add_argument("--no-pushes", action="store_true", help="skip the push tests")
    an.add_argument("--no-roughness", action="store_true", help="skip the rough-terrain test")
    an.add_argument("--no-courses", action="store_true", help="skip the courses whose slope changes along the way")
    an.add_argument("--out", metavar="STEM", help="also draw the analysis figure (return map, multipliers, "
                    "robustness) as STEM.png and STEM.pdf (needs the viz extra)")
    an.add_argument("--json", action="store_true", help="print the analysis as JSON")
    add_policy_option(an, ": the gait of both is measured (needs the gym extra; no Floquet "
                      "multipliers, the return map's fit instead)")
    an.set_defaults(handler=cmd_analyze)

    rep = sub.add_parser("report", help="an HTML page and a Markdown twin for a run directory")
    rep.add_argument("run_dir", metavar="RUN_DIR")
    rep.set_defaults(handler=cmd_report)

    plot = sub.add_parser("plot", help="the paper's evolution figure of one or more runs (PNG and PDF)",
                          description="(a) best and mean fitness, (b) percentage fallen, per generation; "
                                      "several runs: a line each and their mean and spread.")
    plot.add_argument("run_dirs", nargs="+", metavar="RUN_DIR")
    plot.add_argument("--out", metavar="STEM", help="output path without extension (default RUN_DIR/evolution)")
    plot.set_defaults(handler=cmd_plot)

    rp = sub.add_parser("reproduce", help="regenerate the paper's results beside the paper's numbers (one report)",
                        description="Run the paper's experiments — the stored network's gait and slopes, the "
                                    "evolution experiment on several seeds of the original and paper presets, Table 2, "
                                    "the hardware stream — and write DIR/index.html and DIR/report.md with every "
                                    "number beside the paper's. About 3-5 minutes on 2 cores; --quick under 1 minute.")
    rp.add_argument("--out", metavar="DIR", default="reproduce", help="report folder (default ./reproduce)")
    rp.add_argument("--seeds", type=int, help="seeds per preset (default 3; --quick: 1)")
    rp.add_argument("--quick", action="store_true", help="a first look: 1 seed, population 60, 8 generations")
    rp.add_argument("--force", action="store_true", help="write into a non-empty --out folder")
    rp.add_argument("--quiet", action="store_true", help="no progress display")
    rp.set_defaults(handler=cmd_reproduce)


def cmd_analyze(args: argparse.Namespace) -> int:
    from ..analysis.analyze import analyze
    subject, cfg, label = resolve_subject(args)
    simulator = None
    if args.policy:
        _, simulator, label = load_policy(args.policy, subject, label)
    result = analyze(subject, cfg, slopes=None if args.no_slopes else tuple(range(-5, 6)),
                     stability=not args.no_stability, pushes=not args.no_pushes,
                     roughness=not args.no_roughness, simulator=simulator, courses=not args.no_courses)
    if args.out:
        from ..viz import save_figure
        from ..viz.analysis import analysis_figure
        for path in save_figure(analysis_figure(result), args.out):
            print(path, file=sys.stderr)
    if args.json:
        print(json.dumps({"subject": label, "preset": cfg.preset, **result.to_dict()}, indent=2, allow_nan=False))
        return 0
    print(f"gait of {label}  (preset {cfg.preset}, {cfg.body.dynamics} dynamics)")
    for line in result.lines():
        print(line)
    return 0


def cmd_report(args: argparse.Namespace) -> int:
    from ..cpg.genome import Network, decode, load_genome
    from ..evaluation.simulate import simulate
    from ..evolution.rundir import load_run_config, read_history
    from ..viz import require_matplotlib
    from ..viz.report import build_report
    require_matplotlib()
    run_dir = Path(args.run_dir)
    if not (run_dir / "history.csv").exists() or not (run_dir / "best.json").exists():
        raise ConfigError(f"{run_dir} is not a finished run directory: it needs history.csv and best.json")
    cfg = load_run_config(run_dir)
    genes = load_genome(run_dir / "best.json", cfg)
    from ..evaluation.judge import fine_config
    from ..evaluation.simulate import record_interval
    fine = fine_config(cfg)  # the gait at the fine step, as analyze measures it
    rollout = simulate(genes, fine, record_every=record_interval(fine, 1e-4))
    net = Network.from_params(decode(genes, cfg)[0])
    from ..analysis.analyze import analyze
    analysis = analyze(genes, cfg, rollout=rollout)
    html_path, md_path = build_report(run_dir, cfg, read_history(run_dir), genes, rollout, net, analysis)
    print(html_path)
    print(md_path)
    return 0


def cmd_plot(args: argparse.Namespace) -> int:
    from ..evolution.rundir import read_history
    from ..viz import save_figure
    from ..viz.evolution import evolution_figure
    runs = []
    for d in args.run_dirs:
        if not (Path(d) / "history.csv").exists():
            raise ConfigError(f"{d} is not a run directory: no history.csv")
        history = read_history(d)
        if not history:
            raise ConfigError(f"{d} has no generation to plot: its history.csv holds no row (a run killed in its "
                              "first generation: continue it with cpgwalk evolve --resume)")
        runs.append((Path(d).name, history))
    stem = Path(args.out) if args.out else Path(args.run_dirs[0]) / "evolution"
    first = Path(args.run_dirs[0])
    archive = None
    if len(args.run_dirs) == 1 and (first / "archive.npz").exists():  # a quality-diversity run: its archive too
        from ..analysis.archive import run_archive
        archive = run_archive(first)  # read (and checked) before any figure is written
    figures = [(evolution_figure(runs), stem)]
    if archive is not None:
        from ..viz.archive import archive_figure, archive_history_figure
        figures += [(archive_figure(archive), stem.with_name(stem.name + "-archive")),
                    (archive_history_figure(runs[0][1]), stem.with_name(stem.name + "-coverage"))]
    for figure, path_stem in figures:
        for path in save_figure(figure, path_stem):
            print(path)
    return 0


def cmd_reproduce(args: argparse.Namespace) -> int:
    from .. import reproduce
    from ..viz import require_matplotlib
    require_matplotlib()
    budget = reproduce.budget_for(args.seeds, args.quick)
    out = reproduce.check_out_dir(args.out, args.force)
    if args.quiet:
        rep = reproduce.run(budget)
    else:
        from rich.console import Console
        from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn
        console = Console(stderr=True)
        with Progress(TextColumn("[bold]{task.description}"), BarColumn(), TimeElapsedColumn(),
                      console=console) as bar:
            task = bar.add_task("starting (the first run on a machine compiles the kernels)", total=1.0)
            rep = reproduce.run(budget, lambda stage, done: bar.update(task, description=stage, completed=done))
    html_path, md_path = reproduce.write_report(rep, out)
    for row in reproduce.comparison_rows(rep)[:5]:
        print(f"{row[0]:<42} paper {row[2]:>6}   cpgwalk {row[3]}")
    print(html_path)
    print(md_path)
    return 0

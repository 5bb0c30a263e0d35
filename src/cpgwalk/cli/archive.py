"""`cpgwalk archive`: a quality-diversity run's elites listed, filtered, measured, exported (the query is
`cpgwalk.analysis.archive.query`)."""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

from .common import (
    cell,
)


def register(sub: argparse._SubParsersAction) -> None:
    """Add this module's commands, each with its handler."""
    arc = sub.add_parser("archive", help="a quality-diversity run's archive: list, filter, analyse, export elites",
                         description="List the elites of RUN_DIR/archive.npz (cell, fitness, gait descriptors); "
                                     "with --where/--analyze/--measure each elite is also measured on flat ground "
                                     "with the objective off (fell, distance, slip, hip_min, tilt, upright, walker; "
                                     "--analyze adds the slopes of -5..+5 deg walked). docs/howto/qd.md.")
    arc.add_argument("run_dir", metavar="RUN_DIR")
    arc.add_argument("--where", metavar="CONDITIONS", help='e.g. "slip<0.01 hip_min>=0.12 fell=no": NAME OP VALUE '
                     "with OP one of < <= > >= = !=, VALUE a number or yes/no")
    arc.add_argument("--measure", action="store_true", help="measure every elite on flat ground (implied by "
                     "--where on a measured field and by --analyze)")
    arc.add_argument("--analyze", action="store_true", help="also count the slopes of -5..+5 deg each elite walks")
    arc.add_argument("--sort", default="fitness", help="column to sort by, largest first (default fitness)")
    arc.add_argument("--top", type=int, help="list at most this many elites")
    arc.add_argument("--export", metavar="DIR", help="write the listed elites as genome files (DIR/elite-CELL.json, "
                     "with the run's config.toml) for simulate, analyze, mujoco, hardware")
    arc.add_argument("--figure", metavar="STEM", help="the heatmap (and with --analyze the robustness map) as "
                     "STEM.png and STEM.pdf")
    arc.add_argument("--json", action="store_true", help="print the rows as JSON")
    arc.set_defaults(handler=cmd_archive)


def cmd_archive(args: argparse.Namespace) -> int:
    from ..analysis.archive import check_export_dir, export_elites, query, run_archive
    from ..evaluation.judge import fine_config
    from ..evolution.rundir import load_run_config
    run_dir = Path(args.run_dir)
    archive = run_archive(run_dir)
    cfg = load_run_config(run_dir).replace(cpg={"repertoire": ""})  # each elite alone, not a run's controller
    if args.export:
        check_export_dir(Path(args.export))  # before any elite is measured
    q = query(archive, cfg, args.where, args.sort, args.top, args.measure, args.analyze)
    rows = q.rows
    if args.figure:
        from ..viz import save_figure
        from ..viz.archive import archive_figure
        slopes = None
        if args.analyze and not q.conditions and not args.top:
            by_elite = {r["elite"]: r["slopes"] for r in rows}
            slopes = [by_elite.get(i, math.nan) for i in range(len(archive["fitness"]))]
        for path in save_figure(archive_figure(archive, slopes), args.figure):
            print(path, file=sys.stderr)
    if args.export:
        export_elites(Path(args.export), rows, archive, cfg, run_dir)
        print(f"exported {len(rows)} elites to {args.export}", file=sys.stderr)
    if args.json:
        print(json.dumps(rows, indent=1, allow_nan=True).replace("NaN", "null"))
        return 0
    shown = [c for c in q.fields if rows and c in rows[0]]
    step = f"; measured at dt = {fine_config(cfg).evaluation.dt:g} s" if q.measured else ""
    print(f"{len(rows)} of {len(archive['fitness'])} elites  ({run_dir}; axes {', '.join(map(str, archive['names']))}"
          f"{step})")
    print("  ".join(f"{c:>10}" for c in shown))
    for row in rows:
        print("  ".join(f"{cell(row[c]):>10}" for c in shown))
    return 0

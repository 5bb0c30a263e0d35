"""The commands of one network: `simulate`, `gait`, `network`, `animate`, `slopes`."""

from __future__ import annotations

import argparse
import math
import sys
import time

from ..errors import ConfigError
from .common import (
    add_force_option,
    add_subject,
    check_figures,
    check_save,
    fmt,
    resolve_subject,
    save_rollout,
)


def register(sub: argparse._SubParsersAction) -> None:
    """Add this module's commands, each with its handler."""
    sim = sub.add_parser("simulate", help="simulate one network and print its gait statistics",
                         description="Simulate one network (a named one, a genome file or a run directory).")
    add_subject(sim)
    sim.add_argument("--save", metavar="FILE.csv|FILE.npz", help="save the trajectory")
    add_force_option(sim)
    sim.add_argument("--record-every", type=int, default=10, metavar="STEPS",
                     help="record every this many steps (default 10)")
    sim.set_defaults(handler=cmd_simulate)

    gait = sub.add_parser("gait", help="the best-gait figure (stick figures) and the time series figure")
    add_subject(gait)
    gait.add_argument("--interval", type=float, default=0.055, help="seconds between stick figures (0.055)")
    gait.add_argument("--out", metavar="STEM", default="gait", help="output path without extension (gait)")
    add_force_option(gait)
    gait.set_defaults(handler=cmd_gait)

    net = sub.add_parser("network", help="the network figure: the neurons as the body, and the matrix W")
    add_subject(net)
    net.add_argument("--out", metavar="STEM", default="network", help="output path without extension")
    net.set_defaults(handler=cmd_network)

    anim = sub.add_parser("animate", help="a real-time animation: .gif, .mp4 (ffmpeg) or a self-contained .html")
    add_subject(anim)
    anim.add_argument("--out", metavar="FILE", default="walk.gif", help="walk.gif | walk.mp4 | walk.html")
    anim.set_defaults(handler=cmd_animate)

    slp = sub.add_parser("slopes", help="distance and falls against the ground slope (table and figure)")
    add_subject(slp)
    slp.add_argument("--from", dest="slope_from", type=float, default=-5.0, help="first slope (deg, -5)")
    slp.add_argument("--to", dest="slope_to", type=float, default=5.0, help="last slope (deg, 5)")
    slp.add_argument("--step", dest="slope_step", type=float, default=1.0, help="slope step (deg, 1)")
    slp.add_argument("--out", metavar="STEM", default="slopes", help="figure path without extension")
    slp.set_defaults(handler=cmd_slopes)


def cmd_simulate(args: argparse.Namespace) -> int:
    from ..evaluation.simulate import simulate
    if args.record_every < 1:
        raise ConfigError(f"--record-every {args.record_every} is invalid: must be >= 1")
    subject, cfg, label = resolve_subject(args)
    check_save(args.save, args.force)
    started = time.perf_counter()
    r = simulate(subject, cfg, record_every=args.record_every)
    wall = time.perf_counter() - started
    print(f"network      {label}  (preset {cfg.preset}, {cfg.body.dynamics} dynamics)")
    print(f"fitness      {r.fitness:.4f} m  ({cfg.evaluation.fitness})")
    print(f"distance     {r.distance:.4f} m  (hip displacement)")
    print(f"mean speed   {r.mean_speed:.4f} m/s")
    fell = f"yes, at t = {r.t_fall:.3f} s" if r.fell else "no"
    print(f"fell         {fell}  (simulated {r.t_end:.3f} s)")
    print(f"step period  {fmt(r.step_period)} s  (mean time between alternating touchdowns)")
    print(f"hip height   max {r.hip_y_max:.4f} m  (start {r.hip_y_start:.4f} m)")
    print(f"wall time    {wall:.2f} s")
    if args.save:
        save_rollout(r, args.save)
        print(f"saved        {args.save}")
    return 0


def cmd_gait(args: argparse.Namespace) -> int:
    from ..evaluation.simulate import simulate
    from ..viz import save_figure
    from ..viz.gait import gait_figure, timeseries_figure
    if not args.interval > 0:
        raise ConfigError(f"--interval {args.interval} is invalid: must be > 0")
    check_figures(args.out, args.force, ("", "-timeseries"))
    subject, cfg, _ = resolve_subject(args)
    r = simulate(subject, cfg, record_every=10)
    fig, drawn = gait_figure(r, cfg, args.interval)
    paths = save_figure(fig, args.out) + save_figure(timeseries_figure(r), f"{args.out}-timeseries")
    for path in paths:
        print(path)
    print(f"{len(drawn.stick_rows)} stick figures, {len(drawn.right_marks)} right and {len(drawn.left_marks)} "
          "left touchdowns", file=sys.stderr)
    return 0


def cmd_network(args: argparse.Namespace) -> int:
    from ..cpg.genome import Network, decode
    from ..viz import save_figure
    from ..viz.network import network_figure
    subject, cfg, _ = resolve_subject(args)
    net = subject if isinstance(subject, Network) else Network.from_params(decode(subject, cfg)[0])
    fig, _ = network_figure(net, cfg)
    for path in save_figure(fig, args.out):
        print(path)
    return 0


def cmd_animate(args: argparse.Namespace) -> int:
    from ..evaluation.simulate import simulate
    from ..viz import require_matplotlib
    from ..viz.animate import write_animation
    if not args.out.lower().endswith((".gif", ".mp4", ".html")):
        raise ConfigError(f"--out {args.out!r} is invalid: the file must end in .gif, .mp4 or .html")
    if args.out.lower().endswith((".gif", ".mp4")):
        require_matplotlib()
    subject, cfg, label = resolve_subject(args)
    r = simulate(subject, cfg, record_every=100)
    n = write_animation(r, cfg, args.out, title=f"{label} ({cfg.preset})")
    print(args.out)
    print(f"{n} frames at 25 frames per second of body time", file=sys.stderr)
    return 0


def cmd_slopes(args: argparse.Namespace) -> int:
    from ..analysis.stats import slope_sweep
    from ..viz import save_figure
    from ..viz.slopes import slopes_figure, slopes_table
    if not args.slope_step > 0 or args.slope_to < args.slope_from:
        raise ConfigError(f"--from {args.slope_from} --to {args.slope_to} --step {args.slope_step} is invalid: "
                          "need step > 0 and from <= to")
    subject, cfg, _ = resolve_subject(args)
    count = int(math.floor((args.slope_to - args.slope_from) / args.slope_step + 1e-9)) + 1
    slopes = [args.slope_from + k * args.slope_step for k in range(count)]
    for slope in slopes:  # every slope checked as a configuration before the first is simulated
        cfg.replace(terrain={"slope": float(slope)})
    rows = slope_sweep(subject, cfg, slopes)
    print(slopes_table(rows))
    for path in save_figure(slopes_figure(rows), args.out):
        print(path)
    return 0

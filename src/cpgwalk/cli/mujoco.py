"""The walker in another engine: `export mjcf` and `mujoco` (the CPG in closed loop with MuJoCo)."""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from ..errors import ConfigError
from ..files import check_output, write_text
from .common import (
    add_config_options,
    add_force_option,
    add_policy_option,
    add_subject,
    check_save,
    check_timestep,
    fmt,
    load_policy,
    resolve_config,
    resolve_subject,
    save_rollout,
)


def register(sub: argparse._SubParsersAction) -> None:
    """Add this module's commands, each with its handler."""
    exp = sub.add_parser("export", help="the configured walker as a model file for another engine",
                         description="Write the configured body, servos and ground as a model file.")
    exp_sub = exp.add_subparsers(dest="format", required=True, metavar="FORMAT")
    mjcf = exp_sub.add_parser("mjcf", help="MuJoCo's MJCF (XML); docs/howto/mujoco.md",
                              description="The configured walker as MJCF: planar base (slide x, slide y, hinge "
                                          "theta1), the four joints with their ranges, the masses and inertias, "
                                          "speed servos (omega_max), the ground plane at terrain.slope, friction mu.")
    mjcf.add_argument("genome", nargs="?", metavar="GENOME", help="a genome file or run directory: its "
                      "configuration, with its evolved body (genome.body)")
    add_config_options(mjcf, duration=False)
    mjcf.add_argument("--out", metavar="FILE.xml", default="walker.xml", help="output file (walker.xml)")
    mjcf.add_argument("--timestep", type=float, default=1e-4, help="MuJoCo's time step in s (1e-4)")
    mjcf.add_argument("--force", action="store_true", help="replace --out if it exists")
    exp.set_defaults(handler=cmd_export)

    mj = sub.add_parser("mujoco", help="run a genome's CPG in closed loop with MuJoCo as the body and ground",
                        description="The CPG, warm-up, start and hold of simulate, the body and contacts simulated "
                                    "by MuJoCo (extra: mujoco); prints what simulate prints and the gait analysis.")
    add_subject(mj)
    mj.add_argument("--timestep", type=float, default=1e-4,
                    help="MuJoCo's time step in s, a whole multiple of evaluation.dt (1e-4)")
    mj.add_argument("--save", metavar="FILE.csv|FILE.npz", help="save the trajectory")
    mj.add_argument("--video", metavar="WALK.mp4", help="an offscreen video of the side camera (EGL or OSMesa, ffmpeg)")
    add_force_option(mj)
    add_policy_option(mj, ", at the control rate it was trained at")
    mj.set_defaults(handler=cmd_mujoco)


def cmd_export(args: argparse.Namespace) -> int:
    from ..mujoco.mjcf import to_mjcf
    check_timestep(args.timestep)
    # a genome or run directory: its configuration, with the evolved body of genome.body
    out = check_output(args.out, "--out", overwrite=args.force)
    cfg = resolve_subject(args)[1] if args.genome else resolve_config(args)
    text = to_mjcf(cfg, timestep=args.timestep)
    write_text(out, text)
    print(args.out)
    return 0


def cmd_mujoco(args: argparse.Namespace) -> int:
    from ..analysis.gait import measure
    from ..evaluation.judge import fine_config
    from ..evaluation.simulate import simulate
    from ..mujoco.replay import run
    check_timestep(args.timestep)
    subject, cfg, label = resolve_subject(args)
    cfg = fine_config(cfg)  # the CPG (and cpgwalk's own model beside it) at the fine step, where gaits are judged
    check_save(args.save, args.force)
    if args.video and not args.video.endswith(".mp4"):
        raise ConfigError(f"--video {args.video!r} is invalid: the file must end in .mp4")
    if args.video:
        check_output(args.video, "--video", overwrite=args.force)
    if args.video and not Path(args.video).resolve().parent.is_dir():
        raise ConfigError(f"--video {args.video!r} is invalid: its folder does not exist")
    modulated: dict = {}
    if args.policy:
        policy, own_run, label = load_policy(args.policy, subject, label)
        modulated = {"policy": policy, "control_hz": policy.control_hz, "scales": policy.scales}
    started = time.perf_counter()
    if args.video:
        from ..mujoco.video import run_with_video
        r, frames = run_with_video(subject, cfg, args.video, timestep=args.timestep, **modulated)
    else:
        r = run(subject, cfg, timestep=args.timestep, record_every=max(1, round(1e-3 / args.timestep)), **modulated)
    wall = time.perf_counter() - started
    own = own_run(cfg, None) if args.policy else simulate(subject, cfg)
    print(f"network      {label}  (preset {cfg.preset}; body and ground by MuJoCo, timestep {args.timestep:g} s; "
          f"the CPG at {cfg.evaluation.dt:g} s)")
    print(f"fitness      {r.fitness:.4f} m  ({cfg.evaluation.fitness}; cpgwalk's own model: {own.fitness:.4f} m)")
    print(f"distance     {r.distance:.4f} m  (hip displacement)")
    print(f"mean speed   {r.mean_speed:.4f} m/s")
    fell = f"yes, at t = {r.t_fall:.3f} s" if r.fell else "no"
    own_fell = f"yes, at t = {own.t_fall:.3f} s" if own.fell else "no"
    print(f"fell         {fell}  (simulated {r.t_end:.3f} s; cpgwalk's own model: {own_fell})")
    print(f"step period  {fmt(r.step_period)} s  (mean time between alternating touchdowns)")
    print(f"hip height   max {r.hip_y_max:.4f} m  (start {r.hip_y_start:.4f} m)")
    print(f"wall time    {wall:.2f} s")
    for line in measure(r.data, cfg, r.fell, r.t_end).lines():
        print(line)
    if args.video:
        print(f"video        {args.video}  ({frames} frames)")
    if args.save:
        save_rollout(r, args.save)
        print(f"saved        {args.save}")
    return 0

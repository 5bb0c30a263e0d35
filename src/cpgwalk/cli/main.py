"""Command line: ``cpgwalk evolve | simulate | config show``."""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

from .._version import __version__
from ..config import PRESETS, Config, config_to_toml, load_config
from ..errors import ConfigError, CpgwalkError
from ..files import check_output, write_text

DESCRIPTION = ("Evolve Matsuoka CPG controllers for a five-link planar biped "
               "(Baydin, 'Evolution of central pattern generators ...').")


def _add_config_options(p: argparse.ArgumentParser, duration: bool = True) -> None:
    p.add_argument("--preset", choices=PRESETS, default=None,
                   help="model preset: paper (multibody, default), original (the original implementation) or "
                        "robust (the robust-walking study's best candidate: docs/howto/robust.md)")
    p.add_argument("--config", metavar="FILE.toml", help="TOML file overriding any value (sections as docs/model.md)")
    p.add_argument("--set", metavar="SECTION.KEY=VALUE", action="append", default=[],
                   help="override one value, e.g. --set ground.mu=0.8 (repeatable)")
    if duration:
        p.add_argument("--duration", type=float, help="evaluation length in seconds (evaluation.duration)")
    p.add_argument("--dt", type=float, help="time step in seconds (evaluation.dt)")
    p.add_argument("--terrain", metavar="flat|slope:DEG|FILE.toml",
                   help="ground profile: flat, slope:DEG, or a TOML file with a [terrain] table")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="cpgwalk", description=DESCRIPTION)
    parser.add_argument("--version", action="version", version=f"cpgwalk {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    ev = sub.add_parser("evolve", help="run the GA or CMA-ES (the paper's experiment by default)",
                        description="Evolve CPG networks with the GA of docs/model.md §8 (or CMA-ES) on all local "
                                    "cores, a Ray cluster or a GPU. Fitness is maximised.")
    _add_config_options(ev)
    ev.add_argument("--seed", type=int, help="random seed (default 0); a seed reproduces a run exactly (--resume: "
                    "the run's own)")
    ev.add_argument("--population", type=int, help="individuals per generation (ga.population, default 200)")
    ev.add_argument("--generations", type=int, help="generations (ga.generations, default 30)")
    ev.add_argument("--optimizer", choices=("ga", "cmaes", "map-elites", "cma-me"),
                    help="ga (docs/model.md §8, default), cmaes (pycma), or quality diversity: map-elites or cma-me "
                         "(pyribs; an archive of gaits, the [qd] section: docs/howto/qd.md)")
    ev.add_argument("--threads", type=int, help="evaluation threads (default: all cores)")
    ev.add_argument("--backend", choices=("local", "ray", "cuda"), default="local",
                    help="local: this machine's threads (default); ray: Ray tasks on a cluster; "
                         "cuda: one GPU thread per individual")
    ev.add_argument("--address", help="Ray cluster: auto or ray://host:port (default: start a local Ray)")
    ev.add_argument("--out", metavar="DIR", help="run directory (default runs/PRESET-seedSEED)")
    ev.add_argument("--resume", action="store_true", help="continue the run in --out from its checkpoint")
    ev.add_argument("--force", action="store_true", help="overwrite an existing run directory")
    ev.add_argument("--quiet", action="store_true", help="no live display; print only the run directory")
    ev.add_argument("--init", metavar="GENOME|DIR", help="start from these genomes and their mutants (ga.init_sigma) "
                    "instead of random ones: a genome file, a folder of genome files (archive --export) or a run "
                    "directory (a quality-diversity run's elites, else its best.json)")
    ev.add_argument("--no-analysis", action="store_true",
                    help="skip the analysis of the best genome at the end (slopes, slip, stability, pushes)")

    def add_subject(p: argparse.ArgumentParser, duration: bool = True) -> None:
        p.add_argument("genome", nargs="?", metavar="GENOME", help="a genome file or a run directory (its "
                       "best.json); a run's config.toml is the base the config options apply to")
        p.add_argument("--genome", dest="genome_option", metavar="GENOME", help=argparse.SUPPRESS)  # an alias
        p.add_argument("--network", choices=("original-best", "paper-table"), help="a built-in network")
        _add_config_options(p, duration)

    sim = sub.add_parser("simulate", help="simulate one network and print its gait statistics",
                         description="Simulate one network (a named one, a genome file or a run directory).")
    add_subject(sim)
    sim.add_argument("--save", metavar="FILE.csv|FILE.npz", help="save the trajectory")
    sim.add_argument("--record-every", type=int, default=10, metavar="STEPS",
                     help="record every this many steps (default 10)")

    plot = sub.add_parser("plot", help="the paper's evolution figure of one or more runs (PNG and PDF)",
                          description="(a) best and mean fitness, (b) percentage fallen, per generation; "
                                      "several runs: a line each and their mean and spread.")
    plot.add_argument("run_dirs", nargs="+", metavar="RUN_DIR")
    plot.add_argument("--out", metavar="STEM", help="output path without extension (default RUN_DIR/evolution)")

    gait = sub.add_parser("gait", help="the best-gait figure (stick figures) and the time series figure")
    add_subject(gait)
    gait.add_argument("--interval", type=float, default=0.055, help="seconds between stick figures (0.055)")
    gait.add_argument("--out", metavar="STEM", default="gait", help="output path without extension (gait)")

    net = sub.add_parser("network", help="the network figure: the neurons as the body, and the matrix W")
    add_subject(net)
    net.add_argument("--out", metavar="STEM", default="network", help="output path without extension")

    anim = sub.add_parser("animate", help="a real-time animation: .gif, .mp4 (ffmpeg) or a self-contained .html")
    add_subject(anim)
    anim.add_argument("--out", metavar="FILE", default="walk.gif", help="walk.gif | walk.mp4 | walk.html")

    rep = sub.add_parser("report", help="an HTML page and a Markdown twin for a run directory")
    rep.add_argument("run_dir", metavar="RUN_DIR")

    slp = sub.add_parser("slopes", help="distance and falls against the ground slope (table and figure)")
    add_subject(slp)
    slp.add_argument("--from", dest="slope_from", type=float, default=-5.0, help="first slope (deg, -5)")
    slp.add_argument("--to", dest="slope_to", type=float, default=5.0, help="last slope (deg, 5)")
    slp.add_argument("--step", dest="slope_step", type=float, default=1.0, help="slope step (deg, 1)")
    slp.add_argument("--out", metavar="STEM", default="slopes", help="figure path without extension")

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

    an = sub.add_parser("analyze", help="measure a gait: slip, posture, clearance, periodicity, the slopes it walks",
                        description="Record one evaluation and measure it (docs/analysis.md): distance, speed, "
                                    "Froude number, steps, duty factor, stance slip, swing clearance, posture, the "
                                    "return map at right touchdown, and the slopes of -5..+5 deg it walks.")
    add_subject(an)
    an.add_argument("--no-slopes", action="store_true", help="skip the slope runs")
    an.add_argument("--no-stability", action="store_true", help="skip the Floquet multipliers")
    an.add_argument("--no-pushes", action="store_true", help="skip the push tests")
    an.add_argument("--no-roughness", action="store_true", help="skip the rough-terrain test")
    an.add_argument("--out", metavar="STEM", help="also draw the analysis figure (return map, multipliers, "
                    "robustness) as STEM.png and STEM.pdf (needs the viz extra)")
    an.add_argument("--json", action="store_true", help="print the analysis as JSON")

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

    exp = sub.add_parser("export", help="the configured walker as a model file for another engine",
                         description="Write the configured body, servos and ground as a model file.")
    exp_sub = exp.add_subparsers(dest="format", required=True, metavar="FORMAT")
    mjcf = exp_sub.add_parser("mjcf", help="MuJoCo's MJCF (XML); docs/howto/mujoco.md",
                              description="The configured walker as MJCF: planar base (slide x, slide y, hinge "
                                          "theta1), the four joints with their ranges, the masses and inertias, "
                                          "speed servos (omega_max), the ground plane at terrain.slope, friction mu.")
    mjcf.add_argument("genome", nargs="?", metavar="GENOME", help="a genome file or run directory: its "
                      "configuration, with its evolved body (genome.body)")
    _add_config_options(mjcf, duration=False)
    mjcf.add_argument("--out", metavar="FILE.xml", default="walker.xml", help="output file (walker.xml)")
    mjcf.add_argument("--timestep", type=float, default=1e-4, help="MuJoCo's time step in s (1e-4)")
    mjcf.add_argument("--force", action="store_true", help="replace --out if it exists")

    mj = sub.add_parser("mujoco", help="run a genome's CPG in closed loop with MuJoCo as the body and ground",
                        description="The CPG, warm-up, start and hold of simulate, the body and contacts simulated "
                                    "by MuJoCo (extra: mujoco); prints what simulate prints and the gait analysis.")
    add_subject(mj)
    mj.add_argument("--timestep", type=float, default=1e-4,
                    help="MuJoCo's time step in s, a whole multiple of evaluation.dt (1e-4)")
    mj.add_argument("--save", metavar="FILE.csv|FILE.npz", help="save the trajectory")
    mj.add_argument("--video", metavar="WALK.mp4", help="an offscreen video of the side camera (EGL or OSMesa, ffmpeg)")

    hw = sub.add_parser("hardware", help="run a network's CPG in real time on a servo-driven walker",
                        description="Stream joint positions to a servo board over a serial port (pyserial: "
                                    "device paths and URLs such as loop:// or socket://host:port).")
    add_subject(hw, duration=False)
    hw.add_argument("--port", help="serial port or pyserial URL (not needed with --dry-run)")
    hw.add_argument("--protocol", choices=("original", "maestro", "ssc32"), default="original",
                    help="original: the paper's Basic Stamp board; maestro: Pololu compact; ssc32: Lynxmotion")
    hw.add_argument("--calibration", metavar="FILE.toml", help="per-joint channel and pulse mapping "
                    "(default: the original's mapping on channels 0-3)")
    hw.add_argument("--rate", type=float, default=50.0, help="frames per second (50)")
    hw.add_argument("--speed-scale", type=float, default=1.0,
                    help="sim-to-real scaling of every unit output alike (the paper's linear scaling, 1.0)")
    hw.add_argument("--feedback", choices=("on", "off"), default="on",
                    help="on: feedback from the commanded pose (no sensors); off: open loop")
    hw.add_argument("--ramp", type=float, default=1.0, help="seconds to move from neutral to the start pose (1)")
    hw.add_argument("--baud", type=int, help="baud rate (default: the protocol's: 9600 original, 115200 others)")
    hw.add_argument("--duration", dest="run_for", type=float,
                    help="seconds of gait to stream (default: until Ctrl-C)")
    hw.add_argument("--dry-run", metavar="OUT.csv", help="write the exact frames with timestamps instead of sending")
    hw.add_argument("--quiet", action="store_true", help="no live status line")
    hw.add_argument("--any-body", action="store_true", help="stream a genome whose evolved body (genome.body) "
                    "differs from the configured hardware's")

    sw = sub.add_parser("sweep", help="many independent runs from a sweep file, as Ray tasks (resumable)",
                        description="Seeds x presets x grid values, each run in its own directory; finished "
                                    "runs are skipped, interrupted ones resumed (file format: docs/howto/cluster.md).")
    sw.add_argument("sweep_file", metavar="SWEEP.toml")
    sw.add_argument("--address", help="Ray cluster: auto or ray://host:port (default: start a local Ray)")
    sw.add_argument("--quiet", action="store_true", help="no progress display")

    cfg = sub.add_parser("config", help="show the resolved configuration")
    cfg_sub = cfg.add_subparsers(dest="config_command", required=True, metavar="ACTION")
    show = cfg_sub.add_parser("show", help="print the fully resolved configuration as TOML")
    show.add_argument("genome", nargs="?", metavar="RUN_DIR|GENOME", help="a run directory or genome file: its "
                      "configuration (the evolved body of genome.body as [body])")
    _add_config_options(show)
    return parser


def _terrain_overrides(spec: str) -> dict[str, Any]:
    if spec == "flat":
        return {"terrain.slope": 0.0}
    if spec.startswith("slope:"):
        try:
            return {"terrain.slope": float(spec.split(":", 1)[1])}
        except ValueError:
            raise ConfigError(f"--terrain {spec!r} is invalid: expected slope:DEGREES, e.g. slope:-3") from None
    from ..files import read_toml
    path = Path(spec)
    if not path.exists():
        raise ConfigError(f"--terrain {spec!r} is invalid: allowed: flat, slope:DEG or an existing TOML file")
    data = read_toml(path, "--terrain")
    table = data.get("terrain", data)
    if not isinstance(table, dict):
        raise ConfigError(f"--terrain file {spec!r} must hold a [terrain] table")
    return {f"terrain.{k}": v for k, v in table.items()}


def resolve_config(args: argparse.Namespace, extra: dict[str, Any] | None = None, base: Config | None = None,
                   preset: str | None = None) -> Config:
    """Preset (or `base`, a run's configuration) -> --config file -> --terrain -> dedicated flags -> --set
    (last wins). `preset`: the preset when --preset is not given (default paper)."""
    overrides: dict[str, Any] = {}
    if getattr(args, "terrain", None):
        overrides.update(_terrain_overrides(args.terrain))
    if getattr(args, "duration", None) is not None:
        overrides["evaluation.duration"] = args.duration
    if getattr(args, "dt", None) is not None:
        overrides["evaluation.dt"] = args.dt
    overrides.update(extra or {})
    overrides.update(_set_dict(args.set))
    return load_config(args.config, args.preset or preset or "paper", overrides or None, base)


def _set_dict(items: list[str]) -> dict[str, Any]:
    from ..config import parse_override
    return {f"{s}.{k}": v for s, k, v in map(parse_override, items)}


def _fmt(x: float, digits: int = 3) -> str:
    return "—" if x is None or (isinstance(x, float) and math.isnan(x)) else f"{x:.{digits}f}"


def cmd_evolve(args: argparse.Namespace) -> int:
    from ..evolution.run import check_run_dir, evolve, load_run_config, read_history
    extra: dict[str, Any] = {}
    if args.population is not None:
        extra["ga.population"] = args.population
    if args.generations is not None:
        extra["ga.generations"] = args.generations
    if args.optimizer is not None:
        extra["ga.optimizer"] = args.optimizer
    from ..evaluation.simulate import max_threads
    if args.threads is not None and not 1 <= args.threads <= max_threads():
        raise ConfigError(f"--threads {args.threads} is invalid: must be in 1..{max_threads()}")
    if args.seed is not None and args.seed < 0:
        raise ConfigError(f"--seed {args.seed} is invalid: must be a whole number >= 0")
    if args.seed is None and not args.resume:
        args.seed = 0
    out = Path(args.out) if args.out else Path("runs") / f"{args.preset or 'paper'}-seed{args.seed or 0}"
    check_run_dir(out, args.resume, args.force)
    if args.resume:
        from ..evolution.run import run_seed
        seed = run_seed(out)
        if args.seed is not None and args.seed != seed:
            raise ConfigError(f"--seed {args.seed} is invalid with --resume: the run in {out} has seed {seed}, "
                              "which it continues with (drop --seed)")
        args.seed = seed
    if args.init and args.resume:
        raise ConfigError("--init starts a new run; --resume continues one from its checkpoint: choose one")
    given = bool(args.config or args.set or extra or args.duration or args.dt or args.terrain or args.preset)
    start_gen = 0
    if args.resume:
        # the run's stored configuration; one given here must equal it (evolve checks)
        cfg = resolve_config(args, extra, base=None if args.preset else load_run_config(out)) if given else None
        total_gens = load_run_config(out).ga.generations
        start_gen = len(read_history(out)) if (out / "history.csv").exists() else 0
    else:
        cfg = resolve_config(args, extra)
        total_gens = cfg.ga.generations
    from ..evolution.run import initial_genomes
    initial = initial_genomes(args.init, cfg) if args.init else None
    from ..evaluation.evaluators import make_evaluator
    from ..evolution.budget import check_run_fits
    run_cfg = cfg or load_run_config(out)
    estimate = check_run_fits(run_cfg, args.threads or max_threads())  # before a cluster is started
    if run_cfg.incremental.generations:  # two stages, each its own evaluator
        total_gens = run_cfg.ga.generations + run_cfg.incremental.generations
        evaluator = None

        def evaluator_for(stage_cfg: Config):
            return make_evaluator(args.backend, stage_cfg, args.threads, args.address)
    else:
        evaluator = make_evaluator(args.backend, run_cfg, args.threads, args.address)
        evaluator_for = None
    # the analysis' scalar kernels compile in a second process while this one compiles the
    # population kernel and evolves (docs/performance.md, "The first run")
    from ..evaluation.precompile import BackgroundCompile
    background = None if args.no_analysis else BackgroundCompile()
    try:
        if args.quiet:
            result = evolve(cfg, args.seed, out, resume=args.resume, force=args.force, threads=args.threads,
                            evaluator=evaluator, initial=initial, evaluator_for=evaluator_for)
            if background is not None:
                background.wait()
                _analyse_best(result.best_genes, run_cfg, result.out_dir)
            print(result.out_dir)
            return 0
        return _evolve_live(cfg, run_cfg, estimate, args, out, start_gen, total_gens, evaluator, background, initial,
                            evaluator_for)
    finally:
        if background is not None:
            background.stop()
        if hasattr(evaluator, "close"):
            evaluator.close()


def _evolve_live(cfg: Config | None, run_cfg: Config, estimate, args: argparse.Namespace, out: Path,
                 start_gen: int, total_gens: int, evaluator=None, background=None, initial=None,
                 evaluator_for=None) -> int:
    from rich.console import Console
    from rich.progress import (
        BarColumn,
        MofNCompleteColumn,
        Progress,
        TextColumn,
        TimeElapsedColumn,
        TimeRemainingColumn,
    )
    from rich.table import Table

    from ..evaluation.simulate import prepare_kernels
    from ..evolution.budget import describe
    from ..evolution.run import evolve
    console = Console(stderr=True)
    console.print(f"[dim]{describe(estimate)}[/dim]")
    if args.backend == "local":
        with console.status("loading the compiled kernels (the first run on a machine compiles them: about "
                            "20 s; later runs load them in a second)"):
            prepare_kernels(run_cfg)
    state = {"gen": start_gen, "done_before": 0, "pop": 0}  # counts this session's evaluations
    columns = (TextColumn("[bold]gen {task.fields[gen]}/{task.fields[gens]}"), BarColumn(), MofNCompleteColumn(),
               TextColumn("evals  best {task.fields[best]}  mean {task.fields[mean]}  fallen {task.fields[fallen]}"),
               TimeElapsedColumn(), TextColumn("ETA"), TimeRemainingColumn())
    with Progress(*columns, console=console, transient=False) as bar:
        task = bar.add_task("evolve", total=None, gen=start_gen, gens=total_gens, best="—", mean="—", fallen="—")

        def progress(done: int, total: int) -> None:
            if bar.tasks[task].total is None:
                state["pop"] = total
                remaining = total_gens - state["gen"]
                bar.update(task, total=state["done_before"] + remaining * total)
            bar.update(task, completed=state["done_before"] + done, gen=state["gen"] + 1)

        def on_generation(row: dict[str, float]) -> None:
            state["gen"] = int(row["generation"]) + 1
            state["done_before"] += state["pop"]
            bar.update(task, completed=state["done_before"], best=_fmt(row["best_so_far"]), mean=_fmt(row["mean"]),
                       fallen=f"{row['fraction_fallen']:.0%}")

        result = evolve(cfg, args.seed, out, resume=args.resume, force=args.force, threads=args.threads,
                        evaluator=evaluator, progress=progress, on_generation=on_generation, initial=initial,
                        evaluator_for=evaluator_for)
    table = Table(title=f"cpgwalk evolve — {result.out_dir}")
    for name in ("gen", "best", "best so far", "mean", "median", "best walker", "fallen", "walkers w/o feedback",
                 "s"):
        table.add_column(name, justify="right")
    for row in result.history:
        table.add_row(str(int(row["generation"])), _fmt(row["best"]), _fmt(row["best_so_far"]), _fmt(row["mean"]),
                      _fmt(row["median"]), _fmt(row["best_walker"]), f"{row['fraction_fallen']:.0%}",
                      str(int(row["feedback_off_walkers"])), _fmt(row["wall_seconds"], 1))
    console.print(table)
    console.print(f"best fitness {result.best_fitness:.4f} m — best genome: {result.out_dir / 'best.json'}")
    if background is not None:
        with console.status("analysing the best genome (slopes, stability, pushes; --no-analysis skips it)"):
            background.wait()
            lines = _analyse_best(result.best_genes, run_cfg, result.out_dir)
        console.print(f"[bold]the best genome's gait[/bold] (objective off; also in "
                      f"{result.out_dir / 'analysis.json'})")
        for line in lines:
            console.print(line, highlight=False)
    print(result.out_dir)
    return 0


def _analyse_best(genes: np.ndarray, cfg: Config, out: Path) -> list[str]:
    """`analyze` of the best genome on the run's body and terrain without the objective, written to
    out/analysis.json; returns its summary lines."""
    from ..analysis.gait import analyze
    plain = cfg.without_objective()
    result = analyze(genes, plain, roughness=False)
    write_text(out / "analysis.json", json.dumps(result.to_dict(), indent=2, allow_nan=False) + "\n")
    return result.lines()


def cmd_simulate(args: argparse.Namespace) -> int:
    from ..evaluation.simulate import simulate
    if args.record_every < 1:
        raise ConfigError(f"--record-every {args.record_every} is invalid: must be >= 1")
    subject, cfg, label = resolve_subject(args)
    _check_save(args.save)
    started = time.perf_counter()
    r = simulate(subject, cfg, record_every=args.record_every)
    wall = time.perf_counter() - started
    print(f"network      {label}  (preset {cfg.preset}, {cfg.body.dynamics} dynamics)")
    print(f"fitness      {r.fitness:.4f} m  ({cfg.evaluation.fitness})")
    print(f"distance     {r.distance:.4f} m  (hip displacement)")
    print(f"mean speed   {r.mean_speed:.4f} m/s")
    fell = f"yes, at t = {r.t_fall:.3f} s" if r.fell else "no"
    print(f"fell         {fell}  (simulated {r.t_end:.3f} s)")
    print(f"step period  {_fmt(r.step_period)} s  (mean time between alternating touchdowns)")
    print(f"hip height   max {r.hip_y_max:.4f} m  (start {r.hip_y_start:.4f} m)")
    print(f"wall time    {wall:.2f} s")
    if args.save:
        _save_rollout(r, args.save)
        print(f"saved        {args.save}")
    return 0


def _check_save(save: str | None) -> None:
    if save and not save.endswith((".csv", ".npz")):
        raise ConfigError(f"--save {save!r} is invalid: the file must end in .csv or .npz")
    if save:
        check_output(save, "--save")


def _save_rollout(r: Any, path: str) -> None:
    from ..core.layout import CHANNELS
    from ..files import atomic_write

    def write(tmp: Path) -> None:
        with open(tmp, "wb") as fh:
            if path.endswith(".npz"):
                np.savez(fh, **r.data)
            else:
                np.savetxt(fh, np.column_stack([r.data[c] for c in CHANNELS]), delimiter=",",
                           header=",".join(CHANNELS), comments="", fmt="%.10g")
    atomic_write(Path(path), write)


def genome_path(given: str) -> Path:
    """The genome file GENOME names: the file itself, or a run directory's best.json."""
    path = Path(given)
    if path.is_dir():
        if not (path / "best.json").exists():
            raise ConfigError(f"GENOME {given!r} is a folder without best.json: give a genome file or a run directory")
        return path / "best.json"
    return path


def resolve_subject(args: argparse.Namespace, evolved_body: bool = True) -> tuple[Any, Config, str]:
    """(Network or genes, configuration, label) from GENOME / --network and the config options.

    A genome beside a run's config.toml (a run directory or its best.json) is simulated under that
    configuration, with --config, --terrain, --duration, --dt and --set applied on top of it; --preset
    starts from the preset instead. A genome file alone starts from the preset it names. A genome of
    genome.body comes with its evolved body as the configuration's [body] (evolved_body False: the
    configured one)."""
    from ..cpg import networks
    from ..cpg.genome import evolved_config, genome_preset, load_genome
    from ..evolution.run import load_run_config
    if getattr(args, "network", None) and args.genome:
        raise ConfigError("give either GENOME or --network, not both")
    if args.genome:
        path = genome_path(args.genome)
        base = None
        if not args.preset and (path.parent / "config.toml").exists():
            base = load_run_config(path.parent)
        cfg = resolve_config(args, base=base, preset=None if args.preset else genome_preset(path))
        genes = load_genome(path, cfg)
        return genes, evolved_config(genes, cfg) if evolved_body else cfg, str(path)
    name = getattr(args, "network", None) or "original-best"
    cfg = resolve_config(args)
    if cfg.genome.body:
        raise ConfigError("genome.body = true needs a genome with its body genes (GENOME), not a built-in network")
    return networks.by_name(name), cfg, name


def cmd_plot(args: argparse.Namespace) -> int:
    from ..evolution.run import read_history
    from ..viz import save_figure
    from ..viz.evolution import evolution_figure
    runs = []
    for d in args.run_dirs:
        if not (Path(d) / "history.csv").exists():
            raise ConfigError(f"{d} is not a run directory: no history.csv")
        runs.append((Path(d).name, read_history(d)))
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


def cmd_gait(args: argparse.Namespace) -> int:
    from ..evaluation.simulate import simulate
    from ..viz import save_figure
    from ..viz.gait import gait_figure, timeseries_figure
    if not args.interval > 0:
        raise ConfigError(f"--interval {args.interval} is invalid: must be > 0")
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


def cmd_report(args: argparse.Namespace) -> int:
    from ..cpg.genome import Network, decode, load_genome
    from ..evaluation.simulate import simulate
    from ..evolution.run import load_run_config, read_history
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
    from ..analysis.gait import analyze
    analysis = analyze(genes, cfg, rollout=rollout)
    html_path, md_path = build_report(run_dir, cfg, read_history(run_dir), genes, rollout, net, analysis)
    print(html_path)
    print(md_path)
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


def cmd_analyze(args: argparse.Namespace) -> int:
    from ..analysis.gait import analyze
    subject, cfg, label = resolve_subject(args)
    result = analyze(subject, cfg, slopes=None if args.no_slopes else tuple(range(-5, 6)),
                     stability=not args.no_stability, pushes=not args.no_pushes,
                     roughness=not args.no_roughness)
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


def cmd_export(args: argparse.Namespace) -> int:
    from ..mujoco.mjcf import to_mjcf
    _check_timestep(args.timestep)
    # a genome or run directory: its configuration, with the evolved body of genome.body
    out = check_output(args.out, "--out", overwrite=args.force)
    cfg = resolve_subject(args)[1] if args.genome else resolve_config(args)
    text = to_mjcf(cfg, timestep=args.timestep)
    write_text(out, text)
    print(args.out)
    return 0


def _check_timestep(timestep: float) -> None:
    if not (math.isfinite(timestep) and timestep > 0):
        raise ConfigError(f"--timestep {timestep!r} is invalid: must be a finite time > 0 s")


def cmd_mujoco(args: argparse.Namespace) -> int:
    from ..analysis.gait import measure
    from ..evaluation.judge import fine_config
    from ..evaluation.simulate import simulate
    from ..mujoco.replay import run
    _check_timestep(args.timestep)
    subject, cfg, label = resolve_subject(args)
    cfg = fine_config(cfg)  # the CPG (and cpgwalk's own model beside it) at the fine step, where gaits are judged
    _check_save(args.save)
    if args.video and not args.video.endswith(".mp4"):
        raise ConfigError(f"--video {args.video!r} is invalid: the file must end in .mp4")
    if args.video and not Path(args.video).resolve().parent.is_dir():
        raise ConfigError(f"--video {args.video!r} is invalid: its folder does not exist")
    started = time.perf_counter()
    if args.video:
        from ..mujoco.video import run_with_video
        r, frames = run_with_video(subject, cfg, args.video, timestep=args.timestep)
    else:
        r = run(subject, cfg, timestep=args.timestep, record_every=max(1, round(1e-3 / args.timestep)))
    wall = time.perf_counter() - started
    own = simulate(subject, cfg)
    print(f"network      {label}  (preset {cfg.preset}; body and ground by MuJoCo, timestep {args.timestep:g} s; "
          f"the CPG at {cfg.evaluation.dt:g} s)")
    print(f"fitness      {r.fitness:.4f} m  ({cfg.evaluation.fitness}; cpgwalk's own model: {own.fitness:.4f} m)")
    print(f"distance     {r.distance:.4f} m  (hip displacement)")
    print(f"mean speed   {r.mean_speed:.4f} m/s")
    fell = f"yes, at t = {r.t_fall:.3f} s" if r.fell else "no"
    own_fell = f"yes, at t = {own.t_fall:.3f} s" if own.fell else "no"
    print(f"fell         {fell}  (simulated {r.t_end:.3f} s; cpgwalk's own model: {own_fell})")
    print(f"step period  {_fmt(r.step_period)} s  (mean time between alternating touchdowns)")
    print(f"hip height   max {r.hip_y_max:.4f} m  (start {r.hip_y_start:.4f} m)")
    print(f"wall time    {wall:.2f} s")
    for line in measure(r.data, cfg, r.fell, r.t_end).lines():
        print(line)
    if args.video:
        print(f"video        {args.video}  ({frames} frames)")
    if args.save:
        _save_rollout(r, args.save)
        print(f"saved        {args.save}")
    return 0


def cmd_archive(args: argparse.Namespace) -> int:
    from ..analysis.archive import MEASURED, archive_rows, measure_elites, parse_where, run_archive, select
    from ..core.step import DESCRIPTORS
    from ..evolution.run import load_run_config
    run_dir = Path(args.run_dir)
    archive = run_archive(run_dir)
    cfg = load_run_config(run_dir)
    if args.top is not None and args.top < 1:
        raise ConfigError(f"--top {args.top} is invalid: must be >= 1")
    plain = ("elite", "cell", "fitness", *DESCRIPTORS)
    fields = (*plain, *MEASURED, "slopes")
    conditions = parse_where(args.where, fields) if args.where else []
    if args.sort not in fields:
        raise ConfigError(f"--sort {args.sort!r} is invalid: allowed: {', '.join(fields)}")
    needs = {name for name, _, _ in conditions} | {args.sort}
    measure = args.measure or args.analyze or bool(needs & set(MEASURED))
    if "slopes" in needs and not args.analyze:
        raise ConfigError("--where/--sort on slopes needs --analyze")
    if args.export:
        _check_export_dir(Path(args.export))
    rows = archive_rows(archive)
    rows = select(rows, [c for c in conditions if c[0] in plain])  # the cheap conditions first
    if measure:
        rows = measure_elites(rows, archive["genes"], cfg, slopes=False)
        rows = select(rows, [c for c in conditions if c[0] in MEASURED])
    if args.analyze:
        from ..analysis.archive import slopes_walked
        for row in rows:
            row["slopes"] = slopes_walked(archive["genes"][row["elite"]], cfg)
        rows = select(rows, [c for c in conditions if c[0] == "slopes"])
    rows.sort(key=lambda r: (-r[args.sort] if r[args.sort] == r[args.sort] else math.inf, r["elite"]))
    if args.top:
        rows = rows[:args.top]
    if args.figure:
        from ..viz import save_figure
        from ..viz.archive import archive_figure
        slopes = None
        if args.analyze and not conditions and not args.top:
            by_elite = {r["elite"]: r["slopes"] for r in rows}
            slopes = [by_elite.get(i, math.nan) for i in range(len(archive["fitness"]))]
        for path in save_figure(archive_figure(archive, slopes), args.figure):
            print(path, file=sys.stderr)
    if args.export:
        _export_elites(Path(args.export), rows, archive, cfg, run_dir)
    if args.json:
        print(json.dumps(rows, indent=1, allow_nan=True).replace("NaN", "null"))
        return 0
    shown = [c for c in fields if rows and c in rows[0]]
    from ..evaluation.judge import fine_config
    step = f"; measured at dt = {fine_config(cfg).evaluation.dt:g} s" if measure else ""
    print(f"{len(rows)} of {len(archive['fitness'])} elites  ({run_dir}; axes {', '.join(map(str, archive['names']))}"
          f"{step})")
    print("  ".join(f"{c:>10}" for c in shown))
    for row in rows:
        print("  ".join(f"{_cell(row[c]):>10}" for c in shown))
    return 0


def _cell(v: Any) -> str:
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, int):
        return str(v)
    return _fmt(v, 4)


def _check_export_dir(out: Path) -> None:
    if out.exists() and (not out.is_dir() or any(out.iterdir())):
        what = "a file" if not out.is_dir() else (
            "a run directory" if (out / "run.json").exists() or (out / "history.csv").exists() else "not empty")
        raise ConfigError(f"--export {str(out)!r} is invalid: it is {what}; give a new or empty folder")


def _export_elites(out: Path, rows: list[dict[str, Any]], archive: dict[str, np.ndarray], cfg: Config,
                   run_dir: Path) -> None:
    """The elites' genome files and the run's config.toml in a new folder `out`, all or nothing."""
    from ..cpg.genome import save_genome
    from ..files import atomic_folder

    def fill(folder: Path) -> None:
        (folder / "config.toml").write_text(config_to_toml(cfg))
        for row in rows:
            extra = {"fitness": row["fitness"], "cell": row["cell"], "run": str(run_dir),
                     "descriptors": {k: row[k] if row[k] == row[k] else None for k in map(str, archive["gait_names"])}}
            save_genome(folder / f"elite-{row['cell']}.json", archive["genes"][row["elite"]], cfg, extra)
    atomic_folder(out, fill)
    print(f"exported {len(rows)} elites to {out}", file=sys.stderr)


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
    rows = slope_sweep(subject, cfg, slopes)
    print(slopes_table(rows))
    for path in save_figure(slopes_figure(rows), args.out):
        print(path)
    return 0


def cmd_hardware(args: argparse.Namespace) -> int:
    from ..cpg.genome import Network, decode
    from ..hardware.calibration import load_calibration, original_calibration
    from ..hardware.host import HostCpg
    from ..hardware.protocols import PROTOCOLS
    from ..hardware.stream import DryRunSink, SerialSink, stream
    if not args.rate > 0 or args.rate > 1000:
        raise ConfigError(f"--rate {args.rate} is invalid: must be in (0, 1000] Hz")
    if not args.speed_scale > 0:
        raise ConfigError(f"--speed-scale {args.speed_scale} is invalid: must be > 0")
    if args.run_for is not None and not args.run_for > 0:
        raise ConfigError(f"--duration {args.run_for} is invalid: must be > 0 seconds")
    if args.ramp < 0:
        raise ConfigError(f"--ramp {args.ramp} is invalid: must be >= 0 seconds")
    if not args.dry_run and not args.port:
        raise ConfigError("--port is required (or --dry-run OUT.csv)")
    if args.dry_run:
        check_output(args.dry_run, "--dry-run")
    subject, cfg, label = resolve_subject(args, evolved_body=False)
    if cfg.genome.body and not isinstance(subject, Network):
        from ..cpg.genome import decoded_body
        body = decoded_body(subject, cfg)
        differs = [f"{k} = {v:.4g} (hardware {getattr(cfg.body, k):.4g})" for k, v in body.items()
                   if not math.isclose(v, getattr(cfg.body, k), rel_tol=1e-3, abs_tol=1e-9)]
        if differs and not args.any_body:
            raise ConfigError(f"the genome's evolved body differs from the configured hardware's: {differs[0]}"
                              f"{f' and {len(differs) - 1} more' if len(differs) > 1 else ''}; its gait needs "
                              "that body (pass --any-body to stream it anyway)")
    params = subject.to_params() if isinstance(subject, Network) else decode(subject, cfg)[0]
    calibration = load_calibration(args.calibration) if args.calibration else original_calibration()
    protocol = PROTOCOLS[args.protocol]
    host = HostCpg(params, cfg, args.speed_scale, args.feedback == "on")
    if host.unsensed:
        print(f"cpgwalk: note: the host cannot run {'; '.join(host.unsensed)} (they are left out)", file=sys.stderr)
    sink = DryRunSink(args.dry_run) if args.dry_run else SerialSink(args.port, args.baud or protocol.baudrate)

    def status(stats, elapsed: float) -> None:
        if not args.quiet:
            print(f"\r{elapsed:8.2f} s  frames {stats.frames}  late {stats.late}  "
                  f"worst {1000 * stats.worst_lateness:.2f} ms", end="", file=sys.stderr, flush=True)

    try:
        stats = stream(host, calibration, protocol, sink, args.rate, args.run_for, args.ramp, status)
    finally:
        sink.close()
    if not args.quiet:
        print(file=sys.stderr)
    s = stats.summary(args.rate)
    line = (f"{label}: {s['frames']} frames ({stats.gait_frames} of gait) to {sink.name} via {protocol.name}; "
            f"late {s['late']}, worst lateness {s['worst_lateness_ms']:.2f} ms")
    if "mean_rate" in s:
        line += (f"; mean rate {s['mean_rate']:.2f} Hz, jitter p50/p95/p99/max {s['jitter_p50_ms']:.2f}/"
                 f"{s['jitter_p95_ms']:.2f}/{s['jitter_p99_ms']:.2f}/{s['jitter_max_ms']:.2f} ms")
    print(line)
    if stats.error:
        neutral = "sent" if stats.neutral_ok else "attempted, failed"
        raise CpgwalkError(f"{stats.error} (neutral pose: {neutral})")
    return 0


def cmd_sweep(args: argparse.Namespace) -> int:
    from ..evolution.sweep import load_sweep, sweep
    runs, _ = load_sweep(args.sweep_file)  # every configuration checked before anything starts
    if args.quiet:
        summary = sweep(args.sweep_file, args.address)
    else:
        from rich.console import Console
        from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn
        columns = (TextColumn("[bold]sweep"), BarColumn(), MofNCompleteColumn(), TextColumn("runs {task.description}"),
                   TimeElapsedColumn())
        with Progress(*columns, console=Console(stderr=True)) as bar:
            task = bar.add_task("", total=len(runs))

            def update(done: int, total: int, latest: str | None) -> None:
                bar.update(task, completed=done, description=f"(last: {latest})" if latest else "")
            summary = sweep(args.sweep_file, args.address, update)
    print(f"{summary['runs']} runs: {summary['ran']} ran, {summary['skipped']} skipped (already finished)")
    for name, fitness in sorted(summary["best"].items()):
        print(f"  {name}: best {fitness:.4f} m")
    return 0


def cmd_config(args: argparse.Namespace) -> int:
    if getattr(args, "genome", None):  # a run directory or genome file: its configuration and evolved body
        cfg = resolve_subject(args)[1]
    else:
        cfg = resolve_config(args)
    sys.stdout.write(config_to_toml(cfg))
    return 0


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if getattr(args, "genome_option", None):  # --genome GENOME, the older form of the positional GENOME
        if args.genome:
            parser.error("give GENOME once: positional or --genome")
        args.genome = args.genome_option
    try:
        if args.command == "evolve":
            return cmd_evolve(args)
        commands = {"simulate": cmd_simulate, "plot": cmd_plot, "gait": cmd_gait, "network": cmd_network,
                    "animate": cmd_animate, "report": cmd_report, "slopes": cmd_slopes, "analyze": cmd_analyze,
                    "reproduce": cmd_reproduce, "export": cmd_export, "mujoco": cmd_mujoco,
                    "hardware": cmd_hardware, "archive": cmd_archive,
                    "sweep": cmd_sweep,
                    "config": cmd_config}
        return commands[args.command](args)
    except CpgwalkError as exc:
        print(f"cpgwalk: error: {exc}", file=sys.stderr)
        return 2
    except BrokenPipeError:  # the output's reader has gone (e.g. `| head`): nothing left to say
        sys.stdout = open(os.devnull, "w")  # noqa: SIM115 -- so that the exit flush does not fail again
        return 0
    except KeyboardInterrupt:
        print("cpgwalk: interrupted — the last finished generation is saved; continue with --resume",
              file=sys.stderr)
        return 130
    except OSError as exc:
        print(f"cpgwalk: error: {exc.strerror or exc}: {exc.filename or ''}".rstrip(": "), file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())

"""`cpgwalk evolve` (one run, with a live display and the best genome's analysis) and `cpgwalk sweep`."""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

import numpy as np

from ..config import Config
from ..errors import ConfigError, RunDirError
from ..files import write_text
from ..spec.optimizers import OPTIMIZERS
from .common import (
    add_config_options,
    fmt,
    resolve_config,
)


def register(sub: argparse._SubParsersAction) -> None:
    """Add this module's commands, each with its handler."""
    ev = sub.add_parser("evolve", help="run an optimizer of the registry (the paper's GA experiment by default)",
                        description="Evolve CPG networks with the GA of docs/model.md §8, CMA-ES, MAP-Elites, CMA-ME "
                                    "or any optimizer of the registry, on all local cores, a Ray cluster or a GPU. "
                                    "Fitness is maximised.")
    add_config_options(ev)
    ev.add_argument("--seed", type=int, help="random seed (default 0); a seed reproduces a run exactly (--resume: "
                    "the run's own)")
    ev.add_argument("--population", type=int, help="individuals per generation (ga.population, default 200)")
    ev.add_argument("--generations", type=int, help="generations (ga.generations, default 30)")
    ev.add_argument("--optimizer", choices=tuple(OPTIMIZERS),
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
    ev.set_defaults(handler=cmd_evolve)

    sw = sub.add_parser("sweep", help="many independent runs from a sweep file, as Ray tasks (resumable)",
                        description="Seeds x presets x grid values, each run in its own directory; finished "
                                    "runs are skipped, interrupted ones resumed (file format: docs/howto/cluster.md).")
    sw.add_argument("sweep_file", metavar="SWEEP.toml")
    sw.add_argument("--address", help="Ray cluster: auto or ray://host:port (default: start a local Ray)")
    sw.add_argument("--quiet", action="store_true", help="no progress display")
    sw.set_defaults(handler=cmd_sweep)


def cmd_evolve(args: argparse.Namespace) -> int:
    from ..evolution.run import evolve
    from ..evolution.rundir import check_run_dir, load_run_config, read_history, run_dir_path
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
    if args.seed is not None:
        from ..evolution.rundir import check_seed
        try:
            check_seed(args.seed)
        except ConfigError as exc:
            raise ConfigError(str(exc).replace("seed = ", "--seed ", 1)) from None
    if args.seed is None and not args.resume:
        args.seed = 0
    default = Path("runs") / f"{args.preset or 'paper'}-seed{args.seed or 0}"
    out = run_dir_path(args.out) if args.out is not None else default
    check_run_dir(out, args.resume, args.force)
    if args.resume:
        from ..evolution.rundir import run_seed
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
        try:  # for the progress display; a damaged history.csv is written again from the checkpoint
            start_gen = len(read_history(out)) if (out / "history.csv").exists() else 0
        except RunDirError:
            start_gen = 0
    else:
        cfg = resolve_config(args, extra)
        total_gens = cfg.ga.generations
    from ..evolution.rundir import initial_genomes
    initial = initial_genomes(args.init, cfg) if args.init else None
    from ..config import check_battery, check_stages
    from ..evaluation.evaluators import make_evaluator
    from ..evolution.budget import check_run_fits
    run_cfg = cfg or load_run_config(out)
    check_battery(run_cfg)  # before the display, a cluster or a compile is started
    check_stages(run_cfg)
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
        if evaluator is not None:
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
            bar.update(task, completed=state["done_before"], best=fmt(row["best_so_far"]), mean=fmt(row["mean"]),
                       fallen=f"{row['fraction_fallen']:.0%}")

        result = evolve(cfg, args.seed, out, resume=args.resume, force=args.force, threads=args.threads,
                        evaluator=evaluator, progress=progress, on_generation=on_generation, initial=initial,
                        evaluator_for=evaluator_for)
    table = Table(title=f"cpgwalk evolve — {result.out_dir}")
    for name in ("gen", "best", "best so far", "mean", "median", "best walker", "fallen", "walkers w/o feedback",
                 "s"):
        table.add_column(name, justify="right")
    for row in result.history:
        table.add_row(str(int(row["generation"])), fmt(row["best"]), fmt(row["best_so_far"]), fmt(row["mean"]),
                      fmt(row["median"]), fmt(row["best_walker"]), f"{row['fraction_fallen']:.0%}",
                      str(int(row["feedback_off_walkers"])), fmt(row["wall_seconds"], 1))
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
    from ..analysis.analyze import analyze
    plain = cfg.without_objective()
    result = analyze(genes, plain, roughness=False)
    write_text(out / "analysis.json", json.dumps(result.to_dict(), indent=2, allow_nan=False) + "\n")
    return result.lines()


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

"""`cpgwalk reproduce`: every result of the paper regenerated in one run, beside the paper's value.

The numbers are computed in the run; only the paper's own values (`PAPER`, each with the place
in the paper it comes from) are constants. The report is one self-contained page
(`index.html`, images embedded) and its Markdown twin (`report.md`, images beside it).
"""

from __future__ import annotations

import base64
import html
import math
import statistics
import tempfile
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from .analysis.stats import gait_statistics, run_statistics, slope_sweep
from .config import Config, load_config
from .cpg import networks
from .cpg.genome import Network, decode
from .errors import ConfigError
from .evaluation.judge import fine_config
from .evaluation.simulate import record_interval, simulate
from .evolution.run import evolve
from .hardware.calibration import original_calibration
from .hardware.host import joint_trajectory
from .hardware.protocols import PROTOCOLS

# The paper's values, as its text states them (section "Results and Discussion", Tables 1-2).
PAPER: dict[str, tuple[Any, str]] = {
    "distance": (1.3744, "137.44 cm in 10 s (Fig. 6 text)"),
    "speed": (0.13, "approximately 0.13 m/s"),
    "step_period": (0.83, "each step approximately 0.83 s"),
    "human_speed": (1.09, "1.09 m/s after scaling by 168/20"),
    "slopes": (5.0, "tested on slopes up to 5 deg with success"),
    "first_walker_generation": ((5, 6), "a stable gait after five or six generations"),
    "plateau_generation": (10, "a plateau after approximately 10 generations"),
    "final_fraction_fallen": (0.20, "the fraction of unstable gaits stabilises around 20 %"),
    "feedback_off_walkers": (4.73, "on average 4.73 of 200 per generation"),
    "connections": (6, "the best network uses six connections of the possible sixteen"),
    "population": (200, "Table 1"),
}

# Why cpgwalk's value may differ, one line each (docs/reproduce.md says more).
REASONS = {
    "distance": "the stored network's parameters are rounded to 3 digits and the gait is chaotic: the last "
                "digits move the end point by centimetres (a port of the published code gives 1.366 m)",
    "speed": "follows the distance; the paper rounds",
    "step_period": "the paper reads it off its Fig. 6 ('approximately'); cpgwalk averages alternating "
                   "swing touchdowns over 10 s",
    "human_speed": "follows the speed",
    "slopes": "the paper tested 'slightly inclined' ground without listing each slope; the stored network "
              "falls at +5 deg",
    "evolution": "the paper reports one 'typical' run, cpgwalk the mean (range) over seeds; the original's "
                 "mutation without its bug (mutated genes set to 0)",
    "paper_preset": "the physical model (multibody dynamics, friction) is not what produced the paper's numbers",
}


@dataclass
class Budget:
    """Seeds and size of the evolution experiment."""

    seeds: int
    population: int
    generations: int
    duration: float


DEFAULT = Budget(seeds=3, population=200, generations=30, duration=10.0)
# --quick: chosen from a survey of three small budgets with seed 0 (60 x 8, 80 x 8, 100 x 6) as the one in
# which both presets evolve a walker beyond 0.5 m, so that every statistic of the report exists
QUICK = Budget(seeds=1, population=60, generations=8, duration=10.0)


@dataclass
class Reproduction:
    """Everything the report shows; numbers computed in the run."""

    budget: Budget
    stored: dict[str, Any] = field(default_factory=dict)            # the stored network, preset original
    stored_slopes: list[dict[str, Any]] = field(default_factory=list)
    table2: list[tuple[str, str, str]] = field(default_factory=list)  # parameter, paper, stored network
    evolution: dict[str, dict[str, Any]] = field(default_factory=dict)  # preset -> statistics across seeds
    histories: dict[str, list[tuple[str, list[dict[str, float]]]]] = field(default_factory=dict)
    best_rollouts: dict[str, tuple[str, Any]] = field(default_factory=dict)  # preset -> (label, best evolved gait)
    frames: list[dict[str, Any]] = field(default_factory=list)       # the first hardware frames
    wall_seconds: float = 0.0


def _gait(net_or_genes, cfg: Config) -> dict[str, Any]:
    """The gait's statistics, measured at the fine step (evaluation.fine_dt)."""
    cfg = fine_config(cfg)
    r = simulate(net_or_genes, cfg, record_every=record_interval(cfg, 1e-4))
    return {**gait_statistics(r), "rollout": r}


def _slopes_walked(subject, cfg: Config) -> tuple[list[dict[str, Any]], int]:
    rows = slope_sweep(subject, fine_config(cfg), [float(s) for s in range(-5, 6)])
    return rows, sum(row["walked"] for row in rows)


def _connections(net: Network) -> int:
    """Connections in use of the 16 (each evolved weight is used twice, by symmetry)."""
    return 2 * sum(w != 0 for w in net.weights)


def table2_rows(net: Network, cfg: Config) -> list[tuple[str, str, str]]:
    """The paper's Table 2 beside a network in the same layout."""
    paper = networks.paper_table()
    r = cfg.cpg.knee_tau_ratio

    def weights(n: Network) -> str:
        return ", ".join(f"{w:.3f}" if w != 0 else "0" for w in n.weights)
    return [
        ("τ", f"{paper.tau:.3f} (hips), {paper.tau * r:.3f} (knees)",
         f"{net.tau:.3f} (hips), {net.tau * r:.3f} (knees)"),
        ("τ'", f"{paper.tau_prime:.3f} (hips), {paper.tau_prime * r:.3f} (knees)",
         f"{net.tau_prime:.3f} (hips), {net.tau_prime * r:.3f} (knees)"),
        ("w", f"{paper.w:.3f}", f"{net.w:.3f}"),
        ("β", f"{paper.beta:.3f}", f"{net.beta:.3f}"),
        ("u0", f"{paper.u0:.3f}", f"{net.u0:.3f}"),
        ("w1, …, w8", weights(paper), weights(net)),
        ("a1, a2", f"{paper.a1:.3f}, {paper.a2:.3f}", f"{net.a1:.3f}, {net.a2:.3f}"),
        ("connections used (of 16)", str(PAPER["connections"][0]), str(_connections(net))),
    ]


def hardware_frames(net: Network, cfg: Config, seconds: float = 1.0, rate: float = 50.0) -> list[dict[str, Any]]:
    """The first frames of the Basic Stamp stream (`cpgwalk hardware --protocol original`)."""
    angles = joint_trajectory(net.to_params(), cfg, seconds, rate)
    cal, proto = original_calibration(), PROTOCOLS["original"]
    channels = [j.channel for j in cal.joints]
    out = []
    for k, a in enumerate(angles):
        frame = proto.encode(cal.pulses(a), channels, int(round(1000 / rate)))
        out.append({"t": k / rate, "angles": [float(x) for x in a], "bytes": frame.hex(" ")})
    return out


def run(budget: Budget = DEFAULT, progress: Callable[[str, float], None] | None = None) -> Reproduction:
    """Compute every result. progress(stage, fraction done) is called along the way."""
    started = time.perf_counter()
    note = progress or (lambda stage, fraction: None)
    rep = Reproduction(budget)
    original = load_config(preset="original")
    net = networks.original_best()
    note("the stored network's gait (preset original)", 0.0)
    gait = _gait(net, original)
    rep.stored = {k: v for k, v in gait.items() if k != "rollout"}
    rep.stored["rollout"] = gait["rollout"]
    note("the slope test", 0.05)
    rep.stored_slopes, rep.stored["slopes_walked"] = _slopes_walked(net, original)
    walked = [row["slope"] for row in rep.stored_slopes if row["walked"]]
    rep.stored["slope_range"] = (min(walked), max(walked)) if walked else None
    rep.table2 = table2_rows(net, original)
    rep.frames = hardware_frames(net, original)
    runs = [(preset, seed) for preset in ("original", "paper") for seed in range(budget.seeds)]
    per_preset: dict[str, list[dict[str, Any]]] = {"original": [], "paper": []}
    with tempfile.TemporaryDirectory() as tmp:
        for i, (preset, seed) in enumerate(runs):
            note(f"evolution, preset {preset}, seed {seed}", 0.1 + 0.85 * i / len(runs))
            cfg = load_config(preset=preset, overrides={"ga.population": budget.population,
                                                        "ga.generations": budget.generations,
                                                        "evaluation.duration": budget.duration})
            result = evolve(cfg, seed=seed, out_dir=Path(tmp) / f"{preset}-{seed}")
            stats = run_statistics(result.history)
            best = _gait(result.best_genes, cfg)
            _, stats["slopes_walked"] = _slopes_walked(result.best_genes, cfg)
            stats.update({f"best_{k}": v for k, v in best.items() if k != "rollout"})
            stats["best_connections"] = _connections(Network.from_params(decode(result.best_genes, cfg)[0]))
            per_preset[preset].append(stats)
            rep.histories.setdefault(preset, []).append((f"seed {seed}", result.history))
            previous = rep.best_rollouts.get(preset)
            if previous is None or best["fitness"] > previous[1].fitness:
                rep.best_rollouts[preset] = (f"seed {seed}", best["rollout"])
    for preset, rows in per_preset.items():
        rep.evolution[preset] = summarise(rows)
    rep.wall_seconds = time.perf_counter() - started
    note("done", 1.0)
    return rep


def summarise(rows: list[dict[str, Any]]) -> dict[str, Any]:
    """Mean and range over seeds of each statistic (None values left out; counts of None kept)."""
    out: dict[str, Any] = {"seeds": len(rows)}
    keys = ("first_walker_generation", "first_walker_beyond_0.5m_generation", "plateau_generation",
            "final_fraction_fallen", "mean_feedback_off_walkers", "best_fitness", "best_distance", "best_speed",
            "best_step_period", "best_human_speed", "slopes_walked", "best_connections")
    for key in keys:
        values = [r[key] for r in rows if r.get(key) is not None and not (isinstance(r[key], float)
                                                                           and math.isnan(r[key]))]
        out[key] = {"mean": statistics.fmean(values) if values else None,
                    "min": min(values) if values else None, "max": max(values) if values else None,
                    "missing": len(rows) - len(values)}
    out["best_fell"] = sum(bool(r["best_fell"]) for r in rows)
    return out


def _num(v: Any, digits: int = 3) -> str:
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "—"
    if isinstance(v, tuple):
        return "–".join(_num(x, digits) for x in v)
    if isinstance(v, float):
        return f"{v:.{digits}f}"
    return str(v)


def _spread(s: dict[str, Any], digits: int = 2) -> str:
    if s["mean"] is None:
        return f"none in {s['missing']} runs" if s["missing"] else "—"
    text = f"{s['mean']:.{digits}f} ({_num(s['min'], digits)}–{_num(s['max'], digits)})"
    return text + (f"; none in {s['missing']}" if s["missing"] else "")


def comparison_rows(rep: Reproduction) -> list[tuple[str, str, str, str, str, str]]:
    """(quantity, preset, paper, cpgwalk, difference, reason) for the 'paper vs cpgwalk' table."""
    st = rep.stored
    rows = []
    for key, label in (("distance", "best gait: distance in 10 s (m)"), ("speed", "best gait: speed (m/s)"),
                       ("step_period", "best gait: step period (s)"),
                       ("human_speed", "best gait: speed at human size (m/s)")):
        ours = st["fitness"] if key == "distance" else st[key]
        paper = PAPER[key][0]
        rows.append((label, "original, stored network", _num(paper), _num(ours),
                     f"{ours - paper:+.3f}" if math.isfinite(ours) else "—", REASONS[key]))
    slope_range = st["slope_range"]
    rows.append(("slopes walked (deg)", "original, stored network", "±5",
                 f"{_num(slope_range[0], 0)} … {_num(slope_range[1], 0)}" if slope_range else "none",
                 f"{st['slopes_walked']} of 11", REASONS["slopes"]))
    for preset in ("original", "paper"):
        ev = rep.evolution[preset]
        why = REASONS["evolution"] if preset == "original" else REASONS["paper_preset"]
        rows += [
            ("first individual without a fall (generation)", preset, "5–6",
             _spread(ev["first_walker_generation"], 1), "", why),
            ("first stable gait: no fall and beyond 0.5 m (generation)", preset, "5–6",
             _spread(ev["first_walker_beyond_0.5m_generation"], 1), "", why),
            ("best fitness plateaus (generation)", preset, "≈ 10", _spread(ev["plateau_generation"], 1), "", why),
            ("final fraction fallen", preset, "≈ 0.20", _spread(ev["final_fraction_fallen"]), "", why),
            ("walkers with both feedback paths off, per generation", preset, "4.73",
             _spread(ev["mean_feedback_off_walkers"]), "", why),
            ("evolved best: fitness in 10 s (m; original: rearmost point, paper: hip)", preset, "1.374",
             _spread(ev["best_fitness"]), f"fell in {ev['best_fell']} of {ev['seeds']}", why),
            ("evolved best: speed at human size (m/s)", preset, "1.09", _spread(ev["best_human_speed"]), "", why),
            ("evolved best: slopes of −5…+5° walked", preset, "±5°", _spread(ev["slopes_walked"], 1), "", why),
        ]
    return rows


def _figures(rep: Reproduction, out: Path) -> dict[str, Path]:
    from .viz import save_figure
    from .viz.evolution import evolution_figure
    from .viz.gait import gait_figure
    from .viz.network import network_figure
    from .viz.slopes import slopes_figure
    images = {}
    for preset, runs in rep.histories.items():
        images[f"evolution-{preset}"] = save_figure(evolution_figure(runs), out / f"evolution-{preset}")[0]
    fig, _ = gait_figure(rep.stored["rollout"], load_config(preset="original"))
    images["gait"] = save_figure(fig, out / "gait")[0]
    fig, _ = network_figure(networks.original_best(), load_config(preset="original"))
    images["network"] = save_figure(fig, out / "network")[0]
    images["slopes"] = save_figure(slopes_figure(rep.stored_slopes), out / "slopes")[0]
    for preset, (_label, rollout) in rep.best_rollouts.items():
        fig, _ = gait_figure(rollout, load_config(preset=preset))
        images[f"gait-{preset}"] = save_figure(fig, out / f"gait-{preset}")[0]
    return images


def write_report(rep: Reproduction, out_dir: str | Path) -> tuple[Path, Path]:
    """DIR/index.html (self-contained) and DIR/report.md with its figures."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    images = _figures(rep, out)
    comparison = comparison_rows(rep)
    b = rep.budget
    intro = (f"Regenerated by `cpgwalk reproduce` in {rep.wall_seconds:.0f} s: the evolution experiment on "
             f"{b.seeds} seed{'s' if b.seeds > 1 else ''} of each preset, population {b.population}, "
             f"{b.generations} generations, {b.duration:g} s evaluations at the step of each preset; every gait "
             f"below is measured at the fine step, Δt = {load_config().evaluation.fine_dt:g} s (evaluation.fine_dt). "
             "Every cpgwalk number below was "
             "computed in this run; the paper column is the paper's text.")
    frames = rep.frames[:11]
    md = ["# The paper, reproduced", "", intro, "", "## Paper vs cpgwalk", "",
          "| quantity | preset | paper | cpgwalk | difference | why they may differ |", "|---|---|---|---|---|---|"]
    md += ["| " + " | ".join(row) + " |" for row in comparison]
    md += ["", "## The evolution experiment (the paper's Fig. 5)", ""]
    for preset in rep.histories:
        md += [f"![evolution, preset {preset}]({images[f'evolution-{preset}'].name})", ""]
    md += ["## The best gait (Fig. 6): the stored network, preset `original`", "",
           f"![best gait]({images['gait'].name})", ""]
    for preset, (label, _) in rep.best_rollouts.items():
        name = images[f"gait-{preset}"].name
        md += [f"The best evolved gait, preset `{preset}` ({label}):", "", f"![evolved gait]({name})", ""]
    md += ["## The best network (Table 2)", "",
           "| parameter | paper | stored network |", "|---|---|---|"]
    md += [f"| {a} | {p} | {s} |" for a, p, s in rep.table2]
    md += ["", f"![network]({images['network'].name})", "", "## The slope test", "",
           f"![slopes]({images['slopes'].name})", "", "| slope (deg) | distance (m) | fell | walked |",
           "|---|---|---|---|"]
    md += [f"| {r['slope']:+.0f} | {r['distance']:.3f} | {'yes' if r['fell'] else 'no'} | "
           f"{'yes' if r['walked'] else 'no'} |" for r in rep.stored_slopes]
    md += ["", "## The hardware stream (the first 0.2 s to the Basic Stamp, 50 frames/s)", "",
           "| t (s) | right hip, left hip, right knee, left knee (rad) | bytes |", "|---|---|---|"]
    md += [f"| {f['t']:.2f} | {', '.join(f'{a:.3f}' for a in f['angles'])} | `{f['bytes']}` |" for f in frames]
    md_path = out / "report.md"
    md_path.write_text("\n".join(md) + "\n")

    def img(key: str) -> str:
        data = base64.b64encode(images[key].read_bytes()).decode()
        return f'<img alt="{html.escape(key)}" src="data:image/png;base64,{data}" style="max-width:100%">'

    def table(header: tuple[str, ...], rows) -> str:
        head = "".join(f"<th>{html.escape(h)}</th>" for h in header)
        body = "".join("<tr>" + "".join(f"<td>{html.escape(str(c))}</td>" for c in row) + "</tr>" for row in rows)
        return f"<table><tr>{head}</tr>{body}</table>"

    page = [f"""<!doctype html><html lang="en"><head><meta charset="utf-8"><title>The paper, reproduced</title>
<style>body{{font:14px system-ui,sans-serif;max-width:1150px;margin:24px auto;color:#222}}
table{{border-collapse:collapse;margin:8px 0}}td,th{{border:1px solid #ccc;padding:3px 8px;text-align:left}}
code{{font-size:12px}}</style></head><body><h1>The paper, reproduced</h1><p>{html.escape(intro)}</p>
<h2>Paper vs cpgwalk</h2>""",
            table(("quantity", "preset", "paper", "cpgwalk", "difference", "why they may differ"), comparison),
            "<h2>The evolution experiment (the paper's Fig. 5)</h2>",
            *[img(f"evolution-{p}") for p in rep.histories],
            "<h2>The best gait (Fig. 6): the stored network, preset original</h2>", img("gait"),
            *[f"<p>The best evolved gait, preset {p} ({html.escape(label)}):</p>" + img(f"gait-{p}")
              for p, (label, _) in rep.best_rollouts.items()],
            "<h2>The best network (Table 2)</h2>", table(("parameter", "paper", "stored network"), rep.table2),
            img("network"), "<h2>The slope test</h2>", img("slopes"),
            table(("slope (deg)", "distance (m)", "fell", "walked"),
                  [(f"{r['slope']:+.0f}", f"{r['distance']:.3f}", "yes" if r["fell"] else "no",
                    "yes" if r["walked"] else "no") for r in rep.stored_slopes]),
            "<h2>The hardware stream (the first 0.2 s to the Basic Stamp, 50 frames/s)</h2>",
            table(("t (s)", "joint angles (rad)", "bytes"),
                  [(f"{f['t']:.2f}", ", ".join(f"{a:.3f}" for a in f["angles"]), f["bytes"]) for f in frames]),
            "</body></html>"]
    html_path = out / "index.html"
    html_path.write_text("\n".join(page))
    return html_path, md_path


def check_out_dir(out_dir: str | Path, force: bool) -> Path:
    """Refuse to write into a non-empty folder unless `force`."""
    out = Path(out_dir)
    if out.exists() and (not out.is_dir() or any(out.iterdir())) and not force:
        raise ConfigError(f"--out {str(out)!r} exists and is not empty: choose another folder or pass --force")
    return out


def budget_for(seeds: int | None, quick: bool) -> Budget:
    base = QUICK if quick else DEFAULT
    if seeds is None:
        return base
    if seeds < 1:
        raise ConfigError(f"--seeds {seeds} is invalid: must be >= 1")
    return Budget(seeds, base.population, base.generations, base.duration)

"""A run's report: one self-contained HTML page and a Markdown twin."""

from __future__ import annotations

import base64
import html
import math
from pathlib import Path
from typing import Any

from ..analysis.gait import GaitAnalysis
from ..analysis.stats import HUMAN_SCALE, gait_statistics, run_statistics
from ..config import Config, config_to_toml
from ..cpg.genome import Network
from . import save_figure
from .analysis import analysis_figure
from .animate import write_gif
from .evolution import evolution_figure
from .gait import gait_figure, timeseries_figure
from .network import network_figure


def parameter_table(net: Network, cfg: Config) -> list[tuple[str, str]]:
    """The best network in the layout of the paper's Table 2."""
    r = cfg.cpg.knee_tau_ratio
    return [
        ("τ", f"{net.tau:.3f} (hips), {net.tau * r:.3f} (knees)"),
        ("τ'", f"{net.tau_prime:.3f} (hips), {net.tau_prime * r:.3f} (knees)"),
        ("w", f"{net.w:.3f}"),
        ("β", f"{net.beta:.3f}"),
        ("u0", f"{net.u0:.3f}"),
        ("w1, …, w8", ", ".join(f"{w:.3f}" if w != 0 else "0" for w in net.weights)),
        ("a1, a2", f"{net.a1:.3f}, {net.a2:.3f}"),
    ]


def _fmt(v: Any, digits: int = 3) -> str:
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return "—"
    if isinstance(v, float):
        return f"{v:.{digits}f}"
    return str(v)


def statistics_rows(run: dict[str, Any], gait: dict[str, Any]) -> list[tuple[str, str]]:
    return [
        ("generation of the first 10 s walker (no fall)", _fmt(run["first_walker_generation"])),
        ("generation of the first walker beyond 0.5 m", _fmt(run["first_walker_beyond_0.5m_generation"])),
        ("generation where the best plateaus (within 5 % of the final best)", _fmt(run["plateau_generation"])),
        ("final fraction fallen", _fmt(run["final_fraction_fallen"])),
        ("mean walkers with both feedback paths off per generation", _fmt(run["mean_feedback_off_walkers"], 2)),
        ("best gait: distance (hip, m)", _fmt(gait["distance"])),
        ("best gait: fell", f"yes, at {gait['t_fall']:.3f} s" if gait["fell"] else "no"),
        ("best gait: mean speed (m/s)", _fmt(gait["speed"])),
        ("best gait: step period (s)", _fmt(gait["step_period"])),
        (f"best gait: speed scaled to human size (× {HUMAN_SCALE:.1f}, m/s)", _fmt(gait["human_speed"])),
    ]


def build_report(run_dir: Path, cfg: Config, history: list[dict[str, float]], genes, rollout,
                 net: Network, analysis: GaitAnalysis | None = None) -> tuple[Path, Path]:
    """Write RUN_DIR/report/{report.html, report.md} and their figures; returns both paths. With
    `analysis` (`cpgwalk.analyze` of the best genome) the report has a gait-analysis section."""
    out = run_dir / "report"
    out.mkdir(parents=True, exist_ok=True)
    images = {}
    images["evolution"] = save_figure(evolution_figure([(run_dir.name, history)]), out / "evolution")[0]
    fig, _ = gait_figure(rollout, cfg)
    images["gait"] = save_figure(fig, out / "gait")[0]
    images["timeseries"] = save_figure(timeseries_figure(rollout), out / "timeseries")[0]
    fig, _ = network_figure(net, cfg)
    images["network"] = save_figure(fig, out / "network")[0]
    gif = out / "walk.gif"
    write_gif(rollout, cfg, gif)
    images["animation"] = gif
    sections = [("Evolution", "evolution"), ("Best gait", "gait"), ("Time series", "timeseries"),
                ("Network", "network"), ("Animation", "animation")]
    if (run_dir / "archive.npz").exists():  # a quality-diversity run: the archive and its growth
        from ..analysis.archive import run_archive
        from .archive import archive_figure, archive_history_figure
        images["archive"] = save_figure(archive_figure(run_archive(run_dir)), out / "archive")[0]
        images["coverage"] = save_figure(archive_history_figure(history), out / "coverage")[0]
        sections += [("Archive", "archive"), ("Coverage and QD score", "coverage")]
    if analysis is not None:
        images["analysis"] = save_figure(analysis_figure(analysis), out / "analysis")[0]
        sections.append(("Gait analysis", "analysis"))
    analysis_lines = analysis.lines() if analysis is not None else []
    run = run_statistics(history)
    gait = gait_statistics(rollout)
    stats = statistics_rows(run, gait)
    table = parameter_table(net, cfg)
    toml = config_to_toml(cfg, comments=False)

    md = [f"# cpgwalk report — {run_dir.name}", "", f"Preset `{cfg.preset}`, {len(history)} generations, "
          f"population {cfg.ga.population}.", "", "## Statistics", "", "| statistic | value |", "|---|---|"]
    md += [f"| {k} | {v} |" for k, v in stats]
    md += ["", "## Best network (the paper's Table 2 layout)", "", "| parameter | value |", "|---|---|"]
    md += [f"| {k} | {v} |" for k, v in table]
    for title, key in sections:
        md += ["", f"## {title}", "", f"![{title}]({images[key].name})"]
        if key == "analysis":
            md += ["", "```text", *analysis_lines, "```"]
    md += ["", "## Configuration", "", "```toml", toml.rstrip(), "```", ""]
    md_path = out / "report.md"
    md_path.write_text("\n".join(md))

    def img(key: str) -> str:
        mime = "image/gif" if images[key].suffix == ".gif" else "image/png"
        data = base64.b64encode(images[key].read_bytes()).decode()
        return f'<img alt="{key}" src="data:{mime};base64,{data}" style="max-width:100%">'

    def rows_html(rows: list[tuple[str, str]]) -> str:
        return "".join(f"<tr><td>{html.escape(k)}</td><td>{html.escape(v)}</td></tr>" for k, v in rows)

    archive_html = "" if "archive" not in images else (
        "<h2>Archive</h2>" + img("archive") + "<h2>Coverage and QD score</h2>" + img("coverage"))
    analysis_html = "" if analysis is None else (
        "<h2>Gait analysis</h2>" + img("analysis") + "<pre>" + html.escape("\n".join(analysis_lines)) + "</pre>")
    page = f"""<!doctype html><html lang="en"><head><meta charset="utf-8">
<title>cpgwalk report — {html.escape(run_dir.name)}</title>
<style>body{{font:14px system-ui,sans-serif;max-width:1100px;margin:24px auto;color:#222}}
table{{border-collapse:collapse}}td{{border:1px solid #ccc;padding:3px 8px}}
pre{{background:#f6f6f6;padding:8px}}</style>
</head><body>
<h1>cpgwalk report — {html.escape(run_dir.name)}</h1>
<p>Preset <code>{html.escape(cfg.preset)}</code>, {len(history)} generations, population {cfg.ga.population}.</p>
<h2>Statistics</h2><table>{rows_html(stats)}</table>
<h2>Best network (the paper's Table 2 layout)</h2><table>{rows_html(table)}</table>
<h2>Evolution</h2>{img("evolution")}
<h2>Best gait</h2>{img("gait")}
<h2>Time series</h2>{img("timeseries")}
<h2>Network</h2>{img("network")}
<h2>Animation</h2>{img("animation")}
{archive_html}
{analysis_html}
<h2>Configuration</h2><pre>{html.escape(toml)}</pre>
</body></html>
"""
    html_path = out / "report.html"
    html_path.write_text(page)
    return html_path, md_path

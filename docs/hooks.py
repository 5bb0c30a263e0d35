"""MkDocs hook: the configuration and CLI references are generated from the code at build time,
so they cannot fall out of step with it."""

from __future__ import annotations

import argparse
import dataclasses
import math


def _value(v) -> str:
    if isinstance(v, float):
        if math.isinf(v):
            return "inf"
        return f"{v:.6g}"
    if isinstance(v, tuple):
        if v and isinstance(v[0], tuple):
            return f"{len(v)} entries"
        return "[" + ", ".join(_value(x) for x in v) + "]"
    if isinstance(v, bool):
        return "true" if v else "false"
    return str(v)


def configuration_reference() -> str:
    from cpgwalk.config import PRESETS, SECTIONS, load_config

    presets = {name: load_config(preset=name) for name in PRESETS}
    out = []
    for section, cls in SECTIONS.items():
        out.append(f"## `{section}`\n\n{(cls.__doc__ or '').strip()}\n")
        out.append("| key | meaning | unit | " + " | ".join(f"`{name}`" for name in presets) + " |")
        out.append("|---|---|---|" + "---|" * len(presets))
        for f in dataclasses.fields(cls):
            meta = f.metadata
            doc = meta["doc"].replace("|", "\\|")
            if meta.get("choices"):
                doc += " (" + ", ".join(f"`{c}`" for c in meta["choices"]) + ")"
            vals = [_value(getattr(getattr(cfg, section), f.name)).replace("|", "\\|") for cfg in presets.values()]
            out.append(f"| `{f.name}` | {doc} | {meta['unit']} | " + " | ".join(vals) + " |")
        out.append("")
    out.append("## Gene layouts\n\nGenes live in [0, 1]; a value gene maps linearly onto its range, a switch gene "
               "turns its parameter on at `genome.switch_threshold` or above (docs: [the model](model.md) §6).\n")
    from cpgwalk.config import GENE_LAYOUTS
    for layout, genes in GENE_LAYOUTS.items():
        cfg = presets.get(layout, presets["paper"])
        out.append(f"### `{layout}` ({len(genes)} genes)\n")
        out.append("| gene | name | parameter | range | unit | meaning |")
        out.append("|---|---|---|---|---|---|")
        for i, gene in enumerate(genes):
            rng = (f"`genome.{gene.range_key}` = {_value(getattr(cfg.genome, gene.range_key))}"
                   if gene.kind == "value" else "switch")
            out.append(f"| {i} | `{gene.name}` | {gene.parameter} | {rng} | {gene.unit} | {gene.doc} |")
        out.append("")
    return "\n".join(out)


def cli_reference() -> str:
    from cpgwalk.cli import build_parser

    parser = build_parser()
    out = ["```text", parser.format_help().rstrip(), "```", ""]

    def walk(p: argparse.ArgumentParser, prefix: str) -> None:
        for action in p._actions:  # argparse offers no public walk over subcommands
            if isinstance(action, argparse._SubParsersAction):
                for name, sub in action.choices.items():
                    out.extend([f"## `{prefix} {name}`", "", "```text", sub.format_help().rstrip(), "```", ""])
                    walk(sub, f"{prefix} {name}")

    walk(parser, "cpgwalk")
    return "\n".join(out)


def on_page_markdown(markdown: str, page, config, files) -> str:
    if "<!-- configuration-reference -->" in markdown:
        markdown = markdown.replace("<!-- configuration-reference -->", configuration_reference())
    if "<!-- cli-reference -->" in markdown:
        markdown = markdown.replace("<!-- cli-reference -->", cli_reference())
    return markdown

"""Configurations read and written: `load_config` (a preset, a TOML file, overrides), `parse_override`,
and the resolved configuration as a dict or TOML text and back."""

from __future__ import annotations

import dataclasses
import difflib
import tomllib
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import tomli_w

from ..errors import ConfigError
from .checks import check_whole_steps
from .presets import PRESET_VALUES, PRESETS
from .repertoire import check_repertoire, resolve_paths
from .resolve import Config, apply_values
from .sections import SECTIONS
from .values import plain


def parse_override(text: str) -> tuple[str, str, Any]:
    """Parse ``section.key=value`` (value in TOML syntax; bare words are strings)."""
    if "=" not in text or "." not in text.split("=", 1)[0]:
        raise ConfigError(f"--set {text!r} is invalid: expected section.key=value, e.g. ground.mu=0.8")
    path, raw = text.split("=", 1)
    section, key = path.strip().split(".", 1)
    raw = raw.strip()
    try:
        value = tomllib.loads(f"v = {raw}")["v"]
    except tomllib.TOMLDecodeError:
        value = raw
    return section, key, value


def load_config(path: str | Path | None = None, preset: str = "paper",
                overrides: Mapping[str, Any] | list[str] | None = None, base: Config | None = None) -> Config:
    """Resolve a configuration: the preset, then a TOML file, then overrides.

    `overrides` is either a list of ``"section.key=value"`` strings or a mapping
    ``{"section.key": value}`` / ``{"section": {"key": value}}``. `base`: a resolved configuration
    (e.g. a run's) to start from instead of the preset; the file and the overrides apply on top of
    it. Raises `ConfigError`.
    """
    if preset not in PRESETS:
        close = difflib.get_close_matches(str(preset), PRESETS, n=1)
        hint = f" (did you mean '{close[0]}'?)" if close else ""
        raise ConfigError(f"preset = {preset!r} is invalid{hint}: allowed: {', '.join(PRESETS)}")
    cfg = base if base is not None else apply_values(Config(preset=preset), PRESET_VALUES[preset], f"preset {preset}")
    if path is not None:
        from ..files import read_toml
        p = Path(path)
        data = read_toml(p, "config")
        file_preset = data.get("preset", cfg.preset)
        if file_preset not in PRESETS:
            raise ConfigError(f"preset = {file_preset!r} in {p} is invalid: allowed: {', '.join(PRESETS)}")
        if base is None and all(section in data for section in STORED_SECTIONS):
            # a whole stored configuration (a run's config.toml, `config show`): what it lacks — a section
            # or key of a later version — is that option's default, not the preset's present value
            cfg = apply_values(Config(preset=file_preset), data, str(p))
        else:
            if file_preset != cfg.preset and base is None:  # the file's preset is the base its values refer to
                cfg = load_config(None, file_preset)
            cfg = apply_values(cfg, data, str(p))
        if "repertoire" in data.get("cpg", {}):  # a path in the file is relative to the file
            cfg = resolve_paths(cfg, p.parent)
    if overrides:
        nested: dict[str, dict[str, Any]] = {}
        items = overrides.items() if isinstance(overrides, Mapping) else (
            ((s + "." + k), v) for s, k, v in map(parse_override, overrides))
        for name, value in items:
            if isinstance(value, Mapping) and "." not in name:
                nested.setdefault(name, {}).update(value)
                continue
            if "." not in name:
                raise ConfigError(f"override {name!r} is invalid: expected section.key")
            section, key = name.split(".", 1)
            nested.setdefault(section, {})[key] = value
        cfg = apply_values(cfg, nested, "overrides")
        if "repertoire" in nested.get("cpg", {}):  # a path given on the command line is relative to where it runs
            cfg = resolve_paths(cfg, Path.cwd())
    check_whole_steps(cfg)
    check_repertoire(cfg)
    return cfg


def config_to_dict(cfg: Config) -> dict[str, Any]:
    """Nested plain dict (lists for tuples), as written to config.toml."""
    out: dict[str, Any] = {"preset": cfg.preset}
    for name in SECTIONS:
        sec = getattr(cfg, name)
        out[name] = {f.name: plain(getattr(sec, f.name)) for f in dataclasses.fields(sec)}
    return out


def config_to_toml(cfg: Config, comments: bool = True) -> str:
    """The resolved configuration as TOML text (values written by tomli-w), with units and
    descriptions as comments, and the layout's gene table as a comment after [genome]."""
    lines = [tomli_w.dumps({"preset": cfg.preset}).rstrip(), ""]
    for name, cls in SECTIONS.items():
        lines.append(f"[{name}]")
        sec = getattr(cfg, name)
        for f in dataclasses.fields(cls):
            if comments:
                unit = f" [{f.metadata['unit']}]" if f.metadata["unit"] else ""
                lines.append(f"# {f.metadata['doc']}{unit}")
            lines.append(tomli_w.dumps({f.name: plain(getattr(sec, f.name))}).rstrip())
        if comments and name == "genome":
            lines.append(f"# the {cfg.genome.layout} layout's {cfg.n_genes} genes, each in [0, 1]:")
            for i, gene in enumerate(cfg.genes):
                how = (f"-> {gene.parameter} in genome.{gene.range_key} {list(getattr(sec, gene.range_key))}"
                       if gene.kind == "value" else f"-> {gene.parameter} on when >= {sec.switch_threshold}")
                lines.append(f"#   {i:2d} {gene.name:<10} {how}")
        lines.append("")
    return "\n".join(lines)


# the sections every stored configuration has had (config_to_toml writes them all): a file with all of
# them is read as a whole configuration
STORED_SECTIONS = ("body", "ground", "terrain", "cpg", "genome", "start", "evaluation", "ga")


def config_from_dict(data: Mapping[str, Any]) -> Config:
    """Rebuild a Config from `config_to_dict` output (e.g. a run's config.toml). A value the stored
    configuration lacks (a section or key added by a later version) takes its field's default — the
    option off — not the preset's present value: an old run reads back as it ran."""
    preset = data.get("preset", "paper")
    if preset not in PRESETS:
        raise ConfigError(f"preset = {preset!r} in the stored config is invalid: allowed: {', '.join(PRESETS)}")
    return apply_values(Config(preset=preset), {k: v for k, v in data.items() if k != "preset"}, "stored config")

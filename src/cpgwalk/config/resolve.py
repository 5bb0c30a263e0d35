"""`Config`, the whole resolved configuration, and `apply_values`, the one way a configuration is made:
values applied to a base and checked, each by its field's check, then together (`checks.check_whole`)."""

from __future__ import annotations

import dataclasses
import difflib
import functools
import itertools
import sys
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass, field
from typing import Any

from ..errors import ConfigError
from ..spec.genes import BODY_GENES, GENE_LAYOUTS, Gene
from .checks import check_whole
from .sections import (
    MOVED_TO_SELECT,
    ONE_PUSH,
    REMOVED,
    SECTIONS,
    VARIED,
    VARY_PLACES,
    Body,
    Cpg,
    Evaluation,
    Ga,
    Genome,
    Ground,
    Incremental,
    Objective,
    Qd,
    Select,
    Start,
    Terrain,
    Vary,
)
from .values import plain


@dataclass(frozen=True)
class Config:
    """The whole resolved configuration. Build it with `load_config`."""

    preset: str = "paper"
    body: Body = field(default_factory=Body)
    ground: Ground = field(default_factory=Ground)
    terrain: Terrain = field(default_factory=Terrain)
    cpg: Cpg = field(default_factory=Cpg)
    genome: Genome = field(default_factory=Genome)
    start: Start = field(default_factory=Start)
    evaluation: Evaluation = field(default_factory=Evaluation)
    ga: Ga = field(default_factory=Ga)
    objective: Objective = field(default_factory=Objective)
    qd: Qd = field(default_factory=Qd)
    vary: Vary = field(default_factory=Vary)
    incremental: Incremental = field(default_factory=Incremental)
    select: Select = field(default_factory=Select)

    def replace(self, **sections: Mapping[str, Any]) -> Config:
        """A copy with some values changed, e.g. ``cfg.replace(evaluation={"duration": 1.0})``."""
        return apply_values(self, {s: dict(v) for s, v in sections.items()}, "replace")

    def without_objective(self) -> Config:
        """This configuration with the objective's options off (the body, ground and terrain as they
        are): how a gait evolved under an objective is measured."""
        off = {name: f.default for name, f in Objective.__dataclass_fields__.items()}
        return apply_values(self, {"objective": off}, "replace")

    def without_vary(self) -> Config:
        """This configuration with [vary] off (no condition sets, no ranges) and one stage (no
        [incremental]): the fixed conditions it was configured with."""
        return apply_values(self, {"vary": {"conditions": 0, **{name: () for name in VARIED}},
                                   "select": {"battery": "none", "candidates": "population", "gate": False},
                                   "incremental": {"generations": 0}}, "replace")

    def under_conditions(self, drawn: Mapping[str, Any]) -> Config:
        """This configuration under one of [vary]'s condition sets, {quantity: value} (VARIED, and a rough
        ground's "fourier_a", "fourier_b"): the drawn values in place (mass_scale scales [body]'s masses
        and Link 1's inertia, a drawn push replaces objective.pushes and the train) and [vary] off."""
        sections: dict[str, dict[str, Any]] = {}
        for name, value in drawn.items():
            if name in VARY_PLACES:
                section, key = VARY_PLACES[name]
                sections.setdefault(section, {})[key] = value
        if "push_impulse" in drawn or "push_time" in drawn:
            sections.setdefault("objective", {}).update(ONE_PUSH)  # the drawn push is the push, one push
        if "mass_scale" in drawn:
            b, k = self.body, drawn["mass_scale"]
            sections["body"] = {"m": b.m * k, "m1": b.m1 * k, "m2": b.m2 * k, "link1_inertia": b.link1_inertia * k}
        return self.without_vary().replace(**sections)

    @property
    def n_genes(self) -> int:
        """Genome length of this configuration's layout (with the body genes of genome.body)."""
        return len(self.genes)

    @property
    def genes(self) -> tuple[Gene, ...]:
        """The genes of this configuration's layout, in genome order, then genome.body's."""
        return GENE_LAYOUTS[self.genome.layout] + (BODY_GENES if self.genome.body else ())


def check_removed(key: str, value: Any, source: str) -> None:
    """A removed option (sections.REMOVED) in `source`: at the value it ran as today's configuration does,
    nothing to do; any other value is refused in one line naming the commit that had it."""
    neutral, commit, where = REMOVED[key]
    if value != neutral:
        raise ConfigError(f"{key} = {value!r} in {source} is no longer an option: it did not pay and was removed "
                          f"({where}); commit {commit} has it")


def moved_to_select(values: Mapping[str, Any], base: Config, source: str) -> Mapping[str, Any]:
    """`values` with [vary]'s keys of the choice of best.json (MOVED_TO_SELECT, before [select] had them) read as
    the [select] values they meant, and a one-line note on stderr: vary.validate = false is select.battery =
    "none", true with vary.battery's value (else the base's, else "bounds"); vary.validate_from, battery_gate,
    battery_push are select.candidates, gate, push."""
    vary = values.get("vary")
    if not isinstance(vary, Mapping) or not any(key in vary for key in MOVED_TO_SELECT):
        return values
    old = {key: vary[key] for key in MOVED_TO_SELECT if key in vary}
    select = dict(values.get("select") or {})
    if old.get("validate") is False:
        select["battery"] = "none"
    elif "battery" in old or old.get("validate") is True:
        select["battery"] = old.get("battery", base.select.battery if base.select.battery != "none" else "bounds")
    for before, after in (("validate_from", "candidates"), ("battery_gate", "gate"), ("battery_push", "push")):
        if before in old:
            select[after] = old[before]
    print(f"note: {source}: " + ", ".join(f"vary.{k}" for k in old) + " are [select]'s now (read as "
          + ", ".join(f"select.{k} = {v!r}" for k, v in select.items()) + ")", file=sys.stderr)
    return {**values, "vary": {k: v for k, v in vary.items() if k not in MOVED_TO_SELECT}, "select": select}


def apply_values(base: Config, values: Mapping[str, Any], source: str) -> Config:
    """Return `base` with nested `values` {section: {key: value}} applied and checked."""
    sections = {}
    values = moved_to_select(values, base, source)
    for name, section_values in values.items():
        if name == "preset":
            continue
        if name not in SECTIONS:
            close = difflib.get_close_matches(name, list(SECTIONS), n=1)
            hint = f" (did you mean '{close[0]}'?)" if close else ""
            raise ConfigError(f"unknown section '{name}' in {source}{hint}; sections: {', '.join(SECTIONS)}")
        if not isinstance(section_values, Mapping):
            raise ConfigError(f"{name} in {source} must be a table of key = value")
        cls = SECTIONS[name]
        fields = {f.name: f for f in dataclasses.fields(cls)}
        current = getattr(base, name)
        changes = {}
        for key, value in section_values.items():
            if f"{name}.{key}" in REMOVED:
                check_removed(f"{name}.{key}", value, source)
                continue
            if key not in fields:
                close = difflib.get_close_matches(key, list(fields), n=1)
                hint = f" (did you mean '{name}.{close[0]}'?)" if close else ""
                raise ConfigError(f"unknown key '{name}.{key}' in {source}{hint}")
            changes[key] = fields[key].metadata["check"](f"{name}.{key}", value)
        sections[name] = dataclasses.replace(current, **changes)
    cfg = dataclasses.replace(base, **sections)
    check_whole(cfg)
    if cfg.vary.conditions:
        check_vary_corners(cfg)
    return cfg


def vary_corners(cfg: Config) -> Iterator[tuple[dict[str, float], Callable[[], Config]]]:
    """Every corner of the box of [vary]'s ranges (each varied quantity at either end; drawn values never
    leave the box: `cpgwalk.evaluation.vary.draw_conditions`): (the drawn values, a function that gives
    that condition set's configuration or raises its ConfigError)."""
    v = cfg.vary
    varied = [name for name in VARIED if getattr(v, name)]
    for ends in itertools.product((0, 1), repeat=len(varied)):
        drawn = {name: getattr(v, name)[e] for name, e in zip(varied, ends, strict=True)}
        full = dict(drawn)
        if "rough" in drawn:  # its harmonics' coefficients: only their count matters to the checks
            full.update(fourier_a=(0.0,) * v.rough_harmonics, fourier_b=(0.0,) * v.rough_harmonics)
        yield drawn, functools.partial(cfg.under_conditions, full)


def corner_error(cfg: Config, drawn: dict[str, float], exc: ConfigError) -> ConfigError:
    """The one-line error of a condition set at a corner of [vary]'s box: naming the range when one varies."""
    if len(drawn) == 1:
        (name, value), = drawn.items()
        return ConfigError(f"vary.{name} = {plain(getattr(cfg.vary, name))!r} is invalid: at its end {value:g} the "
                           f"conditions are not a valid configuration: {exc}")
    where = ", ".join(f"vary.{name} at {value:g}" for name, value in drawn.items())
    return ConfigError(f"vary's ranges are invalid together: with {where} the conditions are not a valid "
                       f"configuration: {exc}")


@functools.lru_cache(maxsize=64)
def check_vary_corners(cfg: Config) -> None:
    """Every condition set [vary] can draw is a valid configuration, checked at every corner of the box of
    ranges: enough for the checks of `_check_whole`, each of which holds on a box when it holds at its
    corners (bounds on a value, a sum or a difference)."""
    for drawn, config_at in vary_corners(cfg):
        try:
            config_at()
        except ConfigError as exc:
            raise corner_error(cfg, drawn, exc) from None

"""The checks of configurations a search or an environment scores, each built under [vary]'s condition sets
(`Config.under_conditions`): a scorable configuration (`check_scorable`) and one set of conditions given by
hand (`check_conditions`)."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from ..errors import ConfigError
from .resolve import Config, corner_error, vary_corners
from .sections import VARIED


def check_scorable(cfg: Config) -> None:
    """A configuration a search can score (`cpgwalk evolve` checks it before a run directory is made):
    its hold, and every hold [vary] can draw, leaves time to score. A configuration held all along is
    still a valid one to simulate."""
    def check(c: Config) -> None:
        if not c.start.hold < c.evaluation.duration:
            raise ConfigError(f"start.hold = {c.start.hold!r} is invalid: it leaves nothing to score; must be < "
                              f"evaluation.duration ({c.evaluation.duration} s)")
    check(cfg)
    if cfg.vary.conditions:
        for drawn, config_at in vary_corners(cfg):
            try:
                check(config_at())
            except ConfigError as exc:
                raise corner_error(cfg, drawn, exc) from None


def check_conditions(cfg: Config, conditions: Any) -> Config:
    """One set of conditions given by hand ({quantity: value}: an environment's reset options), checked as
    [vary] checks the ranges it draws from (each value as the range [value, value]) and as a search checks
    what it scores (`check_scorable`); returns the configuration under them. A rough ground is given by its
    coefficients, fourier_a and fourier_b (`rough` is a range to draw them from)."""
    if not isinstance(conditions, Mapping):
        raise ConfigError(f"conditions = {conditions!r} is invalid: must be a dict {{quantity: value}}")
    allowed = (*(n for n in VARIED if n not in ("dt", "rough")), "fourier_a", "fourier_b")
    for name, value in conditions.items():
        if name not in allowed:
            raise ConfigError(f"condition {name!r} is invalid: allowed: {', '.join(allowed)}")
        if name not in ("fourier_a", "fourier_b"):
            cfg.replace(vary={name: (value, value), "conditions": 1})  # [vary]'s one-line error for a bad value
    under = cfg.under_conditions(conditions) if conditions else cfg
    check_scorable(under)
    return under

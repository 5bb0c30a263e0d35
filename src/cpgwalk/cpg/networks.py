"""The two named networks of docs/model.md §6."""

from __future__ import annotations

from .genome import Network


def original_best() -> Network:
    """The network stored in the original implementation (it walks 1.37 m in 10 s, preset original)."""
    return Network(tau=0.285, tau_prime=0.302, beta=3.078, u0=0.805, w=-2.0,
                   weights=(-0.607, 0.0, 0.0, -0.311, -1.694, 0.0, -1.934, 0.0), a1=0.123, a2=0.770)


def paper_table() -> Network:
    """The network of the paper's Table 2 (differs from the stored one in the last digit in places)."""
    return Network(tau=0.285, tau_prime=0.302, beta=3.078, u0=0.805, w=-2.120,
                   weights=(-0.607, 0.0, 0.0, -0.311, -1.649, 0.0, -1.934, 0.0), a1=0.124, a2=0.770)


NAMED = {"original-best": original_best, "paper-table": paper_table}


def by_name(name: str) -> Network:
    """A named network; raises ValueError naming the allowed names."""
    from ..errors import ConfigError
    if name not in NAMED:
        raise ConfigError(f"--network {name!r} is invalid: allowed: {', '.join(NAMED)}")
    return NAMED[name]()

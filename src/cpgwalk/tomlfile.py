"""Reading a TOML file with one-line errors that name the kind of file."""

from __future__ import annotations

import tomllib
from pathlib import Path
from typing import Any

from .errors import ConfigError


def read_toml(path: str | Path, kind: str) -> dict[str, Any]:
    """The parsed table of `path`; ConfigError ("<kind> file '...' does not exist", ...) otherwise."""
    p = Path(path)
    try:
        return tomllib.loads(p.read_text())
    except FileNotFoundError:
        raise ConfigError(f"{kind} file {str(p)!r} does not exist") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ConfigError(f"{kind} file {str(p)!r} cannot be read: {exc}") from None
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{kind} file {str(p)!r} is not valid TOML: {exc}") from None

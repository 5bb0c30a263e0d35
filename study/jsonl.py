"""The benchmarks' shared bits: a seed range argument and the rows of a results file (one JSON a line)."""

from __future__ import annotations

import json
from pathlib import Path


def seed_range(text: str) -> list[int]:
    """'0-9' -> [0, 1, ..., 9]; '3' -> [3]."""
    lo, _, hi = text.partition("-")
    return list(range(int(lo), int(hi or lo) + 1))


def read_rows(path: Path) -> list[dict]:
    """The rows of a .jsonl file (none when it does not exist yet)."""
    return [json.loads(x) for x in path.read_text().splitlines()] if path.exists() else []

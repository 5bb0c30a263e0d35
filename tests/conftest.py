"""Shared fixtures. Reference data lives in ../shared (beside the checkout) or ./shared."""

from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def shared_dir() -> Path:
    for candidate in (ROOT / "shared", ROOT.parent / "shared"):
        if (candidate / "data").is_dir():
            return candidate
    raise FileNotFoundError("shared/ (MODEL.md reference data) not found beside the checkout")


@pytest.fixture(scope="session")
def reference_csv() -> Path:
    return shared_dir() / "data" / "original-stored-network-trajectory.csv"

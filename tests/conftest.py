"""Shared fixtures. Reference data lives in tests/data (see its README for its origin)."""

from pathlib import Path

import pytest

DATA = Path(__file__).resolve().parent / "data"


@pytest.fixture(scope="session")
def reference_csv() -> Path:
    return DATA / "original-stored-network-trajectory.csv"

"""Shared fixtures. Real data lives outside the project: JRMOT_SHARED_DATA (default ../shared/data)."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

PROJECT_ROOT = Path(__file__).resolve().parents[1]


def shared_data_root() -> Path:
    return Path(os.environ.get("JRMOT_SHARED_DATA", PROJECT_ROOT.parent / "shared" / "data"))


@pytest.fixture(scope="session")
def shared_data() -> Path:
    """Root of the real data; skips the test with the reason when it is absent."""
    root = shared_data_root()
    if not (root / "README.md").exists():
        pytest.skip(f"real data not found at {root} (set JRMOT_SHARED_DATA to its folder)")
    return root

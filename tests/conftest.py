"""Shared fixtures. Real data lives outside the project: JRMOT_SHARED_DATA (default ../shared/data)."""

from __future__ import annotations

import importlib.util
import os
from collections.abc import Callable
from pathlib import Path
from types import ModuleType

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


@pytest.fixture(scope="session")
def load_script() -> Callable[[str], ModuleType]:
    """``load_script("tune_jrdb")``: ``scripts/tune_jrdb.py`` imported as a module (scripts are
    not a package; tests call their functions directly)."""

    def load(name: str) -> ModuleType:
        spec = importlib.util.spec_from_file_location(name, PROJECT_ROOT / "scripts" / f"{name}.py")
        assert spec is not None and spec.loader is not None
        module = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(module)
        return module

    return load

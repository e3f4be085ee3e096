"""Every shipped tracker preset loads, validates, and names its settings (no stale key)."""

from __future__ import annotations

from pathlib import Path

import pytest

import tracking
from tracking.config import TrackerConfig, load_preset

PRESETS = sorted((Path(tracking.__file__).parent / "presets").glob("*.yaml"))


def test_presets_are_found():
    assert len(PRESETS) >= 8


@pytest.mark.parametrize("path", PRESETS, ids=lambda p: p.stem)
def test_preset_loads_by_name_and_path(path):
    by_name = load_preset(path.stem)
    assert isinstance(by_name, TrackerConfig)
    assert load_preset(str(path)) == by_name

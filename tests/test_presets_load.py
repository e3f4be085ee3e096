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


def test_set_overrides_parse_yaml_values_and_name_bad_items() -> None:
    import pytest

    from tracking.config import ConfigError, load_preset, parse_overrides

    got = parse_overrides(["association.p_assn=0.6", " kalman.hull_scale_2d = [1.1, 1.0]", "a=x"])
    assert got == {"association.p_assn": 0.6, "kalman.hull_scale_2d": [1.1, 1.0], "a": "x"}
    assert load_preset("jrdb").override({"association.p_assn": 0.6}).association.p_assn == 0.6
    with pytest.raises(ConfigError, match=r"--set 'p_assn': expected KEY=VALUE"):
        parse_overrides(["p_assn"])
    with pytest.raises(ConfigError, match=r"--set 'a=\[1,': the value is not YAML"):
        parse_overrides(["a=[1,"])


def test_track_cli_reports_a_bad_set_without_a_traceback(tmp_path, capsys) -> None:
    from jrmot_train.track import main

    assert main(["kitti", "--root", str(tmp_path), "--out", str(tmp_path), "--set", "oops"]) == 2
    err = capsys.readouterr().err
    assert "jrmot-track: error: --set 'oops': expected KEY=VALUE" in err
    assert "Traceback" not in err

"""jrmot-demo's orchestration: variant flags, stage skipping and blocking, run folders."""

from __future__ import annotations

import pytest
from rich.console import Console

from jrmot_train import demo


def test_variant_flags_are_tracker_sets_and_pipeline_switches():
    spec = {
        "tracker": {"association.update_2d": False, "kalman.meas_std_2d_px": 16},
        "pipeline": {"box3d": "centroid"},
    }
    assert demo.variant_argv(spec) == [
        "--set",
        "association.update_2d=false",
        "--set",
        "kalman.meas_std_2d_px=16",
        "--box3d",
        "centroid",
    ]
    assert demo.variant_argv(None) == []
    with pytest.raises(ValueError, match="'trackr'"):
        demo.variant_argv({"trackr": {}})


def test_every_variant_of_the_default_config_parses_as_track_raw_flags():
    import yaml

    from jrmot_train.track_raw import build_parser

    cfg = yaml.safe_load(demo.DEFAULT_CONFIG.read_text())
    assert {"jrmot", "ab3dmot_style"} <= set(cfg["track"]["variants"])
    for spec in [*cfg["track"]["variants"].values(), *cfg["track"]["ablations"].values()]:
        build_parser().parse_args(["--root", "r", "--out", "o", *demo.variant_argv(spec)])


def _fake_stages(calls):
    def ok(name):
        return lambda d: calls.append(name)

    def fail(d):
        calls.append("b")
        raise demo.StageFailed("b broke")

    return [
        demo.Stage("a", ok("a"), (), (), lambda d: True),
        demo.Stage("b", fail, ("a",), (), lambda d: False),
        demo.Stage("c", ok("c"), ("b",), (), lambda d: False),
        demo.Stage("d", ok("d"), ("a",), ("no_such_module_xyz",), lambda d: False),
        demo.Stage("e", ok("e"), ("a",), (), lambda d: False),
    ]


def test_resume_skips_done_stages_and_a_failure_blocks_only_its_dependents(tmp_path, monkeypatch):
    calls: list[str] = []
    monkeypatch.setattr(demo, "STAGES", _fake_stages(calls))
    d = demo.Demo(tmp_path, {})
    demo.run_stages(d, None, True, Console(file=open(tmp_path / "log.txt", "w")))
    assert calls == ["b", "e"]  # a is done (--resume), c needs b, d cannot import its module
    assert d.status["a"].startswith("ok (exists")
    assert d.status["b"] == "failed: b broke"
    assert d.status["c"] == "skipped (needs b)"
    assert d.status["d"].startswith("unavailable: module no_such_module_xyz")
    assert d.status["e"] == "ok"


def test_without_resume_everything_reruns_and_only_selects(tmp_path, monkeypatch):
    calls: list[str] = []
    monkeypatch.setattr(demo, "STAGES", _fake_stages(calls))
    d = demo.Demo(tmp_path, {})
    demo.run_stages(d, {"a", "e"}, False, Console(file=open(tmp_path / "log.txt", "w")))
    assert calls == ["a", "e"]
    assert d.status["b"] == "skipped (not selected)"


def test_a_fresh_run_refuses_a_non_empty_folder(tmp_path):
    (tmp_path / "x").write_text("old")
    with pytest.raises(SystemExit, match="--resume"):
        demo.main(["--out", str(tmp_path)])
    with pytest.raises(SystemExit, match="no such run folder"):
        demo.main(["--resume", str(tmp_path / "missing")])


def test_resume_re_exports_a_model_retrained_after_its_export(tmp_path):
    import torch

    from models.bundle import ExportArtifact, write_bundle

    ck_dir = tmp_path / "train" / "fusion" / "checkpoints"
    ck_dir.mkdir(parents=True)
    old = ck_dir / "epoch_000.ckpt"
    old.write_text("x")
    art = ExportArtifact("fusion", "fusion", {"dim_2d": 2, "dim_3d": 2}, {"w": torch.zeros(1)})
    write_bundle(tmp_path / "bundle", [art], source_checkpoint=old.resolve())
    d = demo.Demo(tmp_path, {})
    done = demo._bundle_has("fusion")
    assert done(d)
    import os

    new = ck_dir / "epoch_009.ckpt"
    new.write_text("y")
    os.utime(new, (old.stat().st_mtime + 10, old.stat().st_mtime + 10))
    assert not done(d)  # the newest checkpoint is not the exported one
    assert not demo._bundle_has("fusion", "detector")(d)


def _report_text(d, tmp_path) -> str:
    from jrmot_train.demo_report import print_report

    path = tmp_path / "report.txt"
    with open(path, "w") as fh:
        print_report(d, Console(file=fh, width=120), [s.name for s in demo.STAGES])
    return path.read_text()


def test_report_prints_the_tables_the_run_has_data_for(tmp_path):
    import json

    d = demo.Demo(tmp_path, {"track": {"split": "test"}})
    d.status, d.seconds = {"generate": "ok", "weights": "failed: offline"}, {"generate": 12.4}
    text = _report_text(d, tmp_path)
    assert "│ generate        │ ok              │ 12      │" in text
    assert "│ train_reid      │ -               │         │" in text
    for absent in ("models (validation", "tracking, test split", "latency per frame"):
        assert absent not in text  # no bundle, no metrics, no timings yet

    d.results["tracking"] = {"jrmot": {"HOTA": 41.234, "MOTA": -2.5, "IDSW": 7}}
    full = tmp_path / "tracks" / "jrmot"
    full.mkdir(parents=True)
    lat = {
        "detector": {"mean_ms": 10.0, "median_ms": 9.0, "calls": 3},
        "reid": {"mean_ms": 2.0, "median_ms": 1.5, "calls": 2},
    }
    seqs = [
        {"latency_ms": lat},
        {"latency_ms": {"detector": dict(lat["detector"], calls=1, mean_ms=20.0, median_ms=19.0)}},
    ]
    (full / "timings.json").write_text(
        json.dumps({"sequences": seqs, "total": {"fps": 3.14159, "frames": 12}})
    )
    text = _report_text(d, tmp_path)
    assert "│ jrmot   │ 41.23 │      │      │ -2.50 │      │    7 │" in text
    # mean weighted by calls: (10 * 3 + 20 * 1) / 4; median of the medians [9, 19]: the upper one
    assert "│ detector │ 12.5 │   19.0 │" in text
    assert "│ reid     │  2.0 │    1.5 │" in text
    assert "end to end: 3.14 frames/s over 12 frames" in text

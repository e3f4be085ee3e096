"""``jrmot-track``'s --out holds exactly one run: staged, swapped in whole, with run_manifest.json."""

from __future__ import annotations

import hashlib
import json

import numpy as np
import pytest

from jrmot_train.track import main as track_main
from tracking.pipeline.output_dir import MANIFEST_NAME, OutputDirError, run_record
from tracking.runners.npz import write_detections_npz
from tracking.types import Detections3D, FrameInput


def _detections(path, shift: float = 0.0) -> None:
    frames = []
    for f in range(5):
        b = np.array([[5.0 + 0.1 * f + shift, 1, 0, 0.8, 0.6, 1.7, 0.0]])
        frames.append(FrameInput(f, Detections3D(b, np.ones(1))))
    write_detections_npz(path, frames)


def _files(folder) -> dict[str, bytes]:
    return {str(p.relative_to(folder)): p.read_bytes() for p in folder.rglob("*") if p.is_file()}


def _npz(inputs, out, *extra) -> int:
    return track_main(["npz", "--detections", str(inputs), "--out", str(out), *extra])


def test_a_run_records_its_settings_and_a_rerun_replaces_the_whole_folder(tmp_path):
    first, second, out = tmp_path / "first", tmp_path / "second", tmp_path / "out"
    _detections(first / "s1.npz")
    _detections(first / "s2.npz")
    _detections(second / "s3.npz")
    assert _npz(first, out, "--set", "lifecycle.n_term=7") == 0
    manifest = json.loads((out / MANIFEST_NAME).read_text())
    assert manifest["tool"] == "jrmot-track" and manifest["mode"] == "npz"
    assert manifest["status"] == "complete" and manifest["output"] == str(out)
    assert manifest["preset"] == "jrdb" and manifest["overrides"] == ["lifecycle.n_term=7"]
    assert manifest["command_line"].startswith("jrmot-track npz --detections ")
    assert manifest["versions"]["numpy"] == np.__version__
    assert manifest["started_utc"] <= manifest["finished_utc"]
    assert (out / "jrdb" / "s1.txt").is_file()

    assert _npz(second, out) == 0
    names = sorted(_files(out))
    assert names == ["jrdb/s3.txt", "kitti/s3.txt", MANIFEST_NAME, "summary.json", "tracks/s3.npz"]
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".")] == []  # no staging left


def test_a_failed_rerun_leaves_the_previous_results_untouched(tmp_path):
    first, second, out = tmp_path / "first", tmp_path / "second", tmp_path / "out"
    _detections(first / "s1.npz")
    assert _npz(first, out) == 0
    before = _files(out)
    _detections(second / "a.npz", shift=1.0)  # tracked, then the run fails on b
    (second / "b.npz").write_bytes(b"not an npz file")
    assert _npz(second, out) == 2  # b's reader error: one line, exit status 2
    assert _files(out) == before
    staged = [p for p in tmp_path.iterdir() if p.name.startswith(".out.staging-")]
    assert len(staged) == 1  # the partial results, kept for a look
    assert (staged[0] / "jrdb" / "a.txt").is_file()
    assert json.loads((staged[0] / MANIFEST_NAME).read_text())["status"] == "failed"


def test_a_folder_that_is_not_a_jrmot_track_output_is_refused(tmp_path):
    inputs, out = tmp_path / "in", tmp_path / "out"
    _detections(inputs / "s1.npz")
    out.mkdir()
    (out / "notes.txt").write_text("mine")
    with pytest.raises(OutputDirError, match=r"out: --out is a non-empty folder"):
        _npz(inputs, out)
    assert _files(out) == {"notes.txt": b"mine"}
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".")] == []


def test_the_record_names_the_bundle_by_its_manifest_sha(tmp_path):
    import argparse

    bundle = tmp_path / "bundle"
    bundle.mkdir()
    (bundle / "manifest.json").write_text('{"schema": 1}')
    args = argparse.Namespace(bundle=bundle, preset="jrdb", set=[], out=tmp_path / "o")
    record = run_record("raw", ["--bundle", str(bundle)], args)
    sha = hashlib.sha256(b'{"schema": 1}').hexdigest()
    assert record["bundle"] == {"path": str(bundle), "manifest_sha256": sha}
    assert record["settings"]["out"] == str(tmp_path / "o")
    json.dumps(record)  # all of it JSON


def test_raw_and_jrdb_modes_are_staged_and_recorded_too(tmp_path):
    from datamodules.sample.config import SampleSetConfig
    from datamodules.sample.generate import generate_sample_set

    root = tmp_path / "jrdb"
    generate_sample_set(root, SampleSetConfig(sequences=1, frames=2, width=376))
    model_free = ["--detector", "labels", "--reid", "histogram", "--box3d", "centroid"]
    model_free += ["--fusion", "concat", "--appearance", "reid", "--device", "cpu"]
    out = tmp_path / "raw"
    assert track_main(["raw", "--root", str(root), "--out", str(out), *model_free]) == 0
    manifest = json.loads((out / MANIFEST_NAME).read_text())
    assert manifest["mode"] == "raw" and manifest["bundle"] is None
    assert manifest["settings"]["detector"] == "labels" and manifest["preset"] == "jrdb"
    assert (out / "timings.json").is_file() and (out / "tracks" / "sample-000_0.npz").is_file()
    out = tmp_path / "from_labels"
    labels = root / "labels" / "labels_3d"
    assert track_main(["jrdb", "--detections", str(labels), "--out", str(out)]) == 0
    assert json.loads((out / MANIFEST_NAME).read_text())["mode"] == "jrdb"
    assert (out / "jrdb" / "sample-000_0.txt").is_file()


def test_raw_mode_names_a_sequence_whose_detections_started_no_track(tmp_path, capsys, caplog):
    """The live pipeline's per-sequence line says NO TRACK REPORTED, and the log says which rule:
    every label box scores 1, under a birth rule of 2."""
    from datamodules.sample.config import SampleSetConfig
    from datamodules.sample.generate import generate_sample_set

    root = tmp_path / "jrdb"
    generate_sample_set(root, SampleSetConfig(sequences=1, frames=3, width=376))
    model_free = ["--detector", "labels", "--reid", "histogram", "--box3d", "centroid"]
    model_free += ["--fusion", "concat", "--appearance", "reid", "--device", "cpu"]
    argv = ["raw", "--root", str(root), "--out", str(tmp_path / "raw"), *model_free]
    with caplog.at_level("WARNING", logger="jrmot.track_raw"):
        assert track_main([*argv, "--set", "lifecycle.birth_min_score=2"]) == 0
    line = next(x for x in capsys.readouterr().out.splitlines() if x.startswith("sample-000_0:"))
    assert line.endswith(", NO TRACK REPORTED (the warning above says why)")
    (warning,) = [r.getMessage() for r in caplog.records if "no track reported" in r.getMessage()]
    assert warning.startswith("sample-000_0: no track reported from ")
    assert "36 outside every track scored under lifecycle.birth_min_score=2;" in warning


def test_raw_mode_marks_a_sequence_whose_scores_do_not_fit_the_score_table(
    tmp_path, capsys, caplog
):
    """``--scores`` with another detector's table (raw scores 5-7) on label boxes that all score
    1: the tracker warns once the sequence has 50 scores, and the sequence's line says so."""
    from datamodules.sample.config import SampleSetConfig
    from datamodules.sample.generate import generate_sample_set

    root = tmp_path / "jrdb"
    generate_sample_set(root, SampleSetConfig(sequences=1, frames=5, width=376))
    table = tmp_path / "scores.yaml"
    table.write_text("Pedestrian: {detector: other, quantiles: [5.0, 6.0, 7.0]}\n")
    model_free = ["--detector", "labels", "--reid", "histogram", "--box3d", "centroid"]
    model_free += ["--fusion", "concat", "--appearance", "reid", "--device", "cpu"]
    argv = ["raw", "--root", str(root), "--out", str(tmp_path / "raw"), *model_free]
    with caplog.at_level("WARNING", logger="tracking.scores"):
        assert track_main([*argv, "--scores", str(table)]) == 0
    line = next(x for x in capsys.readouterr().out.splitlines() if x.startswith("sample-000_0:"))
    assert line.endswith(
        ", SCORES OFF THE PRESET'S DETECTOR SCALE (the warning above says which; --scores)"
    )
    (warning,) = [
        r.getMessage() for r in caplog.records if "SCORE SCALE MISMATCH" in r.getMessage()
    ]
    assert "do not match detector 'other'" in warning and "100.0% of them lie outside" in warning

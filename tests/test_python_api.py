"""The Python API: README's "Python API" code blocks run verbatim (a tiny generated sequence and
a tiny untrained bundle), ``Pipeline.step`` gives the tracks ``jrmot-track raw`` writes, and
``from tracking import Tracker, load_preset`` stays torch-free."""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import torch

from datamodules.sample.config import SampleSetConfig
from datamodules.sample.generate import generate_sample_set
from jrmot_train import track_raw
from models import Pipeline, load_bundle
from models.bundle import write_bundle
from tests.test_e2e_smoke import tiny_artifacts
from tracking import TrackerInputError, TrackSet
from tracking.pipeline.detection_block import PipelineError
from tracking.pipeline.reference import LabelDetector
from tracking.pipeline.run import SequenceTracks
from tracking.sources.jrdb_folder import JrdbFolderSource

ROOT = Path(__file__).resolve().parents[1]
SEQ = "sample-000_0"
FRAMES = 6


def readme_python_blocks(readme: Path = ROOT / "README.md") -> list[str]:
    """The ```python blocks of README's "## Python API" section, in order."""
    text = readme.read_text()
    start = text.index("\n## Python API\n")
    end = text.find("\n## ", start + 1)
    section = text[start : end if end != -1 else len(text)]
    return re.findall(r"```python\n(.*?)```", section, flags=re.DOTALL)


@pytest.fixture(scope="module")
def world(tmp_path_factory):
    """A folder laid out as the README's example expects: data/sample_jrdb and bundle/."""
    threads = torch.get_num_threads()
    torch.set_num_threads(1)  # the suite shares two cores
    base = tmp_path_factory.mktemp("api")
    generate_sample_set(
        base / "data" / "sample_jrdb", SampleSetConfig(sequences=1, frames=FRAMES, width=376)
    )
    write_bundle(base / "bundle", tiny_artifacts())
    yield base
    torch.set_num_threads(threads)


def test_readme_has_the_two_examples():
    blocks = readme_python_blocks()
    assert len(blocks) == 2
    assert "from tracking import" in blocks[0] and "Pipeline.from_bundle" in blocks[1]
    assert all(len(b.strip().splitlines()) <= 15 for b in blocks)


def test_readme_tracker_example_runs_verbatim(capsys):
    namespace: dict = {}
    exec(compile(readme_python_blocks()[0], "README.md (tracker)", "exec"), namespace)
    tracks = namespace["tracks"]
    assert isinstance(tracks, TrackSet)
    # one object walking +0.1 m per frame: one confirmed track, the filter a little behind it
    assert tracks.ids.tolist() == [1] and tracks.confirmed.tolist() == [True]
    np.testing.assert_allclose(tracks.boxes[0, 1:], [1.0, 0.9, 0.8, 0.6, 1.7, 0.0], atol=1e-9)
    assert 5.2 < tracks.boxes[0, 0] <= 5.3
    assert capsys.readouterr().out.startswith("[1] [[5.")


def test_readme_pipeline_example_runs_verbatim(world, monkeypatch, capsys):
    monkeypatch.chdir(world)
    namespace: dict = {}
    exec(compile(readme_python_blocks()[1], "README.md (pipeline)", "exec"), namespace)
    out = capsys.readouterr().out.splitlines()
    assert out[0] == str(sorted(load_bundle(world / "bundle").names))
    assert [int(line.split()[0]) for line in out[1 : 1 + FRAMES]] == list(range(FRAMES))
    assert isinstance(namespace["tracks"], TrackSet)
    timings = namespace["pipeline"].timer.summary_ms()
    assert {"detect", "reid", "frustum3d", "fusion", "track", "frame"} <= set(timings)


def _pipeline(world: Path, detector=None) -> Pipeline:
    root = world / "data" / "sample_jrdb"
    return Pipeline.from_bundle(
        world / "bundle", calibration=root / "calibration", device="cpu", detector=detector
    )


def test_pipeline_gives_the_tracks_jrmot_track_raw_writes(world, tmp_path):
    root = world / "data" / "sample_jrdb"
    source = JrdbFolderSource(root, SEQ)
    # the labels as detections (the untrained detector's boxes have no LiDAR points, so no 3D
    # box and no track); re-id, F-PointNet and fusion come from the bundle
    pipeline = _pipeline(world, LabelDetector(source.seq.labels_2d()))
    tracksets = [pipeline.step(frame) for frame in source]
    ours = SequenceTracks.from_tracksets(SEQ, tracksets, source.frame_ids)
    argv = ["--root", str(root), "--sequences", SEQ, "--bundle", str(world / "bundle")]
    argv += ["--detector", "labels", "--device", "cpu", "--formats", "jrdb", "--out", str(tmp_path)]
    assert track_raw.main(argv) == 0
    theirs = SequenceTracks.load_npz(tmp_path / "tracks" / f"{SEQ}.npz")
    assert len(theirs.ids) > 20  # people were tracked: the comparison is not vacuous
    assert ours.frame_ids == theirs.frame_ids == list(range(FRAMES))
    for name in ("frames", "ids", "boxes", "boxes2d", "scores"):
        np.testing.assert_array_equal(getattr(ours, name), getattr(theirs, name), err_msg=name)


def test_frames_must_increase_until_reset(world):
    pipeline = _pipeline(world)
    frames = list(JrdbFolderSource(world / "data" / "sample_jrdb", SEQ))
    first = pipeline.step(frames[0])
    pipeline.step(frames[3])
    with pytest.raises(TrackerInputError, match="frame 1 given after frame 3"):
        pipeline.step(frames[1])
    pipeline.reset()
    again = pipeline.step(frames[0])
    np.testing.assert_array_equal(again.ids, first.ids)


def test_a_missing_calibration_is_named(world, tmp_path):
    with pytest.raises(PipelineError, match=r"nowhere: field 'calibration': folder not found"):
        Pipeline.from_bundle(world / "bundle", calibration=tmp_path / "nowhere")


def test_tracking_api_imports_no_torch():
    code = (
        "import sys\nfrom tracking import Tracker, load_preset\n"
        "Tracker(load_preset('jrdb'))\n"
        "heavy = sorted({'torch', 'lightning', 'hydra'} & set(sys.modules))\n"
        "assert not heavy, heavy\n"
    )
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    done = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True)
    assert done.returncode == 0, done.stderr


def test_from_bundle_takes_the_appearance_fit_a_preset_asks_for(world, tmp_path):
    """preset jrdb_bench (appearance_calibration: bundle): the tracker gets the bundle's numbers
    for the chosen feature; a bundle without the fit is refused, naming manifest and metric."""
    import dataclasses

    from tracking.config import ConfigError

    calib = world / "data" / "sample_jrdb" / "calibration"
    with pytest.raises(ConfigError, match=r"manifest.json: entry 'fusion' has no metric"):
        Pipeline.from_bundle(world / "bundle", calib, device="cpu", preset="jrdb_bench")
    fit = {"val/llr_temperature_2d": 0.3, "val/llr_offset_2d": 0.9, "val/llr_auc_2d": 0.8}
    arts = [
        dataclasses.replace(a, metrics=fit) if a.name == "fusion" else a for a in tiny_artifacts()
    ]
    write_bundle(tmp_path / "b", arts)
    p = Pipeline.from_bundle(
        tmp_path / "b", calib, device="cpu", preset="jrdb_bench", appearance="reid"
    )
    assert (
        p.tracker.cfg.association.appearance_temperature,
        p.tracker.cfg.association.appearance_offset,
    ) == (0.3, 0.9)

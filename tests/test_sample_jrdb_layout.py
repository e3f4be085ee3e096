"""The JRDB download twin (``jrmot-generate --layout jrdb-download``) and what reads it: the
download's two roots and official names, check-data, the official splits of a partial root,
``jrmot-track raw --split test`` on the test root and its leaderboard output."""

from __future__ import annotations

import argparse
import hashlib
from pathlib import Path

import cv2
import numpy as np
import pytest

from datamodules.sample.cli import main as generate_main
from datamodules.sample.generate import (
    SampleSetError,
    download_config,
    generate_jrdb_download,
)
from jrmot_train import track_raw
from tracking.io.jrdb import JRDBDataset
from tracking.io.jrdb.check import check_jrdb_root
from tracking.io.jrdb.leaderboard import format_leaderboard_2d, format_leaderboard_3d
from tracking.io.jrdb.splits import read_splits
from tracking.pipeline.results import complete_leaderboard, write_sequence_outputs
from tracking.pipeline.run import SequenceTracks

TRAIN = ("bytes-cafe-2019-02-07_0", "huang-2-2019-01-25_0")  # the second is a val sequence
TEST = ("cubberly-auditorium-2019-04-22_1",)


@pytest.fixture(scope="module")
def twin(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("twin") / "jrdb"
    generate_jrdb_download(out, download_config(frames=2), train=TRAIN, test=TEST)
    return out


def test_the_twin_has_the_download_layout(twin: Path) -> None:
    train, test = twin / "train_dataset_with_activity", twin / "test_dataset_without_labels"
    assert sorted(p.name for p in twin.iterdir()) == [
        "generator.json", "test_dataset_without_labels", "train_dataset_with_activity",
    ]  # fmt: skip
    assert not (train / "splits.json").exists() and not (test / "splits.json").exists()
    assert (train / "labels" / "labels_3d").is_dir() and not (test / "labels").exists()
    assert JRDBDataset(train).sequences() == sorted(TRAIN)
    assert JRDBDataset(test).sequences() == list(TEST)
    for root, names in ((train, TRAIN), (test, TEST)):
        cams = sorted(p.name for p in (root / "images").iterdir())
        assert cams == ["image_0", "image_2", "image_4", "image_6", "image_8", "image_stitched"]
        for name in names:
            seq = JRDBDataset(root).sequence(name)
            assert seq.frame_ids == [0, 1]
            pano = cv2.imread(str(seq.image_path(1)))
            assert pano.shape == (480, 3760, 3)  # JRDB's full panorama
            # camera 2 is the panorama's second fifth: the same pixels, up to two JPEG passes
            cam2 = cv2.imread(str(seq.image_path(1, camera=2)))
            assert cam2.shape == (480, 752, 3)
            diff = np.abs(cam2.astype(int) - pano[:, 752:1504].astype(int))
            assert diff.mean() < 3.0
            assert seq.timestamp(1) - seq.timestamp(0) == pytest.approx(1 / 15)
            assert seq.pointcloud_timestamp(1, "lower") == pytest.approx(seq.timestamp(1))


def test_check_data_passes_on_the_twin_and_names_only_the_absent_sequences(twin: Path) -> None:
    report = check_jrdb_root(twin, sequences=[*TRAIN, *TEST])
    assert report.ok, report.format()
    assert report.sequences == dict.fromkeys([*TRAIN, *TEST], 2)
    assert check_jrdb_root(twin / "test_dataset_without_labels", expect="test", sequences=TEST).ok
    # without --sequences every official sequence is expected: only absent ones are problems
    full = check_jrdb_root(twin)
    assert full.problems and all("missing" in p.what for p in full.problems)
    assert not [p for p in full.problems if any(n in p.what for n in (*TRAIN, *TEST))]


def test_a_partial_root_has_the_official_splits_of_its_sequences(twin: Path) -> None:
    train = read_splits(twin / "train_dataset_with_activity")
    assert train == {"train": ["bytes-cafe-2019-02-07_0"], "val": ["huang-2-2019-01-25_0"]}
    assert read_splits(twin / "test_dataset_without_labels") == {"test": list(TEST)}


def _track_args(root: Path, **kw) -> argparse.Namespace:
    args = track_raw.build_parser().parse_args(["--root", str(root), "--out", "unused"])
    for k, v in kw.items():
        setattr(args, k, v)
    return args


def test_track_raw_split_test_on_the_test_root_and_the_leaderboard_guard(twin: Path) -> None:
    test_root = twin / "test_dataset_without_labels"
    assert track_raw._sequences(_track_args(test_root, split="test")) == list(TEST)
    track_raw._require_leaderboard_input(_track_args(test_root, split="test"))
    with pytest.raises(SystemExit, match="not .*'bytes-cafe-2019-02-07_0'"):
        track_raw._require_leaderboard_input(_track_args(twin / "train_dataset_with_activity"))
    with pytest.raises(SystemExit, match="unknown \\['leaderbord'\\]"):
        track_raw._output_formats("jrdb,leaderbord")


def test_leaderboard_output_of_one_sequence_and_the_completion(tmp_path: Path) -> None:
    boxes = np.array([[2.0, 1.0, -0.1, 0.6, 0.5, 1.7, 0.3], [4.0, -1.0, 0.0, 0.7, 0.5, 1.8, -1.0]])
    b2 = np.array([[100.0, 50.0, 140.0, 200.0], [np.nan] * 4])
    tracks = SequenceTracks(
        "huang-2-2019-01-25_1", np.array([0, 1]), np.array([3, 4]), boxes, b2,
        np.array([0.9, 0.8]), [0, 1],
    )  # fmt: skip
    written = write_sequence_outputs(tmp_path, tracks, None, ["leaderboard"])
    lb3, lb2 = written["leaderboard_3d"], written["leaderboard_2d"]
    assert lb3 == tmp_path / "leaderboard" / "3d" / "CIWT" / "data" / "0010.txt"
    assert lb3.read_text() == format_leaderboard_3d([0, 1], [3, 4], boxes, [0.9, 0.8])
    # the row without a 2D box is left out of the 2D file only
    assert lb2.read_text() == format_leaderboard_2d([0], [3], b2[:1], [0.9])
    assert len(lb2.read_text().splitlines()) == 1
    filled = complete_leaderboard(tmp_path)
    assert len(filled) == 26 and "huang-2-2019-01-25_1" not in filled
    for task in ("3d", "2d"):
        data = tmp_path / "leaderboard" / task / "CIWT" / "data"
        assert len(list(data.glob("*.txt"))) == 27
        assert (data / "0000.txt").read_text() == ""
    with pytest.raises(ValueError, match="only for JRDB 2019 test sequences"):
        write_sequence_outputs(
            tmp_path, SequenceTracks("huang-2-2019-01-25_0"), None, ["leaderboard"]
        )


def _digest(root: Path) -> dict[str, str]:
    return {
        str(p.relative_to(root)): hashlib.sha256(p.read_bytes()).hexdigest()
        for p in sorted(root.rglob("*"))
        if p.is_file()
    }


def test_same_request_same_bytes_and_bad_requests(tmp_path: Path) -> None:
    small = download_config(frames=1, width=752)
    one = dict(train=TRAIN[:1], test=TEST)
    generate_jrdb_download(tmp_path / "a", small, **one)
    generate_jrdb_download(tmp_path / "b", small, **one)
    assert _digest(tmp_path / "a") == _digest(tmp_path / "b")
    with pytest.raises(SampleSetError, match="holds a generated JRDB download"):
        generate_jrdb_download(tmp_path / "a", small, **one)
    generate_jrdb_download(tmp_path / "a", small, overwrite=True, **one)
    with pytest.raises(SampleSetError, match=r"not JRDB 2019 test sequence names"):
        generate_jrdb_download(tmp_path / "c", small, train=TRAIN, test=TRAIN)
    (tmp_path / "mine").mkdir()
    (tmp_path / "mine" / "notes.txt").write_text("x")
    with pytest.raises(SampleSetError, match="nothing was removed"):
        generate_jrdb_download(tmp_path / "mine", small, overwrite=True, **one)
    assert (tmp_path / "mine" / "notes.txt").is_file()
    assert generate_main(["--layout", "jrdb-download", "--out", str(tmp_path / "d"),
                          "--sequences", "3"]) == 2  # fmt: skip


def test_the_default_twin_is_full_resolution_with_val_and_test_names() -> None:
    from datamodules.sample.generate import DOWNLOAD_TEST_SEQUENCES, DOWNLOAD_TRAIN_SEQUENCES
    from tracking.io.jrdb.sequences import JRDB_TEST_SEQUENCES, JRDB_VAL_SEQUENCES

    cfg = download_config()
    assert (cfg.width, cfg.height) == (3760, 480)
    assert set(DOWNLOAD_TRAIN_SEQUENCES) & set(JRDB_VAL_SEQUENCES)
    assert set(DOWNLOAD_TRAIN_SEQUENCES) - set(JRDB_VAL_SEQUENCES)
    assert set(DOWNLOAD_TEST_SEQUENCES) <= set(JRDB_TEST_SEQUENCES)

"""``jrmot-check-data`` on small JRDB-layout folders written with the project's own writers."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

from datamodules.sample.config import SampleSetConfig
from datamodules.sample.generate import calibration_for
from jrmot_train.check_data import main as check_main
from tracking.io.jrdb import (
    JRDBBoxes2D,
    JRDBBoxes3D,
    write_image_timestamps,
    write_jrdb_calibration,
    write_labels_2d,
    write_labels_3d,
    write_pcd,
    write_pointcloud_timestamps,
)
from tracking.io.jrdb.check import check_jrdb_root
from tracking.io.jrdb.sequences import (
    JRDB_TEST_SEQUENCES,
    JRDB_TRAIN_SEQUENCES,
    TEST_ROOT_NAME,
    TRAIN_ROOT_NAME,
)

TRAIN = list(JRDB_TRAIN_SEQUENCES[:2])
TEST = list(JRDB_TEST_SEQUENCES[:2])
FRAMES = 3


def write_root(root: Path, names: list[str], labelled: bool) -> Path:
    """A JRDB-layout root: calibration, FRAMES stitched images, both scans, both timestamp files
    and (``labelled``) 3D and stitched 2D labels of one person per frame, for each sequence."""
    write_jrdb_calibration(root / "calibration", calibration_for(SampleSetConfig()))
    scan = {"x": np.array([1.0, 2.0], np.float32), "y": np.zeros(2, np.float32),
            "z": np.zeros(2, np.float32), "intensity": np.ones(2, np.float32)}  # fmt: skip
    for seq in names:
        for f in range(FRAMES):
            img = root / "images" / "image_stitched" / seq / f"{f:06d}.jpg"
            img.parent.mkdir(parents=True, exist_ok=True)
            img.write_bytes(b"\xff\xd8\xff\xd9")  # never decoded by the check
            for lidar in ("upper_velodyne", "lower_velodyne"):
                write_pcd(root / "pointclouds" / lidar / seq / f"{f:06d}.pcd", scan)
        stamps = {f: 100.0 + f / 15 for f in range(FRAMES)}
        write_image_timestamps(root / "timestamps" / seq / "frames_img.json", seq, stamps)
        write_pointcloud_timestamps(
            root / "timestamps" / seq / "frames_pc.json",
            seq,
            {"upper_velodyne": stamps, "lower_velodyne": stamps},
        )
        if labelled:
            one3d = JRDBBoxes3D(np.array(["pedestrian:1"]), np.array([1]),
                                np.array([[3.0, 0.0, 0.0, 0.6, 0.5, 1.7, 0.1]]),
                                np.array([40]), np.array([np.nan]))  # fmt: skip
            one2d = JRDBBoxes2D(np.array(["pedestrian:1"]), np.array([1]),
                                np.array([[1800.0, 100.0, 1900.0, 400.0]]),
                                np.array([0]), np.array([False]))  # fmt: skip
            write_labels_3d(
                root / "labels" / "labels_3d" / f"{seq}.json", dict.fromkeys(range(FRAMES), one3d)
            )
            write_labels_2d(
                root / "labels" / "labels_2d_stitched" / f"{seq}.json",
                dict.fromkeys(range(FRAMES), one2d),
            )
    return root


@pytest.fixture
def download(tmp_path: Path) -> Path:
    write_root(tmp_path / "jrdb" / TRAIN_ROOT_NAME, TRAIN, labelled=True)
    write_root(tmp_path / "jrdb" / TEST_ROOT_NAME, TEST, labelled=False)
    return tmp_path / "jrdb"


def test_a_complete_partial_download_is_ok(download: Path) -> None:
    report = check_jrdb_root(download)
    # the full official lists are expected by default: 25 + 25 sequences are missing
    assert not report.ok
    assert check_jrdb_root(download, sequences=TRAIN + TEST).ok
    report = check_jrdb_root(download / TRAIN_ROOT_NAME, sequences=TRAIN)
    assert report.ok, report.format()
    assert report.sequences == dict.fromkeys(TRAIN, FRAMES)
    report = check_jrdb_root(download / TEST_ROOT_NAME, expect="test", sequences=TEST)
    assert report.ok, report.format()


def test_the_default_expects_every_official_sequence(download: Path) -> None:
    report = check_jrdb_root(download / TRAIN_ROOT_NAME)
    missing = [
        p for p in report.problems if "images/image_stitched" in p.where and "missing" in p.what
    ]
    assert len(missing) == len(JRDB_TRAIN_SEQUENCES) - len(TRAIN)
    assert f"sequence {JRDB_TRAIN_SEQUENCES[5]} missing" in report.format()


def test_every_problem_is_named_in_one_report(download: Path) -> None:
    train = download / TRAIN_ROOT_NAME
    # 1. a missing sequence folder
    lower = train / "pointclouds" / "lower_velodyne" / TRAIN[1]
    for p in lower.iterdir():
        p.unlink()
    lower.rmdir()
    # 2. a missing calibration key
    defaults = train / "calibration" / "defaults.yaml"
    tree = yaml.safe_load(defaults.read_text())
    del tree["calibrated"]["lidar_upper_to_rgb"]["translation"]
    defaults.write_text(yaml.safe_dump(tree))
    # 3. a label file that does not parse
    bad = train / "labels" / "labels_3d" / f"{TRAIN[0]}.json"
    tree = json.loads(bad.read_text())
    tree["labels"]["000001.pcd"][0]["label_id"] = "pedestrian"
    bad.write_text(json.dumps(tree))
    # 4. one frame fewer in one velodyne
    (train / "pointclouds" / "upper_velodyne" / TRAIN[0] / "000002.pcd").unlink()

    report = check_jrdb_root(download, sequences=None)
    text = report.format()
    lines = {str(p) for p in report.problems}
    assert f"{train / 'pointclouds' / 'lower_velodyne'}: sequence {TRAIN[1]} missing" in lines
    assert (
        f"{defaults}: field 'calibrated.lidar_upper_to_rgb.translation': missing calibration key"
        in lines
    )
    assert any(str(bad) in line and "frame 1" in line and "label_id" in line for line in lines), (
        text
    )
    assert any(
        line.startswith(f"{TRAIN[0]}: frame counts differ")
        and "pointclouds/upper_velodyne: 2 frames, missing 1 (first 000002)" in line
        for line in lines
    ), text
    assert "Traceback" not in text


def test_a_test_root_given_as_train_root_is_named(download: Path) -> None:
    report = check_jrdb_root(download / TEST_ROOT_NAME)  # expect defaults to train
    assert len(report.problems) == 1
    assert "this is a JRDB test root" in report.problems[0].what
    assert report.problems[0].where == str(download / TEST_ROOT_NAME)


def test_a_train_root_given_as_test_root_and_a_missing_half_of_the_download(download: Path) -> None:
    report = check_jrdb_root(download / TRAIN_ROOT_NAME, expect="test")
    assert [p.what.split(";")[0] for p in report.problems] == [
        "this is a JRDB train root (labels/, train sequence names)"
    ]
    test_root = download / TEST_ROOT_NAME
    test_root.rename(download.parent / "elsewhere")
    report = check_jrdb_root(download, sequences=[*TRAIN, "my-room_0"])
    assert [str(p) for p in report.problems] == [
        "my-room_0: not a JRDB 2019 train or test sequence",
        f"{test_root}: missing (the download's test root)",
    ]


def test_unknown_and_misplaced_names(tmp_path: Path) -> None:
    root = write_root(tmp_path / "r", [TRAIN[0], "my-own-sequence"], labelled=True)
    report = check_jrdb_root(root, sequences=[TRAIN[0], TEST[0]])
    assert f"{TEST[0]}: not a JRDB 2019 train sequence (it is a test one)" in {
        str(p) for p in report.problems
    }
    full = check_jrdb_root(root)
    assert any(
        p.where.endswith("my-own-sequence") and "unknown sequence" in p.what for p in full.problems
    )


def test_not_a_folder(tmp_path: Path) -> None:
    report = check_jrdb_root(tmp_path / "nowhere")
    assert [str(p) for p in report.problems] == [f"{tmp_path / 'nowhere'}: not a folder"]


def test_cli_exit_status_and_one_report(download: Path, capsys) -> None:
    train = download / TRAIN_ROOT_NAME
    assert check_main([str(train), "--sequences", ",".join(TRAIN)]) == 0
    assert "OK: nothing missing or wrong" in capsys.readouterr().out
    (train / "calibration" / "cameras.yaml").unlink()
    assert check_main([str(train), "--sequences", ",".join(TRAIN)]) == 1
    out = capsys.readouterr().out
    assert "1 problem(s):" in out and "cameras.yaml not found" in out


def test_cli_runs_as_a_module_from_another_folder(download: Path, tmp_path: Path) -> None:
    env = {**os.environ, "PYTHONPATH": str(Path(__file__).resolve().parents[1])}
    run = subprocess.run(
        [sys.executable, "-m", "jrmot_train.check_data", str(download / TEST_ROOT_NAME)],
        cwd=tmp_path, env=env, capture_output=True, text=True, timeout=120,
    )  # fmt: skip
    assert run.returncode == 1
    assert "this is a JRDB test root" in run.stdout
    assert "Traceback" not in run.stdout + run.stderr


def test_the_real_jrdb_frame_passes_calibration_and_frame_checks(shared_data: Path) -> None:
    root = shared_data / "jrdb" / "sample_frame"  # one real frame: no labels, no timestamps
    report = check_jrdb_root(root, sequences=["bytes-cafe-2019-02-07_0"])
    assert report.sequences == {"bytes-cafe-2019-02-07_0": 1}
    assert sorted(p.where for p in report.problems) == sorted(
        str(root / rel) for rel in ("labels/labels_3d", "labels/labels_2d_stitched", "timestamps")
    )

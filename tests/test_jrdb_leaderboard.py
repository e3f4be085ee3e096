"""JRDB leaderboard files (tracking.io.jrdb.leaderboard): naming by sequence index, exact rows."""

from __future__ import annotations

import logging
from pathlib import Path

import numpy as np
import pytest

from tracking.io.jrdb.leaderboard import (
    complete_submission,
    format_leaderboard_2d,
    format_leaderboard_3d,
    leaderboard_path,
    submission_3d_from_results,
    write_leaderboard_2d,
    write_leaderboard_3d,
)
from tracking.io.jrdb.sequences import JRDB_TEST_SEQUENCES

BOXES_3D = np.array([
    [3.0, 1.0, -0.2, 0.6, 0.5, 1.7, 0.5],   # frame 0, track 7
    [-2.0, 4.0, 0.1, 0.8, 0.4, 1.6, -3.0],  # frame 0, track 2
    [3.1, 1.0, -0.2, 0.6, 0.5, 1.7, 0.5],   # frame 1, track 7
])  # fmt: skip


def test_file_naming_by_test_index(tmp_path: Path) -> None:
    assert leaderboard_path(tmp_path, "cubberly-auditorium-2019-04-22_1") == (
        tmp_path / "CIWT" / "data" / "0000.txt"
    )
    assert leaderboard_path(tmp_path, "tressider-2019-04-26_3").name == "0026.txt"
    assert leaderboard_path(tmp_path, "huang-2-2019-01-25_1").name == "0010.txt"
    with pytest.raises(KeyError):
        leaderboard_path(tmp_path, "my-room_0")


def test_3d_rows_exact() -> None:
    text = format_leaderboard_3d([0, 0, 1], [7, 2, 7], BOXES_3D, [0.9, 0.5, 0.8])
    assert text.splitlines() == [
        "0 2 Pedestrian 0 0 -1 -1 -1 -1 -1 -4.000000 0.700000 -2.000000 1.600000 0.800000 "
        "0.400000 3.000000 0.500000",
        "0 7 Pedestrian 0 0 -1 -1 -1 -1 -1 -1.000000 1.050000 3.000000 1.700000 0.600000 "
        "0.500000 -0.500000 0.900000",
        "1 7 Pedestrian 0 0 -1 -1 -1 -1 -1 -1.000000 1.050000 3.100000 1.700000 0.600000 "
        "0.500000 -0.500000 0.800000",
    ]


def _toolkit_3d_columns(box: dict) -> list[float]:
    """The JRDB toolkit's convert_3d (prediction branch), from a labels_3d JSON box dict."""
    rot = box["rot_z"]
    ry = -rot if rot < np.pi else 2 * np.pi - rot
    return [-box["cy"], -box["cz"] + box["h"] / 2, box["cx"], box["h"], box["l"], box["w"], ry]


def test_3d_columns_match_the_toolkit_converter() -> None:
    rng = np.random.default_rng(0)
    boxes = np.column_stack([
        rng.uniform(-20, 20, (50, 3)), rng.uniform(0.3, 2.0, (50, 3)), rng.uniform(-np.pi, np.pi, 50)
    ])  # fmt: skip
    text = format_leaderboard_3d(np.zeros(50), np.arange(50), boxes)
    got = np.array([[float(c) for c in line.split()[10:17]] for line in text.splitlines()])
    keys = ("cx", "cy", "cz", "l", "w", "h", "rot_z")
    want = np.array([_toolkit_3d_columns(dict(zip(keys, b, strict=True))) for b in boxes])
    assert np.allclose(got[:, :6], want[:, :6], atol=1e-6)
    # the same angle (the toolkit leaves -rot_z in (-pi, pi], ours in [-pi, pi))
    assert np.allclose(np.cos(got[:, 6] - want[:, 6]), 1.0, atol=1e-9)


def test_3d_size_orders() -> None:
    conv = format_leaderboard_3d([0], [7], BOXES_3D[:1]).split()[13:16]
    iou = format_leaderboard_3d([0], [7], BOXES_3D[:1], size_order="iou").split()[13:16]
    assert conv == ["1.700000", "0.600000", "0.500000"]  # h l w
    assert iou == ["0.500000", "1.700000", "0.600000"]  # w h l
    with pytest.raises(ValueError, match="size_order"):
        format_leaderboard_3d([0], [7], BOXES_3D[:1], size_order="kitti")


def test_3d_rejects_non_finite_and_negative_ids() -> None:
    bad = BOXES_3D.copy()
    bad[1, 0] = np.nan
    with pytest.raises(ValueError, match=r"row 1 \(frame 0, track 2\)"):
        format_leaderboard_3d([0, 0, 1], [7, 2, 7], bad)
    with pytest.raises(ValueError, match="row 0"):
        format_leaderboard_3d([0], [-1], BOXES_3D[:1])


def test_2d_rows_exact_seam_box_kept_and_unprojectable_rows_left_out(caplog) -> None:
    boxes = np.array([
        [3700.0, 100.0, 3800.0, 300.0],  # across the seam: x2 > 3760
        [np.nan, np.nan, np.nan, np.nan],
        [10.25, 20.5, 60.25, 140.5],
    ])  # fmt: skip
    with caplog.at_level(logging.WARNING):
        text = format_leaderboard_2d([3, 3, 2], [1, 2, 1], boxes, [0.9, 0.8, 0.7])
    assert text.splitlines() == [
        "2 1 Pedestrian 0 0 -1 10.25 20.50 50.00 120.00 -1 -1 -1 -1 -1 -1 -1 0.700000",
        "3 1 Pedestrian 0 0 -1 3700.00 100.00 100.00 200.00 -1 -1 -1 -1 -1 -1 -1 0.900000",
    ]
    assert "1 of 3 rows without a finite box left out" in caplog.text


def test_writers_and_completion(tmp_path: Path) -> None:
    seq = JRDB_TEST_SEQUENCES[3]
    p3 = write_leaderboard_3d(tmp_path / "3d", seq, [0], [1], BOXES_3D[:1], [0.5])
    assert p3 == tmp_path / "3d" / "CIWT" / "data" / "0003.txt"
    assert p3.read_text() == format_leaderboard_3d([0], [1], BOXES_3D[:1], [0.5])
    assert len(p3.read_text().split()) == 18  # TrackEval: 17 KITTI columns + score
    p2 = write_leaderboard_2d(tmp_path / "2d", seq, [0], [1], [[1.0, 2.0, 3.0, 5.0]])
    assert p2.read_text().split()[6:10] == ["1.00", "2.00", "2.00", "3.00"]
    filled = complete_submission(tmp_path / "3d")
    assert len(filled) == 26 and seq not in filled
    files = sorted(p.name for p in (tmp_path / "3d" / "CIWT" / "data").iterdir())
    assert files == [f"{i:04d}.txt" for i in range(27)]
    assert p3.read_text() != ""  # kept


def test_submission_from_our_result_files(tmp_path: Path) -> None:
    from tracking.io.jrdb.results import JRDBTracks, write_jrdb_tracking_file

    seq = JRDB_TEST_SEQUENCES[5]
    tracks = JRDBTracks.from_arrays([0, 0, 1], [7, 2, 7], BOXES_3D, [0.9, 0.5, 0.8])
    write_jrdb_tracking_file(tmp_path / "res" / f"{seq}.txt", tracks)
    assert submission_3d_from_results(tmp_path / "res", tmp_path / "sub") == [seq]
    got = (tmp_path / "sub" / "CIWT" / "data" / "0005.txt").read_text()
    want = format_leaderboard_3d([0, 0, 1], [7, 2, 7], BOXES_3D, [0.9, 0.5, 0.8])
    assert got == want  # through our 6-decimal result file and back, the same text
    assert len(list((tmp_path / "sub" / "CIWT" / "data").iterdir())) == 27

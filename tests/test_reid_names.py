"""Re-id crop names: identity/camera parsing per dataset, unlabelled crops, a folder scan."""

from __future__ import annotations

import logging

import pytest

from datamodules.reid_names import ReidName, parse_reid_filename, scan_reid_crops, unlabelled_reason


@pytest.mark.parametrize(
    ("name", "expected"),
    [
        ("0051_c3s1_005551_00.jpg", ReidName("market", 51, 3)),
        ("data/0001_c7_f0106449.jpg", ReidName("duke", 1, 7)),
        ("0367_010_10_0303noon_0606_2.jpg", ReidName("msmt17", 367, 10)),
        ("2744_037_06_0114noon_0915_0_ex.jpg", ReidName("msmt17", 2744, 6)),
        ("0000_c3s1_107067_00.jpg", None),
        ("-1_c1s1_000401_03.jpg", None),
        ("b0280_c3s3_065619_00.jpg", None),
        ("back0100_c3s2_115894_00.jpg", None),
        ("l0155_c3s1_025176_00.jpg", None),
        ("045_388_gan0734_c3s2_064678_06.jpg", None),
        ("c1s1_001051.jpg", None),
        ("00.jpg", None),
    ],
)
def test_parse_names(name, expected):
    assert parse_reid_filename(name) == expected


def test_reasons_and_identity_key():
    assert [unlabelled_reason(n) for n in ("gan_x.jpg", "b0001_c1s1_000001_00.jpg", "x.jpg")] == [
        "generated",
        "edited",
        "unnamed",
    ]
    assert ReidName("duke", 51, 2).identity == "duke:0051" != ReidName("market", 51, 2).identity


def test_scan_dedupes_and_counts(tmp_path, caplog):
    for rel in ("a/0051_c3s1_005551_00.jpg", "b/0051_c3s1_005551_00.jpg", "b/0051_c4s1_005526_00.jpg",
                "b/0051_c2_f0000001.jpg", "b/bb.jpg", "b/notes.txt"):  # fmt: skip
        (tmp_path / rel).parent.mkdir(parents=True, exist_ok=True)
        (tmp_path / rel).write_bytes(b"")
    with caplog.at_level(logging.INFO):
        crops = scan_reid_crops(tmp_path)
    assert [p.name for p in crops.paths] == [
        "0051_c3s1_005551_00.jpg", "0051_c2_f0000001.jpg", "0051_c4s1_005526_00.jpg",
    ]  # fmt: skip
    assert crops.identities == ["duke:0051", "market:0051"]
    assert crops.label.tolist() == [1, 0, 1] and crops.camera.tolist() == [3, 2, 4]
    assert crops.skipped == {"duplicate": 1, "unnamed": 1} and "left out" in caplog.text
    with pytest.raises(FileNotFoundError, match="re-id crop folder not found"):
        scan_reid_crops(tmp_path / "none")


@pytest.mark.data
def test_real_crops(shared_data):
    crops = scan_reid_crops(shared_data / "reid_crops")
    assert len(crops) == 87 and len(crops.identities) == 83
    assert crops.skipped == {
        "distractor": 2,
        "duplicate": 3,
        "edited": 13,
        "generated": 11,
        "unnamed": 22,
    }
    pairs = {}
    for label, cam in zip(crops.label.tolist(), crops.camera.tolist(), strict=True):
        pairs.setdefault(crops.identities[label], []).append(cam)
    multi = {k: sorted(v) for k, v in pairs.items() if len(v) > 1}
    # every identity seen twice is seen by two cameras: the cross-camera pairs a re-id test needs
    assert multi == {
        "market:0001": [1, 6],
        "market:0051": [3, 4],
        "market:1285": [1, 2],
        "msmt17:2744": [6, 12],
    }

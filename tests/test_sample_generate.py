"""The generated set on disk: JRDB layout read back through the JRDB readers, determinism, CLI."""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

import cv2
import numpy as np
import pytest

from datamodules.sample import SampleSetConfig, SampleSetError, generate_sample_set
from datamodules.sample.cli import main
from datamodules.sample.generate import assign_splits
from datamodules.sample.rig import JRDB_LIDARS, stitched_camera
from tracking.geometry.boxes import points_in_boxes3d
from tracking.geometry.frustum import cylindrical_frustum_mask
from tracking.io.jrdb import JRDBDataset

TINY = SampleSetConfig(sequences=3, frames=4, width=376, seed=3, walkers=(6, 8))


@pytest.fixture(scope="module")
def tiny_set(tmp_path_factory) -> tuple[Path, dict]:
    root = tmp_path_factory.mktemp("sample") / "set"
    return root, generate_sample_set(root, TINY)


def _digest(root: Path) -> dict[str, str]:
    return {
        str(p.relative_to(root)): hashlib.sha256(p.read_bytes()).hexdigest()
        for p in sorted(root.rglob("*"))
        if p.is_file()
    }


def test_layout_reads_back_through_the_jrdb_readers(tiny_set):
    root, summary = tiny_set
    ds = JRDBDataset(root)
    names = ["sample-000_0", "sample-001_0", "sample-002_0"]
    assert ds.sequences() == names
    calib = ds.calibration()
    cam, want = calib.stitched_camera(), stitched_camera(TINY)
    assert (cam.width, cam.height) == (376, 48)
    assert cam.focal_v == pytest.approx(want.focal_v) and cam.v0 == pytest.approx(want.v0)
    for m in JRDB_LIDARS:
        np.testing.assert_allclose(
            calib.lidar_to_base(m.name).matrix(), m.to_base().matrix(), atol=1e-12
        )
    upper = calib.lidar_to_base("upper").matrix()
    np.testing.assert_allclose(upper[:3, 3], [0.0, 0.0, 0.33529], atol=1e-12)
    assert np.arctan2(upper[1, 0], upper[0, 0]) == pytest.approx(0.085)

    for name in names:
        seq = ds.sequence(name)
        assert seq.frame_ids == [0, 1, 2, 3]
        l3, l2 = seq.labels_3d(), seq.labels_2d()
        assert sorted(l3) == sorted(l2) == [0, 1, 2, 3]
        assert seq.timestamp(1) - seq.timestamp(0) == pytest.approx(1 / 15)
        img = cv2.imread(str(seq.image_path(0)))
        assert img.shape == (48, 376, 3)
        cloud = seq.pointcloud(0, "upper")
        assert cloud.fields == ("x", "y", "z", "intensity", "ring")
        assert b"DATA binary_compressed" in seq.pointcloud_path(0, "upper").read_bytes()[:400]
        assert summary["sequences"][name]["labels_3d"] == sum(len(v) for v in l3.values())
        for f in seq.frame_ids:
            assert all(s.startswith("pedestrian:") for s in l3[f].label_id)
            np.testing.assert_array_equal(
                [int(s.split(":")[1]) for s in l2[f].label_id], l2[f].track_id
            )
            # the same people in 2D and 3D (3D needs LiDAR returns, 2D visible pixels)
            both = set(l3[f].track_id) & set(l2[f].track_id)
            assert len(both) >= 0.6 * max(len(l3[f]), len(l2[f]))


def test_written_points_and_boxes_agree(tiny_set):
    root, _ = tiny_set
    ds = JRDBDataset(root)
    calib = ds.calibration()
    cam = calib.stitched_camera()
    seq = ds.sequence("sample-001_0")
    l3, l2 = seq.labels_3d(), seq.labels_2d()
    checked = 0
    for f in seq.frame_ids:
        pts = seq.frame_points(f, calib)[:, :3]
        inside = points_in_boxes3d(pts, l3[f].boxes)
        for k, n in enumerate(l3[f].num_points):
            # range noise can push a return just out of the box; floor returns add a few
            assert inside[k].sum() >= 0.9 * n
            tid = l3[f].track_id[k]
            if tid in l2[f].track_id:
                box2d = l2[f].boxes[list(l2[f].track_id).index(tid)]
                in_frustum = cylindrical_frustum_mask(cam, pts, box2d + [-1, -1, 1, 1])
                b = l3[f].boxes[k]
                body = inside[k] & (pts[:, 2] > b[2] - b[5] / 2 + 0.1)  # not the floor under it
                v = cam.project(pts)[0][:, 1]
                body &= (v >= 0) & (v <= cam.height)  # 2D boxes are clipped to the image
                assert in_frustum[body].mean() >= 0.9
            checked += n
    assert checked > 100


def test_same_seed_same_bytes_other_seed_other_bytes(tiny_set, tmp_path):
    root, _ = tiny_set
    again = tmp_path / "again"
    generate_sample_set(again, TINY)
    assert _digest(root) == _digest(again)
    other = tmp_path / "other"
    cfg = SampleSetConfig(sequences=1, frames=2, width=376, seed=4)
    generate_sample_set(other, cfg)
    a, b = _digest(root), _digest(other)
    key = "images/image_stitched/sample-000_0/000000.jpg"
    assert a[key] != b[key]


def test_splits_and_generator_json(tiny_set):
    root, summary = tiny_set
    splits = json.loads((root / "splits.json").read_text())
    assert splits == summary["splits"]
    assert sorted(sum(splits.values(), [])) == ["sample-000_0", "sample-001_0", "sample-002_0"]
    assert len(splits["val"]) == 1 and len(splits["test"]) == 1
    cfg = SampleSetConfig.from_dict(json.loads((root / "generator.json").read_text()))
    assert cfg == TINY
    six = assign_splits([f"s{i}" for i in range(6)], SampleSetConfig(seed=0))
    assert [len(six[k]) for k in ("train", "val", "test")] == [4, 1, 1]
    assert assign_splits(["a", "b"], SampleSetConfig())["val"] in (["a"], ["b"])


def test_bad_requests_name_what_is_wrong(tmp_path):
    with pytest.raises(ValueError, match="width must be even"):
        generate_sample_set(tmp_path / "x", SampleSetConfig(width=377))
    with pytest.raises(ValueError, match="sequences must be >= 1"):
        generate_sample_set(tmp_path / "x", SampleSetConfig(sequences=0))
    with pytest.raises(ValueError, match="person_height: low 2.0 > high 1.5"):
        generate_sample_set(tmp_path / "x", SampleSetConfig(person_height=(2.0, 1.5)))
    a_file = tmp_path / "file"
    a_file.write_text("x")
    with pytest.raises(SampleSetError, match="is not a folder"):
        generate_sample_set(a_file, SampleSetConfig(sequences=1, frames=1, width=128))
    foreign = tmp_path / "foreign"
    foreign.mkdir()
    (foreign / "thesis.tex").write_text("x")
    with pytest.raises(SampleSetError, match="holds no generator.json"):
        generate_sample_set(foreign, SampleSetConfig(sequences=1, frames=1, width=128))
    with pytest.raises(ValueError, match="unknown fields"):
        SampleSetConfig.from_dict({"sequencs": 2})


def test_cli(tmp_path, capsys):
    out = tmp_path / "cli"
    rc = main(["--out", str(out), "--sequences", "1", "--frames", "2", "--width", "128", "--quiet",
               "--set", "walkers=[2,3]", "--preview", str(tmp_path / "p.png")])  # fmt: skip
    assert rc == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["frames"] == 2 and (out / "splits.json").is_file()
    assert cv2.imread(str(tmp_path / "p.png")).shape[1] == 1200
    assert json.loads((out / "generator.json").read_text())["walkers"] == [2, 3]
    assert main(["--out", str(out), "--width", "127", "--quiet"]) == 2
    assert "width must be even" in capsys.readouterr().err
    assert main(["--out", str(out), "--set", "nope=1"]) == 2

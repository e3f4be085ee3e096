"""Smoke test of ``jrmot-track raw``: a tiny generated sequence, a tiny untrained bundle, every output.

Untrained models detect nonsense; this test checks the plumbing (bundle -> stages -> tracker ->
files -> pictures -> timings, rosbag input, bad input), not accuracy (the demo measures that).
"""

from __future__ import annotations

import json

import numpy as np
import pytest
import torch

from datamodules.sample.config import SampleSetConfig
from datamodules.sample.generate import generate_sample_set
from jrmot_train import track_raw
from models.bundle import BundleError, ExportArtifact, write_bundle
from tracking.pipeline.run import SequenceTracks

SEQ = "sample-000_0"


def tiny_artifacts() -> list[ExportArtifact]:
    from models.detection import build_detector
    from models.fpointnet import build_fpointnet
    from models.fusion import build_fusion
    from models.reid import build_reid

    torch.manual_seed(0)
    det_cfg = {
        "family": "yolo",
        "arch": "yolov3-tiny",
        "num_classes": 1,
        "input_size": [96, 320],
        "score_thresh": 0.0,
        "max_detections": 6,
    }
    reid_cfg = {"backbone": "resnet18", "num_classes": 0, "num_stripes": 4, "local_dim": 16}
    fp_cfg = {
        "class_names": ["pedestrian"],
        "size_clusters": [[0.6, 0.6, 1.7]],
        "in_channels": 4,
        "num_object_points": 32,
        "feature_dim": 16,
        "num_heading_bins": 4,
    }
    reid = build_reid(**reid_cfg)
    with torch.no_grad():
        dim_2d = reid(torch.zeros(1, 3, 32, 16)).global_features.shape[1]
    fus_cfg = {"dim_2d": int(dim_2d), "dim_3d": 16, "hidden": [16, 16], "out_dim": 8}
    mk = [
        (
            "detector",
            "detector",
            build_detector(**dict(det_cfg)),
            det_cfg,
            {"tiling": {"tile_width": 0, "overlap": 32}},
        ),
        (
            "reid",
            "reid",
            reid,
            reid_cfg,
            {"input_hw": [32, 16], "mean": [0.5] * 3, "std": [0.25] * 3, "pixel_range": 255},
        ),
        (
            "fpointnet",
            "fpointnet",
            build_fpointnet(**fp_cfg),
            fp_cfg,
            {"num_points": 64, "min_points": 3, "intensity_scale": 1 / 255},
        ),
        ("fusion", "fusion", build_fusion(**fus_cfg), fus_cfg, {}),
    ]
    return [
        ExportArtifact(name, kind, cfg, m.state_dict(), norm) for name, kind, m, cfg, norm in mk
    ]


@pytest.fixture(scope="module")
def world(tmp_path_factory):
    threads = torch.get_num_threads()
    torch.set_num_threads(1)  # the suite shares two cores; oversubscribed threads crawl
    base = tmp_path_factory.mktemp("smoke")
    root = base / "sample_jrdb"
    generate_sample_set(root, SampleSetConfig(sequences=1, frames=6, width=376))
    bundle = write_bundle(base / "bundle", tiny_artifacts())
    yield root, bundle
    torch.set_num_threads(threads)


def test_raw_mode_writes_tracks_results_pictures_and_timings(world, tmp_path):
    root, bundle = world
    out = tmp_path / "out"
    rc = track_raw.main(
        [
            "--root",
            str(root),
            "--sequences",
            SEQ,
            "--bundle",
            str(bundle),
            "--out",
            str(out),
            "--device",
            "cpu",
            "--bev",
            "--panorama",
            "--save-detections",
            "--score-threshold",
            "0",
        ]
    )
    assert rc == 0
    tracks = SequenceTracks.load_npz(out / "tracks" / f"{SEQ}.npz")
    assert tracks.frame_ids == list(range(6))
    assert (out / "jrdb" / f"{SEQ}.txt").exists() and (out / "kitti" / f"{SEQ}.txt").exists()
    assert len(list((out / "pictures" / SEQ / "bev").glob("*.png"))) == 6
    assert len(list((out / "pictures" / SEQ / "panorama").glob("*.png"))) == 6
    with np.load(out / "detections" / f"{SEQ}.npz") as d:
        assert d["boxes2d"].shape[1] == 4 if len(d["frame"]) else True
    t = json.loads((out / "timings.json").read_text())
    seq = t["sequences"][0]
    assert seq["frames"] == 6 and t["total"]["fps"] > 0
    for stage in ("detect", "reid", "frustum3d", "fusion", "track", "frame"):
        assert seq["latency_ms"][stage]["calls"] == 6


def test_raw_mode_from_a_rosbag_equals_the_folder(world, tmp_path):
    from tracking.sources.jrdb_folder import JrdbFolderSource
    from tracking.sources.rosbag import write_rosbag

    root, bundle = world
    bag = tmp_path / "rec.bag"
    write_rosbag(bag, JrdbFolderSource(root, SEQ))
    common = [
        "--bundle",
        str(bundle),
        "--device",
        "cpu",
        "--formats",
        "kitti",
        "--score-threshold",
        "0",
    ]
    assert (
        track_raw.main(
            ["--root", str(root), "--sequences", SEQ, "--out", str(tmp_path / "a"), *common]
        )
        == 0
    )
    assert (
        track_raw.main(
            [
                "--rosbag",
                str(bag),
                "--calibration",
                str(root / "calibration"),
                "--out",
                str(tmp_path / "b"),
                *common,
            ]
        )
        == 0
    )
    a = (tmp_path / "a" / "kitti" / f"{SEQ}.txt").read_text()
    b = (tmp_path / "b" / "kitti" / "rec.txt").read_text()
    assert a == b


def test_bad_inputs_are_named(world, tmp_path):
    from tracking.sources.frame import SourceError

    root, bundle = world
    with pytest.raises(SourceError, match="sequence.*nope"):
        track_raw.main(
            [
                "--root",
                str(root),
                "--sequences",
                "nope",
                "--bundle",
                str(bundle),
                "--out",
                str(tmp_path),
            ]
        )
    with pytest.raises(BundleError):
        track_raw.main(
            ["--root", str(root), "--bundle", str(tmp_path / "no_bundle"), "--out", str(tmp_path)]
        )


def _copy(root, dst):
    import shutil

    shutil.copytree(root, dst)
    return dst


def test_corrupt_image_and_missing_scan_are_counted_and_the_rest_tracked(world, tmp_path):
    root, bundle = world
    bad = _copy(root, tmp_path / "bad")
    (bad / "images" / "image_stitched" / SEQ / "000002.jpg").write_bytes(b"\xff\xd8 truncated")
    (bad / "pointclouds" / "lower_velodyne" / SEQ / "000004.pcd").unlink()
    out = tmp_path / "out"
    assert (
        track_raw.main(
            [
                "--root",
                str(bad),
                "--sequences",
                SEQ,
                "--bundle",
                str(bundle),
                "--out",
                str(out),
                "--device",
                "cpu",
                "--formats",
                "kitti",
            ]
        )
        == 0
    )
    t = json.loads((out / "timings.json").read_text())["sequences"][0]
    assert t["frames"] == 5 and t["skips"] == {"bad_frame": 1, "no_pointcloud": 1}
    assert SequenceTracks.load_npz(out / "tracks" / f"{SEQ}.npz").frame_ids == [0, 1, 3, 4, 5]
    from tracking.sources.frame import SourceError

    with pytest.raises(SourceError, match=r"000002.jpg: frame 2: field 'image'.*do not decode"):
        track_raw.main(
            [
                "--root",
                str(bad),
                "--sequences",
                SEQ,
                "--bundle",
                str(bundle),
                "--out",
                str(out),
                "--on-bad-frame",
                "raise",
            ]
        )
    with pytest.raises(SourceError, match=r"000002.jpg: frame 2"):  # --strict: the same
        track_raw.main(
            ["--root", str(bad), "--sequences", SEQ, "--bundle", str(bundle), "--out", str(out)]
            + ["--strict"]
        )


def test_a_bundle_of_another_schema_version_is_refused(world, tmp_path):
    root, bundle = world
    other = _copy(bundle, tmp_path / "bundle")
    manifest = json.loads((other / "manifest.json").read_text())
    manifest["schema_version"] = 999
    (other / "manifest.json").write_text(json.dumps(manifest))
    with pytest.raises(BundleError, match="schema_version 999"):
        track_raw.main(
            [
                "--root",
                str(root),
                "--sequences",
                SEQ,
                "--bundle",
                str(other),
                "--out",
                str(tmp_path / "o"),
            ]
        )
    incomplete = _copy(bundle, tmp_path / "nofusion")
    m = json.loads((incomplete / "manifest.json").read_text())
    del m["models"]["fusion"]
    (incomplete / "manifest.json").write_text(json.dumps(m))
    with pytest.raises(BundleError, match="no model of kind 'fusion'"):
        track_raw.main(
            [
                "--root",
                str(root),
                "--sequences",
                SEQ,
                "--bundle",
                str(incomplete),
                "--out",
                str(tmp_path / "o"),
            ]
        )


def test_saved_detections_retrack_to_the_same_tracks(world, tmp_path):
    """Raw mode's --save-detections is the npz format of `jrmot-track npz`: same tracks again."""
    from tracking.pipeline.tracker_setup import make_tracker
    from tracking.runners import npz
    from tracking.sources.jrdb_folder import JrdbFolderSource

    root, bundle = world
    out = tmp_path / "out"
    assert (
        track_raw.main(
            [
                "--root",
                str(root),
                "--sequences",
                SEQ,
                "--bundle",
                str(bundle),
                "--out",
                str(out),
                "--device",
                "cpu",
                "--formats",
                "kitti",
                "--save-detections",
                "--score-threshold",
                "0",
            ]
        )
        == 0
    )
    name, frames = npz.read_detections_npz(out / "detections" / f"{SEQ}.npz", n_frames=6)
    assert name == SEQ and sum(len(f.dets3d) + len(f.dets2d) for f in frames) > 0
    tracker = make_tracker(JrdbFolderSource(root, SEQ).camera, "jrdb")
    again = SequenceTracks.from_tracksets(SEQ, [tracker.step(f) for f in frames], list(range(6)))
    raw = SequenceTracks.load_npz(out / "tracks" / f"{SEQ}.npz")
    np.testing.assert_array_equal(again.ids, raw.ids)
    np.testing.assert_array_equal(again.boxes, raw.boxes)


@pytest.mark.parametrize("appearance", ["reid", "f3d"])
def test_saved_detections_replay_the_appearance_ablations(world, tmp_path, appearance):
    """`jrmot-track npz --appearance A` replays `jrmot-track raw --appearance A` bit for bit, and
    the full pipeline's saved detections hold the same boxes and features as the ablation's run
    (the benchmark re-tracks them instead of re-running the detection block)."""
    from jrmot_train import track as track_cli

    root, bundle = world
    common = ["--root", str(root), "--sequences", SEQ, "--bundle", str(bundle), "--device", "cpu"]
    common += ["--formats", "kitti", "--score-threshold", "0", "--save-detections"]
    # the tiny bundle's F-PointNet finds no valid box: labels through model-free 3D stages
    common += ["--detector", "labels", "--box3d", "centroid", "--fusion", "concat"]
    fused, ablated = tmp_path / "fused", tmp_path / "ablated"
    assert track_raw.main([*common, "--out", str(fused)]) == 0
    assert track_raw.main([*common, "--out", str(ablated), "--appearance", appearance]) == 0
    replay = tmp_path / "replay"
    argv = ["npz", "--detections", str(ablated / "detections"), "--out", str(replay)]
    argv += ["--jrdb-calib", str(root / "calibration"), "--formats", "kitti"]
    assert track_cli.main([*argv, "--appearance", appearance]) == 0
    want = SequenceTracks.load_npz(ablated / "tracks" / f"{SEQ}.npz")
    got = SequenceTracks.load_npz(replay / "tracks" / f"{SEQ}.npz")
    assert len(want.ids) > 0
    np.testing.assert_array_equal(got.ids, want.ids)
    np.testing.assert_array_equal(got.boxes, want.boxes)
    with (
        np.load(fused / "detections" / f"{SEQ}.npz") as a,
        np.load(ablated / "detections" / f"{SEQ}.npz") as b,
    ):
        for key in ("frame", "boxes2d", "scores", "has3d", "boxes3d", "f3d"):
            np.testing.assert_array_equal(a[key], b[key])
        # re-id on CPU is reproducible to float32 rounding between two runs, not bitwise
        np.testing.assert_allclose(a["f2d"], b["f2d"], rtol=0, atol=1e-6)
        assert a["features"].shape[1] != b["features"].shape[1]  # fused vs the ablation's


def test_npz_appearance_names_the_missing_key(tmp_path):
    from tracking.runners.npz import DetectionsFileError, read_detections_npz

    path = tmp_path / "s.npz"
    np.savez(path, frame=np.zeros(1, np.int64), scores=np.ones(1), boxes3d=np.zeros((1, 7)))
    with pytest.raises(DetectionsFileError, match=r"s\.npz: appearance 'f3d' needs key 'f3d'"):
        read_detections_npz(path, appearance="f3d")
    assert len(read_detections_npz(path)[1]) == 1


def test_the_tracker_gets_unit_features_whatever_their_scale(tmp_path):
    """Re-id and F-PointNet features are not unit length (MobileNetV2's pooled feature has norm
    ~14 on the benchmark); the appearance cost assumes unit vectors. Before the boundary made
    them unit, `--appearance reid` tracked 429 births into 0 confirmed tracks on a benchmark
    sequence, with exit 0. The same detections at scale 1 and 14 now give the same tracks, live
    and through a saved NPZ."""
    from tracking.config import load_preset
    from tracking.pipeline.detection_block import FrameDetections
    from tracking.pipeline.results import write_detections_npz
    from tracking.runners.npz import read_detections_npz
    from tracking.tracker import Tracker

    rng = np.random.default_rng(3)
    people = rng.uniform(-6, 6, (4, 2))
    look = rng.normal(size=(4, 32)).astype(np.float32)

    def frames(scale: float) -> list:
        out = []
        for f in range(20):
            b3 = np.zeros((4, 7))
            b3[:, :2] = people + 0.05 * f + rng.normal(0, 0.03, (4, 2))
            b3[:, 2], b3[:, 3:6] = 0.9, [0.6, 0.6, 1.7]
            feat = (scale * (look + 0.05 * rng.normal(size=look.shape))).astype(np.float32)
            box2d = np.tile([100.0, 100.0, 140.0, 200.0], (4, 1))
            out.append(
                FrameDetections(box2d, np.full(4, 0.9), feat, np.ones(4, bool), b3, feat, feat)
            )
        return out

    def track(inputs) -> list:
        tr = Tracker(load_preset("jrdb_sample"), None)
        return [sorted(tr.step(fi).ids.tolist()) for fi in inputs]

    rng_state = rng.bit_generator.state
    unit = frames(1.0)
    rng.bit_generator.state = rng_state
    big = frames(14.0)
    ids_unit = track(d.to_frame_input(f) for f, d in enumerate(unit))
    ids_big = track(d.to_frame_input(f) for f, d in enumerate(big))
    assert sum(map(len, ids_unit)) > 40 and ids_big == ids_unit
    path = tmp_path / "s.npz"
    write_detections_npz(path, "s", list(range(20)), big)
    for appearance in ("fused", "reid", "f3d"):
        _, replay = read_detections_npz(path, appearance=appearance)
        assert track(replay) == ids_unit

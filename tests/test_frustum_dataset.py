"""The frustum dataset on synthetic panorama frames (and the real KITTI pedestrian, data-marked)."""

import numpy as np
import pytest
import torch

from datamodules.frustum import FrustumDataError, FrustumDataset, FrustumFrame, JitterConfig
from tracking.geometry.boxes import points_in_boxes3d
from tracking.geometry.frustum import rotate_boxes_z, rotate_points_z
from tracking.geometry.projection import CylindricalCamera, project_boxes3d_cylindrical
from tracking.geometry.transforms import RigidTransform, rot_z


def synthetic_frame(rng, name="seq/000000", n_people=4):
    cam = CylindricalCamera(1880, 240, 241.462, 104.69, RigidTransform(rot_z(0.0), np.zeros(3)))
    az = rng.uniform(-np.pi, np.pi, n_people)
    r = rng.uniform(3, 10, n_people)
    boxes = np.column_stack(
        [r * np.cos(az), r * np.sin(az), np.full(n_people, -0.1), rng.uniform(0.5, 0.8, n_people),
         rng.uniform(0.4, 0.6, n_people), rng.uniform(1.5, 1.9, n_people), rng.uniform(-np.pi, np.pi, n_people)]
    )  # fmt: skip
    clouds = []
    for b in boxes:
        local = rng.uniform(-0.5, 0.5, (150, 3)) * b[3:6]
        xy = local[:, :2] @ rot_z(b[6])[:2, :2].T + b[:2]
        clouds.append(np.column_stack([xy, local[:, 2] + b[2]]))
    ground = np.column_stack([rng.uniform(-15, 15, (3000, 2)), np.full(3000, -1.0)])
    cloud = np.vstack([*clouds, ground])
    cloud = np.column_stack([cloud, rng.uniform(0, 1, len(cloud))])
    return FrustumFrame(
        name=name,
        points=cloud,
        camera=cam,
        boxes2d=project_boxes3d_cylindrical(cam, boxes),
        boxes3d=boxes,
        class_ids=np.zeros(n_people, dtype=np.int64),
        identities=np.array([f"p{i}" for i in range(n_people)]),
    )


def test_items_carry_the_objects_points_and_box_in_the_frustum_frame():
    frame = synthetic_frame(np.random.default_rng(0))
    ds = FrustumDataset([frame], num_classes=1, num_points=256, in_channels=4)
    assert len(ds) == 4
    for i in range(len(ds)):
        item = ds[i]
        assert item["points"].shape == (256, 4) and item["points"].dtype == torch.float32
        angle = item["angle"].item()
        # back in the base frame, the item's box is the labelled box and seg marks its points
        back = rotate_boxes_z(item["box"].numpy()[None].astype(np.float64), angle)[0]
        np.testing.assert_allclose(back[:6], frame.boxes3d[i, :6], atol=1e-4)
        assert np.cos(back[6] - frame.boxes3d[i, 6]) == pytest.approx(1.0, abs=1e-5)
        pts_base = rotate_points_z(item["points"].numpy().astype(np.float64), angle)[:, :3]
        inside = points_in_boxes3d(pts_base, frame.boxes3d[i : i + 1])[0]
        assert (item["seg"].numpy() == inside).mean() > 0.99
        assert item["seg"].sum() > 50
        # the object lies along the frustum frame's +x
        assert abs(item["box"][1].item()) < 0.5 * item["box"][0].item()
    # evaluation items are repeatable
    torch.testing.assert_close(ds[1]["points"], ds[1]["points"])


def test_jitter_changes_the_frustum_but_keeps_the_object():
    frame = synthetic_frame(np.random.default_rng(1))
    ds = FrustumDataset([frame], 1, num_points=128, jitter=JitterConfig(0.1, 0.1), seed=3)
    a, b = ds[0], ds[0]
    assert not torch.equal(a["points"], b["points"])
    assert a["seg"].sum() > 10 and b["seg"].sum() > 10
    torch.testing.assert_close(a["size_class"], b["size_class"])


def test_skips_are_counted_and_bad_frames_name_the_field():
    rng = np.random.default_rng(2)
    frame = synthetic_frame(rng)
    # an extra box looking at empty sky is skipped and counted
    frame.boxes2d = np.vstack([frame.boxes2d, [[10.0, 0.0, 20.0, 5.0]]])
    frame.boxes3d = np.vstack([frame.boxes3d, [[0.0, 0.0, 30.0, 1, 1, 1, 0]]])
    frame.class_ids = np.append(frame.class_ids, 0)
    frame.identities = np.append(frame.identities, "sky")
    ds = FrustumDataset([frame], 1, num_points=64)
    assert len(ds) == 4 and ds.skipped["too_few_frustum_points"] == 1
    f = synthetic_frame(rng)
    with pytest.raises(FrustumDataError, match="seq/000000: field 'class_ids' has 2 rows"):
        FrustumFrame(f.name, f.points, f.camera, f.boxes2d, f.boxes3d, f.class_ids[:2])
    with pytest.raises(FrustumDataError, match="boxes2d row 1 is not a box"):
        bad = f.boxes2d.copy()
        bad[1, 2] = np.nan
        FrustumFrame(f.name, f.points, f.camera, bad, f.boxes3d, f.class_ids)
    with pytest.raises(ValueError, match=r"seq/000000: boxes3d: row 0 field 'l'"):
        bad = f.boxes3d.copy()
        bad[0, 3] = -1
        FrustumFrame(f.name, f.points, f.camera, f.boxes2d, bad, f.class_ids)
    f.class_ids[:] = 3
    with pytest.raises(FrustumDataError, match="object 0 field 'class_ids' is 3"):
        FrustumDataset([f], num_classes=2, num_points=64)
    with pytest.raises(FrustumDataError, match="in_channels=5"):
        FrustumDataset([synthetic_frame(rng)], 1, in_channels=5)


def test_frames_from_detections_match_labels_one_to_one_across_the_seam():
    from datamodules.frustum import frame_from_detections

    frame = synthetic_frame(np.random.default_rng(4))
    w = frame.camera.width
    labels = frame.boxes2d
    det = np.vstack(
        [
            labels[2] + [2, 1, 2, 1],  # a close match of label 2
            labels[0] + [-w, 0, -w, 0],  # label 0 written one panorama width to the left
            labels[0] + [3, 0, 3, 0],  # a duplicate of label 0, worse: unmatched
            [5.0, 5.0, 9.0, 9.0],  # a false positive
        ]
    )
    out = frame_from_detections(frame, det, min_iou=0.5)
    assert out.identities.tolist() == ["p0", "p2"]
    np.testing.assert_allclose(out.boxes2d[0], labels[0] - [w, 0, w, 0])
    np.testing.assert_allclose(out.boxes2d[1], labels[2] + [2, 1, 2, 1])
    np.testing.assert_array_equal(out.boxes3d, frame.boxes3d[[0, 2]])
    # the detection written one width to the left sees the same frustum as its label
    from datamodules.frustum import FrustumDataset

    a = FrustumDataset([frame_from_detections(frame, det[1:2])], 1, num_points=64)[0]
    b = FrustumDataset([frame_from_detections(frame, labels[0:1])], 1, num_points=64)[0]
    torch.testing.assert_close(a["points"], b["points"])
    assert len(frame_from_detections(frame, np.zeros((0, 4))).boxes2d) == 0
    with pytest.raises(FrustumDataError, match="detection row 1 is not finite"):
        frame_from_detections(frame, np.array([[0, 0, 1, 1], [np.nan, 0, 1, 1]]))


def test_size_clusters_are_the_mean_of_kept_boxes_and_a_missing_class_is_named():
    frames = [synthetic_frame(np.random.default_rng(s), name=f"s/{s}") for s in (6, 7)]
    ds = FrustumDataset(iter(frames), num_classes=2, num_points=32)  # frames may stream
    expected = np.concatenate([f.boxes3d[:, 3:6] for f in frames]).mean(axis=0)
    with pytest.raises(FrustumDataError, match="no training box of class 'cyclist'"):
        ds.mean_sizes(["pedestrian", "cyclist"])
    np.testing.assert_allclose(ds.mean_sizes(["pedestrian"])[0], expected)

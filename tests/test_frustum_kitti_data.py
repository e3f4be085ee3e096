"""The frustum code on the real KITTI object frame 000000 (one labelled pedestrian)."""

import numpy as np
import pytest

from datamodules.frustum import FrustumDataset, kitti_object_frustum_frames
from tracking.geometry.boxes import points_in_boxes3d
from tracking.geometry.frustum import extract_frustum, frustum_mask, rotate_boxes_z

pytestmark = pytest.mark.data


def test_kitti_frustum_holds_the_labelled_pedestrians_points(shared_data):
    (frame,) = kitti_object_frustum_frames(shared_data / "kitti_object", ["Pedestrian"], [0])
    assert len(frame.boxes2d) == 1 and frame.points.shape[1] == 4
    box2d, box3d = frame.boxes2d[0], frame.boxes3d[0]
    # the labelled box: 8.41 m ahead of the camera, 1.84 m to its right (KITTI camera x)
    assert box3d[0] == pytest.approx(8.41) and box3d[1] == pytest.approx(-1.84)
    in_box = points_in_boxes3d(frame.points[:, :3], box3d[None])[0]
    in_frustum = frustum_mask(frame.camera, frame.points[:, :3], box2d)
    assert in_box.sum() > 200  # a pedestrian at 8 m in an HDL-64 scan
    # nearly every point of the pedestrian projects into its 2D box
    assert (in_box & in_frustum).sum() >= 0.97 * in_box.sum()
    fr = extract_frustum(frame.camera, frame.points, box2d, 1024, np.random.default_rng(0))
    assert fr.num_in_box > in_box.sum()  # the frustum also sees the ground and background
    box_f = rotate_boxes_z(box3d[None], -fr.angle)[0]
    # in the frustum frame the pedestrian lies on the centre ray (+x)
    assert box_f[0] > 8.0 and abs(box_f[1]) < 0.3
    ds = FrustumDataset([frame], num_classes=1, num_points=1024)
    item = ds[0]
    assert 0.1 < item["seg"].float().mean() < 0.9
    assert item["points"][:, 3].max() <= 1.0

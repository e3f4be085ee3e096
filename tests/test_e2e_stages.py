"""The detection block's glue: seam-aware crops, the model-free stages, stage output checks."""

from __future__ import annotations

import numpy as np
import pytest

from tracking.geometry.boxes import box3d_corners, points_in_boxes3d
from tracking.geometry.projection import CylindricalCamera, project_boxes3d_cylindrical
from tracking.pipeline.crops import crop_panorama
from tracking.pipeline.detection_block import DetectionBlock, PipelineError
from tracking.pipeline.reference import (
    ColourHistogramEncoder,
    ConcatFusion,
    FrustumCentroidEstimator,
)
from tracking.pipeline.stages import StageTimer

CAM = CylindricalCamera(width=720, height=120, focal_v=90.0, v0=60.0)


def test_crop_wraps_around_the_seam():
    img = np.zeros((10, 20, 3), np.uint8)
    img[:, :, 0] = np.arange(20)[None, :]  # red channel = column index
    crop = crop_panorama(img, np.array([[17.0, 2.0, 23.0, 6.0]]), (4, 6))
    assert crop.shape == (1, 4, 6, 3)
    assert crop[0, 0, :, 0].tolist() == [17, 18, 19, 0, 1, 2]


def test_crop_clips_rows_and_survives_degenerate_boxes():
    img = np.full((10, 20, 3), 7, np.uint8)
    crop = crop_panorama(img, np.array([[3.0, -5.0, 3.2, 30.0], [5.0, 9.6, 5.0, 9.6]]), (8, 4))
    assert crop.shape == (2, 8, 4, 3) and (crop == 7).all()


def test_colour_histogram_matches_a_slow_per_pixel_count():
    rng = np.random.default_rng(1)
    crops = rng.integers(0, 256, (3, 6, 4, 3), dtype=np.uint8)
    enc = ColourHistogramEncoder(bins=4, stripes=2, input_hw=(6, 4))
    fast = enc(crops)
    for n in range(3):
        slow = np.zeros((2, 3, 4))
        for r in range(6):
            for c in range(4):
                for ch in range(3):
                    slow[r * 2 // 6, ch, int(crops[n, r, c, ch]) * 4 // 256] += 1
        slow = slow.ravel() / np.linalg.norm(slow)
        np.testing.assert_allclose(fast[n], slow, rtol=1e-6)


def _person_cloud(centre, rng, n=200):
    box = np.array([[*centre, 0.5, 0.5, 1.7, 0.0]])
    c = box3d_corners(box)[0]
    lo, hi = c.min(axis=0), c.max(axis=0)
    return box, rng.uniform(lo, hi, size=(n, 3))


def test_frustum_centroid_finds_a_person_and_marks_empty_frustums():
    rng = np.random.default_rng(0)
    box, pts = _person_cloud((4.0, 1.0, 0.0), rng)
    wall = np.stack([np.full(300, 9.0), rng.uniform(-5, 5, 300), rng.uniform(-1, 2, 300)], axis=1)
    boxes2d = project_boxes3d_cylindrical(CAM, box)
    empty = boxes2d + [360.0, 0.0, 360.0, 0.0]  # the opposite direction: no points at all
    est = FrustumCentroidEstimator()
    b3, f3, valid = est(np.concatenate([pts, wall]), np.concatenate([boxes2d, empty]), CAM)
    assert valid.tolist() == [True, False]
    assert np.isnan(b3[1]).all()
    np.testing.assert_allclose(b3[0, :2], [4.0, 1.0], atol=0.1)
    assert b3[0, 5] == pytest.approx(1.7, abs=0.15)
    assert f3.shape == (2, est.feature_dim)


def test_concat_fusion_is_unit_length():
    f = ConcatFusion()(np.ones((2, 3), np.float32), np.full((2, 2), 5.0, np.float32))
    np.testing.assert_allclose(np.linalg.norm(f, axis=1), 1.0, rtol=1e-6)
    np.testing.assert_allclose(
        f[0], np.r_[np.full(3, 1 / np.sqrt(3)), np.full(2, 1 / np.sqrt(2))] / np.sqrt(2), rtol=1e-6
    )


class _FixedDetector:
    def __init__(self, boxes, scores):
        self.boxes, self.scores = np.asarray(boxes, float), np.asarray(scores, float)

    def __call__(self, image):
        return self.boxes, self.scores


def _block(det, **kw):
    return DetectionBlock(
        det, ColourHistogramEncoder(), FrustumCentroidEstimator(), ConcatFusion(), **kw
    )


def test_block_splits_3d_and_2d_only_detections_and_times_every_stage():
    rng = np.random.default_rng(0)
    box, pts = _person_cloud((4.0, 1.0, 0.0), rng)
    b2 = project_boxes3d_cylindrical(CAM, box)
    det = _FixedDetector(np.concatenate([b2, b2 + [360, 0, 360, 0], b2]), [0.9, 0.8, 0.1])
    timer = StageTimer()
    img = rng.integers(0, 255, (120, 720, 3), dtype=np.uint8)
    out = _block(det)(img, pts, CAM, timer)
    assert len(out) == 2  # the 0.1 box is under the score threshold
    assert out.has3d.tolist() == [True, False]
    assert out.features.shape == (2, 48 + 6) and out.f2d.shape == (2, 48)
    assert set(timer.summary_ms()) == {"detect", "crop", "reid", "frustum3d", "fusion"}
    # the LiDAR evidence of each 3D box (lifecycle.min_box_points), 0 for the 2D-only row
    assert out.box_points is not None and out.box_points[1] == 0
    assert out.box_points[0] == points_in_boxes3d(pts[:, :3], out.boxes3d[:1]).sum() > 0
    # and the highest point of its column (ground.z_m), NaN for the 2D-only row
    assert out.box_top_z is not None and np.isnan(out.box_top_z[1])
    col = out.boxes3d[:1].copy()
    col[:, 3:5] += 0.1
    col[:, 2] += 0.25
    col[:, 5] += 0.5
    assert out.box_top_z[0] == pts[points_in_boxes3d(pts[:, :3], col)[0], 2].max()
    fi = out.to_frame_input(5) if _has_tracker_types() else None
    if fi is not None:
        assert fi.frame == 5 and len(fi.dets3d) == 1 and len(fi.dets2d) == 1
        assert fi.dets3d.points is not None and fi.dets3d.points.tolist() == [out.box_points[0]]
        assert fi.dets3d.top_z is not None and fi.dets3d.top_z.tolist() == [out.box_top_z[0]]


def _has_tracker_types() -> bool:
    try:
        import tracking.types  # noqa: F401
    except ImportError:
        return False
    return True


def test_block_with_no_detections_gives_empty_arrays():
    out = _block(_FixedDetector(np.zeros((0, 4)), np.zeros(0)))(
        np.zeros((120, 720, 3), np.uint8), np.zeros((0, 3)), CAM, StageTimer()
    )
    assert len(out) == 0 and out.boxes3d.shape == (0, 7)


def test_block_names_a_stage_that_returns_a_bad_shape_or_nan():
    img = np.zeros((120, 720, 3), np.uint8)
    with pytest.raises(PipelineError, match="frame 7: stage 'detect' returned shape"):
        _block(_FixedDetector(np.zeros((2, 4)), np.ones(3)))(
            img, np.zeros((0, 3)), CAM, StageTimer(), "frame 7"
        )
    with pytest.raises(PipelineError, match="stage 'detect' returned non-finite"):
        _block(_FixedDetector([[0, 0, np.nan, 5]], [1.0]))(img, np.zeros((0, 3)), CAM, StageTimer())

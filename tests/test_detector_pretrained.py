"""The released COCO YOLOv3-tiny, parsed by our Darknet reader, finds real people.

Skips when the weights are not cached (``python scripts/fetch_weights.py``) or the real data is
absent.
"""

from __future__ import annotations

import numpy as np
import pytest

from models.backbones import weights_cache_dir
from models.detection import TilingConfig, build_detector, predict, predict_panorama
from tracking.geometry.iou import iou2d

pytestmark = pytest.mark.data


@pytest.fixture(scope="module")
def coco_weights() -> str:
    path = weights_cache_dir() / "yolov3-tiny.weights"
    if not path.exists():
        pytest.skip(f"{path} not cached (run python scripts/fetch_weights.py)")
    return str(path)


def _rgb(path) -> np.ndarray:
    cv2 = pytest.importorskip("cv2")
    image = cv2.imread(str(path))
    assert image is not None, path
    return cv2.cvtColor(image, cv2.COLOR_BGR2RGB)


def test_coco_yolov3_tiny_finds_the_kitti_pedestrian(shared_data, coco_weights) -> None:
    model = build_detector(
        family="yolo",
        weights=coco_weights,
        num_classes=80,
        keep_classes=[0],
        input_size=[384, 1248],
        score_thresh=0.1,
    )
    root = shared_data / "kitti_object" / "training"
    label = (root / "label_2" / "000000.txt").read_text().split()
    assert label[0] == "Pedestrian"
    gt = np.array([[float(v) for v in label[4:8]]])
    det = predict(model, [_rgb(root / "image_2" / "000000.png")])[0]
    assert len(det.boxes) >= 1
    best = int(np.argmax(det.scores))
    assert det.scores[best] > 0.9
    assert iou2d(det.boxes[best : best + 1], gt)[0, 0] > 0.75
    assert (det.scores[iou2d(det.boxes, gt)[:, 0] < 0.1] < 0.5).all()  # no other person


def test_coco_yolov3_tiny_finds_people_on_the_jrdb_panorama(shared_data, coco_weights) -> None:
    model = build_detector(
        family="yolo",
        weights=coco_weights,
        num_classes=80,
        keep_classes=[0],
        input_size=[480, 480],
        score_thresh=0.1,
    )
    paths = sorted(
        (shared_data / "jrdb" / "sample_frame" / "images" / "image_stitched").rglob("*.jpg")
    )
    image = _rgb(paths[0])
    det = predict_panorama(model, image, TilingConfig(tile_width=480, overlap=160), min_score=0.5)
    # the frame shows a cafe with about a dozen people standing or sitting around the turn
    assert len(det.boxes) >= 6
    assert ((det.boxes[:, 0] >= 0) & (det.boxes[:, 0] < image.shape[1])).all()
    heights = det.boxes[:, 3] - det.boxes[:, 1]
    assert (heights > 100).sum() >= 4  # whole standing people, not fragments
    # people are spread around the panorama, not one tile
    assert np.ptp(det.boxes[:, 0]) > image.shape[1] / 2

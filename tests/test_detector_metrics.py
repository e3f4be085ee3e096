"""COCO-style AP: a hand-computed case, pycocotools as an oracle, the seam-aware IoU."""

from __future__ import annotations

import numpy as np
import pytest

from models.detection.metrics import ImageEval, average_precision


def test_hand_computed_ap50() -> None:
    # two ground truths; detections (score order): hit, miss, hit
    # precision at recall 0.5 -> 1, at recall 1.0 -> 2/3; monotone envelope: 1 up to r=0.5,
    # 2/3 for r in (0.5, 1] -> AP50 = (51 * 1 + 50 * 2/3) / 101
    gt = np.array([[0, 0, 10, 10], [20, 0, 30, 10]], float)
    det = np.array([[0, 0, 10, 10], [50, 50, 60, 60], [20, 0, 30, 10]], float)
    res = average_precision([ImageEval(det, np.array([0.9, 0.8, 0.7]), gt)])
    assert res["AP50"] == pytest.approx((51 + 50 * 2 / 3) / 101)
    assert res["AP"] == pytest.approx(res["AP50"])  # exact boxes match at every threshold
    assert res["num_gt"] == 2 and res["num_det"] == 3


def test_localisation_threshold_and_ignored_ground_truth() -> None:
    gt = np.array([[0, 0, 10, 10], [100, 0, 110, 10]], float)
    # IoU 0.6 with the first ground truth: a hit at 0.5 and 0.55, a miss from 0.65 up
    det = np.array([[0, 0, 10, 6], [100, 0, 110, 10]], float)
    res = average_precision(
        [ImageEval(det, np.array([0.9, 0.8]), gt, gt_ignore=np.array([False, True]))]
    )
    assert res["num_gt"] == 1
    assert res["AP50"] == pytest.approx(1.0)
    assert res["AP75"] == pytest.approx(0.0)
    assert res["AP"] == pytest.approx(0.3)  # hits at 0.50, 0.55, 0.60 out of 10 thresholds


def test_no_ground_truth_is_nan_and_no_detections_is_zero() -> None:
    assert np.isnan(
        average_precision([ImageEval(np.zeros((1, 4)) + [0, 0, 1, 1], [0.5], np.zeros((0, 4)))])[
            "AP"
        ]
    )
    res = average_precision([ImageEval(np.zeros((0, 4)), np.zeros(0), np.array([[0, 0, 5, 5.0]]))])
    assert res["AP"] == 0.0


def test_seam_aware_iou_matches_box_across_the_seam() -> None:
    gt = np.array([[95.0, 0, 105, 10]])  # crosses the seam of a 100-wide panorama
    det = np.array([[-5.0, 0, 5, 10]])  # same box written one turn earlier
    assert average_precision([ImageEval(det, [1.0], gt)])["AP50"] == 0.0
    assert average_precision([ImageEval(det, [1.0], gt)], pano_width=100)["AP50"] == 1.0


def test_matches_pycocotools_on_random_detections() -> None:
    coco_mod = pytest.importorskip("pycocotools.coco")
    cocoeval = pytest.importorskip("pycocotools.cocoeval")
    rng = np.random.default_rng(3)
    images, gts, dts = [], [], []
    for img_id in range(1, 9):
        n = int(rng.integers(0, 6))
        xy = rng.uniform(0, 200, (n, 2))
        wh = rng.uniform(20, 60, (n, 2))
        gt = np.concatenate([xy, xy + wh], axis=1)
        noisy = gt + rng.normal(0, 6, gt.shape)
        extra = rng.uniform(0, 200, (int(rng.integers(0, 4)), 2))
        fp = np.concatenate([extra, extra + 30], axis=1)
        det = np.concatenate([noisy, fp])
        det[:, 2:] = np.maximum(det[:, 2:], det[:, :2] + 1)
        scores = rng.uniform(0.05, 1.0, len(det))
        images.append(ImageEval(det, scores, gt))
        for g in gt:
            gts.append(
                {
                    "id": len(gts) + 1,
                    "image_id": img_id,
                    "category_id": 1,
                    "iscrowd": 0,
                    "bbox": [g[0], g[1], g[2] - g[0], g[3] - g[1]],
                    "area": float((g[2] - g[0]) * (g[3] - g[1])),
                }
            )
        for d, s in zip(det, scores, strict=True):
            dts.append(
                {
                    "image_id": img_id,
                    "category_id": 1,
                    "score": float(s),
                    "bbox": [d[0], d[1], d[2] - d[0], d[3] - d[1]],
                }
            )
    coco = coco_mod.COCO()
    coco.dataset = {
        "images": [{"id": i} for i in range(1, 9)],
        "annotations": gts,
        "categories": [{"id": 1, "name": "person"}],
    }
    coco.createIndex()
    ev = cocoeval.COCOeval(coco, coco.loadRes(dts), "bbox")
    ev.params.areaRng = [[0, 1e10]]
    ev.params.areaRngLbl = ["all"]
    ev.evaluate()
    ev.accumulate()
    oracle = ev.eval["precision"][:, :, 0, 0, -1]  # (T, R) at maxDets 100
    ours = average_precision(images)
    assert ours["AP"] == pytest.approx(float(oracle.mean()), abs=1e-9)
    assert ours["AP50"] == pytest.approx(float(oracle[0].mean()), abs=1e-9)

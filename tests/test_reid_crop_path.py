"""One crop-and-normalise path (tracking.pipeline.crops) for re-id training, the fusion feature
cache and deployment: the pixel rule pinned by hand, and the three callers cross-checked bit
for bit on the same labelled boxes of the same image."""

from __future__ import annotations

import cv2
import numpy as np
import pytest
import torch

from datamodules.fusion_features import ReIDCropEncoder
from datamodules.reid import JRDBCropSource, ReIDCropDataset
from models.stages import BundleReid
from tests.test_reid_data import _write_jrdb_layout
from tracking.io.images import read_image_rgb
from tracking.io.jrdb import JRDBDataset
from tracking.pipeline.crops import (
    IMAGENET_MEAN,
    IMAGENET_STD,
    box_pixels,
    crop_panorama,
    cut_crop,
    normalise_crops,
    resize_crop,
)


def test_a_pixel_belongs_to_a_box_when_its_centre_does():
    # rows/cols by hand: pixel i has its centre at i + 0.5
    rows, cols = box_pixels([2.0, 1.0, 5.0, 4.0], 10, 20, wrap=True)
    assert rows.tolist() == [1, 2, 3] and cols.tolist() == [2, 3, 4]
    rows, cols = box_pixels([2.4, 0.6, 5.6, 3.5], 10, 20, wrap=True)
    assert cols.tolist() == [2, 3, 4, 5]  # centres 2.5 .. 5.5 lie in [2.4, 5.6)
    assert rows.tolist() == [1, 2]  # centre 0.5 < 0.6 out; centre 3.5 is not < 3.5
    rows, cols = box_pixels([2.6, 0.5, 5.4, 3.6], 10, 20, wrap=True)
    assert cols.tolist() == [3, 4] and rows.tolist() == [0, 1, 2, 3]


def test_seam_wrap_clipping_and_degenerate_boxes():
    assert box_pixels([17.6, 0, 22.4, 1], 10, 20, wrap=True)[1].tolist() == [18, 19, 0, 1]
    assert box_pixels([17.6, 0, 22.4, 1], 10, 20, wrap=False)[1].tolist() == [18, 19]
    assert box_pixels([3.0, -5.0, 3.2, 30.0], 10, 20, wrap=True)[0].tolist() == list(range(10))
    # a box that keeps no pixel centre gives the one pixel under its centre, clipped to the image
    rows, cols = box_pixels([3.0, 9.6, 3.2, 9.6], 10, 20, wrap=True)
    assert rows.tolist() == [9] and cols.tolist() == [3]
    rows, cols = box_pixels([25.0, 12.0, 26.0, 14.0], 10, 20, wrap=False)
    assert rows.tolist() == [9] and cols.tolist() == [19]


def test_cut_resize_and_normalise_against_slow_versions():
    rng = np.random.default_rng(0)
    image = rng.integers(0, 256, (12, 30, 3), dtype=np.uint8)
    box = [26.2, 1.7, 34.9, 10.2]  # across the seam of a 30-px panorama
    slow = np.stack([[image[r, c % 30] for c in range(26, 35)] for r in range(2, 10)])
    np.testing.assert_array_equal(cut_crop(image, box), slow)
    resized = cv2.resize(slow, (4, 6), interpolation=cv2.INTER_AREA)
    np.testing.assert_array_equal(resize_crop(cut_crop(image, box), (6, 4)), resized)
    np.testing.assert_array_equal(crop_panorama(image, np.array([box]), (6, 4))[0], resized)
    x = normalise_crops(resized[None])
    assert x.dtype == np.float32 and x.shape == (1, 3, 6, 4)
    for c in range(3):
        want = (resized[..., c].astype(np.float32) / np.float32(255.0)) - np.float32(
            IMAGENET_MEAN[c]
        )
        np.testing.assert_array_equal(x[0, c], want / np.float32(IMAGENET_STD[c]))
    with pytest.raises(ValueError, match=r"expected \(\.\.\., h, w, 3\)"):
        normalise_crops(np.zeros((4, 4), np.uint8))


def test_training_crop_equals_deployment_and_fusion_cache_crop(tmp_path):
    """The training Dataset's input for a labelled box, the deployment re-id stage's input for
    the same box (crop_panorama -> BundleReid), and the fusion cache encoder's: equal bits."""
    _write_jrdb_layout(tmp_path)
    hw = (16, 8)
    train, _ = JRDBCropSource(root=str(tmp_path), min_height=10).load(hw)
    dataset = ReIDCropDataset(train, IMAGENET_MEAN, IMAGENET_STD)
    # the identity model hands back what the network would be fed
    deploy = BundleReid(
        torch.nn.Identity(),
        hw,
        np.asarray(IMAGENET_MEAN, np.float32),
        np.asarray(IMAGENET_STD, np.float32),
        torch.device("cpu"),
    )
    fusion = ReIDCropEncoder(
        torch.nn.Identity(),
        {"mean": list(IMAGENET_MEAN), "std": list(IMAGENET_STD), "input_hw": list(hw)},
    )
    sequence = JRDBDataset(tmp_path).sequence("seq_a")
    labels = sequence.labels_2d()[0]
    image = read_image_rgb(sequence.image_path(0))
    checked = 0
    for identity in ("pedestrian:1", "pedestrian:2"):  # pedestrian:1 straddles the seam
        box = labels.boxes[list(labels.label_id).index(identity)]
        index = int(np.flatnonzero(train.identities == f"seq_a/{identity}")[0])  # frame 0
        trained = dataset[index]["image"].numpy()
        deployed = deploy(crop_panorama(image, box[None], hw))[0]
        cached = fusion([cut_crop(image, box, wrap=True)])[0]
        assert trained.dtype == deployed.dtype == cached.dtype == np.float32
        assert trained.shape == (3, *hw)
        np.testing.assert_array_equal(deployed, trained)
        np.testing.assert_array_equal(cached, trained)
        checked += 1
    assert checked == 2

"""Wrap-around panorama tiles: cutting labels into tiles and merging detections back."""

from __future__ import annotations

import numpy as np
import pytest

from models.detection.tiling import (
    TilingConfig,
    boxes_to_tile,
    cut_tile,
    merge_tile_detections,
    normalise_panorama_boxes,
    panorama_nms,
    tile_layout,
)
from tracking.geometry.iou import iou2d, panorama_iou2d


def test_layout_covers_the_turn_with_the_overlap() -> None:
    starts, width = tile_layout(1128, TilingConfig(tile_width=288, overlap=96))
    assert width == 288
    assert starts.tolist() == [0, 188, 376, 564, 752, 940]
    ends = np.append(starts[1:], 1128 + starts[0])
    assert (starts + width - ends >= 96).all()  # each neighbour pair (and the seam) overlaps
    single, w = tile_layout(1128, TilingConfig(tile_width=0, overlap=50))
    assert single.tolist() == [0] and w == 1178


def test_cut_tile_wraps_columns() -> None:
    image = np.arange(10)[None, :, None].repeat(2, 0)
    assert cut_tile(image, 7, 5)[0, :, 0].tolist() == [7, 8, 9, 0, 1]


def test_boxes_to_tile_handles_the_seam_both_ways() -> None:
    pano = 100
    boxes = np.array([[95.0, 0, 105, 10], [40.0, 0, 50, 10], [58.0, 0, 68, 10]])
    # tile over the seam sees the seam box whole
    tb, idx = boxes_to_tile(boxes, start=90, width=30, pano_width=pano, min_visible=0.6)
    assert idx.tolist() == [0]
    np.testing.assert_allclose(tb, [[5.0, 0, 15, 10]])
    # tile starting at 0 sees the seam box's right half only (50% < 60%) and box 1 whole
    tb, idx = boxes_to_tile(boxes, start=0, width=60, pano_width=pano, min_visible=0.6)
    assert idx.tolist() == [1]
    # 8 of the 10 columns of box 2 are inside: kept, clipped to the tile
    tb, idx = boxes_to_tile(boxes, start=0, width=66, pano_width=pano, min_visible=0.6)
    assert idx.tolist() == [1, 2]
    np.testing.assert_allclose(tb[1], [58.0, 0, 66, 10])


def test_round_trip_labels_to_tiles_and_back() -> None:
    rng = np.random.default_rng(0)
    pano, cfg = 1128, TilingConfig(tile_width=288, overlap=96, min_visible=1.0)
    x1 = rng.uniform(0, pano, 30)
    w = rng.uniform(8, 80, 30)  # narrower than the overlap: each box is whole in some tile
    y1 = rng.uniform(0, 100, 30)
    boxes = np.stack([x1, y1, x1 + w, y1 + 40], axis=1)
    starts, tile_w = tile_layout(pano, cfg)
    tile_boxes, tile_scores, seen = [], [], set()
    for s in starts:
        tb, idx = boxes_to_tile(boxes, int(s), tile_w, pano, cfg.min_visible)
        # a "perfect detector": the labels of the tile, plus the cut parts at the tile edges
        cut, _ = boxes_to_tile(boxes, int(s), tile_w, pano, 0.05)
        tile_boxes.append(np.concatenate([tb, cut]))
        tile_scores.append(np.concatenate([0.9 - idx / 100, np.full(len(cut), 0.95)]))
        seen |= set(idx.tolist())
    assert seen == set(range(30))
    merged, _ = merge_tile_detections(tile_boxes, tile_scores, starts, tile_w, pano, cfg)
    assert len(merged) == 30
    iou = panorama_iou2d(merged, boxes, pano)
    assert (iou.max(axis=1) > 0.999).all() and (iou.max(axis=0) > 0.999).all()
    assert ((merged[:, 0] >= 0) & (merged[:, 0] < pano)).all()


def test_person_wider_than_the_overlap_is_kept_from_its_cut_views() -> None:
    pano, cfg = 400, TilingConfig(tile_width=200, overlap=40)
    starts, width = tile_layout(pano, cfg)  # 0, 80, 160, 240, 320
    wide = np.array([[150.0, 0, 330, 50]])  # whole in no tile (it needs a start in [130, 150])
    boxes, scores = [], []
    for s in starts:
        tb, _ = boxes_to_tile(wide, int(s), width, pano, 0.01)
        boxes.append(tb)
        scores.append(np.full(len(tb), 0.8))
    merged, _ = merge_tile_detections(boxes, scores, starts, width, pano, cfg)
    assert len(merged) == 1  # found once, from a cut view, not duplicated
    assert panorama_iou2d(merged, wide, pano)[0, 0] > 0.5


def test_panorama_nms_suppresses_twins_across_the_seam() -> None:
    boxes = normalise_panorama_boxes(np.array([[98.0, 0, 108, 10], [-2.0, 0, 8, 10]]), 100)
    np.testing.assert_allclose(boxes, [[98.0, 0, 108, 10], [98.0, 0, 108, 10]])
    keep = panorama_nms(
        np.array([[98.0, 0, 108, 10], [0, 0, 8, 10], [50, 0, 60, 10]]),
        np.array([0.5, 0.9, 0.7]),
        100,
        0.5,
    )
    assert keep.tolist() == [1, 2]


def test_iou2d_exact_values() -> None:
    iou = iou2d(np.array([[0, 0, 10, 10.0]]), np.array([[5, 0, 15, 10.0], [20, 20, 30, 30]]))
    np.testing.assert_allclose(iou, [[50 / 150, 0.0]])


def test_tiling_config_rejects_bad_values() -> None:
    with pytest.raises(ValueError, match="overlap"):
        TilingConfig(tile_width=50, overlap=60)

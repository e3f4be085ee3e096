"""Rotated 3D / BEV / 2D IoU against shapely, on random and on edge-case boxes."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays
from shapely.geometry import Polygon

from tracking.geometry.boxes import BoxError, bev_corners
from tracking.geometry.iou import (
    convex_hull_area,
    giou2d,
    giou3d,
    ioa2d,
    iou2d,
    iou2d_paired,
    iou3d,
    iou3d_equal_yaw,
    iou3d_equal_yaw_paired,
    iou3d_paired,
    iou_bev,
)


def _shapely_iou3d(a: np.ndarray, b: np.ndarray, vertical_union: bool = False) -> np.ndarray:
    """The slow obvious reference: shapely polygon intersection per pair."""
    ca, cb = bev_corners(a), bev_corners(b)
    out = np.zeros((len(a), len(b)))
    for i in range(len(a)):
        for j in range(len(b)):
            area = Polygon(ca[i]).intersection(Polygon(cb[j])).area
            top = min(a[i, 2] + a[i, 5] / 2, b[j, 2] + b[j, 5] / 2)
            bottom = max(a[i, 2] - a[i, 5] / 2, b[j, 2] - b[j, 5] / 2)
            inter = area * max(0.0, top - bottom)
            union = np.prod(a[i, 3:6]) + np.prod(b[j, 3:6]) - inter
            out[i, j] = inter / union if union > 0 else 0.0
    return out


def _shapely_bev(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    ca, cb = bev_corners(a), bev_corners(b)
    out = np.zeros((len(a), len(b)))
    for i in range(len(a)):
        for j in range(len(b)):
            pa, pb = Polygon(ca[i]), Polygon(cb[j])
            inter = pa.intersection(pb).area
            union = pa.area + pb.area - inter
            out[i, j] = inter / union if union > 0 else 0.0
    return out


def _random_boxes(rng: np.random.Generator, n: int) -> np.ndarray:
    return np.c_[
        rng.uniform(-3, 3, (n, 2)),
        rng.uniform(-1, 1, n),
        rng.uniform(0.3, 4, (n, 3)),
        rng.uniform(-np.pi, np.pi, n),
    ]


def _edge_cases() -> np.ndarray:
    """Touching, nested, identical, rotated-touching and degenerate (zero-size) boxes."""
    return np.array(
        [
            [0.0, 0.0, 0.0, 2.0, 1.0, 1.0, 0.0],
            [2.0, 0.0, 0.0, 2.0, 1.0, 1.0, 0.0],  # shares an edge with row 0
            [0.0, 1.0, 0.0, 2.0, 1.0, 1.0, 0.0],  # shares the other edge
            [2.0, 1.0, 0.0, 2.0, 1.0, 1.0, 0.0],  # touches row 0 at a corner
            [0.0, 0.0, 0.0, 2.0, 1.0, 1.0, 0.0],  # identical to row 0
            [0.0, 0.0, 0.0, 1.0, 0.5, 0.5, 0.0],  # nested in row 0
            [0.0, 0.0, 0.0, 2.0, 1.0, 1.0, np.pi],  # row 0 turned half a turn
            [0.0, 0.0, 0.0, 2.0, 1.0, 1.0, np.pi / 2],  # crosswise
            [0.0, 0.0, 1.0, 2.0, 1.0, 1.0, 0.0],  # on top of row 0 (touching faces)
            [0.0, 0.0, 0.0, 0.0, 1.0, 1.0, 0.3],  # zero length
            [0.0, 0.0, 0.0, 1.0, 1.0, 0.0, 0.3],  # zero height
            [1.0 + np.sqrt(0.5), 0.0, 0.0, 1.0, 1.0, 1.0, np.pi / 4],  # diamond touching row 0
            [0.0, 0.0, 0.0, 1e-9, 1e-9, 1e-9, 1.0],  # tiny
            [100.0, 100.0, 0.0, 2.0, 1.0, 1.0, 0.0],  # far away
        ]
    )


def test_iou3d_matches_shapely_on_random_boxes():
    rng = np.random.default_rng(0)
    a, b = _random_boxes(rng, 60), _random_boxes(rng, 70)  # 4200 pairs
    ours = iou3d(a, b)
    ref = _shapely_iou3d(a, b)
    assert (ref > 0).mean() > 0.2  # the test must see real overlaps
    np.testing.assert_allclose(ours, ref, atol=1e-9, rtol=0)


def test_iou3d_and_bev_match_shapely_on_edge_cases():
    e = _edge_cases()
    np.testing.assert_allclose(iou3d(e, e), _shapely_iou3d(e, e), atol=1e-9, rtol=0)
    np.testing.assert_allclose(iou_bev(e, e), _shapely_bev(e, e), atol=1e-9, rtol=0)


def test_iou3d_exact_values():
    e = _edge_cases()
    iou = iou3d(e, e)
    assert iou[0, 4] == 1.0 and iou[0, 6] == pytest.approx(1.0, abs=1e-12)
    assert iou[0, 1] == 0.0 and iou[0, 3] == 0.0 and iou[0, 8] == 0.0  # touching: no overlap
    assert iou[0, 5] == pytest.approx(0.25 / 2.0)  # nested: its volume over the outer's
    assert iou[0, 7] == pytest.approx(1.0 / 3.0)  # crosswise 2x1 boxes share 1x1 of 3
    assert iou[9, 9] == 0.0 and iou[10, 10] == 0.0  # zero-size: empty union gives 0


def test_iou_bev_random_matches_shapely():
    rng = np.random.default_rng(1)
    a, b = _random_boxes(rng, 40), _random_boxes(rng, 40)
    np.testing.assert_allclose(iou_bev(a, b), _shapely_bev(a, b), atol=1e-9, rtol=0)


def test_many_exactly_touching_footprints_do_not_crash():
    # a row of 200 unit boxes side by side: every neighbour pair touches along a full edge
    x = np.arange(200, dtype=float)
    boxes = np.c_[x, np.zeros(200), np.zeros(200), np.ones((200, 3)), np.zeros(200)]
    iou = iou3d(boxes, boxes)
    np.testing.assert_array_equal(iou, np.eye(200))


def test_vertical_union_quirk_of_the_jrdb_toolkit():
    a = np.array([[0.0, 0.0, 0.0, 1.0, 1.0, 2.0, 0.0]])
    b = np.array([[0.0, 0.0, 1.0, 1.0, 1.0, 2.0, 0.0]])  # same footprint, shifted up by 1
    assert iou3d(a, b)[0, 0] == pytest.approx(1.0 / 3.0)  # overlap 1 of union 3
    # toolkit: footprint 1 x union extent 3 = 3, over 2 + 2 - 3 = 1
    assert iou3d(a, b, vertical_union=True)[0, 0] == pytest.approx(3.0)


def test_iou3d_equal_yaw_takes_the_first_boxes_heading():
    a = np.array([[0.0, 0.0, 0.0, 2.0, 1.0, 1.0, np.pi / 2]])
    b = np.array([[0.0, 0.5, 0.0, 2.0, 1.0, 1.0, 1.3]])  # 0.5 m ahead along a's heading (+y)
    # b turned to a's yaw: 1.5 x 1 x 1 overlap of 2 + 2 - 1.5
    assert iou3d_equal_yaw(a, b)[0, 0] == pytest.approx(1.5 / 2.5)
    rng = np.random.default_rng(2)
    boxes = _random_boxes(rng, 30)
    same = boxes.copy()
    same[:, 6] = boxes[0, 6]
    flipped = same.copy()
    flipped[1::2, 6] += np.pi  # equal up to pi: still exact
    np.testing.assert_allclose(iou3d_equal_yaw(same, flipped), iou3d(same, flipped), atol=1e-12)
    other = _random_boxes(rng, 20)
    np.testing.assert_allclose(
        iou3d_equal_yaw_paired(boxes[:20], other), np.diag(iou3d_equal_yaw(boxes[:20], other))
    )
    np.testing.assert_allclose(iou3d_paired(boxes[:20], other), np.diag(iou3d(boxes[:20], other)))
    np.testing.assert_allclose(
        iou2d_paired(
            boxes[:20, :4] * [1, 1, 0, 0] + [0, 0, 5, 5], other[:, :4] * [1, 1, 0, 0] + [0, 0, 4, 6]
        ),
        np.diag(
            iou2d(
                boxes[:20, :4] * [1, 1, 0, 0] + [0, 0, 5, 5],
                other[:, :4] * [1, 1, 0, 0] + [0, 0, 4, 6],
            )
        ),
    )


def test_iou2d_giou_and_ioa():
    a = np.array([[0.0, 0.0, 2.0, 2.0], [5.0, 5.0, 4.0, 6.0]])  # second: x2 < x1, empty
    b = np.array([[1.0, 1.0, 3.0, 3.0], [2.0, 0.0, 4.0, 2.0]])
    np.testing.assert_allclose(iou2d(a, b), [[1 / 7, 0.0], [0.0, 0.0]])
    np.testing.assert_allclose(ioa2d(a, b), [[0.25, 0.0], [0.0, 0.0]])
    # touching boxes: IoU 0, hull 4 x 2 = union: GIoU 0; disjoint apart: negative
    assert giou2d(a[:1], b[1:])[0, 0] == pytest.approx(0.0)
    far = np.array([[4.0, 0.0, 6.0, 2.0]])
    assert giou2d(a[:1], far)[0, 0] == pytest.approx(0.0 - (12 - 8) / 12)


def test_bad_boxes_name_the_row_and_field():
    good = np.zeros((1, 7)) + 1.0
    with pytest.raises(BoxError, match=r"boxes b: row 0 field 'yaw' is nan"):
        iou3d(good, np.array([[0, 0, 0, 1, 1, 1, np.nan]]))
    with pytest.raises(BoxError, match=r"row 0 field 'w' is negative"):
        iou3d(np.array([[0, 0, 0, 1, -1, 1, 0.0]]), good)
    with pytest.raises(BoxError, match=r"expected \(N, 4\)"):
        iou2d(np.zeros((2, 3)), np.zeros((1, 4)))
    assert iou3d(np.zeros((0, 7)), good).shape == (0, 1)


_finite = dict(allow_nan=False, allow_infinity=False)


@settings(max_examples=60, deadline=None)
@given(
    centres=arrays(np.float64, (6, 3), elements=st.floats(-3, 3, **_finite)),
    sizes=arrays(np.float64, (6, 3), elements=st.floats(0.05, 4, **_finite)),
    yaws=arrays(np.float64, 6, elements=st.floats(-4, 4, **_finite)),
    turn=st.floats(-np.pi, np.pi, **_finite),
    shift=arrays(np.float64, 3, elements=st.floats(-50, 50, **_finite)),
)
def test_iou3d_properties(centres, sizes, yaws, turn, shift):
    boxes = np.c_[centres, sizes, yaws]
    iou = iou3d(boxes, boxes)
    assert np.all((iou >= 0) & (iou <= 1))
    np.testing.assert_allclose(iou, iou.T, atol=1e-12)
    np.testing.assert_allclose(np.diag(iou), 1.0, atol=1e-12)
    vol = np.prod(sizes, axis=1)
    assert np.all(iou <= np.minimum.outer(vol, vol) / np.maximum.outer(vol, vol) + 1e-12)
    # a common rigid motion of the ground frame leaves every IoU unchanged
    c, s = np.cos(turn), np.sin(turn)
    moved = boxes.copy()
    moved[:, 0] = c * boxes[:, 0] - s * boxes[:, 1] + shift[0]
    moved[:, 1] = s * boxes[:, 0] + c * boxes[:, 1] + shift[1]
    moved[:, 2] += shift[2]
    moved[:, 6] += turn
    np.testing.assert_allclose(iou3d(moved, moved), iou, atol=1e-9)


def test_convex_hull_and_giou3d_match_shapely():
    from shapely.geometry import MultiPoint

    rng = np.random.default_rng(4)
    pts = rng.normal(size=(300, 8, 2))
    pts[:50, 4:] = pts[:50, :4]  # repeated points
    pts[50:60] = 0.0  # all points equal
    ref = np.array([MultiPoint(p).convex_hull.area for p in pts])
    np.testing.assert_allclose(convex_hull_area(pts), ref, atol=1e-12)
    a, b = _random_boxes(rng, 25), np.r_[_random_boxes(rng, 20), _edge_cases()]
    ca, cb = bev_corners(a), bev_corners(b)
    iou = _shapely_iou3d(a, b)
    expected = np.zeros_like(iou)
    for i in range(len(a)):
        for j in range(len(b)):
            hull = MultiPoint(np.r_[ca[i], cb[j]]).convex_hull.area
            top = max(a[i, 2] + a[i, 5] / 2, b[j, 2] + b[j, 5] / 2)
            bottom = min(a[i, 2] - a[i, 5] / 2, b[j, 2] - b[j, 5] / 2)
            enclosing = hull * (top - bottom)
            inter_v = iou[i, j] * (np.prod(a[i, 3:6]) + np.prod(b[j, 3:6])) / (1 + iou[i, j])
            union = np.prod(a[i, 3:6]) + np.prod(b[j, 3:6]) - inter_v
            expected[i, j] = (
                iou[i, j] - (enclosing - union) / enclosing if enclosing > 0 else iou[i, j]
            )
    np.testing.assert_allclose(giou3d(a, b), expected, atol=1e-9)
    assert giou3d(a[:1], a[:1])[0, 0] == pytest.approx(1.0)

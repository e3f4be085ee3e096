"""tracking.evaluation.oracle_association: the labels' ids on a run's detections."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from tracking.evaluation.jrdb import evaluate_jrdb_tracks
from tracking.evaluation.oracle_association import fill_gaps, match_frame, perfect_association
from tracking.geometry.iou import iou3d
from tracking.io.jrdb.results import JRDBTracks


def box(x: float, y: float = 5.0, yaw: float = 0.0) -> list[float]:
    """A 1 m cube standing at (x, y): IoU with an equal cube offset by dx along x is
    (1 - dx) / (1 + dx)."""
    return [x, y, 0.5, 1.0, 1.0, 1.0, yaw]


def test_match_frame_takes_the_most_pairs_then_the_largest_iou():
    # det 0 sits on label 0 (IoU 1) and overlaps label 1 at 0.31; det 1 overlaps label 0 only,
    # at 1/3. The largest IoU sum (1.0) pairs one; the most pairs is two (0.31 + 0.33)
    gt = np.array([box(0.0), box(0.527)])
    det = np.array([box(0.0), box(-0.5)])
    iou = iou3d(gt, det)
    np.testing.assert_allclose(iou, [[1.0, 1 / 3], [0.473 / 1.527, 0.0]], atol=1e-9)
    assert match_frame(gt, det, 0.3) == [(0, 1), (1, 0)]
    assert match_frame(gt, det, 0.32) == [(0, 0)]  # 0.3098 is under it: one pair left
    assert match_frame(gt, det[:0], 0.3) == [] and match_frame(gt[:0], det, 0.3) == []


def _best_by_enumeration(iou: np.ndarray, threshold: float) -> tuple[int, float]:
    """(pairs, IoU sum) of the best matching, by trying every injective map of labels."""
    n, m = iou.shape
    best = (0, 0.0)
    for k in range(min(n, m) + 1):
        for rows in itertools.combinations(range(n), k):
            for cols in itertools.permutations(range(m), k):
                v = iou[list(rows), list(cols)]
                if (v >= threshold).all():
                    best = max(best, (k, float(v.sum())))
    return best


@pytest.mark.parametrize("seed", range(12))
def test_match_frame_equals_enumeration_of_every_matching(seed):
    rng = np.random.default_rng(seed)
    n, m = rng.integers(1, 5, size=2)
    gt = np.array([box(x, y) for x, y in rng.uniform(0, 1.5, size=(n, 2))])
    det = np.array([box(x, y) for x, y in rng.uniform(0, 1.5, size=(m, 2))])
    pairs = match_frame(gt, det, 0.3)
    iou = iou3d(gt, det)
    got = (len(pairs), float(sum(iou[r, c] for r, c in pairs)))
    want = _best_by_enumeration(iou, 0.3)
    assert got[0] == want[0] and got[1] == pytest.approx(want[1], abs=1e-12)
    assert len({r for r, _ in pairs}) == len(pairs) == len({c for _, c in pairs})


def _gt() -> JRDBTracks:
    """Person 7 at x = 0, 1, 2 in frames 0-2; person 9 at x = 10 in frames 0-2; person 4 at
    30 m (beyond the evaluator's 25 m) in frame 0."""
    frames = [0, 1, 2, 0, 1, 2, 0]
    ids = [7, 7, 7, 9, 9, 9, 4]
    boxes = [box(0.0), box(1.0), box(2.0), box(10.0), box(10.0), box(10.0), box(30.0, 0.0)]
    return JRDBTracks.from_arrays(frames, ids, boxes)


def test_perfect_association_keeps_matched_detections_with_their_persons_id():
    gt = _gt()
    # frame 0: person 7 (off by 0.1), a box on nobody, the far person; frame 1: person 9 only;
    # frame 2: person 7 and person 9, listed the other way round
    frames = [0, 0, 0, 1, 2, 2]
    boxes = [box(0.1), box(5.0), box(30.0, 0.0), box(10.2), box(10.0), box(2.0)]
    out = perfect_association(gt, frames, boxes)
    assert out.frame.tolist() == [0, 1, 2, 2]
    assert out.track_id.tolist() == [7, 9, 7, 9]  # in each frame, in the labels' order
    np.testing.assert_array_equal(out.boxes[:, 0], [0.1, 10.2, 2.0, 10.0])
    m = evaluate_jrdb_tracks({"s": gt}, {"s": out}, {"s": 3})["pedestrian"]
    # 6 labelled boxes within 25 m, 4 found, no false box, no switch: MOTA = 4 / 6
    assert (m["CLR_TP"], m["CLR_FN"], m["CLR_FP"], m["IDSW"]) == (4, 2, 0, 0)
    assert m["MOTA"] == pytest.approx(100 * 4 / 6)
    empty = perfect_association(gt, [], np.zeros((0, 7)))
    assert len(empty) == 0 and empty.boxes.shape == (0, 7)


def test_perfect_association_names_mismatched_or_non_finite_detections():
    gt = _gt()
    with pytest.raises(ValueError, match=r"det_boxes must be \(2, 7\).*got \(3, 7\)"):
        perfect_association(gt, [0, 1], np.array([box(0.0)] * 3))
    nan = np.array([box(0.0), box(1.0)])
    nan[1, 5] = np.nan
    with pytest.raises(ValueError, match=r"detection row 1 \(frame 1\) has a non-finite box"):
        perfect_association(gt, [0, 1], nan)


def test_fill_gaps_interpolates_gaps_up_to_max_gap_along_the_shorter_arc():
    # id 3: frames 0 and 3, x 0 -> 3, yaw 3.0 -> -3.0 (0.283 rad apart across pi);
    # id 5: frames 0 and 10 (a gap of 9 frames); id 6: frames 4 and 5 (no gap)
    tracks = JRDBTracks.from_arrays(
        [0, 3, 0, 10, 4, 5],
        [3, 3, 5, 5, 6, 6],
        [box(0.0, yaw=3.0), box(3.0, yaw=-3.0), box(0.0), box(9.0), box(1.0), box(1.0)],
    )
    out = fill_gaps(tracks, max_gap=8)
    assert list(zip(out.frame.tolist(), out.track_id.tolist(), strict=True)) == [
        (0, 3), (0, 5), (1, 3), (2, 3), (3, 3), (4, 6), (5, 6), (10, 5),
    ]  # fmt: skip
    filled = out.boxes[(out.track_id == 3) & np.isin(out.frame, [1, 2])]
    np.testing.assert_allclose(filled[:, 0], [1.0, 2.0])
    arc = 2 * np.pi - 6.0
    np.testing.assert_allclose(filled[:, 6], [3.0 + arc / 3, 3.0 + 2 * arc / 3 - 2 * np.pi])
    assert len(fill_gaps(tracks, max_gap=9)) == len(out) + 9  # id 5's gap of 9 now filled
    assert len(fill_gaps(tracks, max_gap=0)) == len(tracks)
    with pytest.raises(ValueError, match="max_gap must be >= 0"):
        fill_gaps(tracks, -1)

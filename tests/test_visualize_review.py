"""Overlays and whole-sequence pictures land where the geometry says (pinned pixels, not images)."""

from __future__ import annotations

import numpy as np

from tracking.visualize import (
    DET_COLOUR,
    GT_COLOUR,
    GT_TRAJ_COLOUR,
    MISS_COLOUR,
    TIMELINE_ABSENT,
    TIMELINE_MISS,
    BevView,
    VideoSink,
    id_colour,
    id_timeline,
    match_tracks_to_gt,
    positions_by_id,
    render_bev,
    render_id_timeline,
    render_panorama,
    render_trajectories,
)

VIEW = BevView(extent_m=10.0, px_per_m=10.0)


def test_bev_overlays_ground_truth_and_detections_at_their_places():
    gt = np.array([[5.0, -3.0, 0.0, 1.0, 1.0, 1.7, 0.0]])
    det = np.array([[-5.0, 3.0, 0.0, 1.0, 1.0, 1.7, 0.0], [np.nan] * 7])
    img = render_bev(np.zeros((0, 3)), np.zeros(0), np.zeros((0, 7)), view=VIEW,
                     gt_boxes=gt, det_boxes=det)  # fmt: skip
    # gt front edge x = 5.5 m -> row 45, y in [-3.5, -2.5] -> cols 125..135
    assert (img[45, 126:135] == GT_COLOUR).all()
    # det front edge x = -4.5 m -> row 145, y in [2.5, 3.5] -> cols 65..75
    assert (img[145, 66:75] == DET_COLOUR).all()
    assert (img[100, 170] == 18).all()  # background elsewhere


def test_bev_track_is_drawn_over_its_ground_truth():
    box = np.array([[5.0, -3.0, 0.0, 1.0, 1.0, 1.7, 0.0]])
    img = render_bev(np.zeros((0, 3)), np.array([7]), box, view=VIEW, gt_boxes=box)
    assert (img[45, 127:134] == id_colour(7)).all()


def test_panorama_overlays_and_the_seam():
    img = np.zeros((50, 100, 3), np.uint8)
    out = render_panorama(img, np.zeros(0), np.zeros((0, 4)),
                          gt_boxes2d=np.array([[20.0, 10.0, 40.0, 40.0]]),
                          det_boxes2d=np.array([[90.0, 5.0, 110.0, 45.0]]))  # fmt: skip
    assert (out[25, 20] == GT_COLOUR).all() and (out[10, 30] == GT_COLOUR).all()
    assert (out[25, 90] == DET_COLOUR).all()
    assert (out[25, 10] == DET_COLOUR).all()  # the box across the seam: its right edge at 110 - 100
    assert (out[45, 5] == DET_COLOUR).all()  # and its wrapped bottom edge
    assert (out[25, 30] == 0).all()  # inside a box nothing is filled


def test_trajectories_draw_tracks_and_ground_truth_paths():
    tracks = {4: np.array([[0.0, -2.0], [5.0, -2.0]])}
    gt = {1: np.array([[0.0, 2.0], [5.0, 2.0]])}
    img = render_trajectories(tracks, gt, VIEW)
    # track: y = -2 m -> col 120, x from 0 to 5 m -> rows 100..50
    assert (img[75, 120] == id_colour(4)).all()
    assert (img[75, 79:82] == GT_TRAJ_COLOUR).all()  # 3 px wide around col 80
    assert (img[75, 140] == 18).all()


def test_positions_by_id_orders_rows_by_frame():
    got = positions_by_id(np.array([2, 0, 1, 0]), np.array([5, 5, 5, 6]),
                          np.array([[2.0, 0], [0.0, 0], [1.0, 0], [9.0, 9]]))  # fmt: skip
    assert got[5][:, 0].tolist() == [0.0, 1.0, 2.0] and got[6].tolist() == [[9.0, 9.0]]


def test_match_leaves_out_pairs_beyond_the_distance():
    m = match_tracks_to_gt(np.array([1, 2]), np.array([[0.0, 0], [5, 5]]),
                           np.array([10, 11]), np.array([[0.3, 0], [5, 7]]), max_dist=1.0)  # fmt: skip
    assert m == {1: 10}


def test_match_is_a_gated_minimum_distance_assignment():
    """The oracle appearance variant (scripts/bench_pipeline.py) pairs detections with labels
    by this: a minimum total distance, and a pair beyond the gate is dropped, not replaced."""
    ids = np.array([7, 8, 9])
    rows = np.array([[0.0, 0.0], [1.0, 0.0], [5.0, 5.0]])
    labels = np.array([[1.1, 0.0], [0.2, 0.1]])
    assert match_tracks_to_gt(np.array([1, 2]), labels, ids, rows, 0.5) == {1: 8, 2: 7}
    # within 0.15 m only label 2 and row 7 (0.22 m) fail; label 1 keeps row 8 (0.1 m)
    assert match_tracks_to_gt(np.array([1, 2]), labels, ids, rows, 0.15) == {1: 8}
    # the gate is inclusive: a pair at exactly the distance is kept
    assert match_tracks_to_gt(np.array([1]), np.array([[0.5, 0.0]]), ids[:1], rows[:1], 0.5) == {
        1: 7
    }
    assert match_tracks_to_gt(np.array([1]), labels[:1], ids[:0], rows[:0], 0.5) == {}


def _timeline():
    gt = {
        0: (np.array([1]), np.array([[0.0, 0.0]])),
        1: (np.array([1, 2]), np.array([[0.0, 0.0], [5.0, 5.0]])),
        2: (np.array([1, 2]), np.array([[0.0, 0.0], [5.0, 5.0]])),
        3: (np.array([1]), np.array([[0.0, 0.0]])),
    }
    tracks = {
        0: (np.array([10]), np.array([[0.1, 0.0]])),
        1: (np.array([10]), np.array([[0.1, 0.0]])),
        2: (np.array([11, 12]), np.array([[0.0, 0.2], [5.0, 5.3]])),
        3: (np.array([11]), np.array([[0.0, 0.2]])),
    }
    return id_timeline([0, 1, 2, 3], gt, tracks)


def test_id_timeline_says_which_track_covers_whom_when():
    order, grid = _timeline()
    assert order == [1, 2]
    assert grid.tolist() == [
        [10, 10, 11, 11],
        [TIMELINE_ABSENT, TIMELINE_MISS, 12, TIMELINE_ABSENT],
    ]


def test_id_timeline_picture_cells_misses_and_switch_ticks():
    order, grid = _timeline()
    img = render_id_timeline(order, grid, cell_w=4, row_h=8, margin=20)

    def cell(r, k, dx=2):
        return img[20 + r * 8 + 3, 20 + k * 4 + dx]

    assert (cell(0, 0) == id_colour(10)).all() and (cell(0, 2) == id_colour(11)).all()
    assert (cell(0, 2, dx=0) == 255).all()  # identity switch 10 -> 11 at frame 2
    assert (cell(0, 1, dx=0) == id_colour(10)).all()  # no tick without a switch
    assert (cell(1, 1) == MISS_COLOUR).all() and (cell(1, 2) == id_colour(12)).all()
    assert (cell(1, 0) == 18).all() and (cell(1, 3) == 18).all()
    assert img.shape == (20 + 2 * 8, 20 + 4 * 4, 3)


def test_video_sink_falls_back_to_the_next_codec(tmp_path):
    sink = VideoSink(tmp_path / "a.mp4", 15.0, codecs=("zzzz", "mp4v"))
    for _ in range(3):
        sink.write(np.zeros((32, 48, 3), np.uint8))
    path = sink.close()
    if sink.codec is None:  # an OpenCV without any mp4 encoder: it says so and writes nothing
        assert sink.failed and path is None
    else:
        assert sink.codec == "mp4v" and path is not None and path.stat().st_size > 0


def test_video_sink_without_any_codec_writes_nothing(tmp_path):
    sink = VideoSink(tmp_path / "b.mp4", 15.0, codecs=("zzzz",))
    sink.write(np.zeros((32, 48, 3), np.uint8))
    assert sink.failed and sink.close() is None and sink.codec is None

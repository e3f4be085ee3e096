"""Pictures land where the geometry says: boxes at their metric place, ids' colours, seam boxes twice."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np

from tracking.visualize import (
    BevView,
    PictureWriter,
    TrailBook,
    id_colour,
    render_bev,
    render_panorama,
)


def test_bev_maps_forward_up_and_left_left():
    v = BevView(extent_m=10.0, px_per_m=10.0)
    px = v.to_px(np.array([[0.0, 0.0], [5.0, 0.0], [0.0, 5.0]]))
    assert px.tolist() == [[100, 100], [100, 50], [50, 100]]


def test_bev_draws_a_track_in_its_colour_at_its_place():
    v = BevView(extent_m=10.0, px_per_m=10.0)
    box = np.array([[5.0, -3.0, 0.0, 1.0, 1.0, 1.7, 0.0]])
    img = render_bev(np.zeros((0, 3)), np.array([7]), box, view=v)
    col = np.array(id_colour(7))
    # the footprint's front edge x = 5.5 m -> row 45, spanning y in [-3.5, -2.5] -> cols 125..135
    assert (img[45, 127:134] == col).all(axis=1).all()
    assert not (img[80:, :] == col).all(axis=2).any()  # nothing behind the robot


def test_panorama_box_across_the_seam_is_drawn_on_both_sides():
    img = np.zeros((50, 100, 3), np.uint8)
    out = render_panorama(img, np.array([3]), np.array([[90.0, 10.0, 110.0, 40.0]]))
    col = np.array(id_colour(3))
    assert (out[25, 90] == col).all() and (out[25, 10] == col).all()
    assert not (out[25, 50] == col).all()


def test_picture_writer_writes_pngs_and_an_mp4(tmp_path):
    pw = PictureWriter(tmp_path, mp4=True, view=BevView(5.0, 10.0), trails=TrailBook(5))
    img = np.zeros((48, 160, 3), np.uint8)
    for f in range(3):
        ts = SimpleNamespace(
            ids=np.array([1]),
            boxes=np.array([[1.0 + 0.2 * f, 0.0, 0.0, 0.5, 0.5, 1.7, 0.0]]),
            boxes2d=np.array([[10.0, 5.0, 30.0, 40.0]]),
        )
        pw(f, img, np.random.default_rng(f).normal(size=(100, 4)), ts)
    videos = pw.close()
    assert sorted(p.name for p in (tmp_path / "bev").iterdir()) == [
        "000000.png",
        "000001.png",
        "000002.png",
    ]
    assert len(list((tmp_path / "panorama").iterdir())) == 3
    assert len(pw.trails.trails[1]) == 3
    for v in videos:  # OpenCV wheels ship an mp4v encoder; if one is missing the writer says so
        assert v.stat().st_size > 0

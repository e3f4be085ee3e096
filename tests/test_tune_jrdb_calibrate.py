"""scripts/tune_jrdb.py --calibrate-appearance: detections take the id of the 2D label they
overlap; false positives and low scores stay out; the fit equals one on the true assignment."""

from __future__ import annotations

import numpy as np
import pytest

from tracking.appearance_llr import LabelledFrame, fit_appearance_llr, labelled_pair_distances
from tracking.io.jrdb.labels import JRDBBoxes2D, write_labels_2d
from tracking.types import Detections2D, Detections3D, FrameInput


@pytest.fixture(scope="module")
def tune(load_script):
    return load_script("tune_jrdb")


def test_calibration_matches_labels_and_skips_false_positives(tune, tmp_path):
    rng = np.random.default_rng(0)
    ident = np.eye(3, 8)
    labels, frames, truth = {}, [], []
    for f in range(40):
        x1 = np.array([100.0, 300.0, 500.0]) + f
        boxes = np.stack([x1, np.full(3, 50.0), x1 + 40, np.full(3, 150.0)], 1)
        labels[f] = JRDBBoxes2D(
            np.array([f"pedestrian:{k + 1}" for k in range(3)]),
            np.arange(1, 4),
            boxes,
            np.zeros(3, dtype=np.int64),
            np.zeros(3, dtype=bool),
        )
        feats = ident + rng.normal(0, 0.3, (3, 8))
        xy = np.array([[3.0, 0.0], [3.0, 1.0], [3.0, 2.0]]) + rng.normal(0, 0.05, (3, 2))
        # detections in shuffled order, one false positive far from every label, one low score
        fp_box = np.array([[1000.0, 50.0, 1040.0, 150.0]])
        order = rng.permutation(3)
        b2 = np.vstack([boxes[order] + rng.normal(0, 1.0, (3, 4)), fp_box, boxes[:1]])
        b3 = np.zeros((5, 7))
        b3[:3, :2], b3[3, :2], b3[4, :2] = xy[order], [3.0, 0.5], xy[0]
        f_all = np.vstack([feats[order], rng.normal(size=(1, 8)), rng.normal(size=(1, 8))])
        scores = np.array([0.9, 0.9, 0.9, 0.9, 0.1])
        frames.append(FrameInput(f, Detections3D(b3, scores, b2, f_all), Detections2D()))
        truth.append(LabelledFrame(f, np.arange(1, 4), feats, xy))
    write_labels_2d(tmp_path / "labels" / "labels_2d_stitched" / "seq.json", labels)
    got = tune.calibrate_appearance(tmp_path, [("seq", frames)], 0.3)
    want = fit_appearance_llr(*labelled_pair_distances(truth))
    assert got["n_same"] == want.n_same and got["n_other"] == want.n_other
    assert got["temperature"] == pytest.approx(want.temperature, rel=1e-12)
    assert got["offset"] == pytest.approx(want.offset, rel=1e-12)
    assert got["overrides"] == want.overrides()
    assert got["overrides"]["association.cost"] == "sum"
    assert got["frames_without_features_or_2d_boxes"] == 0
    # a frame without features is counted, not silently dropped
    bare = [FrameInput(0, Detections3D(frames[0].dets3d.boxes, frames[0].dets3d.scores))]
    counted = tune.calibrate_appearance(tmp_path, [("seq", bare + frames[1:])], 0.3)
    assert counted["frames_without_features_or_2d_boxes"] == 1


def test_calibration_names_the_frame_and_field_of_non_finite_features(tune, tmp_path):
    box = np.array([[100.0, 50.0, 140.0, 150.0]])
    labels = {3: JRDBBoxes2D(np.array(["pedestrian:1"]), np.array([1]), box, np.zeros(1, int),
                             np.zeros(1, bool))}  # fmt: skip
    write_labels_2d(tmp_path / "labels" / "labels_2d_stitched" / "seq.json", labels)
    feat = np.full((1, 4), np.nan)
    frame = FrameInput(3, Detections3D(np.zeros((1, 7)), np.ones(1), box, feat), Detections2D())
    with pytest.raises(SystemExit, match=r"seq\.npz: frame 3: field 'features': 1 rows"):
        tune.calibrate_appearance(tmp_path, [("seq", [frame])], 0.3)

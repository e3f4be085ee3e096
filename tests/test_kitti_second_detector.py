"""A second 3D detector with another score scale: PV-RCNN-format detections made here from the
real PointRCNN ones (scores squashed monotonically into [0, 1] by a sigmoid, some headings
un-wrapped by 2 pi), written in the KITTI detection CSV layout under tmp_path.

With a calibration fitted on each detector's own files the tracker gives exactly the result of the
original-scale run (the calibration is rank-based): fitted on the same 3 sequences, and fitted on
the whole split (then equal to the shipped presets' PointRCNN run). With PointRCNN's table it
warns about the score scale and, on the 2D presets, writes no Car track (an error with the
reason). A fit on a few sequences only is not the split's: pedestrian score quantiles of 3
sequences differ enough to halve the boxes kept by the 2D preset's rule (729 vs 289)."""

from __future__ import annotations

import json
import logging
from pathlib import Path

import numpy as np
import pytest
import yaml

from jrmot_train.track import main as track_main
from tracking.io.kitti.labels import read_tracking_file

SEQUENCES = ("0000", "0003", "0017")  # the runs; the made-up detector covers the whole split
CLASSES = ("Car", "Pedestrian")


def pv_score(raw: np.ndarray) -> np.ndarray:
    """A detector-like probability: PointRCNN's logit 1 -> 0.5, its top scores -> ~1."""
    return 1.0 / (1.0 + np.exp(-(raw - 1.0) / 1.5))


def make_second_detector_root(src: Path, dst: Path) -> None:
    """``dst``: a KITTI tracking root whose 3D detections are PV-RCNN-like (see module doc)."""
    for name in ("calib", "label_02", "detections_2d_rrc"):
        (dst / name).symlink_to(src / name)
    (dst / "seqmaps").symlink_to(src / "seqmaps")
    seqmap = [ln for ln in (src / "seqmaps" / "train.seqmap").read_text().splitlines() if ln]
    for cls in CLASSES:
        out = dst / "detections_3d_pointrcnn" / cls
        out.mkdir(parents=True)
        for seq in [ln.split()[0] for ln in seqmap]:
            lines = (src / "detections_3d_pointrcnn" / cls / f"{seq}.txt").read_text().split()
            rows = []
            for i, line in enumerate(lines):
                c = line.split(",")
                c[6] = repr(float(pv_score(np.float64(c[6]))))
                if i % 3 == 0:  # un-wrapped headings: rot_y and alpha + 2 pi
                    c[13] = repr(float(c[13]) + 2 * np.pi)
                    c[14] = repr(float(c[14]) + 2 * np.pi)
                rows.append(",".join(c))
            (out / f"{seq}.txt").write_text("\n".join(rows) + "\n")


def run(root: Path, out: Path, *extra: str) -> int:
    args = ["kitti", "--root", str(root), "--out", str(out), "--sequences", *SEQUENCES]
    return track_main([*args, *extra])


def fit_split(root: Path, out: Path, detector: str) -> Path:
    assert (
        track_main(["kitti", "--root", str(root), "--out", str(out), "--fit-scores", detector]) == 0
    )
    return out / "scores.yaml"


def assert_same_results(a: dict, b: dict) -> int:
    """Same rows, ids, 2D boxes and scores; 3D boxes equal up to the written heading rounding."""
    n = 0
    for seq in SEQUENCES:
        fa, ia, ta, b2a, b3a, sa = a[seq]
        fb, ib, tb, b2b, b3b, sb = b[seq]
        assert np.array_equal(fa, fb) and np.array_equal(ia, ib) and np.array_equal(ta, tb), seq
        assert np.array_equal(b2a, b2b) and np.array_equal(sa, sb), seq
        np.testing.assert_allclose(b3a, b3b, atol=0.011)  # headings written rounded, 2 pi apart
        n += len(fa)
    return n


def result_rows(folder: Path) -> dict[str, tuple]:
    out = {}
    for seq in SEQUENCES:
        r = read_tracking_file(folder / f"{seq}.txt")
        out[seq] = (r.frame, r.track_id, r.type, r.boxes2d, r.hwl_xyz_ry, r.score)
    return out


@pytest.fixture(scope="module")
def roots(shared_data, tmp_path_factory):
    src = shared_data / "kitti_tracking"
    pv = tmp_path_factory.mktemp("pvrcnn_root")
    make_second_detector_root(src, pv)
    return src, pv


@pytest.mark.data
def test_own_calibration_gives_the_original_scale_result_exactly(roots, tmp_path):
    src, pv = roots
    scores = pv / "detections_3d_pointrcnn" / "Car" / "0000.txt"
    s = np.array([float(ln.split(",")[6]) for ln in scores.read_text().split()])
    assert 0.0 < s.min() and s.max() < 1.0  # the made-up detector's scale
    assert run(src, tmp_path / "fit_src", "--fit-scores", "pointrcnn") == 0
    assert run(pv, tmp_path / "fit_pv", "--fit-scores", "pvrcnn") == 0
    p = ["--protocol", "3d"]
    assert run(src, tmp_path / "a", *p, "--scores", str(tmp_path / "fit_src" / "scores.yaml")) == 0
    assert run(pv, tmp_path / "b", *p, "--scores", str(tmp_path / "fit_pv" / "scores.yaml")) == 0
    n_boxes = assert_same_results(result_rows(tmp_path / "a"), result_rows(tmp_path / "b"))
    summary = json.loads((tmp_path / "b" / "summary.json").read_text())
    assert summary["empty_classes"] == []
    assert summary["command"] == "kitti" and summary["strict"] is False  # one write, both parts
    for cls in CLASSES:
        assert summary["totals"][cls]["tracks"] > 0, cls
    assert sum(t["boxes"] for t in summary["totals"].values()) == n_boxes


@pytest.mark.data
def test_split_fit_reproduces_the_shipped_presets_on_a_new_scale(roots, tmp_path):
    """PV-RCNN with its own whole-split fit = PointRCNN with the presets' (2D protocol) tables."""
    src, pv = roots
    table = fit_split(pv, tmp_path / "fit", "pvrcnn")
    assert run(src, tmp_path / "a") == 0
    assert run(pv, tmp_path / "b", "--scores", str(table)) == 0
    assert assert_same_results(result_rows(tmp_path / "a"), result_rows(tmp_path / "b")) > 0
    # and fitting PointRCNN's own files again gives the presets' table, knot for knot
    from tracking.config import load_preset

    again = yaml.safe_load(fit_split(src, tmp_path / "fit_src", "pointrcnn").read_text())
    for cls in CLASSES:
        assert again[cls]["quantiles"] == load_preset(f"kitti_{cls.lower()}").scores.quantiles


@pytest.mark.data
def test_wrong_detector_table_warns_and_an_empty_class_is_an_error(roots, tmp_path, caplog):
    _, pv = roots
    with caplog.at_level(logging.WARNING):
        # the shipped PointRCNN tables; a birth rule that no [0, 1] score passes on their scale
        code = run(pv, tmp_path / "res", "--set", "lifecycle.birth_min_score=0.8")
    mismatch = [r.getMessage() for r in caplog.records if "SCORE SCALE MISMATCH" in r.getMessage()]
    assert len(mismatch) == len(CLASSES)  # once per class (one table each), not per sequence
    assert "'pointrcnn'" in mismatch[0] and "[0." in mismatch[0]
    summary = json.loads((tmp_path / "res" / "summary.json").read_text())
    assert summary["empty_classes"] == summary["rejected_classes"] == list(CLASSES)
    assert code == 3
    errors = [r.getMessage() for r in caplog.records if "EMPTY RESULT" in r.getMessage()]
    assert errors and "birth_min_score" in errors[0]
    rows = {(r["class"], r["sequence"]): r for r in summary["rows"]}
    assert rows[("Car", "0000")]["detections"] > 0 and rows[("Car", "0000")]["boxes"] == 0


@pytest.mark.data
def test_a_score_file_without_a_class_is_one_line_error(shared_data, tmp_path, capsys):
    scores = tmp_path / "scores.yaml"
    scores.write_text("Car: {detector: other, quantiles: [0.0, 1.0]}\n")
    root = shared_data / "kitti_tracking"
    argv = ["kitti", "--root", str(root), "--out", str(tmp_path / "out"), "--scores", str(scores)]
    assert track_main(argv) == 2
    err = capsys.readouterr().err
    assert "no score calibration for class(es) ['Pedestrian']" in err and "Traceback" not in err

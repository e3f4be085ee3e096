"""KITTI protocols: the CIWT oracle from trackeval (real data), the rules on a hand-made frame,
and bad input reported with file and line."""

from __future__ import annotations

import contextlib
import io
from pathlib import Path

import numpy as np
import pytest

from tracking.evaluation.benchmark import evaluate_kitti
from tracking.evaluation.kitti import ResultFileError

ORACLE_FIELDS = ("HOTA", "DetA", "AssA", "LocA", "MOTA", "MOTP", "IDSW", "Frag", "MT", "ML", "IDF1")


def _read_oracle(path: Path) -> dict[str, dict[str, str]]:
    out: dict[str, dict[str, str]] = {}
    lines = [line for line in path.read_text().splitlines() if line.strip()]
    for i, line in enumerate(lines):
        if line.startswith("## "):
            names, values = lines[i + 1].split(), lines[i + 2].split()
            out[line[3:].strip()] = dict(zip(names, values, strict=True))
    return out


@pytest.mark.data
def test_kitti2d_reproduces_the_trackeval_oracle_for_ciwt(shared_data: Path):
    root = shared_data / "kitti_tracking"
    oracle = _read_oracle(root / "oracle_CIWT_train_trackeval.txt")
    ours = evaluate_kitti(root, root / "trackers_CIWT_2d", root / "seqmaps" / "train.seqmap")
    for cls in ("car", "pedestrian"):
        for name in ORACLE_FIELDS:
            # trackeval prints every value with '{:1.5g}'
            assert f"{ours[cls][name]:1.5g}" == oracle[cls][name], (cls, name)
        # and everything else it printed
        for name, printed in oracle[cls].items():
            if name in ours[cls]:
                assert f"{ours[cls][name]:1.5g}" == printed, (cls, name)


def _row(frame, tid, typ, box, occ=0, trunc=0, score=None, box3d="1.5 1.6 4.0 0.0 1.5 10.0 0.0"):
    x1, y1, x2, y2 = box
    line = f"{frame} {tid} {typ} {trunc} {occ} 0.0 {x1} {y1} {x2} {y2} {box3d}"
    return line + (f" {score}" if score is not None else "")


def _layout(tmp_path: Path, gt_rows: list[str], result_rows: list[str], n_frames: int = 3):
    (tmp_path / "label_02").mkdir()
    (tmp_path / "results").mkdir()
    (tmp_path / "label_02" / "0000.txt").write_text("\n".join(gt_rows) + "\n")
    (tmp_path / "results" / "0000.txt").write_text("\n".join(result_rows) + "\n")
    (tmp_path / "seqmap").write_text(f"0000 empty 000000 {n_frames:06d}\n")
    return tmp_path, tmp_path / "results", tmp_path / "seqmap"


GT = [
    _row(0, 0, "Car", (100, 100, 200, 200)),
    _row(0, 1, "Van", (300, 100, 400, 200)),
    _row(0, -1, "DontCare", (500, 100, 600, 200)),
    _row(0, 2, "Car", (1000, 100, 1100, 200), occ=3),  # too occluded: not scored
]


def test_kitti2d_rules_on_a_hand_made_frame(tmp_path: Path):
    results = [
        _row(0, 5, "Car", (100, 100, 200, 200), score=1),  # TP
        _row(0, 6, "Car", (300, 100, 400, 200), score=1),  # on the Van: removed
        _row(0, 7, "Car", (510, 110, 590, 190), score=1),  # inside DontCare: removed
        _row(0, 8, "Car", (700, 100, 750, 120), score=1),  # 20 px tall: removed
        _row(0, 9, "Car", (800, 100, 900, 200), score=1),  # false positive
        _row(0, 10, "Car", (1000, 100, 1100, 200), score=1),  # on the occluded car: removed
        _row(0, 11, "Pedestrian", (100, 100, 200, 200), score=1),  # another class
    ]
    m = evaluate_kitti(*_layout(tmp_path, GT, results), classes=["car"])["car"]
    assert (m["CLR_TP"], m["CLR_FP"], m["CLR_FN"], m["IDSW"]) == (1, 1, 0, 0)
    assert (m["Dets"], m["GT_Dets"]) == (2, 1)
    assert m["MOTA"] == pytest.approx(0.0)


def test_malformed_result_line_names_file_and_line(tmp_path: Path):
    results = [_row(0, 5, "Car", (100, 100, 200, 200), score=1), "0 6 Car 0 0 0.0 1 2 3"]
    with pytest.raises(ValueError, match=r"results/0000.txt:line 2"):
        evaluate_kitti(*_layout(tmp_path, GT, results), classes=["car"])


def test_non_number_names_file_line_and_field(tmp_path: Path):
    results = [_row(0, 5, "Car", (100, 100, 200, 200), score=1).replace(" 100 ", " abc ", 1)]
    with pytest.raises(ValueError, match=r"results/0000.txt:line 1.*'x1'"):
        evaluate_kitti(*_layout(tmp_path, GT, results), classes=["car"])


def test_unknown_class_names_file_and_line(tmp_path: Path):
    results = [
        _row(0, 5, "Car", (100, 100, 200, 200), 0, 0, 1),
        _row(1, 6, "Spaceship", (1, 1, 50, 50), 0, 0, 1),
    ]
    with pytest.raises(
        ResultFileError, match=r"results/0000.txt:line 2: field 'type': unknown class 'Spaceship'"
    ):
        evaluate_kitti(*_layout(tmp_path, GT, results), classes=["car"])


def test_frame_out_of_range_names_file_and_line(tmp_path: Path):
    results = [
        _row(0, 5, "Car", (100, 100, 200, 200), score=1),
        _row(3, 5, "Car", (1, 1, 50, 50), score=1),
    ]
    with pytest.raises(
        ResultFileError,
        match=r"results/0000.txt:line 2: field 'frame': frame 3 outside the sequence's 0..2",
    ):
        evaluate_kitti(*_layout(tmp_path, GT, results), classes=["car"])


def test_duplicate_track_id_in_a_frame_names_file_and_line(tmp_path: Path):
    results = [
        _row(0, 5, "Car", (100, 100, 200, 200), score=1),
        _row(1, 5, "Car", (100, 100, 200, 200), score=1),
        _row(1, 5, "Car", (300, 100, 400, 200), score=1),
    ]
    with pytest.raises(
        ResultFileError,
        match=r"results/0000.txt:line 3: field 'track_id': track id 5 appears twice in frame 1 \(first at line 2\)",
    ):
        evaluate_kitti(*_layout(tmp_path, GT, results), classes=["car"])


def test_missing_result_file_and_unknown_eval_class(tmp_path: Path):
    gt_dir, res_dir, seqmap = _layout(tmp_path, GT, [])
    (res_dir / "0000.txt").unlink()
    with pytest.raises(FileNotFoundError, match="sequence 0000"):
        evaluate_kitti(gt_dir, res_dir, seqmap)
    (res_dir / "0000.txt").write_text("")
    with pytest.raises(ValueError, match="class 'cyclist' cannot be evaluated"):
        evaluate_kitti(gt_dir, res_dir, seqmap, classes=["cyclist"])


def test_kitti3d_uses_3d_iou_at_quarter_threshold(tmp_path: Path):
    # gt car at z=10 m; result shifted 1.5 m along its 4 m length: 3D IoU 2.5/5.5 = 0.4545 > 0.25
    gt = [_row(f, 0, "Car", (100, 100, 200, 200)) for f in range(3)]
    shifted = "1.5 1.6 4.0 0.0 1.5 11.5 1.5707963267948966"
    far = "1.5 1.6 4.0 0.0 1.5 13.5 1.5707963267948966"  # 3.5 m off: IoU 0.5/7.5 < 0.25
    results = [
        _row(0, 5, "Car", (100, 100, 200, 200), score=2, box3d=shifted),
        _row(1, 5, "Car", (100, 100, 200, 200), score=2, box3d=shifted),
        _row(2, 5, "Car", (100, 100, 200, 200), score=2, box3d=far),
    ]
    gt = [
        g.replace("1.5 1.6 4.0 0.0 1.5 10.0 0.0", "1.5 1.6 4.0 0.0 1.5 10.0 1.5707963267948966")
        for g in gt
    ]
    m = evaluate_kitti(*_layout(tmp_path, gt, results), classes=["car"], mode="kitti3d")["car"]
    assert (m["TP"], m["FN"], m["FP"]) == (2, 1, 1)
    assert m["MOTP"] == pytest.approx(100.0 * 2.5 / 5.5)
    # one track, mean score 2: two TPs give one recall point after the dropped first one
    assert m["best_threshold"] == pytest.approx(2.0)
    assert m["MOTA"] == m["MOTA@best"] == pytest.approx(100.0 * (2 - 1) / 3)
    assert m["sAMOTA"] == pytest.approx(100.0 / 40)  # that point (recall 1/40) has sMOTA 1


def _random_kitti_layout(
    tmp_path: Path, rng: np.random.Generator, n_seq: int = 2, n_frames: int = 25
):
    """Synthetic label/result files exercising every KITTI rule (distractors, DontCare,
    occlusion/truncation, small boxes, ID switches, false positives)."""
    gt_types = ["Car", "Car", "Van", "Pedestrian", "Pedestrian", "Person", "Cyclist"]
    (tmp_path / "gt" / "label_02").mkdir(parents=True)
    (tmp_path / "trk" / "T" / "data").mkdir(parents=True)
    seqmap = []
    for s in range(n_seq):
        name = f"{s:04d}"
        objs = []
        for k in range(14):
            x, y = rng.uniform(0, 1000), rng.uniform(50, 250)
            w, h = rng.uniform(15, 150), rng.uniform(15, 120)
            objs.append(
                (
                    k,
                    gt_types[k % len(gt_types)],
                    x,
                    y,
                    w,
                    h,
                    int(rng.choice([0, 0, 0, 1, 2, 3])),
                    int(rng.choice([0, 0, 0, 1])),
                )
            )
        gt_lines, trk_lines = [], []
        next_id = 100
        for t in range(n_frames):
            for k, typ, x, y, w, h, occ, trunc in objs:
                if rng.random() < 0.15:
                    continue
                x += 3 * t
                gt_lines.append(_row(t, k, typ, (x, y, x + w, y + h), occ=occ, trunc=trunc))
                if typ in ("Cyclist",) or rng.random() < 0.2:
                    continue
                tid = k if rng.random() > 0.1 else next_id
                next_id += tid == next_id
                cls = {"Van": "Car", "Person": "Pedestrian"}.get(typ, typ)
                j = rng.normal(0, 0.08 * w, 4)
                trk_lines.append(
                    _row(
                        t,
                        tid + 1000 * (tid == next_id - 1),
                        cls,
                        (x + j[0], y + j[1], x + w + j[2], y + h + j[3]),
                        score=0.5,
                    )
                )
            for _ in range(int(rng.integers(0, 3))):  # false positives, some tiny, some in DontCare
                x, y = rng.uniform(0, 1000), rng.uniform(50, 250)
                trk_lines.append(
                    _row(
                        t,
                        int(rng.integers(500, 510)),
                        rng.choice(["Car", "Pedestrian"]),
                        (x, y, x + rng.uniform(10, 80), y + rng.uniform(10, 80)),
                        score=0.5,
                    )
                )
            gt_lines.append(_row(t, -1, "DontCare", (400, 100, 600, 220)))
        # unique ids per frame: drop later duplicates
        seen, uniq = set(), []
        for line in trk_lines:
            key = tuple(line.split()[:2])
            if key not in seen:
                seen.add(key)
                uniq.append(line)
        (tmp_path / "gt" / "label_02" / f"{name}.txt").write_text("\n".join(gt_lines) + "\n")
        (tmp_path / "trk" / "T" / "data" / f"{name}.txt").write_text("\n".join(uniq) + "\n")
        seqmap.append(f"{name} empty 000000 {n_frames:06d}")
    (tmp_path / "gt" / "evaluate_tracking.seqmap.train").write_text("\n".join(seqmap) + "\n")
    return tmp_path / "gt", tmp_path / "trk"


def test_kitti2d_agrees_with_trackeval_on_synthetic_files(tmp_path: Path):
    trackeval = pytest.importorskip("trackeval")
    gt_dir, trk_dir = _random_kitti_layout(tmp_path, np.random.default_rng(5))
    ours = evaluate_kitti(gt_dir, trk_dir / "T" / "data", gt_dir / "evaluate_tracking.seqmap.train")
    eval_cfg = trackeval.Evaluator.get_default_eval_config()
    eval_cfg.update(USE_PARALLEL=False, PRINT_RESULTS=False, PRINT_CONFIG=False, TIME_PROGRESS=False,
                    OUTPUT_SUMMARY=False, OUTPUT_DETAILED=False, PLOT_CURVES=False)  # fmt: skip
    ds_cfg = trackeval.datasets.Kitti2DBox.get_default_dataset_config()
    ds_cfg.update(GT_FOLDER=str(gt_dir), TRACKERS_FOLDER=str(trk_dir), SPLIT_TO_EVAL="train",
                  PRINT_CONFIG=False)  # fmt: skip
    cfg = {"THRESHOLD": 0.5, "PRINT_CONFIG": False}
    metrics = [
        trackeval.metrics.HOTA(cfg),
        trackeval.metrics.CLEAR(cfg),
        trackeval.metrics.Identity(cfg),
    ]
    with contextlib.redirect_stdout(io.StringIO()):
        res, _ = trackeval.Evaluator(eval_cfg).evaluate(
            [trackeval.datasets.Kitti2DBox(ds_cfg)], metrics
        )
    for cls in ("car", "pedestrian"):
        ref = res["Kitti2DBox"]["T"]["COMBINED_SEQ"][cls]
        assert ours[cls]["CLR_TP"] > 20 and ours[cls]["IDSW"] > 0  # the case is not trivial
        for name in ("HOTA", "DetA", "AssA", "LocA", "AssRe", "AssPr"):
            assert ours[cls][name] == pytest.approx(
                100 * float(np.mean(ref["HOTA"][name])), abs=1e-9
            )
        for name in (
            "MOTA",
            "MOTP",
            "CLR_TP",
            "CLR_FN",
            "CLR_FP",
            "IDSW",
            "Frag",
            "MT",
            "PT",
            "ML",
        ):
            scale = (
                1
                if name in ("CLR_TP", "CLR_FN", "CLR_FP", "IDSW", "Frag", "MT", "PT", "ML")
                else 100
            )
            assert ours[cls][name] == pytest.approx(scale * float(ref["CLEAR"][name]), abs=1e-9), (
                name
            )
        for name in ("IDTP", "IDFN", "IDFP"):
            assert ours[cls][name] == int(ref["Identity"][name])


@pytest.mark.data
def test_ground_truth_as_tracker_scores_perfectly_in_both_modes(shared_data: Path, tmp_path: Path):
    root = shared_data / "kitti_tracking"
    seqmap = tmp_path / "one.seqmap"
    seqmap.write_text("0000 empty 000000 000154\n")
    m = evaluate_kitti(root, root / "label_02", seqmap, mode="kitti2d")
    for cls in ("car", "pedestrian"):
        r = m[cls]
        assert r["GT_Dets"] > 15
        assert (r["MOTA"], r["HOTA"], r["IDF1"], r["IDSW"], r["CLR_FP"]) == (
            100.0,
            100.0,
            100.0,
            0,
            0,
        )
    m = evaluate_kitti(root, root / "label_02", seqmap, mode="kitti3d")
    for cls in ("car", "pedestrian"):
        r = m[cls]
        assert (r["MOTA"], r["IDS"], r["FRAG"], r["FP"], r["FN"]) == (100.0, 0, 0, 0, 0)
        assert r["MOTP"] == pytest.approx(100.0)
    # equal scores: all 40 recall points are reached with nothing removed
    assert m["car"]["sAMOTA"] == m["car"]["AMOTA"] == 100.0
    assert m["car"]["AMOTP"] == pytest.approx(100.0)
    # AB3DMOT's sweep takes at most one recall point per true positive: with 22 matched
    # pedestrian boxes (its TP counts the 3 ignorable ones too) it reaches 21 of the 40 points
    # (the first, recall 0, is dropped)
    assert (m["pedestrian"]["TP"], m["pedestrian"]["Ignored_TP"]) == (22, 3)
    assert m["pedestrian"]["sAMOTA"] == pytest.approx(100.0 * 21 / 40)


def test_nan_value_names_file_line_and_field(tmp_path: Path):
    results = [_row(0, 5, "Car", (100, 100, 200, 200), score=1).replace(" 200 ", " nan ", 1)]
    with pytest.raises(ValueError, match=r"results/0000.txt:line 1.*'x2'"):
        evaluate_kitti(*_layout(tmp_path, GT, results), classes=["car"])


def test_empty_result_file_counts_every_gt_box_as_missed(tmp_path: Path):
    gt_dir, res_dir, seqmap = _layout(tmp_path, GT, [])
    (res_dir / "0000.txt").write_text("")
    m = evaluate_kitti(gt_dir, res_dir, seqmap, classes=["car"])["car"]
    assert (m["CLR_TP"], m["CLR_FN"], m["CLR_FP"], m["ML"], m["MOTA"]) == (0, 1, 0, 1, 0.0)
    assert m["HOTA"] == 0.0


def test_result_without_2d_boxes_is_warned_about(tmp_path: Path, caplog):
    results = [
        _row(0, 5, "Car", (-1, -1, -1, -1), score=1),
        _row(1, 5, "Car", (-1, -1, -1, -1), score=1),
    ]
    with caplog.at_level("WARNING", logger="tracking.evaluation.kitti"):
        evaluate_kitti(*_layout(tmp_path, GT, results), classes=["car"], mode="kitti3d")
    assert "no car row has a 2D box" in caplog.text

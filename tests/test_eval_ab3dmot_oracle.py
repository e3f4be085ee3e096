"""kitti3d mode equals AB3DMOT's own evaluator (scripts/KITTI/evaluate.py).

The oracle (``kitti_tracking/oracle_ab3dmot_3d/``, see its README) holds two trackers' results on
the 10 train sequences and every token that evaluator printed for them, per class and setting
(3D IoU 0.25, 3D IoU 0.5, 2D IoU 0.5). We compare our numbers formatted as it formats them.
"""

from __future__ import annotations

import json
from functools import cache
from pathlib import Path

import numpy as np
import pytest

from tracking.evaluation.ab3dmot import (
    CURVE_KEYS,
    SUMMARY_KEYS,
    Ab3dmotResult,
    EvaluatorQuirks,
    _trajectory_counts,
    ab3dmot_evaluate,
    evaluate_ab3dmot,
    load_devkit_sequences,
)
from tracking.evaluation.cli import main as eval_main

TRACKERS = ("ab3dmot", "tracker_b")
CLASSES = ("car", "pedestrian")
SETTINGS = ("3d_0.25", "3d_0.5", "2d_0.5")
CASES = [(t, c, s) for t in TRACKERS for c in CLASSES for s in SETTINGS]
SIX_DECIMALS = ("threshold", "recall_point")  # printed with '%f'
DEFAULT_QUIRKS = EvaluatorQuirks()


def _root() -> Path:
    from tests.conftest import shared_data_root

    return shared_data_root() / "kitti_tracking"


def _oracle_file(name: str) -> dict:
    # keep the printed tokens as strings: "0.7900" must stay "0.7900"
    text = (_root() / "oracle_ab3dmot_3d" / name).read_text()
    return json.loads(text, parse_float=str, parse_int=str)


@cache
def _sequences(tracker: str, cls: str, iou: str):
    root = _root()
    results = root / "oracle_ab3dmot_3d" / tracker / cls
    seqs = load_devkit_sequences(root, results, root / "seqmaps" / "train.seqmap", [cls], iou)
    return seqs[cls]


@cache
def _ours(tracker: str, cls: str, setting: str, quirks: EvaluatorQuirks = DEFAULT_QUIRKS):
    iou, thr = setting.split("_")
    return ab3dmot_evaluate(_sequences(tracker, cls, iou), float(thr), quirks)


def _printed(key: str, value: float) -> str:
    if key in SIX_DECIMALS:
        return f"{value:f}"
    return f"{value:.4f}" if isinstance(value, float) else str(value)


def _mismatches(ours: Ab3dmotResult, expected: dict[str, str]) -> list:
    return [(k, tok, _printed(k, ours.summary[k])) for k, tok in expected.items()
            if _printed(k, ours.summary[k]) != tok]  # fmt: skip


@pytest.mark.data
@pytest.mark.parametrize(("tracker", "cls", "setting"), CASES, ids=["-".join(c) for c in CASES])
def test_summary_equals_the_evaluator(shared_data: Path, tracker: str, cls: str, setting: str):
    expected = _oracle_file("expected.json")[tracker][cls][setting]
    assert set(expected) == set(SUMMARY_KEYS)
    assert _mismatches(_ours(tracker, cls, setting), expected) == []


@pytest.mark.data
@pytest.mark.parametrize(("tracker", "cls", "setting"), CASES, ids=["-".join(c) for c in CASES])
def test_recall_curve_equals_the_evaluator(shared_data: Path, tracker: str, cls: str, setting: str):
    expected = _oracle_file("expected_recall_curves.json")[tracker][cls][setting]
    ours = _ours(tracker, cls, setting).curve
    assert len(ours) == len(expected)
    for i, (mine, theirs) in enumerate(zip(ours, expected, strict=True)):
        assert list(theirs) == list(CURVE_KEYS)
        bad = [(k, tok, _printed(k, mine[k])) for k, tok in theirs.items()
               if _printed(k, mine[k]) != tok]  # fmt: skip
        assert bad == [], f"recall row {i}"


@pytest.mark.data
@pytest.mark.parametrize(
    ("case", "quirks"),
    [
        (("ab3dmot", "pedestrian", "3d_0.25"), EvaluatorQuirks(reaverage_each_pass=False)),
        (("ab3dmot", "car", "2d_0.5"), EvaluatorQuirks(sticky_matched=False)),
    ],
    ids=["reaverage", "sticky"],
)
def test_each_quirk_is_needed_for_the_printed_numbers(shared_data: Path, case, quirks):
    expected = _oracle_file("expected.json")[case[0]][case[1]][case[2]]
    assert _mismatches(_ours(*case, quirks), expected) != []


@pytest.mark.data
def test_cli_writes_the_same_numbers_in_percent(shared_data: Path, tmp_path: Path, capsys):
    root = _root()
    out = tmp_path / "m.json"
    argv = ["--mode", "kitti3d", "--gt-dir", str(root), "--classes", "pedestrian"]
    argv += ["--results", str(root / "oracle_ab3dmot_3d" / "tracker_b" / "pedestrian")]
    argv += ["--seqmap", str(root / "seqmaps" / "train.seqmap"), "--iou", "2d"]
    argv += ["--threshold", "0.5", "--recall-curve", "--out", str(out)]
    assert eval_main(argv) == 0
    m = json.loads(out.read_text())["pedestrian"]
    ref = _ours("tracker_b", "pedestrian", "2d_0.5")
    for k in SUMMARY_KEYS:
        scale = 1.0 if isinstance(ref.summary[k], int) or k == "FAR" else 100.0
        assert m[k] == pytest.approx(scale * ref.summary[k], rel=1e-12), k
    assert len(m["recall_curve"]) == len(ref.curve)
    assert "sAMOTA" in capsys.readouterr().out
    # the API gives the same
    api = evaluate_ab3dmot(root, root / "oracle_ab3dmot_3d" / "tracker_b" / "pedestrian",
                           root / "seqmaps" / "train.seqmap", ["pedestrian"], 0.5, "2d")  # fmt: skip
    assert api["pedestrian"].summary == ref.summary


def _slow_trajectory_counts(tracks: list[tuple[list[int], list[bool]]]) -> tuple[int, ...]:
    """The devkit's walk over each gt track, written out box by box."""
    ids = frag = mt = pt = ml = n_ign = 0
    for v, ign in tracks:
        if all(ign):
            n_ign += 1
            continue
        if all(x == -1 for x in v):
            ml += 1
            continue
        last = v[0]
        tracked = 1 if v[0] >= 0 else 0
        for f in range(1, len(v)):
            if ign[f]:
                last = -1
                continue
            if last not in (-1, v[f]) and v[f] != -1 and v[f - 1] != -1:
                ids += 1
            is_last = f == len(v) - 1
            if v[f - 1] != v[f] and v[f] != -1:
                if is_last or (last != -1 and v[f + 1] != -1):
                    frag += 1
            if v[f] != -1:
                tracked += 1
                last = v[f]
        ratio = tracked / (len(v) - sum(ign))
        mt, pt, ml = mt + (ratio > 0.8), pt + (0.2 <= ratio <= 0.8), ml + (ratio < 0.2)
    return ids, frag, mt, pt, ml, len(tracks), n_ign


def test_trajectory_counts_match_a_box_by_box_walk():
    rng = np.random.default_rng(3)
    for _ in range(300):
        tracks = []
        for _ in range(int(rng.integers(1, 6))):
            n = int(rng.integers(1, 9))
            tracks.append(
                (rng.choice([-1, -1, 4, 7, -3], size=n).tolist(), (rng.random(n) < 0.25).tolist())
            )
        # interleave the tracks' boxes in frame order, each track keeping its own order
        gt_id = rng.permutation(
            np.concatenate([np.full(len(v), i) for i, (v, _) in enumerate(tracks)])
        )
        v = np.zeros(len(gt_id), np.int64)
        ign = np.zeros(len(gt_id), bool)
        for i, (vals, flags) in enumerate(tracks):
            v[gt_id == i], ign[gt_id == i] = vals, flags
        assert _trajectory_counts(gt_id, v, ign) == _slow_trajectory_counts(tracks)


def _write(tmp_path: Path, gt: list[str], res: list[str]) -> tuple[Path, Path, Path]:
    (tmp_path / "label_02").mkdir()
    (tmp_path / "res").mkdir()
    (tmp_path / "label_02" / "0000.txt").write_text("".join(r + "\n" for r in gt))
    (tmp_path / "res" / "0000.txt").write_text("".join(r + "\n" for r in res))
    (tmp_path / "seqmap").write_text("0000 empty 000000 000002\n")
    return tmp_path, tmp_path / "res", tmp_path / "seqmap"


def test_hand_made_frame_follows_the_evaluator_rules(tmp_path: Path):
    box3d = "1.5 1.6 4.0 0.0 1.5 10.0 0.0"
    gt = [
        f"0 1 Car 0 0 0 0 0 100 100 {box3d}",
        f"0 2 Van 0 0 0 300 0 400 100 {box3d}",  # neighbour: ignorable
        "0 -1 DontCare -1 -1 -10 500 0 600 100 -1 -1 -1 -1000 -1000 -1000 -10",
    ]
    res = [
        f"0 7 Car 0 0 0 0 0 100 50 {box3d} 1.0",  # 2D IoU exactly 0.5: a match at 0.5
        f"0 8 Car 0 0 0 300 0 400 100 {box3d} 1.0",  # matched to the Van: an ignored TP
        f"0 9 Car 0 0 0 510 0 600 100 {box3d} 1.0",  # 90 % inside DontCare: ignored
        f"0 10 Van 0 0 0 700 0 800 100 {box3d} 1.0",  # neighbour type, unmatched: ignored
        f"0 11 Car 0 0 0 900 0 1000 20 {box3d} 1.0",  # 20 px tall, unmatched: ignored
        f"0 12 Car 0 0 0 900 100 1000 200 {box3d} 1.0",  # a false positive
    ]
    r = evaluate_ab3dmot(*_write(tmp_path, gt, res), ["car"], 0.5, "2d")["car"].summary
    assert (r["TP"], r["Ignored_TP"], r["FP"], r["FN"], r["Ignored_FN"]) == (2, 1, 1, 0, 0)
    assert (r["Tracker_Objects_Total"], r["Ignored_Tracker_Objects"]) == (6, 3)
    assert (r["GT_Objects_Total"], r["Ignored_GT_Objects"], r["GT_Trajectories"]) == (2, 1, 2)
    assert r["MOTA"] == 1 - 1 / 1  # one scored gt box, one FP
    assert r["MOTP"] == (0.5 + 1.0) / 2  # ignored TPs count in MOTP
    assert r["FAR"] == 1 / 3  # 3 frames: END - FIRST + 1

"""``jrmot-eval --mode jrdb3d --root ROOT --split SPLIT``: a JRDB-layout root's labels for the
split's sequences, a partial run scored with the missing sequences as empty output (``--strict``:
an error), per-sequence rows and TrackEval's COMBINED row; and the progress bar helper."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from tracking.evaluation.cli import main
from tracking.evaluation.jrdb import (
    COMBINED,
    evaluate_jrdb_per_sequence,
    evaluate_jrdb_tracks,
    read_jrdb_run,
)
from tracking.io.jrdb.labels import JRDBBoxes3D, write_labels_3d
from tracking.io.jrdb.results import JRDBTracks, write_jrdb_tracking_file
from tracking.progress import progress_bar, progress_wanted

PERSON = (0.6, 0.5, 1.7)  # l, w, h in metres


def _people(xs: list[float], frames: int, id_offset: int = 0) -> JRDBTracks:
    f, ids, boxes = [], [], []
    for t in range(frames):
        for k, x in enumerate(xs):
            f.append(t)
            ids.append(k + id_offset)
            boxes.append([x, 1.0, 0.0, *PERSON, 0.0])
    return JRDBTracks.from_arrays(f, ids, boxes, np.full(len(f), 0.9))


def _write_labels(path: Path, people: JRDBTracks, frames: int) -> None:
    out = {}
    for t in range(frames):
        rows = people.frame == t
        n = int(rows.sum())
        out[t] = JRDBBoxes3D(
            np.array([f"pedestrian:{i}" for i in people.track_id[rows]]),
            people.track_id[rows],
            people.boxes[rows],
            np.full(n, 50, np.int64),
            np.full(n, np.nan),
        )
    write_labels_3d(path, out)


@pytest.fixture
def root(tmp_path: Path) -> Path:
    """Three labelled sequences; val = a (2 people, 3 frames) and b (1 person, 4 frames)."""
    r = tmp_path / "root"
    _write_labels(r / "labels" / "labels_3d" / "a.json", _people([2.0, 9.0], 3), 3)
    _write_labels(r / "labels" / "labels_3d" / "b.json", _people([4.0], 4), 4)
    _write_labels(r / "labels" / "labels_3d" / "c.json", _people([5.0], 2), 2)
    (r / "splits.json").write_text(json.dumps({"train": ["c"], "val": ["a", "b"]}))
    return r


def _eval(root: Path, results: Path, out: Path, *extra: str) -> int:
    return main(
        ["--mode", "jrdb3d", "--root", str(root), "--split", "val", "--results", str(results)]
        + ["--out", str(out), "--no-progress", *extra]
    )


def test_partial_run_scores_the_missing_sequence_as_empty_output(root, tmp_path, capsys):
    res = tmp_path / "res"
    write_jrdb_tracking_file(res / "a.txt", _people([2.0, 9.0], 3, id_offset=5))  # perfect on a
    assert _eval(root, res, tmp_path / "m.json") == 0
    captured = capsys.readouterr()
    assert "WARNING: 1 of 2 sequences have no result file" in captured.err
    assert "\n  b\n" in captured.err
    m = json.loads((tmp_path / "m.json").read_text())
    assert m["missing_sequences"] == ["b"]
    assert list(m["per_sequence"]) == ["a", "b", COMBINED]
    a, b, comb = (m["per_sequence"][k] for k in ("a", "b", COMBINED))
    assert (a["CLR_TP"], a["CLR_FN"], a["MOTA"]) == (6, 0, 100.0)
    assert (b["CLR_TP"], b["CLR_FN"], b["MOTA"]) == (0, 4, 0.0)
    # COMBINED pools the counts: 6 of 10 boxes found (not the mean of 100 and 0)
    assert (comb["CLR_TP"], comb["CLR_FN"]) == (6, 4)
    assert comb["MOTA"] == pytest.approx(60.0)
    assert m["pedestrian"] == comb  # the class row is the combined one, as before
    # the table has a row per sequence and the COMBINED row; train's c is not scored
    assert "COMBINED" in captured.out and "│ a " in captured.out and "│ c " not in captured.out
    # the same as an explicitly empty result file for b
    (res / "b.txt").write_text("")
    assert _eval(root, res, tmp_path / "m2.json") == 0
    assert json.loads((tmp_path / "m2.json").read_text())["per_sequence"] == m["per_sequence"]
    assert "WARNING" not in capsys.readouterr().err


def test_strict_makes_a_missing_sequence_an_error(root, tmp_path, capsys):
    res = tmp_path / "res"
    write_jrdb_tracking_file(res / "a.txt", _people([2.0], 3))
    assert _eval(root, res, tmp_path / "m.json", "--strict") == 2
    err = capsys.readouterr().err
    assert "1 of 2 result files missing in" in err and "b.txt" in err
    assert not (tmp_path / "m.json").exists()


def test_root_needs_a_known_split(root, tmp_path, capsys):
    (tmp_path / "res").mkdir()
    code = main(["--mode", "jrdb3d", "--root", str(root), "--results", str(tmp_path / "res")])
    assert code == 2 and "--root needs --split" in capsys.readouterr().err
    code = main(
        ["--mode", "jrdb3d", "--root", str(root), "--split", "test"]
        + ["--results", str(tmp_path / "res")]
    )
    assert code == 2 and "no such split (has ['train', 'val'])" in capsys.readouterr().err


def test_combined_row_equals_the_pooled_evaluation(root, tmp_path):
    res = tmp_path / "res"
    write_jrdb_tracking_file(res / "a.txt", _people([2.0], 3, id_offset=1))
    write_jrdb_tracking_file(res / "b.txt", _people([4.0, 12.0], 4))
    gt, tracks, n, missing = read_jrdb_run(root, res, sequences=["a", "b"])
    assert missing == []
    seen = []
    per = evaluate_jrdb_per_sequence(gt, tracks, n, on_sequence=seen.append)
    assert seen == ["a", "b"]
    assert per[COMBINED] == evaluate_jrdb_tracks(gt, tracks, n)["pedestrian"]
    assert per["a"] == evaluate_jrdb_tracks({"a": gt["a"]}, tracks, n)["pedestrian"]


def test_progress_bar_is_off_without_a_terminal(capsys):
    assert not progress_wanted()  # pytest captures stderr: not a terminal
    steps = []
    with progress_bar(3, "seq", "frames") as advance:
        for k in range(3):
            advance()
            steps.append(k)
    assert steps == [0, 1, 2]
    assert capsys.readouterr().err == ""


def test_progress_bar_draws_on_a_terminal(monkeypatch, capsys):
    import sys

    monkeypatch.setattr(sys.stderr, "isatty", lambda: True, raising=False)
    assert progress_wanted() and not progress_wanted(enabled=False)
    with progress_bar(2, "seq-x", "frames") as advance:
        advance()
        advance()
    err = capsys.readouterr().err
    assert "seq-x" in err and "2/2" in err and "frames/s" in err


def test_a_log_line_during_the_bar_goes_through_the_bar_and_the_handler_comes_back(
    monkeypatch, capsys
):
    import logging
    import sys

    monkeypatch.setattr(sys.stderr, "isatty", lambda: True, raising=False)
    before = sys.stderr
    handler = logging.StreamHandler(before)
    log = logging.getLogger("jrmot.test.progress")
    log.addHandler(handler)
    try:
        with progress_bar(2, "seq-y", "frames") as advance:
            # rich's proxy, which prints above the bar, and the handler writes to it
            assert sys.stderr is not before and handler.stream is sys.stderr
            log.warning("frame 1 skipped")
            advance()
        assert sys.stderr is before and handler.stream is before
    finally:
        log.removeHandler(handler)
    assert "frame 1 skipped" in capsys.readouterr().err

"""CLEAR / HOTA / identity on hand-made sequences with hand-computed answers, and the metric
core cross-checked against trackeval's metric classes on random sequences."""

from __future__ import annotations

import numpy as np
import pytest

from tracking.evaluation import EvaluationInputError, SequenceData, evaluate_sequences
from tracking.evaluation.clear import clear_counts
from tracking.evaluation.hota import hota_counts, hota_metrics
from tracking.evaluation.identity import identity_counts


def _seq(frames: list[tuple[list[int], list[int], list[list[float]]]], name: str = "s"):
    gts = [np.array(g, dtype=np.int64) for g, _, _ in frames]
    trks = [np.array(k, dtype=np.int64) for _, k, _ in frames]
    sims = [np.array(s, dtype=float).reshape(len(g), len(k)) for g, k, s in frames]
    return SequenceData(gts, trks, sims, name=name)


def id_switch_seq() -> SequenceData:
    """One gt track over 4 frames, followed by tracker id 10 then id 20."""
    return _seq(
        [([1], [10], [[1.0]]), ([1], [10], [[1.0]]), ([1], [20], [[1.0]]), ([1], [20], [[1.0]])]
    )


def fragmentation_seq() -> SequenceData:
    """One gt track over 5 frames; in frame 2 tracker 10 is off target, then it comes back."""
    f = ([1], [10], [[1.0]])
    return _seq([f, f, ([1], [10], [[0.0]]), f, f])


def false_positive_seq() -> SequenceData:
    """gt 1 matched by tracker 10; tracker 11 overlaps nothing."""
    return _seq([([1], [10, 11], [[1.0, 0.0]])])


def test_id_switch():
    m = evaluate_sequences([id_switch_seq()])
    assert (m["CLR_TP"], m["CLR_FN"], m["CLR_FP"], m["IDSW"], m["Frag"]) == (4, 0, 0, 1, 0)
    assert m["MOTA"] == pytest.approx(75.0)  # (4 - 0 - 1) / 4
    assert m["MODA"] == pytest.approx(100.0)
    assert (m["MT"], m["PT"], m["ML"]) == (1, 0, 0)
    # HOTA: DetA 1; both pairs have TPA 2 over 4 + 2 - 2: AssA 0.5; AssRe 2/4; AssPr 2/2
    assert m["DetA"] == pytest.approx(100.0)
    assert m["AssA"] == pytest.approx(50.0)
    assert m["AssRe"] == pytest.approx(50.0) and m["AssPr"] == pytest.approx(100.0)
    assert m["HOTA"] == pytest.approx(100.0 * np.sqrt(0.5))
    # identity: gt -> one of the two tracks: IDTP 2, IDFN 2, IDFP 2
    assert (m["IDTP"], m["IDFN"], m["IDFP"]) == (2, 2, 2)
    assert m["IDF1"] == pytest.approx(50.0)


def test_fragmentation():
    m = evaluate_sequences([fragmentation_seq()])
    assert (m["CLR_TP"], m["CLR_FN"], m["CLR_FP"], m["IDSW"], m["Frag"]) == (4, 1, 1, 0, 1)
    assert m["MOTA"] == pytest.approx(60.0)  # (4 - 1 - 0) / 5
    assert (m["MT"], m["PT"], m["ML"]) == (0, 1, 0)  # tracked 4/5 = 0.8 is not > 0.8
    # DetA 4 / (4 + 1 + 1); TPA 4 over 5 + 5 - 4: AssA 4/6; HOTA sqrt(4/6 * 4/6)
    assert m["DetA"] == pytest.approx(100.0 * 4 / 6)
    assert m["AssA"] == pytest.approx(100.0 * 4 / 6)
    assert m["HOTA"] == pytest.approx(100.0 * 4 / 6)
    assert (m["IDTP"], m["IDFN"], m["IDFP"]) == (4, 1, 1)
    assert m["IDF1"] == pytest.approx(80.0)


def test_a_frame_without_tracker_boxes_does_not_fragment():
    # TrackEval's rule (kept for leaderboard agreement): such a frame is skipped, not a gap
    f = ([1], [10], [[1.0]])
    m = evaluate_sequences([_seq([f, f, ([1], [], []), f, f])])
    assert (m["CLR_TP"], m["CLR_FN"], m["Frag"]) == (4, 1, 0)


def test_false_positive():
    m = evaluate_sequences([false_positive_seq()])
    assert (m["CLR_TP"], m["CLR_FN"], m["CLR_FP"], m["IDSW"]) == (1, 0, 1, 0)
    assert m["MOTA"] == pytest.approx(0.0)
    assert m["CLR_Pr"] == pytest.approx(50.0)
    assert m["DetA"] == pytest.approx(50.0) and m["DetPr"] == pytest.approx(50.0)
    assert m["AssA"] == pytest.approx(100.0)
    assert (m["IDTP"], m["IDFP"]) == (1, 1)


def test_partial_overlap_localisation():
    m = evaluate_sequences([_seq([([1], [10], [[0.62]])])])
    assert m["MOTP"] == pytest.approx(62.0)
    # alphas 0.05..0.60 (12 of 19) match; above, one FN and one FP, DetA and AssA 0
    assert m["DetA"] == pytest.approx(100.0 * 12 / 19)
    assert m["AssA"] == pytest.approx(100.0 * 12 / 19)
    assert m["HOTA"] == pytest.approx(100.0 * 12 / 19)
    # LocA: 0.62 where matched, 1 by convention where no TP
    assert m["LocA"] == pytest.approx(100.0 * (12 * 0.62 + 7) / 19)
    # below the 0.5 CLEAR threshold the pair is a miss plus a false positive
    low = evaluate_sequences([_seq([([1], [10], [[0.45]])])])
    assert (low["CLR_TP"], low["CLR_FN"], low["CLR_FP"]) == (0, 1, 1)
    assert (low["ML"], low["IDTP"]) == (1, 0)


def test_sequences_combine_by_summing_counts():
    m = evaluate_sequences([id_switch_seq(), fragmentation_seq(), false_positive_seq()])
    assert (m["CLR_TP"], m["CLR_FN"], m["CLR_FP"], m["IDSW"], m["Frag"]) == (9, 1, 2, 1, 1)
    assert m["MOTA"] == pytest.approx(100.0 * (9 - 2 - 1) / 10)
    # AssA is TP-weighted over sequences: (4 * 0.5 + 4 * 4/6 + 1 * 1) / 9
    assert m["AssA"] == pytest.approx(100.0 * (2 + 16 / 6 + 1) / 9)
    assert m["GT_IDs"] == 3 and m["IDs"] == 5


def test_continuity_bonus_keeps_the_previous_pair():
    # frame 1: tracker 20 overlaps more, but 10 continues the track at >= threshold: no switch
    s = _seq([([1], [10], [[0.9]]), ([1], [10, 20], [[0.6, 0.95]])])
    c = clear_counts(s.validated(), 0.5)
    assert (c.tp, c.idsw, c.fp) == (2, 0, 1)


def test_empty_inputs():
    only_gt = _seq([([1, 2], [], []), ([1], [], [])])
    m = evaluate_sequences([only_gt])
    assert (m["CLR_FN"], m["ML"], m["MOTA"], m["HOTA"]) == (3, 2, 0.0, 0.0)
    only_trk = _seq([([], [5], [])])
    m = evaluate_sequences([only_trk])
    assert (m["CLR_FP"], m["IDFP"]) == (1, 1)


def test_bad_sequences_name_sequence_frame_and_field():
    dup = _seq([([1], [10], [[1.0]]), ([1], [10, 10], [[1.0, 1.0]])], name="seq7")
    with pytest.raises(
        EvaluationInputError, match=r"sequence 'seq7': frame 1 field 'tracker_ids': id 10"
    ):
        evaluate_sequences([dup])
    nan = _seq([([1], [10], [[np.nan]])], name="seq8")
    with pytest.raises(EvaluationInputError, match=r"'seq8': frame 0 field 'similarity'"):
        evaluate_sequences([nan])


def _random_sequence(rng: np.random.Generator) -> SequenceData:
    gts, trks, sims = [], [], []
    for _ in range(25):
        g = np.flatnonzero(rng.random(6) < 0.7)
        k = np.flatnonzero(rng.random(8) < 0.7) + 100
        s = rng.random((len(g), len(k)))
        s[s < 0.4] = 0.0
        gts.append(g)
        trks.append(k)
        sims.append(s)
    return SequenceData(gts, trks, sims, name="random").validated()


def test_metric_core_agrees_with_trackeval_on_random_sequences():
    trackeval = pytest.importorskip("trackeval")
    rng = np.random.default_rng(3)
    for _ in range(10):
        seq = _random_sequence(rng)
        data = {
            "num_timesteps": seq.n_frames,
            "num_gt_ids": seq.n_gt_ids,
            "num_tracker_ids": seq.n_tracker_ids,
            "num_gt_dets": seq.n_gt_dets,
            "num_tracker_dets": seq.n_tracker_dets,
            "gt_ids": seq.gt_index,
            "tracker_ids": seq.tracker_index,
            "similarity_scores": seq.similarity,
            "seq": "random",
        }
        ref_h = trackeval.metrics.HOTA().eval_sequence(data)
        ref_c = trackeval.metrics.CLEAR({"PRINT_CONFIG": False}).eval_sequence(data)
        ref_i = trackeval.metrics.Identity({"PRINT_CONFIG": False}).eval_sequence(data)
        ours_h = hota_metrics(hota_counts(seq))
        for k in ("HOTA", "DetA", "AssA", "LocA", "AssRe", "AssPr", "DetRe", "DetPr"):
            assert ours_h[k] == pytest.approx(float(np.mean(ref_h[k])), abs=1e-12), k
        c = clear_counts(seq, 0.5)
        assert (c.tp, c.fn, c.fp, c.idsw, c.frag, c.mt, c.pt, c.ml) == tuple(
            int(ref_c[k]) for k in ("CLR_TP", "CLR_FN", "CLR_FP", "IDSW", "Frag", "MT", "PT", "ML")
        )
        assert c.motp_sum == pytest.approx(ref_c["MOTP_sum"], abs=1e-9)
        i = identity_counts(seq, 0.5)
        assert (i.idtp, i.idfn, i.idfp) == (ref_i["IDTP"], ref_i["IDFN"], ref_i["IDFP"])

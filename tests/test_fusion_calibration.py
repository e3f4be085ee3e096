"""The appearance fit that travels with a bundle (models/fusion/calibration.py): its pairs, its
manifest metrics, and the tracker settings it turns into, as jrmot-track applies them."""

from __future__ import annotations

import json
import logging

import numpy as np
import pytest
import torch

from models.bundle import ExportArtifact, write_bundle
from models.fusion import build_fusion
from models.fusion.calibration import (
    bundle_appearance_fit,
    calibrated_overrides,
    llr_metric,
    llr_metrics,
)
from tracking.appearance_llr import fit_appearance_llr, sequence_pair_distances
from tracking.config import ConfigError, load_preset

FUSION = {"dim_2d": 8, "dim_3d": 4, "hidden": [16, 8], "out_dim": 8}


def _people(seed: int = 0, n_seq: int = 2, n_people: int = 5, n_frames: int = 12, noise=0.6):
    """Unit features of labelled boxes: each person a direction plus per-box noise; frame
    numbers every 3rd (a cached split's stride)."""
    rng = np.random.default_rng(seed)
    feats, ids, frames, seqs = [], [], [], []
    for s in range(n_seq):
        look = rng.normal(size=(n_people, 16))
        for f in range(n_frames):
            for p in range(n_people):
                if rng.random() < 0.2:  # not every person in every frame
                    continue
                v = look[p] + noise * rng.normal(size=16)
                feats.append(v / np.linalg.norm(v))
                ids.append(p)  # the same label in both sequences: they must not pair up
                frames.append(3 * f)
                seqs.append(s)
    return np.array(feats), np.array(ids), np.array(frames), np.array(seqs)


def test_sequence_pairs_equal_a_loop_and_never_cross_sequences():
    feats, ids, frames, seqs = _people(n_frames=6)
    same, other = sequence_pair_distances(feats, ids, frames, seqs, gaps=(3, 6))
    want_same, want_other = [], []
    for i in range(len(ids)):
        for j in range(len(ids)):
            if seqs[i] != seqs[j] or frames[j] - frames[i] not in (3, 6):
                continue
            d2 = float(((feats[i] - feats[j]) ** 2).sum())
            (want_same if ids[i] == ids[j] else want_other).append(d2)
    np.testing.assert_allclose(np.sort(same), np.sort(want_same), atol=1e-12)
    np.testing.assert_allclose(np.sort(other), np.sort(want_other), atol=1e-12)
    assert len(want_same) > 20 and len(want_other) > 80
    with pytest.raises(ValueError, match="12 feature rows, 11 ids"):
        sequence_pair_distances(feats[:12], ids[:11], frames[:12], seqs[:12])


def test_llr_metrics_are_the_fit_under_their_manifest_names():
    feats, ids, frames, seqs = _people(n_frames=40)
    got = llr_metrics(feats, ids, frames, seqs, "_2d", gaps=(3, 6, 9))
    fit = fit_appearance_llr(*sequence_pair_distances(feats, ids, frames, seqs, (3, 6, 9)))
    assert got == {
        "val/llr_temperature_2d": fit.temperature,
        "val/llr_offset_2d": fit.offset,
        "val/llr_auc_2d": fit.auc,
    }
    # noise 0.6 per coordinate of 16: same-person d2 ~ 0.6, others ~ 2: neutral in between
    assert 0.6 < fit.offset < 2.0 and fit.auc > 0.95


def test_llr_metrics_without_evidence_are_empty_with_a_warning(caplog):
    feats, ids, frames, seqs = _people(n_people=1, n_frames=6)  # nobody to confuse
    with caplog.at_level(logging.WARNING, logger="models.fusion.calibration"):
        assert llr_metrics(feats, ids, frames, seqs, "_3d") == {}
    assert "appearance LLR_3d not fitted" in caplog.text


def _bundle(path, metrics: dict | None, with_fusion: bool = True):
    torch.manual_seed(0)
    state = build_fusion(**FUSION).state_dict()
    artifacts = [ExportArtifact("fusion", "fusion", FUSION, state, metrics=metrics or {})]
    if not with_fusion:
        artifacts = [ExportArtifact("other", "fusion", FUSION, state)]
    write_bundle(path, artifacts)
    return path


FIT = {
    **{llr_metric(k, ""): v for k, v in (("temperature", 0.19), ("offset", 1.35), ("auc", 0.93))},
    **{llr_metric(k, "_2d"): v for k, v in (("temperature", 0.17), ("offset", 0.7), ("auc", 0.9))},
}


def test_bundle_fit_per_feature_and_errors_naming_manifest_and_metric(tmp_path):
    b = _bundle(tmp_path / "b", FIT)
    assert bundle_appearance_fit(b) == {"temperature": 0.19, "offset": 1.35, "auc": 0.93}
    assert bundle_appearance_fit(b, "reid") == {"temperature": 0.17, "offset": 0.7, "auc": 0.9}
    with pytest.raises(
        ConfigError,
        match=r"b/manifest.json: entry 'fusion' has no metric val/llr_temperature_3d \(the f3d",
    ):
        bundle_appearance_fit(b, "f3d")
    with pytest.raises(ConfigError, match=r"appearance 'fusd'"):
        bundle_appearance_fit(b, "fusd")
    none = _bundle(tmp_path / "n", None, with_fusion=False)
    with pytest.raises(ConfigError, match=r"n/manifest.json: no 'fusion' entry"):
        bundle_appearance_fit(none)


def test_calibrated_overrides_put_the_fit_beneath_the_users_overrides(tmp_path):
    b = _bundle(tmp_path / "b", FIT)
    bench = load_preset("jrdb_bench")
    assert bench.association.appearance_calibration == "bundle"
    assert calibrated_overrides(bench, {"lifecycle.n_init": 2}, b) == {
        "association.appearance_temperature": 0.19,
        "association.appearance_offset": 1.35,
        "lifecycle.n_init": 2,
    }
    mine = {"association.appearance_temperature": 0.5}  # a sweep's value wins
    got = calibrated_overrides(bench, mine, b, "reid")
    assert got == {**mine, "association.appearance_offset": 0.7}
    with pytest.raises(ConfigError, match=r"pass the bundle the detections came from"):
        calibrated_overrides(bench, None, None)
    plain = load_preset("jrdb")  # appearance_calibration 'preset': nothing read
    assert calibrated_overrides(plain, {"lifecycle.n_init": 2}, None) == {"lifecycle.n_init": 2}
    with pytest.raises(ConfigError, match=r"appearance_calibration: 'file' is not one of"):
        plain.override({"association.appearance_calibration": "file"})


def _detections_npz(path):
    """Two people crossing with distinct features (jrmot-track npz's format)."""
    from tracking.pipeline.detection_block import FrameDetections
    from tracking.pipeline.results import write_detections_npz

    rng = np.random.default_rng(4)
    look = rng.normal(size=(2, 8)).astype(np.float32)
    look /= np.linalg.norm(look, axis=1, keepdims=True)
    frames = []
    for f in range(16):
        b3 = np.zeros((2, 7))
        b3[:, 0] = [4.0 + 0.15 * f, 6.4 - 0.15 * f]  # they pass each other at frame 8
        b3[:, 1] = [0.0, 0.1]
        b3[:, 2], b3[:, 3:6] = 0.9, [0.6, 0.6, 1.7]
        feat = look + 0.05 * rng.normal(size=look.shape).astype(np.float32)
        frames.append(
            FrameDetections(
                boxes2d=np.tile([100.0, 100.0, 140.0, 200.0], (2, 1)),
                scores=np.ones(2),
                f2d=feat,
                has3d=np.ones(2, bool),
                boxes3d=b3,
                f3d=feat[:, :4].copy(),
                features=feat,
            )
        )
    write_detections_npz(path, "seq", list(range(16)), frames)
    return path


def test_jrmot_track_npz_applies_the_bundles_fit_or_refuses(tmp_path, capsys):
    """jrdb_bench without --bundle exits 2 naming the flag; with --bundle the tracks equal those
    of the same preset with the fit's numbers set by hand (and differ from its own numbers)."""
    from jrmot_train import track as track_cli
    from tracking.pipeline.run import SequenceTracks

    dets = _detections_npz(tmp_path / "dets" / "seq.npz")
    far = {llr_metric("temperature", ""): 0.01, llr_metric("offset", ""): 2.0}
    b = _bundle(tmp_path / "b", {**far, llr_metric("auc", ""): 0.5})
    base = ["npz", "--detections", str(dets), "--formats", "jrdb", "--preset", "jrdb_bench"]
    assert track_cli.main([*base, "--out", str(tmp_path / "none")]) == 2
    assert "pass the bundle the detections came from (--bundle)" in capsys.readouterr().err

    def tracks(name: str, *extra: str) -> SequenceTracks:
        assert track_cli.main([*base, "--out", str(tmp_path / name), *extra]) == 0
        return SequenceTracks.load_npz(tmp_path / name / "tracks" / "seq.npz")

    got = tracks("bundle", "--bundle", str(b))
    by_hand = tracks(
        "hand",
        "--set", "association.appearance_calibration=preset",
        "--set", "association.appearance_temperature=0.01",
        "--set", "association.appearance_offset=2.0",
    )  # fmt: skip
    own = tracks("own", "--set", "association.appearance_calibration=preset")
    assert len(got.ids) > 0
    np.testing.assert_array_equal(got.ids, by_hand.ids)
    np.testing.assert_array_equal(got.boxes, by_hand.boxes)
    assert len(got.ids) != len(own.ids) or not np.array_equal(got.boxes, own.boxes)
    manifest = json.loads((tmp_path / "bundle" / "run_manifest.json").read_text())
    assert str(b) in json.dumps(manifest)


def test_raw_mode_refuses_the_bundle_fit_for_features_a_stand_in_made(tmp_path):
    """The fit describes the bundle's trained features: with --fusion concat (or --reid
    histogram, --box3d centroid where the feature uses them) jrdb_bench stops before any work."""
    from jrmot_train import track_raw

    b = _bundle(tmp_path / "b", FIT)

    def overrides(*flags: str) -> dict:
        argv = ["--root", str(tmp_path), "--bundle", str(b), "--out", str(tmp_path / "o")]
        return track_raw._tracker_overrides(track_raw.build_parser().parse_args([*argv, *flags]))

    fit = {"association.appearance_temperature": 0.19, "association.appearance_offset": 1.35}
    assert overrides("--preset", "jrdb_bench") == fit
    # re-id alone is untouched by a stand-in 3D stage: its own fit applies
    got = overrides("--preset", "jrdb_bench", "--appearance", "reid", "--box3d", "centroid")
    assert got == {"association.appearance_temperature": 0.17, "association.appearance_offset": 0.7}
    with pytest.raises(SystemExit, match=r"but --fusion concat replaces one of them"):
        overrides("--preset", "jrdb_bench", "--fusion", "concat")
    with pytest.raises(SystemExit, match=r"--reid histogram"):
        overrides("--preset", "jrdb_bench", "--appearance", "reid", "--reid", "histogram")
    assert overrides("--preset", "jrdb", "--fusion", "concat") == {}  # 'preset': no fit read
    # --scores: the detector's score calibration joins the fit (the tracker maps scores with it)
    scores = tmp_path / "scores.yaml"
    scores.write_text("Pedestrian: {detector: frcnn, quantiles: [0.05, 0.5, 0.99]}\n")
    assert overrides("--preset", "jrdb_bench", "--scores", str(scores)) == {
        **fit,
        "scores.detector": "frcnn",
        "scores.quantiles": [0.05, 0.5, 0.99],
    }


def test_fusion_validation_records_one_fit_per_feature():
    """FusionModule's val epoch fits the fused, 2D and 3D features alike and hands the fits
    to the export (here on hand-made features where each input identifies the person)."""
    from jrmot_train.modules.fusion import FusionModule

    feats, ids, frames, seqs = _people(n_frames=40)
    n = len(ids)
    module = FusionModule(net=FUSION | {"dim_2d": 16, "dim_3d": 16}, optimizer=torch.optim.Adam)
    module._val = [
        {
            "f2d": torch.from_numpy(feats).float(),
            "f3d": torch.from_numpy(feats[:, ::-1].copy()).float(),
            "label": torch.from_numpy(ids + 100 * seqs),
            "frame": torch.from_numpy(frames // 3 + 1000 * seqs),
            "sequence": torch.from_numpy(seqs),
            "emb": torch.from_numpy(feats).float(),
        }
    ]
    module.log = lambda *a, **k: None  # no trainer attached
    module._trainer = type("T", (), {"sanity_checking": False})()
    module.on_validation_epoch_end()
    m = module.export_metrics
    for suffix in ("", "_2d", "_3d"):
        assert {llr_metric(k, suffix) for k in ("temperature", "offset", "auc")} <= set(m)
    want = llr_metrics(feats, ids + 100 * seqs, frames // 3 + 1000 * seqs, seqs)
    assert m[llr_metric("offset", "")] == pytest.approx(want[llr_metric("offset", "")], rel=1e-6)
    assert m[llr_metric("auc", "_3d")] > 0.95 and n > 300

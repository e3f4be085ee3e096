"""The benchmark split (datamodules/sample/bench.py) and scripts/bench_pipeline.py's parts."""

from __future__ import annotations

import hashlib
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

from datamodules.sample.bench import PRESETS, bench_splits, generate_bench_set
from tracking.io.jrdb import JRDBDataset
from tracking.runners.npz import read_detections_npz

ROOT = Path(__file__).resolve().parents[1]
SCRIPT = ROOT / "scripts" / "bench_pipeline.py"


@pytest.fixture(scope="module")
def bp(load_script):
    return load_script("bench_pipeline")


@pytest.fixture(scope="module")
def short_set(tmp_path_factory) -> Path:
    root = tmp_path_factory.mktemp("bench") / "set"
    generate_bench_set(root, "tiny", seed=5, frames=2)
    return root


def _digest(root: Path) -> dict[str, str]:
    return {
        str(p.relative_to(root)): hashlib.sha256(p.read_bytes()).hexdigest()
        for p in sorted(root.rglob("*"))
        if p.is_file()
    }


def test_bench_preset_is_the_split_the_issue_asks_for():
    base, profiles = PRESETS["bench"]
    splits = bench_splits("bench")
    assert (len(splits["test"]), len(splits["val"]), len(splits["train"])) == (8, 4, 6)
    configs = [p.config(base) for p in profiles]
    for c in configs:
        c.validate()
        assert c.frames >= 200 and (c.width, c.height) == (3760, 480)
        assert c.lidar_rings == 16 and c.lidar_azimuth_step_deg == 0.2
    for split in ("test", "val"):
        cs = [c for c, p in zip(configs, profiles, strict=True) if p.split == split]
        # people at frame 0: walkers + groups x group size + standing
        lo = min(c.walkers[0] + c.groups[0] * c.group_size[0] + c.standing[0] for c in cs)
        hi = max(c.walkers[1] + c.groups[1] * c.group_size[1] + c.standing[1] for c in cs)
        assert lo <= 4 and hi >= 40, (split, lo, hi)
        assert any(c.ego_motion for c in cs) and not all(c.ego_motion for c in cs)
        assert sum(c.groups[1] > 0 for c in cs) >= len(cs) - 1


def test_short_set_has_its_fixed_splits_and_profiles(short_set):
    splits = json.loads((short_set / "splits.json").read_text())
    assert splits == bench_splits("tiny")
    assert splits["test"] == ["tiny-000_0", "tiny-001_0"]
    ds = JRDBDataset(short_set)
    assert ds.sequences() == sorted(sum(splits.values(), []))
    assert len(ds.sequence("tiny-001_0").frame_ids) == 2
    meta = json.loads((short_set / "generator.json").read_text())
    assert meta["extra"]["bench_preset"] == "tiny"
    assert meta["extra"]["profiles"]["tiny-001_0"]["ego_motion"] is True
    # the crowded test sequence holds more people than the sparse one
    n = [len(ds.sequence(s).labels_3d()[0]) for s in splits["test"]]
    assert n[1] > 3 * n[0]


def test_same_seed_same_bytes_in_parallel_too(short_set, tmp_path):
    again = tmp_path / "again"
    generate_bench_set(again, "tiny", seed=5, frames=2, workers=2)
    assert _digest(again) == _digest(short_set)


def test_gt3d_detections_are_the_labels_plus_the_stated_noise(bp, short_set, tmp_path, monkeypatch):
    test = bench_splits("tiny")["test"]
    zero = dict.fromkeys(bp.GT3D_NOISE, 0.0)
    monkeypatch.setattr(bp, "GT3D_NOISE", zero)
    out = bp.gt3d_detections(short_set, test, tmp_path / "clean", seed=0)
    seq = JRDBDataset(short_set).sequence(test[1])
    name, frames = read_detections_npz(out / f"{test[1]}.npz")
    assert name == test[1] and len(frames) == 2
    lab = seq.labels_3d()[1]
    np.testing.assert_allclose(frames[1].dets3d.boxes, lab.boxes)
    monkeypatch.setattr(bp, "GT3D_NOISE", {**zero, "xy_m": 0.1})
    noisy = bp.gt3d_detections(short_set, test, tmp_path / "noisy", seed=0)
    _, nf = read_detections_npz(noisy / f"{test[1]}.npz")
    d = nf[1].dets3d.boxes - lab.boxes
    assert np.abs(d[:, 2:]).max() == 0 and 0.02 < np.abs(d[:, :2]).mean() < 0.2


def test_bootstrap_matches_a_plain_loop_and_pins_a_hand_case(bp):
    rng = np.random.default_rng(1)
    values = rng.normal(size=(3, 5))
    got = bp.bootstrap_summary(values, 500, seed=7)
    idx = np.random.default_rng(7).integers(0, 5, size=(500, 5))
    slow = sorted(np.mean([values[s, j] for s in range(3) for j in row]) for row in idx)
    np.testing.assert_allclose(got["ci95"], np.percentile(slow, [2.5, 97.5]))
    assert got["mean"] == pytest.approx(values.mean())
    same = bp.bootstrap_summary(np.array([[2.0, 2.0], [4.0, 4.0]]), 50, seed=0)
    assert same["mean"] == 3.0 and same["ci95"] == [3.0, 3.0]  # identical sequences: no spread
    assert same["per_seed_mean"] == [2.0, 4.0] and same["seed_std"] == pytest.approx(np.sqrt(2))


def test_acceptance_pairs_the_variants_per_sequence(bp):
    """Two seeds x three sequences, full pipeline 12 HOTA / 8 MOTA above the baseline on each:
    the HOTA margin is met (intervals apart), the MOTA margin is not; the paired difference's
    interval has zero width when the difference is the same on every sequence."""
    base = {"HOTA": 20.0, "DetA": 0, "AssA": 0, "MOTA": 30.0, "IDF1": 0, "IDSW": 0}
    per_seed = {}
    for s in (0, 1):
        per_seed[s] = {"jrmot": {}, "ab3dmot_style": {}}
        for k, q in enumerate(("a", "b", "c")):
            b = {m: v + 5 * k for m, v in base.items()}
            f = dict(b, HOTA=b["HOTA"] + 12, MOTA=b["MOTA"] + 8)
            per_seed[s]["ab3dmot_style"][q], per_seed[s]["jrmot"][q] = b, f
    table = bp.summarise(per_seed, 500, 0)
    acc = bp.acceptance(per_seed, table, 500, 0)
    assert acc["HOTA"]["difference"]["mean"] == pytest.approx(12.0)
    assert acc["HOTA"]["difference"]["ci95"] == pytest.approx([12.0, 12.0])
    assert acc["HOTA"]["intervals_disjoint"] and acc["HOTA"]["met"]
    assert acc["MOTA"]["difference"]["mean"] == pytest.approx(8.0) and not acc["MOTA"]["met"]
    assert acc["HOTA_at_least"] == {"required": 50.0, "mean": pytest.approx(37.0), "met": False}
    assert bp.acceptance({0: {"jrmot": per_seed[0]["jrmot"]}}, {"jrmot": {}}, 10, 0) == {}


def test_contrasts_pair_every_variant_with_the_full_pipeline(bp):
    """Full pipeline minus each variant, paired: a constant offset gives a zero-width interval;
    the slow double loop over seeds and sequences gives the same mean; a variant missing from a
    seed is left out; the table prints what the JSON holds."""
    rng = np.random.default_rng(3)
    per_seed: dict = {}
    for s in (0, 1):
        full = {q: dict(zip(bp.METRICS, rng.uniform(10, 60, 6), strict=True)) for q in "abcd"}
        minus2 = {q: {m: v - 2.0 for m, v in r.items()} for q, r in full.items()}
        noisy = {q: {m: v + rng.normal() for m, v in r.items()} for q, r in full.items()}
        per_seed[s] = {"jrmot": full, "no_appearance": minus2, "no_2d_update": noisy}
    got = bp.contrasts(per_seed, 200, 0)
    assert set(got) == {"no_appearance", "no_2d_update"}
    assert got["no_appearance"]["HOTA"]["mean"] == pytest.approx(2.0)
    assert got["no_appearance"]["MOTA"]["ci95"] == pytest.approx([2.0, 2.0])
    slow = np.mean(
        [
            per_seed[s]["jrmot"][q]["IDSW"] - per_seed[s]["no_2d_update"][q]["IDSW"]
            for s in (0, 1)
            for q in "abcd"
        ]
    )
    assert got["no_2d_update"]["IDSW"]["mean"] == pytest.approx(slow)
    lo, hi = got["no_2d_update"]["IDSW"]["ci95"]
    assert lo <= slow <= hi and lo < hi
    del per_seed[1]["no_2d_update"]
    assert set(bp.contrasts(per_seed, 200, 0)) == {"no_appearance"}
    assert bp.contrasts({0: {"no_appearance": {}}}, 10, 0) == {}
    lines = bp.format_contrasts(bp.contrasts(per_seed, 200, 0)).splitlines()
    assert lines[0] == "| jrmot minus | HOTA | MOTA | IDSW |"
    assert (
        lines[2]
        == "| no_appearance | +2.00 [+2.00, +2.00] | +2.00 [+2.00, +2.00] | +2.00 [+2.00, +2.00] |"
    )


def test_association_margin_at_the_oracle_detector_is_its_own_contrast(bp):
    """oracle_2d minus oracle_2d_ab3dmot_style (the same boxes, AB3DMOT-style association)
    comes out beside the full pipeline's contrasts, not among them."""
    per_seed: dict = {}
    for s in (0, 1):
        full = {q: dict.fromkeys(bp.METRICS, 40.0 + s) for q in "ab"}
        lower = {q: {m: v - 3.0 for m, v in r.items()} for q, r in full.items()}
        oracle = {q: {m: v + 10.0 for m, v in r.items()} for q, r in full.items()}
        oracle_ab3d = {q: {m: v + 6.0 for m, v in r.items()} for q, r in full.items()}
        per_seed[s] = {"jrmot": full, "ab3dmot_style": lower, "oracle_2d": oracle,
                       bp.ORACLE_AB3D: oracle_ab3d}  # fmt: skip
    _, accept = bp.summary_and_acceptance(per_seed, 100, 0)
    assert set(accept["contrasts"]) == {"ab3dmot_style", "oracle_2d"}
    margin = accept["contrasts_at_oracle_2d"][bp.ORACLE_AB3D]
    assert margin["HOTA"]["mean"] == pytest.approx(4.0)
    assert margin["MOTA"]["ci95"] == pytest.approx([4.0, 4.0])
    del per_seed[1][bp.ORACLE_AB3D]  # missing from one seed: not paired at all
    assert "contrasts_at_oracle_2d" not in bp.summary_and_acceptance(per_seed, 100, 0)[1]


def test_summarise_keeps_variants_and_counts(bp):
    per_seed = {
        s: {"a": {q: dict.fromkeys(bp.METRICS, float(s + k)) for k, q in enumerate("xy")}}
        for s in (0, 1)
    }
    table = bp.summarise(per_seed, 100, 0)
    assert table["a"]["n"] == {"seeds": 2, "sequences": 2}
    assert table["a"]["HOTA"]["mean"] == 1.0


def test_demo_config_sets_seed_budget_and_variants(bp):
    cfg = bp.demo_config("tiny", 4)
    for c in cfg["train"].values():
        assert "seed=4" in c["overrides"] and "trainer.deterministic=warn" in c["overrides"]
    assert "+trainer.limit_train_batches=2" in cfg["train"]["detector"]["overrides"]
    assert list(cfg["track"]["variants"]) == list(bp.VARIANTS)
    demo = bp.demo_config("demo", 0)
    assert "data.batches_per_epoch=10" in demo["train"]["reid"]["overrides"]
    # the budget is steps, not wall-clock: no trainer.max_time unless asked for
    assert not any("max_time" in o for c in demo["train"].values() for o in c["overrides"])
    capped = bp.demo_config("demo", 0, time_caps=True)
    assert any("max_time" in o for o in capped["train"]["reid"]["overrides"])


def test_bench_budget_trains_the_box_stages_longer(bp, tmp_path):
    """The default budget: the demo's step limits except the detector and F-PointNet (the two
    stages that decide the boxes), which train 12 and 16 epochs of 30 batches with the rate
    stepped down, the detector at a 256 x 512 letterbox; its overrides compose into a StepLR
    and an input size the recipe builds."""
    from tests.test_fpointnet_recipe import compose_recipe

    demo, bench = bp.demo_config("demo", 0), bp.demo_config("bench", 0)
    assert "trainer.max_epochs=2" in demo["train"]["detector"]["overrides"]
    assert "trainer.max_epochs=12" in bench["train"]["detector"]["overrides"]
    from jrmot_train.demo import Demo, train_overrides

    # the overrides as the training stage passes them (its {field} filling included)
    passed = train_overrides(Demo(tmp_path / "run", bench), "detector")
    assert passed[0] == "experiment=sample_detector"
    cfg = compose_recipe("sample_detector", tmp_path, passed[3:])
    assert cfg.trainer.max_epochs == 12
    # a larger letterbox of the tile's own 2:1 shape: the 960 x 480 bench tile at 0.53, no padding
    assert list(cfg.model.net.input_size) == [256, 512]
    assert not any("input_size" in o for o in demo["train"]["detector"]["overrides"])
    assert list(compose_recipe("sample_detector", tmp_path, []).model.net.input_size) == [160, 320]
    assert cfg.model.scheduler == {
        "_target_": "torch.optim.lr_scheduler.StepLR", "_partial_": True, "step_size": 7,
        "gamma": 0.3,
    }  # fmt: skip
    assert "trainer.max_epochs=4" in demo["train"]["fpointnet"]["overrides"]
    assert "trainer.max_epochs=16" in bench["train"]["fpointnet"]["overrides"]
    assert "model.scheduler.step_size=10" in bench["train"]["fpointnet"]["overrides"]
    for model in ("reid", "fusion"):
        assert bench["train"][model]["overrides"] == demo["train"][model]["overrides"]
    with pytest.raises(ValueError, match="budget 'huge'"):
        bp.demo_config("huge", 0)


def test_detector_tiling_follows_the_panorama_height(bp):
    """At the demo's 144 rows the recipe is unchanged; at JRDB's 480 rows the tile, overlap and
    smallest person scale by 480/144, so a 960 x 480 tile fills the 160 x 320 letterbox at the
    demo's pixel scale (6 tiles per 3760-column panorama instead of 20)."""
    from models.detection.tiling import TilingConfig, tile_layout

    assert bp.detector_scale_overrides(144) == []
    got = bp.detector_scale_overrides(480)
    assert got == ["model.tiling.tile_width=960", "model.tiling.overlap=320", "data.min_height=27"]
    assert len(tile_layout(3760, TilingConfig(tile_width=960, overlap=320))[0]) == 6
    assert len(tile_layout(3760, TilingConfig(tile_width=288, overlap=96))[0]) == 20
    cfg = bp.demo_config("demo", 0, rows=480, preset="jrdb")
    assert set(got) <= set(cfg["train"]["detector"]["overrides"])
    assert not set(got) & set(cfg["train"]["reid"]["overrides"])
    assert cfg["track"]["preset"] == "jrdb" and cfg["track"]["pictures"] is False


def test_oracle_appearance_gives_each_person_one_vector(bp, short_set, tmp_path, monkeypatch):
    test = bench_splits("tiny")["test"]
    monkeypatch.setattr(bp, "GT3D_NOISE", {**dict.fromkeys(bp.GT3D_NOISE, 0.0), "xy_m": 0.05})
    dets = bp.gt3d_detections(short_set, test, tmp_path / "dets", seed=0)
    seq = JRDBDataset(short_set).sequence(test[1])
    src = dets / f"{test[1]}.npz"
    with np.load(src) as z:
        arrays = {k: z[k] for k in z.files}
    n = len(arrays["frame"])
    arrays["features"] = np.full((n, 256), 0.25, np.float32)
    # one row far from everyone, and one 2D-only row: neither is any person's
    far = np.zeros((1, 7))
    far[0, :6] = [40.0, 40.0, 0.0, 0.5, 0.5, 1.7]
    arrays["frame"] = np.concatenate([arrays["frame"], [0, 0]])
    arrays["boxes3d"] = np.concatenate([arrays["boxes3d"], far, far])
    arrays["boxes2d"] = np.concatenate([arrays["boxes2d"], np.full((2, 4), np.nan)])
    arrays["scores"] = np.concatenate([arrays["scores"], [1.0, 1.0]])
    arrays["has3d"] = np.concatenate([arrays["has3d"], [True, False]])
    arrays["features"] = np.concatenate([arrays["features"], np.full((2, 256), 0.25, np.float32)])
    with open(src, "wb") as fh:
        np.savez(fh, **arrays)
    out = bp.oracle_appearance_detections(short_set, [test[1]], dets, tmp_path / "oracle", 3)
    with np.load(out / f"{test[1]}.npz") as z:
        feat, frame = z["features"].astype(np.float64), z["frame"]
        np.testing.assert_array_equal(z["boxes3d"], arrays["boxes3d"])
    np.testing.assert_allclose(np.linalg.norm(feat[:-1], axis=1), 1.0, atol=1e-6)
    np.testing.assert_array_equal(feat[-1], 0.25)  # the 2D-only row is kept
    labels = seq.labels_3d()
    ids = np.concatenate([labels[f].track_id for f in (0, 1)])  # gt3d rows: frame 0, then 1
    assert len(ids) == n and frame[:n].tolist() == sorted(frame[:n].tolist())
    for t in np.unique(ids):
        rows = feat[:n][ids == t]
        np.testing.assert_array_equal(rows, np.broadcast_to(rows[0], rows.shape))
    assert len(ids) > len(np.unique(ids))  # someone is in both frames
    d2 = ((feat[:n, None] - feat[None, :n]) ** 2).sum(-1)
    other = ids[:, None] != ids[None, :]
    assert 1.2 < d2[other].min() and d2[other].max() < 2.8  # 256-d random unit vectors
    assert ((feat[:n] - feat[n]) ** 2).sum(-1).min() > 0.5  # the far row is nobody's
    # the same seed gives the same vectors; a file without features is refused
    again = bp.oracle_appearance_detections(short_set, [test[1]], dets, tmp_path / "again", 3)
    with np.load(again / f"{test[1]}.npz") as z:
        np.testing.assert_array_equal(z["features"], feat.astype(np.float32))
    bare = tmp_path / "bare"
    bp.gt3d_detections(short_set, test, bare, seed=0)
    with pytest.raises(SystemExit, match=r"bare/tiny-001_0.npz: no 'features'"):
        bp.oracle_appearance_detections(short_set, [test[1]], bare, tmp_path / "o2", 3)
    with np.load(bare / f"{test[1]}.npz") as z:
        empty = {**{k: z[k] for k in z.files}, "features": np.zeros((len(z["frame"]), 0))}
    with open(bare / f"{test[1]}.npz", "wb") as fh:
        np.savez(fh, **empty)
    with pytest.raises(SystemExit, match=r"no 'features' \(R, F\) key with F > 0"):
        bp.oracle_appearance_detections(short_set, [test[1]], bare, tmp_path / "o3", 3)
    # a sequence where the detector found nobody (the writer's flat empty arrays) has no feature
    # to replace: copied as it is
    none = {k: np.zeros(0) for k in ("frame", "boxes2d", "scores", "has3d", "boxes3d", "features")}
    with open(bare / f"{test[1]}.npz", "wb") as fh:
        np.savez(fh, sequence=test[1], **none)
    out = bp.oracle_appearance_detections(short_set, [test[1]], bare, tmp_path / "o4", 3)
    assert (out / f"{test[1]}.npz").read_bytes() == (bare / f"{test[1]}.npz").read_bytes()


def test_feature_ablations_replay_saved_detections_others_rerun_the_block(bp):
    from jrmot_train.demo import _replayable

    replayed = [v for v, spec in bp.VARIANTS.items() if _replayable(spec)]
    assert [v for v in bp.VARIANTS if v not in replayed] == ["oracle_2d"]
    assert _replayable({"pipeline": {"appearance": "f3d"}, "tracker": {"a": 1}})
    assert not _replayable({"pipeline": {"appearance": "reid", "box3d": "centroid"}})


@pytest.mark.slow
def test_tiny_budget_end_to_end(tmp_path):
    """Trains the four models for a few steps, tracks 2 short sequences with every variant."""
    out = tmp_path / "run"
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    proc = subprocess.run(
        [sys.executable, str(SCRIPT), "run", "--budget", "tiny", "--seeds", "1", "--out", str(out)],
        capture_output=True,
        text=True,
        env=env,
        cwd=ROOT,
        timeout=1800,
    )
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-3000:]
    body = json.loads((out / "bench.json").read_text())
    assert set(body["summary"]) == {*body["variants"]}
    for m in body["summary"].values():
        assert m["n"] == {"seeds": 1, "sequences": 2}
        assert m["HOTA"]["ci95"][0] <= m["HOTA"]["mean"] <= m["HOTA"]["ci95"][1]
    assert body["reproducibility"]["torch_num_threads"] == 2
    assert any((out / "tb").iterdir())
    assert (out / "pictures" / "jrmot" / "tiny-000_0" / "id_timeline.png").exists()
    assert set(body["acceptance"]) == {
        "baseline", "HOTA", "MOTA", "HOTA_at_least", "contrasts", "contrasts_at_oracle_2d",
        "contrasts_at_oracle_appearance", "contrasts_at_oracle_association",
        "contrasts_at_oracle_association_filled",
    }  # fmt: skip
    oracle_ab3d = "oracle_2d_ab3dmot_style"  # oracle_2d's boxes, AB3DMOT-style association
    assert set(body["acceptance"]["contrasts_at_oracle_2d"]) == {oracle_ab3d}
    assert set(body["acceptance"]["contrasts_at_oracle_appearance"]) == {"ab3dmot_style"}
    oracles = {"oracle_association", "oracle_association_filled"}  # labels' ids on jrmot's boxes
    for o in oracles:
        assert set(body["acceptance"][f"contrasts_at_{o}"]) == {"ab3dmot_style", "jrmot"}
    not_learned = {"jrmot", "gt3d_noisy", "gt3d_noisy_jrdb_preset", oracle_ab3d, *oracles}
    learned = set(body["summary"]) - not_learned
    # every learned-detector variant, the oracle features on its detections included
    assert set(body["acceptance"]["contrasts"]) == learned
    assert {"oracle_appearance", "gnn_association"} <= learned
    assert not (out / "bench.partial.json").exists()  # superseded by bench.json
    # `report` rebuilds the same summary from the per-sequence values in bench.json
    again = subprocess.run(
        [sys.executable, str(SCRIPT), "report", "--run", str(out)],
        capture_output=True, text=True, env=env, cwd=ROOT, timeout=300,
    )  # fmt: skip
    assert again.returncode == 0, again.stderr[-2000:]
    assert json.loads((out / "bench.json").read_text())["summary"] == body["summary"]
    assert "| jrmot |" in again.stdout and "acceptance:" in again.stdout
    assert "| jrmot minus | HOTA | MOTA | IDSW |" in again.stdout
    # `retrack` with jrdb_bench, which takes the appearance fit from the bundle: the tiny
    # fusion training's val split is too small to fit one, so it refuses before tracking
    retrack = [sys.executable, str(SCRIPT), "retrack", "--run", str(out)]
    rt = subprocess.run(
        [*retrack, "--preset", "jrdb_bench"],
        capture_output=True, text=True, env=env, cwd=ROOT, timeout=600,
    )  # fmt: skip
    assert rt.returncode != 0
    assert "manifest.json: entry 'fusion' has no metric val/llr_temperature" in rt.stderr
    assert not (out / "seed_0" / "retrack_jrdb_bench").exists()
    # the same preset with its own numbers: the tracker-only variants again from the saved
    # detections, another preset
    own = tmp_path / "bench_own_numbers.yaml"
    bench = yaml.safe_load((ROOT / "tracking" / "presets" / "jrdb_bench.yaml").read_text())
    bench["association"]["appearance_calibration"] = "preset"
    own.write_text(yaml.safe_dump(bench))
    rt = subprocess.run(
        [*retrack, "--preset", str(own), "--tag", "own"],
        capture_output=True, text=True, env=env, cwd=ROOT, timeout=600,
    )  # fmt: skip
    assert rt.returncode == 0, rt.stdout[-2000:] + rt.stderr[-2000:]
    redo = json.loads((out / "bench_own.json").read_text())
    assert redo["preset"] == str(own) and set(redo["summary"]) == set(body["summary"])
    assert redo["scored_as_the_run_tracked_them"] == {}  # oracle_2d's detections were saved
    manifest = json.loads(
        (out / "seed_0" / "retrack_own" / "jrmot" / "run_manifest.json").read_text()
    )
    assert str(own) in json.dumps(manifest)


def test_report_reads_the_partial_file_of_an_unfinished_run(bp, tmp_path, capsys):
    """A run writes bench.partial.json after each seed; `report --partial` scores those seeds,
    and plain `report` names the partial file when bench.json is missing."""
    per_seed = {
        0: {v: {q: dict.fromkeys(bp.METRICS, 10.0 + k) for k, q in enumerate("xy")}
            for v in ("jrmot", "ab3dmot_style")}
    }  # fmt: skip
    body = {"per_seed": per_seed, "bootstrap": {"resamples": 50, "seed": 0}}
    path = bp.write_partial(tmp_path, body)
    assert path.name == "bench.partial.json" and json.loads(path.read_text())["partial"] is True
    with pytest.raises(SystemExit, match=r"bench\.json: not found; .*--partial"):
        bp.main(["report", "--run", str(tmp_path)])
    assert bp.main(["report", "--run", str(tmp_path), "--partial"]) == 0
    rewritten = json.loads(path.read_text())
    assert rewritten["summary"]["jrmot"]["HOTA"]["mean"] == pytest.approx(10.5)
    assert "| jrmot |" in capsys.readouterr().out


@pytest.mark.parametrize("cmd", ["report", "retrack"])
def test_report_and_retrack_name_a_missing_or_broken_bench_json(bp, tmp_path, cmd):
    extra = ["--preset", "jrdb_bench"] if cmd == "retrack" else []
    with pytest.raises(SystemExit, match=r"bench\.json: not found; finish the run first"):
        bp.main([cmd, "--run", str(tmp_path), *extra])
    (tmp_path / "bench.json").write_text('{"per_seed": ')
    with pytest.raises(SystemExit, match=r"bench\.json: not JSON"):
        bp.main([cmd, "--run", str(tmp_path), *extra])


def test_the_run_skips_the_oracle_variant_naming_a_featureless_file(
    bp, short_set, tmp_path, capsys
):
    import types

    test = bench_splits("tiny")["test"]
    run = types.SimpleNamespace(out=tmp_path / "seed_0")
    dets = run.out / "tracks" / "jrmot" / "detections"
    bp.gt3d_detections(short_set, test, dets, seed=0)  # 3D rows, no 'features' key
    assert bp.track_oracle_appearance(run, short_set, test, 0) is None
    err = capsys.readouterr().err
    assert f"oracle_appearance: skipped, {dets / (test[0] + '.npz')}: no 'features'" in err
    assert not (run.out / "tracks" / "oracle_appearance").exists()  # nothing was tracked
    assert (
        bp.track_oracle_appearance(types.SimpleNamespace(out=tmp_path / "x"), short_set, test, 0)
        is None
    )


def test_association_oracles_label_the_rows_the_tracker_takes_in(
    bp, short_set, tmp_path, monkeypatch
):
    """Exact boxes under their labels' ids score MOTA 100; a row under the preset's score floor
    is not taken in (the tracker's ``measurements``), so its label is a miss in both oracles."""
    from tracking.pipeline.evaluate import evaluate_run

    test = bench_splits("tiny")["test"]
    monkeypatch.setattr(bp, "GT3D_NOISE", dict.fromkeys(bp.GT3D_NOISE, 0.0))
    dets = bp.gt3d_detections(short_set, test, tmp_path / "dets", seed=0)
    out = bp.association_oracles(short_set, test, dets, "jrdb", tmp_path / "exact")
    assert set(out) == {"oracle_association", "oracle_association_filled"}
    for folder in out.values():
        m = evaluate_run(short_set, folder, sequences=test)
        assert (m["MOTA"], m["CLR_FP"], m["IDSW"], m["CLR_FN"]) == (100.0, 0, 0, 0)
    src = dets / f"{test[1]}.npz"
    with np.load(src) as z:
        arrays = {k: z[k] for k in z.files}
    arrays["scores"][3] = 0.2
    with open(src, "wb") as fh:
        np.savez(fh, **arrays)
    floor = tmp_path / "floor.yaml"
    preset = yaml.safe_load((ROOT / "tracking" / "presets" / "jrdb.yaml").read_text())
    preset.setdefault("lifecycle", {})["min_det_score"] = 0.5
    floor.write_text(yaml.safe_dump(preset))
    out = bp.association_oracles(short_set, test, dets, str(floor), tmp_path / "floor")
    for folder in out.values():  # 2 frames: no gap to fill
        m = evaluate_run(short_set, folder, sequences=[test[1]])
        assert (m["CLR_FN"], m["CLR_FP"], m["IDSW"]) == (1, 0, 0)
    # a sequence where the detector found nobody (the writer's flat empty arrays, no frame):
    # an empty result file, every label a miss
    none = {k: np.zeros(0) for k in ("frame", "boxes2d", "scores", "has3d", "boxes3d")}
    with open(src, "wb") as fh:
        np.savez(fh, sequence=test[1], **none)
    out = bp.association_oracles(short_set, [test[1]], dets, "jrdb", tmp_path / "none")
    for folder in out.values():
        assert (folder / "jrdb" / f"{test[1]}.txt").read_text() == ""
        m = evaluate_run(short_set, folder, sequences=[test[1]])
        assert (m["CLR_TP"], m["CLR_FP"]) == (0, 0) and m["CLR_FN"] > 0

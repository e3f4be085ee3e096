"""A benchmark of the learned pipeline: N training seeds x the benchmark test split x every variant.

    python scripts/bench_pipeline.py generate --out data/bench_jrdb                 # once (fixed by seed)
    python scripts/bench_pipeline.py run --data data/bench_jrdb --out outputs/bench  # 3 seeds, bench budget
    python scripts/bench_pipeline.py run --budget tiny --out /tmp/bench_tiny         # smoke test
    python scripts/bench_pipeline.py pictures --run outputs/bench                    # redraw pictures
    python scripts/bench_pipeline.py report --run outputs/bench                      # table again
    python scripts/bench_pipeline.py retrack --run outputs/bench --preset jrdb       # tracker only

``run`` trains the four models per training seed with the real recipes through the demo's stage
engine (``jrmot_train.demo``: ``jrmot-train experiment=sample_*``, export, ``jrmot-track raw`` /
``npz`` per variant), adds the ground-truth-3D-with-noise reference, scores every variant per test
sequence in JRDB 3D mode and prints mean and 95% interval (bootstrap over sequences, seeded) over
seeds x sequences of HOTA, DetA, AssA, MOTA, IDF1, IDSW. Writes ``OUT/bench.json`` (or ``--out-json``)
and TensorBoard scalars under ``OUT/tb``. Budgets: ``bench`` (the default) = the demo's overrides
with longer detector and F-PointNet training (``BENCH_TRAIN``); ``demo`` = the demo's training
overrides (conf/demo/default.yaml); ``tiny`` = a few steps per model on the ``tiny`` preset (2 test
sequences).
"""

from __future__ import annotations

import argparse
import copy
import json
import os
import platform
import shutil
import sys
import time
from pathlib import Path

import numpy as np
import yaml

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

METRICS = ("HOTA", "DetA", "AssA", "MOTA", "IDF1", "IDSW")
GT3D = "gt3d_noisy"
GT3D_JRDB = "gt3d_noisy_jrdb_preset"  # the same boxes through the untuned `jrdb` preset
# oracle_2d's saved detections through AB3DMOT-style association: with the 2D detector taken
# out, what the tracking block's association adds (oracle_2d minus this; both share every box)
ORACLE_AB3D = "oracle_2d_ab3dmot_style"

# tracker overrides (tracking/config.py) and pipeline switches (jrmot-track raw flags) per variant;
# the first is the full pipeline, whose saved detections the tracker-only variants re-track
# AB3DMOT-style association: 3D IoU only, no appearance, no 2D update, no 2D-only round
AB3DMOT_ASSOCIATION = {
    "association.cost": "iou",
    "association.use_appearance": False,
    "association.update_2d": False,
    "association.second_round_2d": False,
}
# the single most likely joint event per cluster (hard 0/1 assignment, global nearest
# neighbour, as AB3DMOT's Hungarian) instead of JPDA's marginals over every joint event
HARD_ASSIGNMENT = {"association.method": "mbest", "association.m_best": 1}
# boxes made from labels all score 1, off the preset's detector scale (its score calibration
# would warn): they enter as raw scores, which every score rule of the preset passes either way
LABEL_SCORES: dict[str, list] = {"scores.quantiles": []}
ORACLE_AB3D_SPEC = {"tracker": {**AB3DMOT_ASSOCIATION, **LABEL_SCORES}}
VARIANTS: dict[str, dict] = {
    "jrmot": {},
    "ab3dmot_style": {"tracker": AB3DMOT_ASSOCIATION},
    # AB3DMOT's own settings (Weng et al.; its KITTI defaults) in this tracker, on the same boxes:
    # hard assignment on 3D IoU, no appearance, confirmed after 3 matches (min_hits), ended after
    # 2 misses (max_age), matched frames reported only. ab3dmot_style keeps this preset's crowd
    # lifecycle instead (n_term 14, hits by JPDA probability, 8 coasting frames reported), so it is
    # the stronger baseline and the one the acceptance uses
    "ab3dmot_settings": {
        "tracker": {
            **AB3DMOT_ASSOCIATION,
            **HARD_ASSIGNMENT,
            "lifecycle.n_init": 3,
            "lifecycle.n_term": 2,
            "lifecycle.hit_min_prob": None,
            "output.max_misses": 0,
        }
    },
    "no_2d_update": {"tracker": {"association.update_2d": False}},
    "no_appearance": {"tracker": {"association.use_appearance": False}},
    "no_second_round": {"tracker": {"association.second_round_2d": False}},
    # jrdb_bench turns the 2D-only round off (on its thin-box 2D-only detections it helps nowhere
    # on val: at iou2d_temperature 0.25 it cost HOTA and MOTA, at 0.05 it is nearly inert): this
    # variant turns it back on, so "jrmot minus it" is what turning it off gains
    "with_2d_only_round": {"tracker": {"association.second_round_2d": True}},
    # jrdb_bench stands every 3D box on the ground with its height from the column's top point
    # (tracking/ground.py); this variant keeps the F-PointNet's own z and height
    "no_ground": {"tracker": {"ground.z_m": None}},
    # ... and centres every 3D box on its LiDAR points (tracking/centroid.py); this variant keeps
    # the F-PointNet's own centre
    "no_centroid": {"tracker": {"centroid.radial_offset_m": None}},
    "reid_feature_only": {"pipeline": {"appearance": "reid"}},
    "f3d_feature_only": {"pipeline": {"appearance": "f3d"}},
    "gnn_association": {"tracker": HARD_ASSIGNMENT},
    "oracle_2d": {"pipeline": {"detector": "labels"}, "tracker": LABEL_SCORES},
}
# the full pipeline's saved detections with each 3D row's appearance feature replaced by its
# person's (oracle_appearance_detections): how much better appearance could still make it
ORACLE_APP = "oracle_appearance"
# a detection row is its person's when its ground centre is within this of the person's label
# (Hungarian per frame); the label boxes of people are ~0.5 m across
ORACLE_APP_MATCH_M = 0.5
# the labels' ids on the detections the full pipeline's tracker takes in (association_oracles):
# no false box, no identity switch, each detection reported where it was; "filled" also bridges
# gaps of up to ORACLE_ASSOC_GAP frames between two detections of one person, as an offline
# tracker could. What any tracker could make of these boxes, give or take its filter's smoothing
ORACLE_ASSOC = "oracle_association"
ORACLE_ASSOC_FILLED = "oracle_association_filled"
ORACLE_ASSOC_GAP = 8  # frames: jrdb_bench's output.max_misses, the coasting it reports
ORACLE_ASSOCS = (ORACLE_ASSOC, ORACLE_ASSOC_FILLED)
# the ground-truth 3D boxes with noise carry no appearance feature (see gt3d_detections)
GT3D_SPEC = {"tracker": {"association.use_appearance": False, **LABEL_SCORES}}
# i.i.d. per box and frame. Note: with 0.10 m in x/y the val-tuned `jrdb_sample` preset (sharp
# IoU likelihood, high clutter) starts almost no tracks (2 of 9 on a tiny sequence), `jrdb` all
GT3D_NOISE = {"xy_m": 0.05, "z_m": 0.05, "size_frac": 0.05, "yaw_rad": 0.15, "drop": 0.05}

TINY_TRAIN = {
    "detector": [
        "trainer.max_epochs=1",
        "+trainer.limit_train_batches=2",
        "+trainer.limit_val_batches=2",
    ],
    "reid": ["trainer.max_epochs=1", "data.batches_per_epoch=2"],
    "fpointnet": [
        "trainer.max_epochs=1",
        "+trainer.limit_train_batches=2",
        "+trainer.limit_val_batches=2",
    ],
    "fusion": ["trainer.max_epochs=2", "data.frame_stride=4"],
}
# the benchmark's own budget (the default): the demo's step limits, with the two stages that
# decide the boxes trained longer. Measured on the benchmark (seed 0, val, 2026-12-17): at the
# demo's 2 x 30 detector steps the full pipeline finds 51% of the val people (2D IoU 0.5, score
# 0.3; 71% of the fully visible), and F-PointNet's val mean 3D IoU rises 0.45 (4 x 30 steps) ->
# 0.61 (8 x 30) at a constant learning rate that then oscillates (0.53 at 12 x 30): here the
# rate steps down x0.3 after 5 epochs. F-PointNet validates on 40 batches (2,560 frustums) per
# epoch instead of the whole val split (~20,000), which cost more than its training; the
# detector on 40 val frames spread over the 4 val rooms (the demo's 20 were one sparse room).
# Detector val AP50 (20 frames) after 2 / 3 / 4 epochs: 0.77 / 0.91 / 0.86; ~40 s per epoch.
# F-PointNet at 16 x 30 steps, the rate down x0.3 after 10 (seed 0, 2026-12-24): val mean 3D IoU
# of the kept checkpoint (best AP3D@0.5) 0.569 -> 0.626, AP3D@0.5 0.834 -> 0.891, for ~200 s
# more per seed (8 x 30 with the step after 5: the 2026-12-23 runs).
# Detector at 12 x 30 steps, the rate down x0.3 after 7 (seed 0, 2026-12-24): val AP50 (40
# frames) of the kept checkpoint 0.666 -> 0.711, AP 0.254 -> 0.301; at a constant rate it had
# levelled off after 4 epochs (0.665 / 0.666 / 0.639); ~4 min more per seed.
# Detector letterbox 256 x 512 instead of the recipe's 160 x 320 (seed 0, 2026-12-24): a 960 x 480
# tile of the benchmark's panorama is seen at 0.53 of its pixels instead of 0.33 (it fills either
# letterbox without padding), so a person 80-160 px tall, whom the 160-row letterbox found 55% of
# the time, is 43-85 px to the network instead of 27-53. Val AP50 (40 frames) of the kept
# checkpoint (epoch 9 of 12) 0.711 -> 0.810, AP 0.301 -> 0.377, for ~2.2x the detector's
# compute (~73 s per epoch on 2 cores, 14.7 min in all, instead of ~33 s).
BENCH_TRAIN = {
    "detector": [
        "trainer.max_epochs=12",
        "+trainer.limit_train_batches=30",
        "data.max_val_frames=40",
        # braces doubled: the stage fills {out}-style fields in (jrmot_train.demo.train_overrides)
        "model.scheduler={{_target_:torch.optim.lr_scheduler.StepLR,_partial_:true,"
        "step_size:7,gamma:0.3}}",
        "model.net.input_size=[256,512]",
    ],
    "fpointnet": [
        "trainer.max_epochs=16",
        "+trainer.limit_train_batches=30",
        "+trainer.limit_val_batches=40",
        "model.scheduler.step_size=10",
        "model.scheduler.gamma=0.3",
    ],
}
BUDGETS = ("bench", "demo", "tiny")
TRAIN_STAGES: tuple[str, ...] = ("weights", "train_reid", "train_fpointnet", "export_3d")
TRAIN_STAGES += ("train_fusion", "train_detector", "export", "track")


# ------------------------------------------------------------------------ reproducibility


def fix_threads_and_seeds(threads: int, seed: int) -> dict:
    """One thread count for OpenMP/MKL/torch/OpenCV, deterministic torch; returns what was set."""
    for var in ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS"):
        os.environ[var] = str(threads)  # inherited by the training subprocesses
    import cv2
    import torch

    torch.set_num_threads(threads)
    torch.use_deterministic_algorithms(True, warn_only=True)
    torch.manual_seed(seed)
    cv2.setNumThreads(threads)
    return {
        "threads": threads,
        "env": {v: os.environ[v] for v in ("OMP_NUM_THREADS", "MKL_NUM_THREADS")},
        "torch_num_threads": torch.get_num_threads(),
        "torch_deterministic": torch.are_deterministic_algorithms_enabled(),
        "trainer_deterministic": "warn (torch.use_deterministic_algorithms(True, warn_only=True))",
        "torch": torch.__version__,
        "numpy": np.__version__,
        "python": platform.python_version(),
        "machine": platform.machine(),
        "processor": platform.processor(),
        "cpu_count": os.cpu_count(),
    }


# ------------------------------------------------------------------------ the demo's engine


# the sample detector's tiling is sized for the demo's 144-row panorama (a 288 x 144 tile fills
# its 160 x 320 letterbox); a taller panorama scales the tile, the overlap and the smallest
# labelled person with its height, so the detector sees people at the demo's pixel scale and its
# letterbox holds image, not padding (at 480 rows: 6 tiles of 960 columns instead of 20 of 288)
DEMO_PANORAMA_ROWS = 144
DEMO_TILING = {"model.tiling.tile_width": 288, "model.tiling.overlap": 96, "data.min_height": 8}


def detector_scale_overrides(panorama_rows: int) -> list[str]:
    """Hydra overrides of the sample detector recipe for panoramas ``panorama_rows`` tall."""
    if panorama_rows == DEMO_PANORAMA_ROWS:
        return []
    k = panorama_rows / DEMO_PANORAMA_ROWS
    return [f"{key}={round(v * k)}" for key, v in DEMO_TILING.items()]


def panorama_rows(data: Path) -> int:
    """The panorama height that ``<data>/calibration/defaults.yaml`` states."""
    from tracking.pipeline.panorama_check import require_panorama_size_calibration

    return require_panorama_size_calibration(data / "calibration")[1]


def budget_overrides(budget: str, model: str, demo_overrides: list[str]) -> list[str]:
    """The step-limit overrides of ``model``'s recipe under ``budget`` (one of ``BUDGETS``)."""
    if budget not in BUDGETS:
        raise ValueError(f"budget {budget!r}: expected one of {BUDGETS}")
    if budget == "tiny":
        return list(TINY_TRAIN[model])
    if budget == "bench" and model in BENCH_TRAIN:
        return list(BENCH_TRAIN[model])
    return list(demo_overrides)


def demo_config(
    budget: str,
    train_seed: int,
    time_caps: bool = False,
    rows: int = DEMO_PANORAMA_ROWS,
    preset: str | None = None,
) -> dict:
    """The demo's config with the benchmark's variants, training seed and budget.

    Training budgets are the recipes' step limits (max_epochs x limit_train_batches /
    batches_per_epoch), the same work on every machine (the demo itself no longer caps by
    wall-clock). ``time_caps=True`` adds a ``+trainer.max_time`` of each stage's ``budget_s``,
    as the demo did until 2026-12-17, to measure what such caps do to the spread. ``rows``: the
    benchmark set's panorama height (the detector's tiling follows it). ``preset``: the tracker
    preset (default: the demo's). No per-frame pictures while tracking (``draw_pictures`` draws
    the benchmark's own afterwards).
    """
    from jrmot_train.demo import DEFAULT_CONFIG

    cfg = copy.deepcopy(yaml.safe_load(DEFAULT_CONFIG.read_text()))
    for model, c in cfg["train"].items():
        overrides = budget_overrides(budget, model, c.get("overrides", []))
        if model == "detector":
            overrides = overrides + detector_scale_overrides(rows)
        overrides = [o for o in overrides if "trainer.max_time" not in o]
        if time_caps:
            m, sec = divmod(int(c.get("budget_s", 60)), 60)
            overrides.append(f"+trainer.max_time=00:00:{m:02d}:{sec:02d}")
        else:
            c["budget_s"] = max(float(c.get("budget_s", 60)), 1800.0)  # a runaway-stage limit only
        c["overrides"] = overrides + [f"seed={train_seed}", "trainer.deterministic=warn"]
    cfg["track"]["variants"] = copy.deepcopy(VARIANTS)
    cfg["track"].pop("ablations", None)
    cfg["track"]["pictures"] = False
    if preset is not None:
        cfg["track"]["preset"] = preset
    return cfg


def seed_run(
    out: Path,
    data: Path,
    budget: str,
    train_seed: int,
    resume: bool,
    console,
    time_caps: bool,
    preset: str | None = None,
    stages: tuple[str, ...] = TRAIN_STAGES,
):
    """Train, export and track every variant for one training seed (the demo's ``stages``)."""
    from jrmot_train.demo import Demo, run_stages

    out.mkdir(parents=True, exist_ok=True)
    link = out / "data" / "sample_jrdb"  # the demo reads <out>/data/sample_jrdb
    link.parent.mkdir(parents=True, exist_ok=True)
    if not link.exists():
        link.symlink_to(data.resolve(), target_is_directory=True)
    elif link.resolve() != data.resolve():
        raise SystemExit(f"{link} points to {link.resolve()}, not {data.resolve()}")
    cfg = demo_config(budget, train_seed, time_caps, panorama_rows(data), preset)
    d = Demo(out.resolve(), cfg, resume=resume)
    run_stages(d, set(stages), resume, console)
    return d


def gt3d_detections(data: Path, sequences: list[str], out_dir: Path, seed: int) -> Path:
    """Detection NPZs (``jrmot-track npz`` format) of the 3D labels with Gaussian noise.

    Base frame. Per box: centre x, y += N(0, xy_m), z += N(0, z_m), each size *= 1 + N(0,
    size_frac), yaw += N(0, yaw_rad); a box is dropped with probability ``drop``. The 2D box is
    the person's 2D label (NaN without one). Noise is drawn from SeedSequence([seed, sequence
    index]): the same for every training seed, so this row has no training spread.
    """
    from tracking.io.jrdb import JRDBDataset

    n = GT3D_NOISE
    ds = JRDBDataset(data)
    out_dir.mkdir(parents=True, exist_ok=True)
    for k, name in enumerate(sequences):
        rng = np.random.default_rng(np.random.SeedSequence([seed, k]))
        seq = ds.sequence(name)
        l3, l2 = seq.labels_3d(), seq.labels_2d()
        rows: dict[str, list] = {"frame": [], "boxes3d": [], "boxes2d": []}
        for f in seq.frame_ids:
            b = np.asarray(l3[f].boxes, np.float64).reshape(-1, 7).copy()
            keep = rng.random(len(b)) >= n["drop"]
            b[:, :2] += rng.normal(0.0, n["xy_m"], (len(b), 2))
            b[:, 2] += rng.normal(0.0, n["z_m"], len(b))
            b[:, 3:6] *= 1.0 + rng.normal(0.0, n["size_frac"], (len(b), 3))
            b[:, 6] += rng.normal(0.0, n["yaw_rad"], len(b))
            box2d = {int(t): bx for t, bx in zip(l2[f].track_id, l2[f].boxes, strict=True)}
            b2 = np.array([box2d.get(int(t), np.full(4, np.nan)) for t in l3[f].track_id])
            rows["frame"].append(np.full(int(keep.sum()), f, np.int64))
            rows["boxes3d"].append(b[keep])
            rows["boxes2d"].append(b2.reshape(-1, 4)[keep])
        cat = {k: np.concatenate(v) if v else np.zeros(0) for k, v in rows.items()}
        with open(out_dir / f"{name}.npz", "wb") as fh:
            np.savez(
                fh,
                sequence=name,
                frame=cat["frame"],
                boxes3d=cat["boxes3d"].reshape(-1, 7),
                boxes2d=cat["boxes2d"].reshape(-1, 4),
                scores=np.ones(len(cat["frame"])),
                has3d=np.ones(len(cat["frame"]), bool),
            )
    return out_dir


def unit_vector(rng: np.random.Generator, dim: int) -> np.ndarray:
    v = rng.normal(size=dim)
    return v / np.linalg.norm(v)


class NoFusedFeature(SystemExit):
    """A detection file with 3D rows but no fused feature: the oracle has nothing to replace."""


def oracle_appearance_detections(
    data: Path, sequences: list[str], dets_dir: Path, out_dir: Path, seed: int
) -> Path:
    """Copies of the saved detection NPZs (``jrmot-track npz`` format) whose fused feature
    (``features``) is an oracle's: a 3D row matched to a person's 3D label within
    ``ORACLE_APP_MATCH_M`` (``tracking.visualize.match_tracks_to_gt``, the id timeline's gated
    Hungarian on ground-centre distance, per frame) carries that person's random unit vector, drawn
    from SeedSequence([seed, sequence index, track id]); any other 3D row a fresh one (from
    SeedSequence([seed, sequence index])). Two rows of one person are then at squared distance
    0, of two people at about 2. Everything else in the file is kept. Refuses
    (``NoFusedFeature``, a SystemExit naming the file) a file whose 3D rows carry no
    ``features``: there is no feature width to copy."""
    from tracking.io.jrdb import JRDBDataset
    from tracking.visualize import match_tracks_to_gt

    ds = JRDBDataset(data)
    out_dir.mkdir(parents=True, exist_ok=True)
    for k, name in enumerate(sequences):
        src = dets_dir / f"{name}.npz"
        with np.load(src) as z:
            arrays = {key: z[key] for key in z.files}
        frame, has3d = arrays["frame"], arrays["has3d"].astype(bool)
        if not has3d.any():  # nobody detected (its arrays may be flat): nothing to replace
            shutil.copyfile(src, out_dir / f"{name}.npz")
            continue
        feat = arrays.get("features")
        if feat is None or feat.ndim != 2 or feat.shape[1] == 0:
            raise NoFusedFeature(f"{src}: no 'features' (R, F) key with F > 0, nothing to replace")
        feat = feat.astype(np.float64)
        boxes = arrays["boxes3d"].reshape(-1, 7)
        rng = np.random.default_rng(np.random.SeedSequence([seed, k]))
        person: dict[int, np.ndarray] = {}
        labels = ds.sequence(name).labels_3d()
        for f in np.unique(frame[has3d]):
            rows = np.flatnonzero((frame == f) & has3d)
            lab = labels.get(int(f))
            lab_boxes = np.zeros((0, 7)) if lab is None else np.asarray(lab.boxes).reshape(-1, 7)
            lab_ids = np.zeros(0, np.int64) if lab is None else np.asarray(lab.track_id)
            by_person = match_tracks_to_gt(
                lab_ids, lab_boxes[:, :2], np.arange(len(rows)), boxes[rows, :2], ORACLE_APP_MATCH_M
            )
            person_of = {i: t for t, i in by_person.items()}  # row index in `rows` -> track id
            for i, row in enumerate(rows):
                if i in person_of:
                    t = person_of[i]
                    if t not in person:
                        person[t] = unit_vector(
                            np.random.default_rng(np.random.SeedSequence([seed, k, t])),
                            feat.shape[1],
                        )
                    feat[row] = person[t]
                else:
                    feat[row] = unit_vector(rng, feat.shape[1])
        arrays["features"] = feat.astype(np.float32)
        with open(out_dir / f"{name}.npz", "wb") as fh:
            np.savez(fh, **arrays)
    return out_dir


def track_oracle_appearance(
    d, data: Path, sequences: list[str], seed: int, tracks_root: Path | None = None
) -> Path | None:
    """``ORACLE_APP`` from the full pipeline's saved detections with oracle features; its
    folder, or None without those detections."""
    from jrmot_train.demo import _track_variant_from_detections

    dets = d.out / "tracks" / "jrmot" / "detections"
    if not dets.is_dir():
        return None
    try:
        oracle = oracle_appearance_detections(
            data, sequences, dets, d.out / "tracks" / f"{ORACLE_APP}_detections", seed
        )
    except NoFusedFeature as err:
        print(f"{ORACLE_APP}: skipped, {err}", file=sys.stderr)
        return None
    _track_variant_from_detections(d, ORACLE_APP, {}, oracle, tracks_root)
    return (tracks_root or d.out / "tracks") / ORACLE_APP


def track_gt3d(d, data: Path, sequences: list[str], seed: int) -> None:
    """The noisy ground-truth boxes through the benchmark's preset and through ``jrdb``."""
    import dataclasses

    from jrmot_train.demo import _track_variant_from_detections

    dets = gt3d_detections(data, sequences, d.out / "tracks" / f"{GT3D}_detections", seed)
    _track_variant_from_detections(d, GT3D, GT3D_SPEC, dets)
    other = dataclasses.replace(d, cfg={**d.cfg, "track": {**d.cfg["track"], "preset": "jrdb"}})
    _track_variant_from_detections(other, GT3D_JRDB, GT3D_SPEC, dets)


def track_oracle_baseline(d, tracks_root: Path | None = None) -> Path | None:
    """``ORACLE_AB3D`` from oracle_2d's saved detections; its folder, or None without them."""
    from jrmot_train.demo import _track_variant_from_detections

    dets = d.out / "tracks" / "oracle_2d" / "detections"
    if not dets.is_dir():
        return None
    _track_variant_from_detections(d, ORACLE_AB3D, ORACLE_AB3D_SPEC, dets, tracks_root)
    return (tracks_root or d.out / "tracks") / ORACLE_AB3D


def association_oracles(
    data: Path, sequences: list[str], dets_dir: Path, preset: str, tracks_root: Path
) -> dict[str, Path]:
    """``ORACLE_ASSOC`` and ``ORACLE_ASSOC_FILLED`` tracks (``jrdb/<seq>.txt`` under
    ``tracks_root/<variant>``) from the saved detections in ``dets_dir``: per frame the 3D rows
    ``preset``'s tracker takes in (``Tracker.measurements``: calibrated scores, its score floor,
    its ground and centroid rules, thin boxes out) given their person's id by
    ``tracking.evaluation.oracle_association``. {variant: folder}."""
    from tracking.config import load_preset
    from tracking.evaluation.jrdb import read_jrdb_gt
    from tracking.evaluation.oracle_association import fill_gaps, perfect_association
    from tracking.io.jrdb.calibration import read_jrdb_calibration
    from tracking.io.jrdb.results import format_jrdb_tracking_file
    from tracking.pipeline.run import atomic_write_text
    from tracking.pipeline.tracker_setup import jrdb_tracker
    from tracking.runners.npz import read_detections_npz

    cfg = load_preset(preset)
    camera = read_jrdb_calibration(data / "calibration").stitched_camera()
    folders = {v: tracks_root / v for v in ORACLE_ASSOCS}
    for name in sequences:
        _, frames = read_detections_npz(dets_dir / f"{name}.npz")
        tracker = jrdb_tracker(cfg, camera)
        seen = [(fr.frame, tracker.measurements(fr)[0].boxes) for fr in frames]
        # a sequence where the detector found nobody may hold no frame at all
        det_frames = np.concatenate(
            [np.full(len(b), f, np.int64) for f, b in seen] or [np.zeros(0, np.int64)]
        )
        det_boxes = np.concatenate([b.reshape(-1, 7) for _, b in seen] or [np.zeros((0, 7))])
        plain = perfect_association(read_jrdb_gt(data, name), det_frames, det_boxes)
        filled = fill_gaps(plain, ORACLE_ASSOC_GAP)
        for v, rows in zip(ORACLE_ASSOCS, (plain, filled), strict=True):
            path = folders[v] / "jrdb" / f"{name}.txt"
            path.parent.mkdir(parents=True, exist_ok=True)
            atomic_write_text(path, format_jrdb_tracking_file(rows))
    return folders


def track_association_oracles(
    d, data: Path, sequences: list[str], tracks_root: Path | None = None
) -> dict[str, Path]:
    """``association_oracles`` of the full pipeline's saved detections; {} without them."""
    dets = d.out / "tracks" / "jrmot" / "detections"
    if not dets.is_dir():
        return {}
    root = tracks_root or d.out / "tracks"
    return association_oracles(data, sequences, dets, d.cfg["track"]["preset"], root)


# ------------------------------------------------------------------------ scoring


def per_sequence_metrics(data: Path, tracks_dir: Path, sequences: list[str]) -> dict[str, dict]:
    from tracking.pipeline.evaluate import evaluate_run

    out = {}
    for s in sequences:
        m = evaluate_run(data, tracks_dir, sequences=[s])
        out[s] = {c: float(m[c]) for c in METRICS}
    return out


def bootstrap_summary(values: np.ndarray, n_boot: int, seed: int) -> dict:
    """values (S seeds, Q sequences): mean over all, and the 2.5/97.5 percentiles of that mean
    when the Q sequences are resampled with replacement (seeds kept whole)."""
    values = np.asarray(values, np.float64)
    rng = np.random.default_rng(seed)
    q = values.shape[1]
    idx = rng.integers(0, q, size=(n_boot, q))
    boots = values[:, idx].mean(axis=(0, 2))  # (n_boot,)
    lo, hi = np.percentile(boots, [2.5, 97.5])
    per_seed = values.mean(axis=1)
    return {
        "mean": float(values.mean()),
        "ci95": [float(lo), float(hi)],
        "seed_std": float(per_seed.std(ddof=1)) if len(per_seed) > 1 else 0.0,
        "per_seed_mean": [float(v) for v in per_seed],
    }


def summarise(per_seed: dict[int, dict], n_boot: int, seed: int) -> dict:
    """{variant: {metric: bootstrap_summary}} over the seeds x sequences each variant has."""
    variants = list(dict.fromkeys(v for s in per_seed.values() for v in s))
    table = {}
    for v in variants:
        seeds = [s for s in per_seed if v in per_seed[s]]
        seqs = sorted(per_seed[seeds[0]][v])
        table[v] = {
            c: bootstrap_summary(
                np.array([[per_seed[s][v][q][c] for q in seqs] for s in seeds]), n_boot, seed
            )
            for c in METRICS
        }
        table[v]["n"] = {"seeds": len(seeds), "sequences": len(seqs)}
    return table


# the acceptance: the full pipeline against AB3DMOT-style association, per metric
ACCEPT_BASELINE = "ab3dmot_style"
ACCEPT_MARGIN = {"HOTA": 10.0, "MOTA": 10.0}
ACCEPT_MIN_HOTA = 50.0


def values_of(
    per_seed: dict[int, dict], variant: str, metric: str, seeds: list[int], seqs: list[str]
) -> np.ndarray:
    """(len(seeds), len(seqs)) array of one variant's per-sequence ``metric``."""
    return np.array([[per_seed[s][variant][q][metric] for q in seqs] for s in seeds])


def paired_difference(a: np.ndarray, b: np.ndarray, n_boot: int, seed: int) -> dict:
    """a, b (S seeds, Q sequences) of two variants: mean of a - b and the 2.5/97.5 percentiles
    of that mean when the Q sequences are resampled (the same resample for both: paired)."""
    return bootstrap_summary(np.asarray(a, np.float64) - np.asarray(b, np.float64), n_boot, seed)


def acceptance(per_seed: dict[int, dict], table: dict, n_boot: int, seed: int) -> dict:
    """The issue's criteria, computed from the run: margins over ``ACCEPT_BASELINE`` with the
    intervals of both variants and of their paired difference, and the full pipeline's HOTA."""
    base, full = ACCEPT_BASELINE, "jrmot"
    if base not in table or full not in table:
        return {}
    seeds = [s for s in per_seed if base in per_seed[s] and full in per_seed[s]]
    seqs = sorted(per_seed[seeds[0]][full])
    out: dict = {"baseline": base}
    for c, margin in ACCEPT_MARGIN.items():
        diff = paired_difference(
            values_of(per_seed, full, c, seeds, seqs),
            values_of(per_seed, base, c, seeds, seqs),
            n_boot,
            seed,
        )
        lo_full, hi_base = table[full][c]["ci95"][0], table[base][c]["ci95"][1]
        out[c] = {
            "difference": diff,
            "margin_required": margin,
            "intervals_disjoint": bool(lo_full > hi_base),
            "met": bool(diff["mean"] >= margin and lo_full > hi_base),
        }
    out["HOTA_at_least"] = {
        "required": ACCEPT_MIN_HOTA,
        "mean": table[full]["HOTA"]["mean"],
        "met": bool(table[full]["HOTA"]["mean"] >= ACCEPT_MIN_HOTA),
    }
    return out


CONTRAST_METRICS = ("HOTA", "MOTA", "IDSW")


def contrasts(
    per_seed: dict[int, dict],
    n_boot: int,
    seed: int,
    full: str = "jrmot",
    against: tuple[str, ...] = (*VARIANTS, ORACLE_APP),
) -> dict:
    """What each part adds: ``full`` minus every variant of ``against`` (default: the other
    learned ones), paired per seed and sequence (``paired_difference``), for
    ``CONTRAST_METRICS``; variants missing from a seed that has ``full`` are left out."""
    seeds = [s for s in per_seed if full in per_seed[s]]
    if not seeds:
        return {}
    seqs = sorted(per_seed[seeds[0]][full])
    out: dict = {}
    for v in against:
        if v == full or not all(v in per_seed[s] for s in seeds):
            continue
        out[v] = {
            c: paired_difference(
                values_of(per_seed, full, c, seeds, seqs),
                values_of(per_seed, v, c, seeds, seqs),
                n_boot,
                seed,
            )
            for c in CONTRAST_METRICS
        }
    return out


def summary_and_acceptance(per_seed: dict[int, dict], n_boot: int, seed: int) -> tuple:
    """(summarise table, acceptance) of per-sequence values: what run, retrack and report print.
    The acceptance carries ``contrasts`` (what each part adds, with its interval)."""
    table = summarise(per_seed, n_boot, seed)
    accept = acceptance(per_seed, table, n_boot, seed)
    if accept:
        accept["contrasts"] = contrasts(per_seed, n_boot, seed)
        at_oracle = contrasts(per_seed, n_boot, seed, "oracle_2d", (ORACLE_AB3D,))
        if at_oracle:
            accept["contrasts_at_oracle_2d"] = at_oracle
        # the lead over the baseline that perfect appearance features would give
        at_oracle_app = contrasts(per_seed, n_boot, seed, ORACLE_APP, (ACCEPT_BASELINE,))
        if at_oracle_app:
            accept["contrasts_at_oracle_appearance"] = at_oracle_app
        # what perfect association of the same boxes would lead by (and how far the full
        # pipeline is from it)
        for oracle in ORACLE_ASSOCS:
            at = contrasts(per_seed, n_boot, seed, oracle, (ACCEPT_BASELINE, "jrmot"))
            if at:
                accept[f"contrasts_at_{oracle}"] = at
    return table, accept


def format_contrasts(diffs: dict, full: str = "jrmot") -> str:
    """``contrasts`` as a markdown table: mean [95% interval] of the paired difference."""
    lines = [f"| {full} minus | " + " | ".join(CONTRAST_METRICS) + " |"]
    lines.append("|---" * (len(CONTRAST_METRICS) + 1) + "|")
    for v, d in diffs.items():
        cells = [
            f"{d[c]['mean']:+.2f} [{d[c]['ci95'][0]:+.2f}, {d[c]['ci95'][1]:+.2f}]"
            for c in CONTRAST_METRICS
        ]
        lines.append(f"| {v} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def print_summary(table: dict, accept: dict) -> None:
    print(format_table(table))
    if accept.get("contrasts"):
        print()
        print(format_contrasts(accept["contrasts"]))
    if accept.get("contrasts_at_oracle_2d"):
        print()
        print(format_contrasts(accept["contrasts_at_oracle_2d"], "oracle_2d"))
    for oracle in (ORACLE_APP, *ORACLE_ASSOCS):
        if accept.get(f"contrasts_at_{oracle}"):
            print()
            print(format_contrasts(accept[f"contrasts_at_{oracle}"], oracle))
    if accept:
        rest = {k: v for k, v in accept.items() if not k.startswith("contrasts")}
        print("acceptance: " + json.dumps(rest))


def read_bench_json(run: Path, partial: bool = False) -> dict:
    """A finished run's ``bench.json`` (``partial``: the ``bench.partial.json`` of the seeds
    scored so far); ``SystemExit`` naming the file when it is missing or not JSON."""
    path = Path(run) / (PARTIAL_JSON if partial else "bench.json")
    try:
        return json.loads(path.read_text())
    except FileNotFoundError:
        hint = (
            "no seed has been scored yet" if partial else "finish the run first (run ... --resume)"
        )
        if not partial and (Path(run) / PARTIAL_JSON).exists():
            hint += f", or read the seeds scored so far with --partial ({PARTIAL_JSON})"
        raise SystemExit(f"{path}: not found; {hint}") from None
    except json.JSONDecodeError as err:
        raise SystemExit(f"{path}: not JSON ({err})") from None


def log_tensorboard(tb_dir: Path, per_seed: dict[int, dict], table: dict) -> None:
    """bench/<variant>/<metric>: per sequence (step = training seed) and the summary mean."""
    from torch.utils.tensorboard import SummaryWriter

    with SummaryWriter(str(tb_dir)) as w:
        for s, variants in per_seed.items():
            for v, seqs in variants.items():
                for q, m in seqs.items():
                    for c in METRICS:
                        w.add_scalar(f"bench_seq/{v}/{q}/{c}", m[c], s)
        for v, m in table.items():
            for c in METRICS:
                w.add_scalar(f"bench/{v}/{c}_mean", m[c]["mean"], 0)
                w.add_scalar(f"bench/{v}/{c}_ci_lo", m[c]["ci95"][0], 0)
                w.add_scalar(f"bench/{v}/{c}_ci_hi", m[c]["ci95"][1], 0)


def format_table(table: dict) -> str:
    head = "| variant | " + " | ".join(METRICS) + " |"
    lines = [head, "|---" * (len(METRICS) + 1) + "|"]
    for v, m in table.items():
        cells = [
            f"{m[c]['mean']:.2f} [{m[c]['ci95'][0]:.2f}, {m[c]['ci95'][1]:.2f}]" for c in METRICS
        ]
        lines.append(f"| {v} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


# ------------------------------------------------------------------------ pictures


def draw_pictures(run: Path, data: Path, frame_variants: list[str], mp4: bool) -> list[str]:
    """Seed 0's pictures per variant: trajectory plot and id timeline per test sequence, and
    per-frame BEV + panorama (ground truth and raw detections overlaid) of the first sequence
    for ``frame_variants``."""
    from tracking.io.jrdb.splits import read_split
    from tracking.pipeline.run import SequenceTracks
    from tracking.sources.jrdb_folder import JrdbFolderSource
    from tracking.visualize import review_sequence

    seed_dirs = sorted(p for p in run.glob("seed_*") if (p / "tracks").is_dir())
    if not seed_dirs:
        return []
    tracks_root = seed_dirs[0] / "tracks"
    test = read_split(data, "test")
    written = []
    for variant_dir in sorted(p for p in tracks_root.iterdir() if (p / "tracks").is_dir()):
        v = variant_dir.name
        for k, name in enumerate(test):
            tpath = variant_dir / "tracks" / f"{name}.npz"
            if not tpath.exists():
                continue
            dets = _raw_detections(tracks_root, v, name)
            paths = review_sequence(
                JrdbFolderSource(data, name),
                SequenceTracks.load_npz(tpath),
                run / "pictures" / v / name,
                detections=dets,
                frames=k == 0 and v in frame_variants,
                mp4=mp4,
                title=f"{v} {name}",
            )
            written += [str(p) for p in paths]
    return written


def _raw_detections(tracks_root: Path, variant: str, name: str) -> dict | None:
    """frame (R,), boxes3d (R, 7) base frame (NaN rows: 2D-only), boxes2d (R, 4) panorama xyxy
    of the detections ``variant`` tracked, where they were saved (else None)."""
    from jrmot_train.demo import _replayable

    if variant in (GT3D, GT3D_JRDB):
        folder = tracks_root / f"{GT3D}_detections"
    elif variant in VARIANTS and not _replayable(VARIANTS[variant]):
        folder = tracks_root / variant / "detections"  # its own detection block's output
    elif variant == ORACLE_AB3D:
        folder = tracks_root / "oracle_2d" / "detections"
    else:
        folder = tracks_root / "jrmot" / "detections"  # tracker-only: the full pipeline's
    p = folder / f"{name}.npz"
    if not p.exists():
        return None
    with np.load(p) as z:
        b3 = z["boxes3d"].reshape(-1, 7)
        has3d = z["has3d"].astype(bool) if "has3d" in z.files else np.ones(len(b3), bool)
        b2 = z["boxes2d"].reshape(-1, 4) if "boxes2d" in z.files else np.full((len(b3), 4), np.nan)
        return {
            "frame": z["frame"].astype(np.int64),
            "boxes3d": np.where(has3d[:, None], b3, np.nan),
            "boxes2d": b2,
        }


# ------------------------------------------------------------------------ commands


def cmd_generate(args) -> int:
    from datamodules.sample.bench import generate_bench_set

    summary = generate_bench_set(args.out, args.preset, args.seed, overwrite=args.overwrite)
    print(json.dumps(summary, indent=1))
    return 0


# written after every training seed (the seeds scored so far), removed when bench.json is:
# an interrupted run still has a table with intervals (`report --run OUT --partial`)
PARTIAL_JSON = "bench.partial.json"


def run_result(
    args,
    data: Path,
    test: list[str],
    seeds: list[int],
    env: dict,
    per_seed: dict[int, dict],
    table_accept: tuple | None = None,
) -> dict:
    """The body of ``bench.json`` for the training ``seeds`` scored in ``per_seed``; summary and
    acceptance are computed from them unless given as ``table_accept``."""
    table, accept = table_accept or summary_and_acceptance(per_seed, args.bootstrap, args.seed)
    return {
        "command": " ".join(sys.argv),
        "budget": args.budget,
        "time_caps": args.time_caps,
        "train_overrides": {
            m: c["overrides"]
            for m, c in demo_config(
                args.budget, seeds[0], args.time_caps, panorama_rows(data), args.preset
            )["train"].items()
        },
        "data": str(data),
        "generator": json.loads((data / "generator.json").read_text()).get("extra", {}),
        "test_sequences": test,
        "training_seeds": seeds,
        "bootstrap": {"resamples": args.bootstrap, "seed": args.seed, "over": "sequences"},
        "reproducibility": env,
        "preset": args.preset or "jrdb_sample (conf/demo/default.yaml track.preset)",
        "variants": {
            **VARIANTS,
            GT3D: {**GT3D_SPEC, "noise": GT3D_NOISE},
            GT3D_JRDB: {**GT3D_SPEC, "noise": GT3D_NOISE, "preset": "jrdb"},
            ORACLE_AB3D: {**ORACLE_AB3D_SPEC, "detections": "oracle_2d"},
            ORACLE_APP: {"features": "oracle (labels)", "match_m": ORACLE_APP_MATCH_M},
            ORACLE_ASSOC: {"association": "oracle (labels)", "detections": "jrmot"},
            ORACLE_ASSOC_FILLED: {
                "association": "oracle (labels)",
                "detections": "jrmot",
                "gaps_filled_frames": ORACLE_ASSOC_GAP,
            },
        },
        "summary": table,
        "acceptance": accept,
        "per_seed": per_seed,
    }


def write_partial(out: Path, body: dict) -> Path:
    """``OUT/bench.partial.json``: ``body`` marked partial (the seeds scored so far)."""
    path = out / PARTIAL_JSON
    path.write_text(json.dumps({**body, "partial": True}, indent=1))
    return path


def cmd_run(args) -> int:
    from rich.console import Console

    from tracking.io.jrdb.splits import read_split

    console = Console(stderr=True)
    t_start = time.perf_counter()
    env = fix_threads_and_seeds(args.threads, args.seed)
    out: Path = args.out.resolve()
    out.mkdir(parents=True, exist_ok=True)
    data = args.data
    if data is None:
        if args.budget != "tiny":
            raise SystemExit("give --data (python scripts/bench_pipeline.py generate --out DIR)")
        from datamodules.sample.bench import generate_bench_set

        data = out / "data_tiny"
        if not (data / "splits.json").exists():
            generate_bench_set(data, "tiny", args.data_seed, overwrite=True)
    data = data.resolve()
    if not (data / "splits.json").exists():
        raise SystemExit(f"{data}/splits.json: not found (generate the benchmark set first)")
    test = read_split(data, "test")
    seeds = list(range(args.seeds)) if args.seed_list is None else args.seed_list
    per_seed: dict[int, dict] = {}
    status: dict[int, dict] = {}
    seconds: dict[int, dict] = {}
    # --train-only: the bundles for tuning on val (scripts/tune_jrdb.py), no tracking
    stages = tuple(st for st in TRAIN_STAGES if st != "track") if args.train_only else TRAIN_STAGES
    for s in seeds:
        console.print(f"[bold]training seed {s}[/bold]")
        d = seed_run(
            out / f"seed_{s}",
            data,
            args.budget,
            s,
            args.resume,
            console,
            args.time_caps,
            args.preset,
            stages,
        )
        if args.train_only:
            print(json.dumps({"seed": s, "bundle": str(d.bundle), "status": d.status}))
            continue
        status[s], seconds[s] = dict(d.status), {k: round(v, 1) for k, v in d.seconds.items()}
        if d.status.get("track", "").startswith("ok") or any(
            (d.out / "tracks" / v / "jrdb").is_dir() for v in VARIANTS
        ):
            t0 = time.perf_counter()
            track_gt3d(d, data, test, args.seed)
            seconds[s][GT3D] = round(time.perf_counter() - t0, 1)
            t0 = time.perf_counter()
            if track_oracle_baseline(d) is not None:
                seconds[s][ORACLE_AB3D] = round(time.perf_counter() - t0, 1)
            t0 = time.perf_counter()
            if track_oracle_appearance(d, data, test, args.seed) is not None:
                seconds[s][ORACLE_APP] = round(time.perf_counter() - t0, 1)
            t0 = time.perf_counter()
            if track_association_oracles(d, data, test):
                seconds[s][ORACLE_ASSOC] = round(time.perf_counter() - t0, 1)
        per_seed[s] = {
            v: per_sequence_metrics(data, d.out / "tracks" / v, test)
            for v in [*VARIANTS, GT3D, GT3D_JRDB, ORACLE_AB3D, ORACLE_APP, *ORACLE_ASSOCS]
            if (d.out / "tracks" / v / "jrdb").is_dir()
        }
        write_partial(out, run_result(args, data, test, list(per_seed), env, per_seed))
    if args.train_only:
        return 0
    table, accept = summary_and_acceptance(per_seed, args.bootstrap, args.seed)
    log_tensorboard(out / "tb", per_seed, table)
    pictures = [] if args.no_pictures else draw_pictures(out, data, args.frame_pictures, args.mp4)
    result = {
        **run_result(args, data, test, seeds, env, per_seed, (table, accept)),
        "stage_status": status,
        "stage_seconds": seconds,
        "pictures": len(pictures),
        "seconds_total": round(time.perf_counter() - t_start, 1),
    }
    out_json = args.out_json or out / "bench.json"
    out_json.write_text(json.dumps(result, indent=1))
    (out / PARTIAL_JSON).unlink(missing_ok=True)
    print_summary(table, accept)
    print(f"wrote {out_json}; TensorBoard: tensorboard --logdir {out / 'tb'}")
    failed = {
        s: {k: v for k, v in st.items() if k in TRAIN_STAGES and not v.startswith("ok")}
        for s, st in status.items()
    }
    failed = {s: f for s, f in failed.items() if f}
    if failed:
        print(f"stages not ok: {json.dumps(failed)}", file=sys.stderr)
    return 0 if not failed and table else 1


def require_appearance_fits(preset: str, bundles: list[Path]) -> None:
    """Exit before any tracking when ``preset`` takes the appearance cost from the bundle
    (``association.appearance_calibration: bundle``) and a bundle lacks the fit of a feature
    the variants use (fused, re-id alone, F-PointNet alone), naming the bundle and metric."""
    from models.fusion.calibration import APPEARANCE_SUFFIX, bundle_appearance_fit
    from tracking.config import ConfigError, load_preset

    if load_preset(preset).association.appearance_calibration != "bundle":
        return
    for bundle in bundles:
        for appearance in APPEARANCE_SUFFIX:
            try:
                bundle_appearance_fit(bundle, appearance)
            except ConfigError as err:
                raise SystemExit(f"--preset {preset}: {err}") from err


def cmd_retrack(args) -> int:
    """Re-track a finished run's tracker-only variants from its saved detections with the code
    and ``--preset`` of now (no training, no detection block), score them, and write
    ``OUT/bench_<tag>.json``. Outputs go to ``OUT/seed_<s>/retrack_<tag>/<variant>``; the run's
    own tracks are kept. Variants that ran their own detection block (``oracle_2d``) are
    re-tracked from their saved detections where the run kept them, else scored as they were."""
    from jrmot_train.demo import Demo, _replayable, _track_variant_from_detections

    run: Path = args.run.resolve()
    body = read_bench_json(run, args.partial)
    data, test = Path(body["data"]), body["test_sequences"]
    tag = args.tag or args.preset
    require_appearance_fits(
        args.preset, [run / f"seed_{s}" / "bundle" for s in body["training_seeds"]]
    )
    per_seed: dict[int, dict] = {}
    kept_as_run: dict[int, list[str]] = {}
    for s in body["training_seeds"]:
        seed_dir = run / f"seed_{s}"
        cfg = demo_config(body["budget"], s, body["time_caps"], panorama_rows(data), args.preset)
        d = Demo(seed_dir, cfg, resume=True)
        root = seed_dir / f"retrack_{tag}"
        if root.exists():
            shutil.rmtree(root)
        root.mkdir(parents=True)
        base_dets = seed_dir / "tracks" / "jrmot" / "detections"
        folders: dict[str, Path] = {}
        for name, spec in VARIANTS.items():
            dets = base_dets if _replayable(spec) else seed_dir / "tracks" / name / "detections"
            if dets.is_dir():
                # a variant's own detection block already ran: only its tracker part replays
                replay = spec if _replayable(spec) else {"tracker": spec.get("tracker") or {}}
                _track_variant_from_detections(d, name, replay, dets, root)
                folders[name] = root / name
            elif (seed_dir / "tracks" / name / "jrdb").is_dir():
                folders[name] = seed_dir / "tracks" / name
                kept_as_run.setdefault(s, []).append(name)
        gt_dets = seed_dir / "tracks" / f"{GT3D}_detections"
        if gt_dets.is_dir():
            _track_variant_from_detections(d, GT3D, GT3D_SPEC, gt_dets, root)
            folders[GT3D] = root / GT3D
            folders[GT3D_JRDB] = seed_dir / "tracks" / GT3D_JRDB
        oracle_baseline = track_oracle_baseline(d, root)
        if oracle_baseline is not None:
            folders[ORACLE_AB3D] = oracle_baseline
        oracle_app = track_oracle_appearance(d, data, test, args.seed, root)
        if oracle_app is not None:
            folders[ORACLE_APP] = oracle_app
        folders.update(track_association_oracles(d, data, test, root))
        per_seed[s] = {v: per_sequence_metrics(data, f, test) for v, f in folders.items()}
    table, accept = summary_and_acceptance(per_seed, args.bootstrap, args.seed)
    result = {
        **{k: body[k] for k in ("data", "test_sequences", "training_seeds", "budget")},
        "command": " ".join(sys.argv),
        "retracked_from": str(run / (PARTIAL_JSON if args.partial else "bench.json")),
        "partial": bool(body.get("partial", False)),
        "preset": args.preset,
        "scored_as_the_run_tracked_them": kept_as_run,
        "bootstrap": {"resamples": args.bootstrap, "seed": args.seed, "over": "sequences"},
        "summary": table,
        "acceptance": accept,
        "per_seed": per_seed,
    }
    out_json = run / f"bench_{tag}.json"
    out_json.write_text(json.dumps(result, indent=1))
    log_tensorboard(run / "tb" / f"retrack_{tag}", per_seed, table)
    print_summary(table, accept)
    print(f"wrote {out_json}")
    return 0


def cmd_report(args) -> int:
    """Table and acceptance again from a finished run's ``bench.json`` (its per-sequence values;
    ``--partial``: the seeds scored so far): the markdown table on stdout, ``summary`` and
    ``acceptance`` rewritten in the file."""
    path = args.run / (PARTIAL_JSON if args.partial else "bench.json")
    body = read_bench_json(args.run, args.partial)
    per_seed = {int(s): v for s, v in body["per_seed"].items()}
    n_boot, seed = body["bootstrap"]["resamples"], body["bootstrap"]["seed"]
    body["summary"], body["acceptance"] = summary_and_acceptance(per_seed, n_boot, seed)
    path.write_text(json.dumps(body, indent=1))
    print_summary(body["summary"], body["acceptance"])
    return 0


def cmd_pictures(args) -> int:
    data = args.data or Path(json.loads((args.run / "bench.json").read_text())["data"])
    paths = draw_pictures(args.run, data, args.frame_pictures, args.mp4)
    print(json.dumps({"pictures": len(paths), "under": str(args.run / "pictures")}))
    return 0


def build_parser() -> argparse.ArgumentParser:
    from datamodules.sample.bench import DEFAULT_SEED, PRESETS

    p = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    sub = p.add_subparsers(dest="cmd", required=True)
    g = sub.add_parser("generate", help="write the benchmark split (fixed by seed)")
    g.add_argument("--out", type=Path, required=True)
    g.add_argument("--preset", default="bench", choices=sorted(PRESETS))
    g.add_argument("--seed", type=int, default=DEFAULT_SEED)
    g.add_argument("--overwrite", action="store_true")
    r = sub.add_parser("run", help="train, track and score (N training seeds)")
    r.add_argument("--data", type=Path, default=None, help="benchmark set (tiny: generated)")
    r.add_argument("--out", type=Path, required=True, help="run folder")
    r.add_argument("--out-json", type=Path, default=None, help="default OUT/bench.json")
    r.add_argument("--budget", choices=BUDGETS, default="bench")
    r.add_argument("--seeds", type=int, default=3, help="training seeds 0..N-1")
    r.add_argument("--seed-list", type=int, nargs="+", default=None, help="explicit seeds")
    r.add_argument("--seed", type=int, default=0, help="bootstrap / noise / torch seed")
    r.add_argument("--data-seed", type=int, default=DEFAULT_SEED, help="tiny set's seed")
    r.add_argument("--bootstrap", type=int, default=2000, help="bootstrap resamples")
    r.add_argument("--threads", type=int, default=2)
    r.add_argument(
        "--preset", default=None, help="tracker preset of every variant (default: the demo's)"
    )
    r.add_argument("--resume", action="store_true", help="keep stages whose outputs exist")
    r.add_argument(
        "--time-caps",
        action="store_true",
        help="keep the demo's wall-clock training caps (machine-dependent; to reproduce the demo)",
    )
    r.add_argument(
        "--train-only",
        action="store_true",
        help="train and export the bundles only (then tune on val; --resume tracks them later)",
    )
    r.add_argument("--no-pictures", action="store_true")
    r.add_argument(
        "--frame-pictures",
        type=lambda s: [v for v in s.split(",") if v],
        default=["jrmot", "ab3dmot_style"],
        help="variants that get per-frame BEV/panorama pictures (first test sequence)",
    )
    r.add_argument("--mp4", action="store_true", help="videos of the per-frame pictures")
    rt = sub.add_parser(
        "retrack", help="re-track a finished run's saved detections with another preset/code"
    )
    rt.add_argument("--run", type=Path, required=True)
    rt.add_argument("--preset", required=True, help="tracker preset name or YAML path")
    rt.add_argument("--tag", default=None, help="name of the output (default: the preset)")
    rt.add_argument("--bootstrap", type=int, default=2000)
    rt.add_argument("--seed", type=int, default=0)
    rt.add_argument("--partial", action="store_true", help=f"the seeds in OUT/{PARTIAL_JSON}")
    t = sub.add_parser("report", help="table and acceptance again from OUT/bench.json")
    t.add_argument("--run", type=Path, required=True)
    t.add_argument("--partial", action="store_true", help=f"the seeds in OUT/{PARTIAL_JSON}")
    q = sub.add_parser("pictures", help="redraw the pictures of a finished run")
    q.add_argument("--run", type=Path, required=True)
    q.add_argument("--data", type=Path, default=None)
    q.add_argument(
        "--frame-pictures", type=lambda s: s.split(","), default=["jrmot", "ab3dmot_style"]
    )
    q.add_argument("--mp4", action="store_true")
    return p


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    commands = {"generate": cmd_generate, "run": cmd_run, "report": cmd_report}
    commands["retrack"] = cmd_retrack
    return {**commands, "pictures": cmd_pictures}[args.cmd](args)


if __name__ == "__main__":
    raise SystemExit(main())

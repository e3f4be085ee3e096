"""Write a generated sample set in JRDB's layout, through the JRDB writers of ``tracking.io.jrdb``.

Two layouts: ``generate_sample_set`` writes one root with ``splits.json`` (below);
``generate_jrdb_download`` writes a small twin of the JRDB 2019 download (its two roots, official
sequence names, per-camera images, no labels in the test root, no ``splits.json``).

Layout (as real JRDB, plus ``splits.json`` and ``generator.json`` at the root)::

    calibration/{defaults,lidars,cameras}.yaml
    images/image_stitched/<seq>/<frame:06d>.jpg
    pointclouds/{upper,lower}_velodyne/<seq>/<frame:06d>.pcd   (x y z intensity ring, LZF)
    labels/labels_3d/<seq>.json   labels/labels_2d_stitched/<seq>.json
    timestamps/<seq>/frames_img.json
"""

from __future__ import annotations

import dataclasses
import json
import logging
import shutil
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from datamodules.sample.config import JRDB_STITCHED_WIDTH, SampleSetConfig
from datamodules.sample.labels import label_id
from datamodules.sample.lidar import Scan
from datamodules.sample.rig import JRDB_LIDARS, stitched_camera
from datamodules.sample.sequence import (
    FrameData,
    render_frames,
    sequence_rng,
    simulate_sequence,
)
from tracking.io.jrdb import (
    JRDBBoxes2D,
    JRDBBoxes3D,
    JRDBCalibration,
    JRDBCameraIntrinsics,
    JRDBDataset,
    write_image_timestamps,
    write_jrdb_calibration,
    write_labels_2d,
    write_labels_3d,
    write_pcd,
    write_pointcloud_timestamps,
)
from tracking.io.jrdb.sequences import (
    JRDB_TEST_SEQUENCES,
    JRDB_TRAIN_SEQUENCES,
    TEST_ROOT_NAME,
    TRAIN_ROOT_NAME,
)

log = logging.getLogger(__name__)

SINGLE_CAMERAS = tuple(f"sensor_{k}" for k in range(10))  # JRDB's ten cameras in cameras.yaml
SINGLE_CAMERA_WIDTH = 752  # JRDB single-camera width at full resolution
FIRST_TIMESTAMP = 1_549_584_000.0  # seconds; sequence i starts i hours later


class SampleSetError(ValueError):
    """The output folder or the request cannot be used (names the path and what is wrong)."""


def sequence_names(cfg: SampleSetConfig) -> list[str]:
    return [f"{cfg.name_prefix}-{i:03d}_0" for i in range(cfg.sequences)]


def assign_splits(names: list[str], cfg: SampleSetConfig) -> dict[str, list[str]]:
    """{"train", "val", "test"} sequence lists, shuffled by ``cfg.seed``. With a non-zero
    fraction, val gets at least one sequence from 2 sequences on, test from 3 on."""
    n = len(names)
    n_val = int(round(n * cfg.val_fraction))
    n_test = int(round(n * cfg.test_fraction))
    if n >= 2 and cfg.val_fraction > 0:
        n_val = max(n_val, 1)
    if n >= 3 and cfg.test_fraction > 0:
        n_test = max(n_test, 1)
    n_val = min(n_val, max(n - 1, 0))
    n_test = min(n_test, max(n - 1 - n_val, 0))
    order = np.random.default_rng(np.random.SeedSequence([int(cfg.seed), 7919])).permutation(n)
    val = sorted(names[i] for i in order[:n_val])
    test = sorted(names[i] for i in order[n_val : n_val + n_test])
    train = sorted(set(names) - set(val) - set(test))
    return {"train": train, "val": val, "test": test}


def calibration_for(cfg: SampleSetConfig) -> JRDBCalibration:
    """JRDB calibration of the generated rig: the real lidar mounting, and single cameras whose
    median fy / cy are the scaled panorama's focal_v / v0 (which the reader derives them from)."""
    cam = stitched_camera(cfg)
    w = int(round(SINGLE_CAMERA_WIDTH * cfg.scale))
    k = np.array([[cam.focal_v, 0.0, w / 2.0], [0.0, cam.focal_v, cam.v0], [0.0, 0.0, 1.0]])
    cameras = {
        name: JRDBCameraIntrinsics(k.copy(), np.zeros(5), w, cam.height) for name in SINGLE_CAMERAS
    }
    lidars = {f"{m.name}_velodyne": m.to_base() for m in JRDB_LIDARS}
    return JRDBCalibration(lidars=lidars, stitched=cam, cameras=cameras)


def _scan_columns(s: Scan) -> dict[str, np.ndarray]:
    """PCD columns as in JRDB's velodyne files: x y z intensity (float32), ring (uint16)."""
    p = s.points.astype(np.float32)
    return {"x": p[:, 0], "y": p[:, 1], "z": p[:, 2], "intensity": s.intensity, "ring": s.ring}


def labels3d_of(frame: FrameData) -> JRDBBoxes3D:
    """One rendered frame's 3D labels in JRDB's schema (base frame boxes, lidar point counts)."""
    lab = frame.labels_3d
    return JRDBBoxes3D(
        label_id=np.array([label_id(i) for i in lab.ids], dtype=str),
        track_id=lab.ids.astype(np.int64),
        boxes=lab.boxes,
        num_points=lab.num_points.astype(np.int64),
        observation_angle=np.full(len(lab.ids), np.nan),
    )


def labels2d_of(frame: FrameData) -> JRDBBoxes2D:
    """One rendered frame's 2D labels in JRDB's stitched schema (panorama pixels)."""
    lab = frame.labels_2d
    return JRDBBoxes2D(
        label_id=np.array([label_id(i) for i in lab.ids], dtype=str),
        track_id=lab.ids.astype(np.int64),
        boxes=lab.boxes,
        occlusion=lab.occlusion.astype(np.int64),
        truncated=lab.truncated.astype(bool),
    )


# What the generator writes at the root of a set: an old set is removed only if it holds a
# marker file and nothing but these, so ``overwrite`` never deletes a folder it did not write.
_MARKERS = ("generator.json", "splits.json")
_GENERATED = frozenset({"calibration", "images", "pointclouds", "labels", "timestamps", *_MARKERS})


def check_out_dir(out_dir: Path, overwrite: bool) -> None:
    """Refuse a non-empty ``out_dir`` unless ``overwrite``; then remove the old generated set.

    A stale set left in place would mix old frames and sequences with the new ones (more images
    than labels, old sequences still listed), so the folder must be empty or be replaced whole.
    """
    if out_dir.exists() and not out_dir.is_dir():
        raise SampleSetError(f"{out_dir}: exists and is not a folder")
    if not out_dir.is_dir():
        return
    entries = sorted(e.name for e in out_dir.iterdir())
    if not entries:
        return
    markers = [m for m in _MARKERS if (out_dir / m).is_file()]
    foreign = [e for e in entries if e not in _GENERATED]
    if not markers or foreign:
        why = (
            "holds no generator.json or splits.json"
            if not markers
            else f"holds entries the generator does not write: {', '.join(foreign[:5])}"
        )
        raise SampleSetError(
            f"{out_dir}: folder is not empty and {why} (not a generated sample set); "
            "choose another folder (nothing was removed)"
        )
    if not overwrite:
        raise SampleSetError(
            f"{out_dir}: holds a generated sample set ({', '.join(entries)}); pass --overwrite "
            "(overwrite=True) to remove it first, or choose another folder"
        )
    log.warning("%s: removing the old generated set first: %s", out_dir, ", ".join(entries))
    for name in entries:
        path = out_dir / name
        if path.is_dir() and not path.is_symlink():
            shutil.rmtree(path)
        else:
            path.unlink()


def write_frame(ds: JRDBDataset, seq: str, frame: FrameData, jpeg_quality: int) -> int:
    """Write one frame's image and both scans; returns the bytes written."""
    path = ds.image_path(seq, frame.index)
    path.parent.mkdir(parents=True, exist_ok=True)
    ok, jpg = cv2.imencode(".jpg", frame.image, [cv2.IMWRITE_JPEG_QUALITY, int(jpeg_quality)])
    if not ok:
        raise OSError(f"{path}: JPEG encoding failed")
    path.write_bytes(jpg.tobytes())
    size = len(jpg)
    for m in JRDB_LIDARS:
        pcd = ds.pointcloud_path(f"{m.name}_velodyne", seq, frame.index)
        write_pcd(pcd, _scan_columns(frame.scans[m.name]))
        size += pcd.stat().st_size
    return size


def generate_sample_set(
    out_dir: Path,
    config: SampleSetConfig | None = None,
    *,
    overwrite: bool = False,
    preview: Path | None = None,
) -> dict:
    """Generate ``config.sequences`` sequences under ``out_dir`` in JRDB's layout.

    Same config -> byte-identical files. ``preview``: also write a PNG of the middle frame of
    the first sequence. Returns a summary: {"root", "splits", "sequences": {name: {...}},
    "frames", "seconds", "frames_per_s", "bytes"}.
    """
    cfg = config or SampleSetConfig()
    cfg.validate()
    out_dir = Path(out_dir)
    check_out_dir(out_dir, overwrite)
    out_dir.mkdir(parents=True, exist_ok=True)
    ds = JRDBDataset(out_dir)
    names = sequence_names(cfg)
    splits = assign_splits(names, cfg)
    write_jrdb_calibration(ds.calibration_dir, calibration_for(cfg))
    start = time.perf_counter()
    summary: dict = {"root": str(out_dir), "splits": splits, "sequences": {}}
    total_bytes = 0
    for i, seq in enumerate(names):
        split = next(k for k, v in splits.items() if seq in v)
        written = _write_sequence(ds, seq, i, cfg, _SAMPLE, preview if i == 0 else None)
        total_bytes += written.pop("bytes")
        summary["sequences"][seq] = {"split": split, **written}
        log.info("%s: %d frames, %d people (%s)", seq, cfg.frames, written["people"], split)
    (out_dir / "splits.json").write_text(json.dumps(splits, indent=1) + "\n", encoding="utf-8")
    if cfg.write_generator_json:
        (out_dir / "generator.json").write_text(
            json.dumps(cfg.to_dict(), indent=1, sort_keys=True) + "\n", encoding="utf-8"
        )
    seconds = time.perf_counter() - start
    frames = cfg.sequences * cfg.frames
    summary.update(
        frames=frames, seconds=seconds, frames_per_s=frames / max(seconds, 1e-9), bytes=total_bytes
    )
    return summary


@dataclass(frozen=True)
class _Extras:
    """What a sequence gets beyond the sample set's files (which stay byte-identical without)."""

    labels: bool  # labels/labels_3d and labels/labels_2d_stitched
    single_cameras: bool  # images/image_<k>/ for JRDB's five cameras
    pointcloud_timestamps: bool  # timestamps/<seq>/frames_pc.json


_SAMPLE = _Extras(labels=True, single_cameras=False, pointcloud_timestamps=False)
_DOWNLOAD_TRAIN = _Extras(labels=True, single_cameras=True, pointcloud_timestamps=True)
_DOWNLOAD_TEST = _Extras(labels=False, single_cameras=True, pointcloud_timestamps=True)


def _write_sequence(
    ds: JRDBDataset,
    seq: str,
    index: int,
    cfg: SampleSetConfig,
    extras: _Extras,
    preview: Path | None,
) -> dict:
    """Simulate and write sequence number ``index`` (its seed) as ``seq``; returns its summary
    {"frames", "people", "labels_3d", "labels_2d", "bytes"}."""
    rng = sequence_rng(cfg.seed, index)
    sim = simulate_sequence(rng, cfg)
    t0 = FIRST_TIMESTAMP + 3600.0 * index
    labels3d, labels2d, stamps = {}, {}, {}
    n3 = n2 = size = 0
    for frame in render_frames(rng, cfg, sim, t0=t0):
        size += write_frame(ds, seq, frame, cfg.jpeg_quality)
        if extras.single_cameras:
            size += write_single_camera_images(ds, seq, frame, cfg)
        labels3d[frame.index] = labels3d_of(frame)
        labels2d[frame.index] = labels2d_of(frame)
        stamps[frame.index] = frame.timestamp
        n3 += len(frame.labels_3d.ids)
        n2 += len(frame.labels_2d.ids)
        if preview is not None and frame.index == cfg.frames // 2:
            from datamodules.sample.preview import write_preview

            write_preview(preview, frame)
    if extras.labels:
        write_labels_3d(ds.labels_3d_path(seq), labels3d)
        write_labels_2d(ds.labels_2d_path(seq), labels2d)
    write_image_timestamps(ds.timestamps_path(seq), seq, stamps)
    if extras.pointcloud_timestamps:
        # both scans are simulated at the image's instant
        both = {f"{m.name}_velodyne": dict(stamps) for m in JRDB_LIDARS}
        write_pointcloud_timestamps(ds.pointcloud_timestamps_path(seq), seq, both)
    return {
        "frames": cfg.frames,
        "people": len(sim.crowd.looks),
        "labels_3d": n3 if extras.labels else 0,
        "labels_2d": n2 if extras.labels else 0,
        "bytes": size,
    }


# JRDB's five single cameras (images/image_<k>/), evenly around the panorama.
JRDB_IMAGE_CAMERAS = (0, 2, 4, 6, 8)


def write_single_camera_images(
    ds: JRDBDataset, seq: str, frame: FrameData, cfg: SampleSetConfig
) -> int:
    """Write ``images/image_<k>/<seq>/<frame>.jpg`` for JRDB's five cameras; returns the bytes.

    Each is a ``SINGLE_CAMERA_WIDTH * scale`` wide crop of the panorama (wrapping at the seam),
    camera j of 5 starting at column ``j * width / 5``: the layout and image size of JRDB's
    single cameras, not a pinhole rendering (no recipe reads them)."""
    w = int(round(SINGLE_CAMERA_WIDTH * cfg.scale))
    size = 0
    for j, k in enumerate(JRDB_IMAGE_CAMERAS):
        cols = (j * cfg.width // len(JRDB_IMAGE_CAMERAS) + np.arange(w)) % cfg.width
        path = ds.image_path(seq, frame.index, camera=k)
        path.parent.mkdir(parents=True, exist_ok=True)
        ok, jpg = cv2.imencode(
            ".jpg", frame.image[:, cols], [cv2.IMWRITE_JPEG_QUALITY, int(cfg.jpeg_quality)]
        )
        if not ok:
            raise OSError(f"{path}: JPEG encoding failed")
        path.write_bytes(jpg.tobytes())
        size += len(jpg)
    return size


# --- the JRDB download's layout (a test twin of a real download) --------------------------------

# A few official names (tracking.io.jrdb.sequences): train ones, two of them in the default val
# split, and test ones. Sequence i of the list below is simulated with seed [seed, i].
DOWNLOAD_TRAIN_SEQUENCES = (
    "bytes-cafe-2019-02-07_0",
    "huang-2-2019-01-25_0",  # val
    "tressider-2019-03-16_1",  # val
)
DOWNLOAD_TEST_SEQUENCES = (
    "cubberly-auditorium-2019-04-22_1",
    "huang-2-2019-01-25_1",
)
DOWNLOAD_MARKER = "generator.json"


def download_config(**changes: Any) -> SampleSetConfig:
    """The twin's default config: JRDB's full 3760 x 480 panorama, few frames, small crowds."""
    base = SampleSetConfig(
        sequences=len(DOWNLOAD_TRAIN_SEQUENCES) + len(DOWNLOAD_TEST_SEQUENCES),
        frames=3,
        width=JRDB_STITCHED_WIDTH,
        walkers=(2, 4),
        groups=(0, 1),
        standing=(0, 1),
        spawn_rate=0.0,
    )
    return dataclasses.replace(base, **changes)


def generate_jrdb_download(
    out_dir: Path,
    config: SampleSetConfig | None = None,
    *,
    train: Sequence[str] = DOWNLOAD_TRAIN_SEQUENCES,
    test: Sequence[str] = DOWNLOAD_TEST_SEQUENCES,
    overwrite: bool = False,
) -> dict:
    """A small set in exactly the JRDB 2019 download's layout, for tests of the user's path::

        <out>/train_dataset_with_activity/   calibration/, images/image_stitched/ and
                                             image_{0,2,4,6,8}/, pointclouds/, timestamps/
                                             (frames_img.json, frames_pc.json), labels/
        <out>/test_dataset_without_labels/   the same without labels/
        <out>/generator.json                 the config and the names (the overwrite marker)

    Sequences carry official JRDB names (``train`` / ``test``, each checked against
    ``tracking.io.jrdb.sequences``), no ``splits.json`` is written (the readers fall back to
    the official split). ``config.sequences`` is ignored (the names decide). Same config and
    names -> byte-identical files. Returns {"root", "roots", "sequences", "frames", "seconds",
    "bytes"}.
    """
    cfg = config or download_config()
    train, test = list(train), list(test)
    _check_download_names(train, test)
    cfg = dataclasses.replace(cfg, sequences=len(train) + len(test))
    cfg.validate()
    out_dir = Path(out_dir)
    _check_download_out(out_dir, overwrite)
    roots = {"train": out_dir / TRAIN_ROOT_NAME, "test": out_dir / TEST_ROOT_NAME}
    start = time.perf_counter()
    summary: dict = {"root": str(out_dir), "roots": {k: str(v) for k, v in roots.items()}}
    summary["sequences"] = {}
    total = 0
    jobs = [("train", n, _DOWNLOAD_TRAIN) for n in train] + [
        ("test", n, _DOWNLOAD_TEST) for n in test
    ]
    for kind in roots:
        ds = JRDBDataset(roots[kind])
        ds.root.mkdir(parents=True, exist_ok=True)
        write_jrdb_calibration(ds.calibration_dir, calibration_for(cfg))
    for i, (kind, seq, extras) in enumerate(jobs):
        written = _write_sequence(JRDBDataset(roots[kind]), seq, i, cfg, extras, None)
        total += written.pop("bytes")
        summary["sequences"][seq] = {"root": kind, **written}
        log.info(
            "%s/%s: %d frames, %d people", roots[kind].name, seq, cfg.frames, written["people"]
        )
    marker = {"layout": "jrdb-download", "train": train, "test": test, "config": cfg.to_dict()}
    (out_dir / DOWNLOAD_MARKER).write_text(
        json.dumps(marker, indent=1, sort_keys=True) + "\n", encoding="utf-8"
    )
    summary.update(frames=len(jobs) * cfg.frames, seconds=time.perf_counter() - start, bytes=total)
    return summary


def _check_download_names(train: list[str], test: list[str]) -> None:
    for kind, names, official in (
        ("train", train, JRDB_TRAIN_SEQUENCES),
        ("test", test, JRDB_TEST_SEQUENCES),
    ):
        bad = [n for n in names if n not in official]
        if bad:
            raise SampleSetError(
                f"{kind} sequences {bad}: not JRDB 2019 {kind} sequence names "
                "(tracking/io/jrdb/sequences.py)"
            )
        if len(set(names)) != len(names):
            raise SampleSetError(f"{kind} sequences listed twice: {names}")
    if not train or not test:
        raise SampleSetError("the download layout needs at least one train and one test sequence")


def _check_download_out(out_dir: Path, overwrite: bool) -> None:
    """As ``check_out_dir`` for the download layout: only a folder holding the generator's
    marker and its two roots is ever removed."""
    if out_dir.exists() and not out_dir.is_dir():
        raise SampleSetError(f"{out_dir}: exists and is not a folder")
    if not out_dir.is_dir():
        return
    entries = sorted(e.name for e in out_dir.iterdir())
    if not entries:
        return
    ours = {DOWNLOAD_MARKER, TRAIN_ROOT_NAME, TEST_ROOT_NAME}
    if not (out_dir / DOWNLOAD_MARKER).is_file() or set(entries) - ours:
        raise SampleSetError(
            f"{out_dir}: folder is not empty and is not a generated JRDB download (it holds "
            f"{', '.join(entries[:5])}); choose another folder (nothing was removed)"
        )
    if not overwrite:
        raise SampleSetError(
            f"{out_dir}: holds a generated JRDB download; pass --overwrite (overwrite=True) to "
            "remove it first, or choose another folder"
        )
    log.warning("%s: removing the old generated download first", out_dir)
    for name in entries:
        path = out_dir / name
        if path.is_dir() and not path.is_symlink():
            shutil.rmtree(path)
        else:
            path.unlink()

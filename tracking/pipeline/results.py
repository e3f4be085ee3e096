"""Write one sequence's tracks in the project's npz, JRDB and KITTI result formats (atomically),
and the JRDB leaderboard's 3D and 2D submission folders (``tracking.io.jrdb.leaderboard``).

JRDB rows go through the eval engineer's ``tracking.io.jrdb.results`` (JRDB's KITTI-like 3D
columns, what JRDB's own tools read); KITTI rows take the base frame as KITTI's z-up ground frame (both x forward, y left,
z up) and convert through ``tracking.geometry.boxes.ground_to_kitti_camera``. 2D boxes are
panorama pixels in both.
"""

from __future__ import annotations

import logging
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from tracking.geometry.boxes import ground_to_kitti_camera, observation_angle
from tracking.geometry.projection import CylindricalCamera
from tracking.pipeline.run import SequenceTracks, atomic_write, atomic_write_text

log = logging.getLogger(__name__)

CLASS_NAME = "Pedestrian"


def kitti_objects(tracks: SequenceTracks, jrdb_columns: bool = False):
    """The tracks as ``tracking.io.kitti.KittiObjects`` rows (class Pedestrian).

    jrdb_columns: the 3D columns in JRDB's KITTI-like convention (``tracking.io.jrdb.kitti_like``,
    what JRDB's tools read) instead of KITTI's own camera convention.
    """
    from tracking.io.kitti.labels import KittiObjects

    n = len(tracks.ids)
    if jrdb_columns:
        from tracking.io.jrdb.kitti_like import boxes_to_jrdb_kitti_like

        hwl = boxes_to_jrdb_kitti_like(tracks.boxes) if n else np.zeros((0, 7))
    else:
        hwl = ground_to_kitti_camera(tracks.boxes)
    alpha = observation_angle(hwl)
    b2 = np.where(np.isfinite(tracks.boxes2d), tracks.boxes2d, -1.0)
    return KittiObjects(
        frame=tracks.frames.astype(np.int64),
        track_id=tracks.ids.astype(np.int64),
        type=np.full(n, CLASS_NAME),
        truncated=np.zeros(n),
        occluded=np.zeros(n, np.int64),
        alpha=alpha,
        boxes2d=b2,
        hwl_xyz_ry=hwl,
        score=tracks.scores.astype(np.float64),
        source=tracks.sequence,
    )


def write_kitti(path: Path, tracks: SequenceTracks) -> None:
    """KITTI tracking result file; 3D boxes in KITTI's camera convention (base frame as ground)."""
    from tracking.io.kitti.labels import format_tracking_file

    atomic_write_text(path, format_tracking_file(kitti_objects(tracks)))


def write_jrdb(path: Path, tracks: SequenceTracks) -> None:
    """JRDB tracking result file (``tracking.io.jrdb.results``, what JRDB's toolkit reads)."""
    from tracking.io.jrdb.results import JRDBTracks, format_jrdb_tracking_file

    rows = JRDBTracks.from_arrays(tracks.frames, tracks.ids, tracks.boxes, tracks.scores)
    atomic_write_text(path, format_jrdb_tracking_file(rows))


def write_detections_npz(path: Path, sequence: str, frame_ids: list[int], dets: list) -> None:
    """The detection block's per-frame output, concatenated with a ``frame`` column.

    The format of ``tracking.runners.npz`` (``jrmot-track npz``): every array as the block
    returned it (``f2d`` as re-id gave it; the reader makes its rows unit length with
    ``tracking.costs.unit_rows``, as ``FrameDetections.to_frame_input`` does), so a replay hands
    the tracker the same numbers, bit for bit, for every ``--appearance``.
    """
    from tracking.runners.npz import timestamp_arrays

    keys: tuple[str, ...] = (
        "frame",
        "boxes2d",
        "scores",
        "has3d",
        "boxes3d",
        "f2d",
        "f3d",
        "features",
    )
    if all(d.box_points is not None for d in dets):  # lifecycle.min_box_points replays too
        keys += ("box_points",)
    if all(d.box_top_z is not None for d in dets):  # and ground.z_m
        keys += ("box_top_z",)
    if all(d.box_centroid is not None for d in dets):  # and centroid.radial_offset_m
        keys += ("box_centroid",)
    rows: dict[str, list[NDArray]] = {k: [] for k in keys}
    for f, d in zip(frame_ids, dets, strict=True):
        rows["frame"].append(np.full(len(d), f, np.int64))
        for k in list(rows)[1:]:
            rows[k].append(getattr(d, k))

    def cat(k):
        parts = [p for p in rows[k] if len(p)]
        return np.concatenate(parts) if parts else np.zeros(0)

    # the reader's optional clock keys: a replay predicts over the same dt
    arrays = {k: cat(k) for k in rows}
    arrays.update(timestamp_arrays((f, d.timestamp) for f, d in zip(frame_ids, dets, strict=True)))

    def write(p: Path) -> None:
        with open(p, "wb") as fh:
            np.savez(fh, sequence=sequence, **arrays)

    atomic_write(path, write)


# Where ``--formats leaderboard`` puts the two submissions under the run's output folder: one
# folder per task, each holding the toolkit's CIWT/data/<index:04d>.txt (zip the CIWT folder).
LEADERBOARD_DIRS = {"3d": Path("leaderboard") / "3d", "2d": Path("leaderboard") / "2d"}


def check_leaderboard_sequences(names: list[str]) -> None:
    """``ValueError`` naming the first sequence that is not a JRDB 2019 test sequence: only those
    have a leaderboard file (its number is the sequence's index in the test list)."""
    from tracking.io.jrdb.sequences import is_test_sequence

    bad = [n for n in names if not is_test_sequence(n)]
    if bad:
        raise ValueError(
            f"leaderboard files exist only for JRDB 2019 test sequences; {len(bad)} given are "
            f"not (first: {bad[0]!r}); track the test root (paths.jrdb_test, --split test)"
        )


def write_leaderboard(out_dir: Path, tracks: SequenceTracks) -> dict[str, Path]:
    """The sequence's rows in both submissions: 3D from the base-frame boxes, 2D from the
    panorama boxes (rows without a finite 2D box are left out, counted in a warning)."""
    from tracking.io.jrdb.leaderboard import write_leaderboard_2d, write_leaderboard_3d

    check_leaderboard_sequences([tracks.sequence])
    args = (tracks.frames, tracks.ids)
    return {
        "leaderboard_3d": write_leaderboard_3d(
            out_dir / LEADERBOARD_DIRS["3d"], tracks.sequence, *args, tracks.boxes, tracks.scores
        ),
        "leaderboard_2d": write_leaderboard_2d(
            out_dir / LEADERBOARD_DIRS["2d"], tracks.sequence, *args, tracks.boxes2d, tracks.scores
        ),
    }


def complete_leaderboard(out_dir: Path) -> list[str]:
    """Write empty files for the test sequences the run did not track, in both submissions (the
    toolkit refuses a submission missing one); returns those names (logged as a warning)."""
    from tracking.io.jrdb.leaderboard import complete_submission

    filled = complete_submission(Path(out_dir) / LEADERBOARD_DIRS["3d"])
    complete_submission(Path(out_dir) / LEADERBOARD_DIRS["2d"])
    return filled


def write_sequence_outputs(
    out_dir: Path,
    tracks: SequenceTracks,
    camera: CylindricalCamera | None,
    formats: list[str],
    detections: list | None = None,
) -> dict[str, Path]:
    """npz always, then each format ("kitti", "jrdb", "leaderboard": this sequence's file in
    both submissions, ``complete_leaderboard`` at the end of the run); each file appears whole
    or not at all."""
    out_dir = Path(out_dir)
    written = {"npz": out_dir / "tracks" / f"{tracks.sequence}.npz"}
    tracks.save_npz(written["npz"])
    if "kitti" in formats:
        written["kitti"] = out_dir / "kitti" / f"{tracks.sequence}.txt"
        write_kitti(written["kitti"], tracks)
    if "jrdb" in formats:
        written["jrdb"] = out_dir / "jrdb" / f"{tracks.sequence}.txt"
        write_jrdb(written["jrdb"], tracks)
    if "leaderboard" in formats:
        written.update(write_leaderboard(out_dir, tracks))
    if detections is not None:
        written["detections"] = out_dir / "detections" / f"{tracks.sequence}.npz"
        write_detections_npz(written["detections"], tracks.sequence, tracks.frame_ids, detections)
    return written

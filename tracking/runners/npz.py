"""The project's own precomputed-detection format (NPZ), and a batch runner over it.

One ``<sequence>.npz`` per sequence (what ``jrmot-track raw --save-detections`` writes), R rows
over all frames, one per detection:

    frame     (R,)   int64    frame index of the row
    boxes2d   (R, 4) float64  [x1, y1, x2, y2] image/panorama pixels (NaN: no 2D box)
    scores    (R,)   float64  detector confidence
    has3d     (R,)   bool     the row has a 3D box (else it is a 2D-only detection)
    boxes3d   (R, 7) float64  [x, y, z, l, w, h, yaw], ground/base frame (ignored where ~has3d)
    features  (R, F) float    fused appearance feature of 3D rows (optional; zero columns: none;
                              read as unit rows, as every appearance feature)
    f2d       (R, F2) float   2D appearance feature (optional; used by the 2D-only round and
                              to keep tracks' 2D appearance current; read as unit rows)
    f3d       (R, F3) float   3D shape feature (optional; F-PointNet's penultimate layer)
    box_points (R,)  int64    LiDAR points inside the 3D box (optional; what
                              ``lifecycle.min_box_points`` reads; absent: no row is thin)
    box_top_z (R,)   float64  z of the highest LiDAR point in the 3D box's column (optional;
                              NaN: empty column; what ``ground.z_m`` reads; absent: boxes kept)
    box_centroid (R, 2) float64 mean [x, y] of the LiDAR points inside the 3D box (optional;
                              NaN: empty box; what ``centroid.radial_offset_m`` reads)
    sequence  ()     str      sequence name (optional; the file stem otherwise)
    timestamp_frames (K,) int64   frames with a timestamp (optional, with ``timestamps``; older
    timestamps       (K,) float64 files have neither: the tracker then uses the fixed frame rate)
                              seconds of those frames (sensor clock); every frame of a
                              detection row needs one when present

Optional keys may be absent. ``appearance`` picks the feature 3D rows carry into the tracker:
``"fused"`` reads ``features``, ``"reid"`` ``f2d`` and ``"f3d"`` ``f3d`` (the ablations of
``jrmot-track raw --appearance``, replayed from one saved detection block); a named key that is
missing is an error. A file of only 3D rows needs just ``frame``, ``scores``,
``boxes3d``. Rows need not be sorted. Frames run from 0 to ``max(frame)`` (or ``--n-frames``).
"""

from __future__ import annotations

import zipfile
import zlib
from collections.abc import Iterable
from pathlib import Path

import numpy as np

from tracking.costs import unit_rows
from tracking.types import Detections2D, Detections3D, FrameInput, TrackerInputError


class DetectionsFileError(TrackerInputError):
    """A detection NPZ that is missing a key or has inconsistent shapes (names file and key)."""


def _get(z, path: Path, key: str, shape_tail: tuple, n: int | None, required: bool):
    if key not in z.files:
        if required:
            raise DetectionsFileError(f"{path}: missing key '{key}' (have {sorted(z.files)})")
        return None
    arr = np.asarray(z[key])
    if n is not None and len(arr) != n:
        raise DetectionsFileError(f"{path}: key '{key}' has {len(arr)} rows, 'frame' has {n}")
    if shape_tail and (arr.ndim != 1 + len(shape_tail) or arr.shape[1:] != shape_tail):
        if not (arr.size == 0 and n == 0):
            raise DetectionsFileError(
                f"{path}: key '{key}' must be (R, {shape_tail}), got {arr.shape}"
            )
        arr = arr.reshape(0, *shape_tail)
    return arr


# which NPZ key 3D rows take their tracker appearance from, per ``appearance`` choice
APPEARANCE_KEYS = {"fused": "features", "reid": "f2d", "f3d": "f3d"}


def read_detections_npz(
    path: str | Path, n_frames: int | None = None, appearance: str = "fused"
) -> tuple[str, list[FrameInput]]:
    """(sequence name, one FrameInput per frame) from a detection NPZ."""
    p = Path(path)
    if appearance not in APPEARANCE_KEYS:
        raise ValueError(f"appearance {appearance!r}: expected one of {sorted(APPEARANCE_KEYS)}")
    try:
        return _read_npz(p, n_frames, appearance)
    except (zipfile.BadZipFile, EOFError, zlib.error) as err:
        raise DetectionsFileError(
            f"{p}: not a readable NPZ file ({type(err).__name__}: {err}); truncated or corrupt?"
        ) from None
    except ValueError as err:
        if isinstance(err, TrackerInputError):
            raise
        raise DetectionsFileError(f"{p}: not a readable NPZ file ({err})") from None


def _read_npz(p: Path, n_frames: int | None, appearance: str) -> tuple[str, list[FrameInput]]:
    with np.load(p, allow_pickle=False) as z:
        frame_raw = _get(z, p, "frame", (), None, True)
        assert frame_raw is not None
        frame = frame_raw.astype(np.int64)
        n = len(frame)
        scores_raw = _get(z, p, "scores", (), n, True)
        boxes_raw = _get(z, p, "boxes3d", (7,), n, True)
        assert scores_raw is not None and boxes_raw is not None
        scores = scores_raw.astype(np.float64)
        boxes3d = boxes_raw.astype(np.float64)
        has3d = _get(z, p, "has3d", (), n, False)
        has3d = np.ones(n, dtype=bool) if has3d is None else has3d.astype(bool)
        boxes2d = _get(z, p, "boxes2d", (4,), n, False)
        key = APPEARANCE_KEYS[appearance]
        if appearance != "fused" and key not in z.files:
            raise DetectionsFileError(
                f"{p}: appearance '{appearance}' needs key '{key}' (have {sorted(z.files)})"
            )
        feats = _get(z, p, key, (), n, False) if key in z.files else None
        f2d = _get(z, p, "f2d", (), n, False) if "f2d" in z.files else None
        box_points = _get(z, p, "box_points", (), n, False)
        if (
            box_points is not None
            and len(box_points)
            and not np.issubdtype(box_points.dtype, np.integer)
        ):
            raise DetectionsFileError(
                f"{p}: key 'box_points' must hold integer counts, got {box_points.dtype}"
            )
        top_z = _get(z, p, "box_top_z", (), n, False)
        if top_z is not None and len(top_z) and top_z.dtype.kind != "f":
            raise DetectionsFileError(
                f"{p}: key 'box_top_z' must hold float heights (NaN: none), got {top_z.dtype}"
            )
        centroid = _get(z, p, "box_centroid", (2,), n, False)
        if centroid is not None and len(centroid) and centroid.dtype.kind != "f":
            raise DetectionsFileError(
                f"{p}: key 'box_centroid' must hold float positions (NaN: none), got "
                f"{centroid.dtype}"
            )
        name = str(z["sequence"]) if "sequence" in z.files else p.stem
        stamps = _read_timestamps(z, p)
    if (frame < 0).any():
        r = int(np.flatnonzero(frame < 0)[0])
        raise DetectionsFileError(f"{p}: row {r} key 'frame' is {frame[r]}, must be >= 0")
    if not has3d.all() and boxes2d is None:
        raise DetectionsFileError(f"{p}: rows without a 3D box need key 'boxes2d'")

    def usable(f: np.ndarray | None) -> np.ndarray | None:
        if f is None or f.ndim != 2 or f.shape[1] == 0:
            return None
        return f.astype(np.float64)

    feats, f2d = usable(feats), usable(f2d)
    # unit rows, as the live detection block hands them over (the tracker's L2 appearance cost
    # assumes unit vectors, whichever feature ``appearance`` picked)
    feats = None if feats is None else unit_rows(feats)
    f2d = None if f2d is None else unit_rows(f2d)
    total = int(frame.max()) + 1 if n else 0
    if n_frames is not None:
        if total > n_frames:
            raise DetectionsFileError(f"{p}: frame {total - 1} beyond n_frames {n_frames}")
        total = n_frames
    order = np.argsort(frame, kind="stable")
    bounds = np.searchsorted(frame[order], np.arange(total + 1))
    out = []
    for f in range(total):
        i = order[bounds[f] : bounds[f + 1]]
        i3, i2 = i[has3d[i]], i[~has3d[i]]
        d3 = Detections3D(
            boxes3d[i3],
            scores[i3],
            None if boxes2d is None else boxes2d[i3].astype(np.float64),
            None if feats is None else feats[i3],
            None if f2d is None else f2d[i3],
            None if box_points is None else box_points[i3].astype(np.int64),
            None if top_z is None else top_z[i3].astype(np.float64),
            None if centroid is None else centroid[i3].astype(np.float64).reshape(-1, 2),
        )
        d2 = Detections2D()
        if len(i2):
            assert boxes2d is not None
            d2 = Detections2D(
                boxes2d[i2].astype(np.float64), scores[i2], None if f2d is None else f2d[i2]
            )
        out.append(FrameInput(f, d3, d2, stamps.get(f)))
    if stamps:
        missing = sorted(set(frame.tolist()) - set(stamps))
        if missing:
            raise DetectionsFileError(
                f"{p}: frame {missing[0]} has detection rows but no entry in 'timestamp_frames' "
                f"({len(missing)} such frames)"
            )
    return name, out


def _read_timestamps(z, p: Path) -> dict[int, float]:
    """{frame: seconds} from the optional keys 'timestamp_frames' and 'timestamps' ({} without)."""
    has = ("timestamp_frames" in z.files, "timestamps" in z.files)
    if not any(has):
        return {}
    if not all(has):
        raise DetectionsFileError(f"{p}: keys 'timestamp_frames' and 'timestamps' come together")
    frames = np.asarray(z["timestamp_frames"]).reshape(-1).astype(np.int64)
    times = _get(z, p, "timestamps", (), len(frames), True).astype(np.float64)
    if not np.isfinite(times).all():
        r = int(np.flatnonzero(~np.isfinite(times))[0])
        raise DetectionsFileError(
            f"{p}: row {r} of key 'timestamps' is {times[r]} (finite seconds)"
        )
    if len(np.unique(frames)) != len(frames):
        raise DetectionsFileError(f"{p}: key 'timestamp_frames' lists a frame twice")
    return dict(zip(frames.tolist(), times.tolist(), strict=True))


def timestamp_arrays(stamps: Iterable[tuple[int, float | None]]) -> dict[str, np.ndarray]:
    """The optional clock keys ('timestamp_frames', 'timestamps') of (frame, seconds) pairs,
    frames without a stamp left out; {} when no frame has one (what ``_read_timestamps`` reads)."""
    timed = [(f, t) for f, t in stamps if t is not None]
    if not timed:
        return {}
    return {
        "timestamp_frames": np.array([f for f, _ in timed], np.int64),
        "timestamps": np.array([t for _, t in timed], np.float64),
    }


def write_detections_npz(path: str | Path, frames: list[FrameInput], sequence: str = "") -> None:
    """Write frames back in the NPZ format (3D rows then 2D-only rows per frame)."""
    rows: dict[str, list] = {k: [] for k in ("frame", "boxes2d", "scores", "has3d", "boxes3d")}
    for fr in frames:
        d3, d2 = fr.dets3d, fr.dets2d
        n3, n2 = len(d3), len(d2)
        rows["frame"].append(np.full(n3 + n2, fr.frame, np.int64))
        b2 = d3.boxes2d if d3.boxes2d is not None else np.full((n3, 4), np.nan)
        rows["boxes2d"].append(np.concatenate([b2.reshape(n3, 4), d2.boxes.reshape(n2, 4)]))
        rows["scores"].append(np.concatenate([d3.scores, d2.scores]))
        rows["has3d"].append(np.concatenate([np.ones(n3, bool), np.zeros(n2, bool)]))
        rows["boxes3d"].append(np.concatenate([d3.boxes.reshape(n3, 7), np.zeros((n2, 7))]))
    arrays: dict[str, np.ndarray] = {
        k: np.concatenate(v) if v else np.zeros(0) for k, v in rows.items()
    }
    with3d = [fr.dets3d for fr in frames if len(fr.dets3d)]
    if with3d and all(d.points is not None for d in with3d):  # 2D-only rows count 0
        per_frame = [(_points_of(fr.dets3d), np.zeros(len(fr.dets2d), np.int64)) for fr in frames]
        arrays["box_points"] = np.concatenate([np.concatenate(p) for p in per_frame])
    if with3d and all(d.top_z is not None for d in with3d):  # 2D-only rows NaN
        tops = [(_top_z_of(fr.dets3d), np.full(len(fr.dets2d), np.nan)) for fr in frames]
        arrays["box_top_z"] = np.concatenate([np.concatenate(t) for t in tops])
    if with3d and all(d.centroid is not None for d in with3d):  # 2D-only rows NaN
        cents = [(_centroid_of(fr.dets3d), np.full((len(fr.dets2d), 2), np.nan)) for fr in frames]
        arrays["box_centroid"] = np.concatenate([np.concatenate(c) for c in cents])
    arrays.update(timestamp_arrays((fr.frame, fr.timestamp) for fr in frames))
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    with open(p, "wb") as fh:
        np.savez(fh, sequence=np.array(sequence or p.stem), **arrays)  # type: ignore[arg-type]


def _centroid_of(d3: Detections3D) -> np.ndarray:
    """(N, 2) float64 point centroids of ``d3`` (NaN for an empty frame without them)."""
    if d3.centroid is None:
        return np.full((len(d3), 2), np.nan)
    return np.asarray(d3.centroid, np.float64).reshape(len(d3), 2)


def _top_z_of(d3: Detections3D) -> np.ndarray:
    """(N,) float64 column-top heights of ``d3`` (NaN for an empty frame without them)."""
    if d3.top_z is None:
        return np.full(len(d3), np.nan)
    return np.asarray(d3.top_z, np.float64).reshape(len(d3))


def _points_of(d3: Detections3D) -> np.ndarray:
    """(N,) int64 point counts of ``d3`` (zeros for an empty frame without counts)."""
    if d3.points is None:
        return np.zeros(len(d3), np.int64)
    return np.asarray(d3.points, np.int64).reshape(len(d3))

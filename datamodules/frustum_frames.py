"""Frame adapters for F-PointNet's training data: sensor frames -> ``FrustumFrame``.

A ``FrustumFrame`` is one sensor frame reduced to what frustums need (points, camera, matched
2D/3D labels). Adapters build them from the JRDB-format layout (``iter_jrdb_frustum_frames``)
and from KITTI object frames (``iter_kitti_object_frustum_frames``), and swap labelled 2D boxes
for matched detections (``detection_frames``, ``frame_from_detections``). The Dataset and
DataModule that cut frustums out of these frames are ``datamodules.frustum``.
"""

from __future__ import annotations

import logging
from collections.abc import Iterable, Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from tracking.geometry.boxes import as_boxes3d
from tracking.geometry.frustum import Camera
from tracking.geometry.projection import CylindricalCamera

log = logging.getLogger(__name__)


class FrustumDataError(ValueError):
    """A frame whose labels or points cannot make frustums (names the frame and field)."""


@dataclass
class FrustumFrame:
    """One frame's frustum inputs.

    name: "<sequence>/<frame>" for messages. points: (P, C) float64, xyz + extra channels
    (intensity in [0, 1]) in the camera's caller frame (JRDB base / KITTI ground).
    boxes2d: (N, 4) [x1, y1, x2, y2] pixels (panorama: x2 may pass the width).
    boxes3d: (N, 7) canonical boxes, same frame as the points. class_ids: (N,) int64.
    identities: (N,) str track identities ("" when unknown). image: optional (H, W, 3) uint8 RGB.
    """

    name: str
    points: NDArray
    camera: Camera
    boxes2d: NDArray
    boxes3d: NDArray
    class_ids: NDArray
    identities: NDArray = field(default_factory=lambda: np.zeros(0, dtype=str))
    image: NDArray | None = None

    def __post_init__(self) -> None:
        n = len(self.boxes2d)
        self.boxes2d = np.asarray(self.boxes2d, dtype=np.float64).reshape(-1, 4)
        self.boxes3d = as_boxes3d(self.boxes3d, f"{self.name}: boxes3d")
        self.class_ids = np.asarray(self.class_ids, dtype=np.int64).reshape(-1)
        if len(self.identities) == 0:
            self.identities = np.full(n, "", dtype=object)
        self.identities = np.asarray(self.identities, dtype=object)
        for fname in ("boxes3d", "class_ids", "identities"):
            if len(getattr(self, fname)) != n:
                raise FrustumDataError(
                    f"{self.name}: field '{fname}' has {len(getattr(self, fname))} rows, "
                    f"boxes2d has {n}"
                )
        bad = ~np.isfinite(self.boxes2d).all(axis=1) | (self.boxes2d[:, 2] <= self.boxes2d[:, 0])
        bad |= self.boxes2d[:, 3] <= self.boxes2d[:, 1]
        if bad.any():
            r = int(np.flatnonzero(bad)[0])
            raise FrustumDataError(f"{self.name}: boxes2d row {r} is not a box: {self.boxes2d[r]}")
        pts = np.asarray(self.points, dtype=np.float64)
        if pts.ndim != 2 or pts.shape[1] < 3:
            raise FrustumDataError(f"{self.name}: points must be (P, C>=3), got {pts.shape}")
        if not np.isfinite(pts).all():
            r = int(np.argwhere(~np.isfinite(pts))[0, 0])
            raise FrustumDataError(f"{self.name}: points row {r} is not finite")
        self.points = pts


def kitti_object_frustum_frames(
    root: str | Path,
    class_names: Sequence[str],
    indices: Sequence[int] | None = None,
    split: str = "training",
) -> list[FrustumFrame]:
    """All of ``iter_kitti_object_frustum_frames`` in a list (small sets only)."""
    return list(iter_kitti_object_frustum_frames(root, class_names, indices, split))


def iter_kitti_object_frustum_frames(
    root: str | Path,
    class_names: Sequence[str],
    indices: Sequence[int] | None = None,
    split: str = "training",
) -> Iterator[FrustumFrame]:
    """KITTI object frames (velodyne + camera 2), read one at a time, in the KITTI ground frame.

    Objects of ``class_names`` (KITTI types, e.g. "Pedestrian") with a 3D box are kept; the
    reflectance channel is already in [0, 1].
    """
    import cv2

    from tracking.io.kitti import (
        KittiObjectLayout,
        read_kitti_calib,
        read_object_label,
        read_velodyne,
    )

    layout = KittiObjectLayout(root, split)
    for idx in layout.indices() if indices is None else indices:
        calib = read_kitti_calib(layout.calib(idx))
        image = cv2.imread(str(layout.image(idx)), cv2.IMREAD_COLOR)
        if image is None:
            raise FrustumDataError(f"{layout.image(idx)}: cannot read the image")
        h, w = image.shape[:2]
        camera = calib.camera(2, width=w, height=h)
        velo = read_velodyne(layout.velodyne(idx))
        xyz = calib.velo_to_ground().apply(velo[:, :3])
        points = np.column_stack([xyz, velo[:, 3]])
        objs = read_object_label(layout.label(idx))
        keep = np.isin(objs.type, list(class_names)) & objs.has_box3d
        objs = objs.select(np.flatnonzero(keep))
        names = list(class_names)
        yield FrustumFrame(
            name=f"{layout.label(idx)}",
            points=points,
            camera=camera,
            boxes2d=objs.boxes2d,
            boxes3d=objs.boxes3d(),
            class_ids=np.array([names.index(t) for t in objs.type], dtype=np.int64),
            image=image[:, :, ::-1].copy(),
        )


def jrdb_frustum_frames(
    root: str | Path,
    sequences: Sequence[str],
    class_names: Sequence[str] = ("pedestrian",),
    frame_stride: int = 1,
    intensity_scale: float = 1.0 / 255.0,
    with_images: bool = False,
) -> list[FrustumFrame]:
    """All of ``iter_jrdb_frustum_frames`` in a list (small sets only: frames hold clouds)."""
    return list(
        iter_jrdb_frustum_frames(
            root, sequences, class_names, frame_stride, intensity_scale, with_images
        )
    )


def iter_jrdb_frustum_frames(
    root: str | Path,
    sequences: Sequence[str],
    class_names: Sequence[str] = ("pedestrian",),
    frame_stride: int = 1,
    intensity_scale: float = 1.0 / 255.0,
    with_images: bool = False,
) -> Iterator[FrustumFrame]:
    """JRDB-format sequences -> frames (read one at a time) in the base frame, stitched camera.

    2D and 3D labels correspond through their shared ``label_id`` ("pedestrian:12"); objects
    with only one of the two, or of another category, are left out. Points are both velodynes
    merged, [x, y, z, intensity * intensity_scale]. A ``label_id`` listed twice in one frame
    (2D or 3D) is a ``FrustumDataError`` naming the labels file, the frame and the id: which
    of the two boxes belongs to the other side's label cannot be told, so no guess is made.
    """
    import cv2

    from tracking.io.jrdb import JRDBDataset

    ds = JRDBDataset(root)
    calib = ds.calibration()
    camera = calib.stitched_camera()
    names = list(class_names)
    for seq_name in sequences:
        seq = ds.sequence(seq_name)
        labels3d, labels2d = seq.labels_3d(), seq.labels_2d()
        for frame in seq.frame_ids[::frame_stride]:
            l3, l2 = labels3d.get(frame), labels2d.get(frame)
            if l3 is None or l2 is None:
                continue
            _require_unique_label_ids(ds.labels_2d_stitched_path(seq_name), frame, l2.label_id)
            _require_unique_label_ids(ds.labels_3d_path(seq_name), frame, l3.label_id)
            row3 = {str(lid): k for k, lid in enumerate(l3.label_id)}
            pairs = [
                (k2, row3[str(lid)], str(lid).split(":")[0])
                for k2, lid in enumerate(l2.label_id)
                if str(lid) in row3 and str(lid).split(":")[0] in names
            ]
            pts = seq.frame_points(frame, calib)[:, :4].copy()
            pts[:, 3] *= intensity_scale
            image = None
            if with_images:
                path = seq.image_path(frame)
                bgr = cv2.imread(str(path), cv2.IMREAD_COLOR)
                if bgr is None:
                    raise FrustumDataError(f"{path}: cannot read the stitched image")
                image = bgr[:, :, ::-1].copy()
            yield FrustumFrame(
                name=f"{seq_name}/{frame:06d}",
                points=pts,
                camera=camera,
                boxes2d=l2.boxes[[p[0] for p in pairs]].reshape(-1, 4),
                boxes3d=l3.boxes[[p[1] for p in pairs]].reshape(-1, 7),
                class_ids=np.array([names.index(p[2]) for p in pairs], dtype=np.int64),
                identities=np.array([str(l2.label_id[p[0]]) for p in pairs], dtype=object),
                image=image,
            )


def _require_unique_label_ids(path: Path, frame: int, label_ids: NDArray) -> None:
    """FrustumDataError naming ``path``, ``frame`` and the id when a ``label_id`` labels two
    objects of one frame: pairing 2D and 3D labels by id would silently keep only one of them
    (``JRDBSequence.label_pairs`` refuses the same)."""
    from tracking.io.jrdb.labels import first_duplicate

    twice = first_duplicate(np.asarray(label_ids, dtype=str))
    if twice is not None:
        raise FrustumDataError(
            f"{path}: frame {frame}: field 'label_id': {twice!r} labels two objects"
        )


def detection_frames(
    frames: Iterable[FrustumFrame], folder: Path, min_iou: float
) -> Iterator[FrustumFrame]:
    """Each frame with its labelled 2D boxes swapped for the matched detections of
    ``folder/<sequence>.json`` (JRDB stitched 2D label schema); a frame without detections
    keeps none (counted in the log)."""
    from tracking.io.jrdb import read_labels_2d

    cache: dict[str, dict] = {}
    missing = 0
    for frame in frames:
        seq, _, index = frame.name.rpartition("/")
        if seq not in cache:
            path = folder / f"{seq}.json"
            if not path.is_file():
                raise FrustumDataError(f"{path}: no detections for sequence '{seq}'")
            cache = {seq: read_labels_2d(path)}  # one sequence at a time
        dets = cache[seq].get(int(index))
        if dets is None:
            missing += 1
        boxes = np.zeros((0, 4)) if dets is None else dets.boxes
        yield frame_from_detections(frame, boxes, min_iou)
    if missing:
        log.info("detection_frames: %d frames without detections in %s", missing, folder)


def frame_from_detections(
    frame: FrustumFrame, detections_xyxy: NDArray, min_iou: float = 0.5
) -> FrustumFrame:
    """Training from detections: the frame with its labelled 2D boxes replaced by the 2D
    detections matched to them (one-to-one, Hungarian on 2D IoU, IoU >= ``min_iou``); each
    matched detection keeps its label's 3D box, class and identity. Unmatched boxes are dropped.

    On a panorama the IoU is seam-aware (``panorama_iou2d``); a detection keeps its own columns
    (frustum masks and angles are periodic in the panorama's columns).
    """
    from scipy.optimize import linear_sum_assignment

    from tracking.geometry.iou import iou2d, panorama_iou2d

    det = np.asarray(detections_xyxy, dtype=np.float64).reshape(-1, 4)
    if not np.isfinite(det).all():
        r = int(np.argwhere(~np.isfinite(det))[0, 0])
        raise FrustumDataError(f"{frame.name}: detection row {r} is not finite: {det[r]}")
    if len(det) == 0 or len(frame.boxes2d) == 0:
        keep_l, keep_d = np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64)
    else:
        if isinstance(frame.camera, CylindricalCamera):
            iou = panorama_iou2d(frame.boxes2d, det, frame.camera.width)
        else:
            iou = iou2d(frame.boxes2d, det)
        rows, cols = linear_sum_assignment(-iou)
        ok = iou[rows, cols] >= min_iou
        keep_l, keep_d = rows[ok], cols[ok]
    return FrustumFrame(
        name=frame.name,
        points=frame.points,
        camera=frame.camera,
        boxes2d=det[keep_d].reshape(-1, 4),
        boxes3d=frame.boxes3d[keep_l].reshape(-1, 7),
        class_ids=frame.class_ids[keep_l],
        identities=frame.identities[keep_l],
        image=frame.image,
    )

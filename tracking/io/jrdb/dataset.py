"""A JRDB-format root (real JRDB or the generated sample set): where its files live, and one
sequence's frames, timestamps, point clouds and labels.

Layout::

    calibration/{defaults,lidars,cameras}.yaml
    images/image_stitched/<seq>/<frame:06d>.jpg     images/image_<k>/<seq>/<frame:06d>.jpg
                                                    (or .jpeg/.png/.bmp, any case)
    pointclouds/{upper,lower}_velodyne/<seq>/<frame:06d>.pcd
    labels/labels_3d/<seq>.json                     labels/labels_2d_stitched/<seq>.json
    labels/labels_2d/<seq>_image<k>.json            (single camera k, raw image pixels)
    timestamps/<seq>/frames_img.json                ({"data": [{"cameras": [{"name":
                                                      "stitched_image0", "url", "timestamp"}]}]})
    timestamps/<seq>/frames_pc.json                 ({"data": [{"pointclouds": [{"name":
                                                      "upper_velodyne", "url", "timestamp"}]}]})
"""

from __future__ import annotations

import json
import logging
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from tracking.geometry.transforms import FloatArray
from tracking.io.errors import DataFormatError, require_file
from tracking.io.jrdb.calibration import LIDARS, JRDBCalibration, lidar_name, read_jrdb_calibration
from tracking.io.jrdb.labels import (
    JRDBBoxes2D,
    JRDBBoxes3D,
    correspond_2d_3d,
    first_duplicate,
    read_labels_2d,
    read_labels_3d,
)
from tracking.io.jrdb.pcd import PcdCloud, read_pcd

log = logging.getLogger(__name__)

# The readers' one error type: every JRDB reader raises it (it is ``DataFormatError``).
JRDBError = DataFormatError
STITCHED_TIMESTAMP_CAMERA = "stitched_image0"
# Image files a sequence folder may hold (matched case-insensitively: ``.JPG`` and ``.png`` too).
IMAGE_EXTENSIONS = (".jpg", ".jpeg", ".png", ".bmp")


@dataclass(frozen=True)
class JRDBLabelPairs:
    """One frame's 2D labels (stitched or one camera), its 3D labels, and which belong together.

    pairs: (M, 2) int64 rows ``[i_2d, i_3d]`` of boxes with the same ``label_id``, by ``i_2d``.
    """

    boxes_2d: JRDBBoxes2D
    boxes_3d: JRDBBoxes3D
    pairs: NDArray[np.int64]


class JRDBDataset:
    """Paths under a JRDB-format root, and its sequences."""

    def __init__(self, root: str | Path) -> None:
        self.root = Path(root)

    @property
    def calibration_dir(self) -> Path:
        return self.root / "calibration"

    def calibration(self) -> JRDBCalibration:
        return read_jrdb_calibration(self.calibration_dir)

    def pointcloud_path(self, lidar: str, seq: str, frame: int) -> Path:
        return self.root / "pointclouds" / lidar_name(lidar) / seq / f"{frame:06d}.pcd"

    def image_path(self, seq: str, frame: int, camera: str | int = "stitched") -> Path:
        """camera: "stitched" or a single camera's index (0, 2, 4, 6, 8 in JRDB).

        The layout's ``.jpg`` path, or the file there with another of ``IMAGE_EXTENSIONS`` (any
        case) when only that exists (so writers get ``.jpg`` and readers find ``.png``)."""
        path = self.root / "images" / f"image_{camera}" / seq / f"{frame:06d}.jpg"
        if path.is_file():
            return path
        for ext in IMAGE_EXTENSIONS:
            for variant in (ext, ext.upper()):
                if path.with_suffix(variant).is_file():
                    return path.with_suffix(variant)
        return path

    def labels_3d_path(self, seq: str) -> Path:
        return self.root / "labels" / "labels_3d" / f"{seq}.json"

    def labels_2d_stitched_path(self, seq: str) -> Path:
        return self.root / "labels" / "labels_2d_stitched" / f"{seq}.json"

    labels_2d_path = labels_2d_stitched_path  # the older name

    def labels_2d_camera_path(self, seq: str, index: int) -> Path:
        """Single camera ``index``'s 2D labels (``labels_2d/<seq>_image<index>.json``)."""
        return self.root / "labels" / "labels_2d" / f"{seq}_image{int(index)}.json"

    def timestamps_path(self, seq: str) -> Path:
        """The image timestamps (``frames_img.json``)."""
        return self.root / "timestamps" / seq / "frames_img.json"

    def pointcloud_timestamps_path(self, seq: str) -> Path:
        return self.root / "timestamps" / seq / "frames_pc.json"

    def sequences(self) -> list[str]:
        """Sequence names with stitched images or upper-velodyne scans, sorted."""
        names: set[str] = set()
        for base in (
            self.root / "images" / "image_stitched",
            self.root / "pointclouds" / LIDARS[0],
        ):
            if base.is_dir():
                names.update(p.name for p in base.iterdir() if p.is_dir())
        if not names:
            raise FileNotFoundError(
                f"no JRDB sequences (images/image_stitched or pointclouds) under {self.root}"
            )
        return sorted(names)

    def sequence(self, name: str) -> JRDBSequence:
        return JRDBSequence(self, name)


def _frame_files(folder: Path, extensions: tuple[str, ...]) -> dict[int, Path]:
    """{frame: file} of the ``<digits>.<ext>`` files in ``folder`` (ext any case), ascending;
    ``DataFormatError`` if one frame has two files or the folder holds no frame at all."""
    found: dict[int, Path] = {}
    for p in folder.iterdir():
        if not (p.suffix.lower() in extensions and p.stem.isdigit() and p.is_file()):
            continue
        frame = int(p.stem)
        if frame in found:
            raise DataFormatError(
                folder, f"frame {frame} has two files: {found[frame].name} and {p.name}"
            )
        found[frame] = p
    if not found:
        raise DataFormatError(
            folder,
            f"sequence has 0 frames: no <digits>.<ext> file with ext one of {extensions} "
            "(any case)",
            field="frames",
        )
    return dict(sorted(found.items()))


class JRDBSequence:
    """One sequence of a ``JRDBDataset``.

    frame_ids: the frames with a stitched image (or, with no images at all, an upper-velodyne
    scan), ascending. Point clouds come back in their lidar's own frame; ``frame_points``
    merges both in the base frame.
    """

    def __init__(self, dataset: JRDBDataset, name: str) -> None:
        self.dataset = dataset
        self.name = name
        images = dataset.root / "images" / "image_stitched" / name
        clouds = dataset.root / "pointclouds" / LIDARS[0] / name
        self._stitched: dict[int, Path] = {}
        if images.is_dir():
            self._stitched = _frame_files(images, IMAGE_EXTENSIONS)
            self.frame_ids = list(self._stitched)
        elif clouds.is_dir():
            self.frame_ids = list(_frame_files(clouds, (".pcd",)))
        else:
            raise FileNotFoundError(
                f"JRDB sequence '{name}' not found: neither {images} nor {clouds}"
            )
        self._timestamps: dict[int, float] | None = None
        self._pc_timestamps: dict[str, dict[int, float]] | None = None
        self._labels: dict[str, dict] = {}  # file path -> {frame: boxes}, for label_pairs

    def image_path(self, frame: int, camera: str | int = "stitched") -> Path:
        """The image file of ``frame`` as found (any of ``IMAGE_EXTENSIONS``, any case); the
        ``.jpg`` path of the layout when there is none."""
        if str(camera) == "stitched" and frame in self._stitched:
            return self._stitched[frame]
        return self.dataset.image_path(self.name, frame, camera)

    def pointcloud_path(self, frame: int, lidar: str) -> Path:
        return self.dataset.pointcloud_path(lidar, self.name, frame)

    def pointcloud(self, frame: int, lidar: str) -> PcdCloud:
        """One lidar's scan, in that lidar's frame (``.points`` (N, 3), ``.columns`` by field)."""
        return read_pcd(self.pointcloud_path(frame, lidar))

    def frame_points(self, frame: int, calib: JRDBCalibration) -> FloatArray:
        """Both velodynes of ``frame`` merged in the base frame.

        Returns (N, 5) float64 [x, y, z, intensity, lidar] with lidar 0 = upper, 1 = lower.
        Points with a non-finite coordinate (no return) are dropped, counted in a log warning.
        """
        parts = []
        for k, lidar in enumerate(LIDARS):
            path = self.pointcloud_path(frame, lidar)
            cloud = read_pcd(path)
            if "intensity" not in cloud.columns:
                raise DataFormatError(
                    path, f"missing (has {' '.join(cloud.fields)})", field="intensity"
                )
            xyz = cloud.xyz()
            finite = np.isfinite(xyz).all(axis=1)
            if not finite.all():
                log.warning(
                    "%s: dropped %d of %d points with non-finite x/y/z",
                    path,
                    (~finite).sum(),
                    len(xyz),
                )
            base = calib.lidar_to_base(lidar).apply(xyz[finite])
            intensity = cloud.columns["intensity"].astype(np.float64)[finite]
            parts.append(np.column_stack([base, intensity, np.full(len(base), float(k))]))
        return np.concatenate(parts, axis=0)

    def labels_3d(self) -> dict[int, JRDBBoxes3D]:
        return read_labels_3d(self.dataset.labels_3d_path(self.name))

    def labels_2d_stitched(self) -> dict[int, JRDBBoxes2D]:
        """{frame: 2D labels} on the stitched panorama (x2 may pass the seam)."""
        return read_labels_2d(self.dataset.labels_2d_stitched_path(self.name))

    labels_2d = labels_2d_stitched  # the older name

    def labels_2d_camera(self, index: int) -> dict[int, JRDBBoxes2D]:
        """{frame: 2D labels} of single camera ``index`` (0, 2, 4, 6, 8), raw image pixels."""
        return read_labels_2d(self.dataset.labels_2d_camera_path(self.name, index))

    def _cached(self, path: Path, reader) -> dict:
        key = str(path)
        if key not in self._labels:
            self._labels[key] = reader(path)
        return self._labels[key]

    def label_pairs(self, frame: int, camera: str | int = "stitched") -> JRDBLabelPairs:
        """``frame``'s 2D labels (``camera`` "stitched" or a single camera's index) and 3D labels,
        matched by ``label_id``; a frame missing from a file has no boxes there. Each file is
        read once per ``JRDBSequence``."""
        path_2d = (
            self.dataset.labels_2d_stitched_path(self.name)
            if camera == "stitched"
            else self.dataset.labels_2d_camera_path(self.name, int(camera))
        )
        path_3d = self.dataset.labels_3d_path(self.name)
        boxes_2d = self._cached(path_2d, read_labels_2d).get(frame, JRDBBoxes2D.empty())
        boxes_3d = self._cached(path_3d, read_labels_3d).get(frame, JRDBBoxes3D.empty())
        for path, boxes in ((path_2d, boxes_2d), (path_3d, boxes_3d)):
            twice = first_duplicate(boxes.label_id)
            if twice is not None:
                raise DataFormatError(
                    path, f"{twice!r} labels two objects", frame=frame, field="label_id"
                )
        return JRDBLabelPairs(boxes_2d, boxes_3d, correspond_2d_3d(boxes_2d, boxes_3d))

    def timestamp(self, frame: int) -> float | None:
        """Seconds of the stitched image of ``frame``; None when the sequence has no timestamps
        file; ``KeyError`` when the file does not list the frame."""
        if self._timestamps is None:
            path = self.dataset.timestamps_path(self.name)
            if not path.is_file():
                return None
            self._timestamps = read_image_timestamps(path)
        return self._timestamps[frame]

    def pointcloud_timestamp(self, frame: int, lidar: str = "upper") -> float | None:
        """Seconds of ``lidar``'s scan of ``frame`` (``frames_pc.json``); None when the sequence
        has no such file; ``KeyError`` when the file does not list the frame."""
        if self._pc_timestamps is None:
            path = self.dataset.pointcloud_timestamps_path(self.name)
            if not path.is_file():
                return None
            self._pc_timestamps = read_pointcloud_timestamps(path)
        return self._pc_timestamps[lidar_name(lidar)][frame]


def _load_timestamp_entries(path: str | Path, what: str) -> tuple[Path, list]:
    p = require_file(path, what)
    try:
        tree = json.loads(p.read_text(encoding="utf-8"))
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise DataFormatError(p, f"not valid JSON ({exc})") from None
    data = tree.get("data") if isinstance(tree, dict) else None
    if not isinstance(data, list):
        raise DataFormatError(p, "expected an object with a 'data' list", field="data")
    return p, data


def _named_timestamps(
    p: Path, data: list, list_key: str, name: str, field_prefix: str = ""
) -> dict[int, float]:
    """{frame: seconds} of the sensor ``name`` in each entry's ``list_key`` list: its url names
    the frame; entries without it fall back to their position and top-level timestamp."""
    out: dict[int, float] = {}
    for position, entry in enumerate(data):
        sensors = entry.get(list_key, []) if isinstance(entry, dict) else []
        mine = next(
            (c for c in sensors if isinstance(c, dict) and c.get("name") == name),
            None,
        )
        source = mine if mine is not None else entry
        stem = Path(str(mine.get("url", ""))).stem if mine is not None else ""
        frame = int(stem) if stem.isdigit() else position
        try:
            t = float(source["timestamp"])
        except (KeyError, TypeError, ValueError):
            raise DataFormatError(
                p,
                f"entry {position}: no numeric timestamp",
                frame=frame,
                field=f"{field_prefix}timestamp",
            ) from None
        if not np.isfinite(t):
            raise DataFormatError(
                p,
                f"entry {position}: timestamp is {t}",
                frame=frame,
                field=f"{field_prefix}timestamp",
            )
        if frame in out:
            raise DataFormatError(
                p, f"entry {position}: frame listed twice", frame=frame, field=f"{field_prefix}url"
            )
        out[frame] = t
    return out


def read_image_timestamps(
    path: str | Path, camera_name: str = STITCHED_TIMESTAMP_CAMERA
) -> dict[int, float]:
    """{frame: seconds} from a JRDB ``frames_img.json``: the ``camera_name`` entry's url names
    the frame; entries without one fall back to their position and top-level timestamp.

    camera_name: the ``name`` in each entry's ``cameras`` list; the default is the panorama's
    (single cameras' names are whatever the file lists; none were available to check).
    """
    p, data = _load_timestamp_entries(path, "JRDB image timestamps")
    return _named_timestamps(p, data, "cameras", camera_name)


def read_pointcloud_timestamps(path: str | Path) -> dict[str, dict[int, float]]:
    """{"upper_velodyne" | "lower_velodyne": {frame: seconds}} from a JRDB ``frames_pc.json``:
    each lidar's entry's url names the frame; entries without one fall back to their position
    and top-level timestamp."""
    p, data = _load_timestamp_entries(path, "JRDB point-cloud timestamps")
    return {
        lidar: _named_timestamps(p, data, "pointclouds", lidar, f"{lidar}.") for lidar in LIDARS
    }


def write_image_timestamps(path: str | Path, seq: str, timestamps: dict[int, float]) -> None:
    """Write {frame: seconds} as a JRDB ``frames_img.json`` (one ``stitched_image0`` entry each)."""
    data = [
        {
            "frame_id": int(f),
            "timestamp": float(t),
            "cameras": [
                {
                    "name": STITCHED_TIMESTAMP_CAMERA,
                    "url": f"image_stitched/{seq}/{int(f):06d}.jpg",
                    "timestamp": float(t),
                }
            ],
        }
        for f, t in sorted(timestamps.items())
    ]
    _dump_timestamps(path, data)


def write_pointcloud_timestamps(
    path: str | Path, seq: str, timestamps: dict[str, dict[int, float]]
) -> None:
    """Write {lidar: {frame: seconds}} as a JRDB ``frames_pc.json`` (one entry per frame listing
    each lidar that has it; the entry's own timestamp is the upper lidar's, else the first)."""
    frames = sorted({int(f) for stamps in timestamps.values() for f in stamps})
    data = []
    for f in frames:
        clouds = [
            {
                "name": lidar_name(lidar),
                "url": f"pointclouds/{lidar_name(lidar)}/{seq}/{f:06d}.pcd",
                "timestamp": float(stamps[f]),
            }
            for lidar, stamps in timestamps.items()
            if f in stamps
        ]
        upper = [c for c in clouds if c["name"] == LIDARS[0]]
        data.append(
            {"frame_id": f, "timestamp": (upper or clouds)[0]["timestamp"], "pointclouds": clouds}
        )
    _dump_timestamps(path, data)


def _dump_timestamps(path: str | Path, data: list) -> None:
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    p.write_text(json.dumps({"data": data}, indent=1), encoding="utf-8")

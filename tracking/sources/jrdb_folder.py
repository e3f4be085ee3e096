"""A JRDB-format sequence folder (real JRDB or the generated sample set) as a frame source.

Reads through the data engineer's readers (``tracking.io.jrdb``): the stitched panorama's file
(decoded here, so a bag made from the same bytes decodes alike), both LiDAR scans in their own
frames, the frame timestamps and the calibration (``<root>/calibration``).
"""

from __future__ import annotations

import logging
from collections.abc import Iterator
from pathlib import Path
from typing import Literal

import numpy as np

from tracking.geometry.transforms import FloatArray
from tracking.sources.frame import LIDARS, SensorFrame, SkipCounter, SourceError
from tracking.sources.images import decode_image

log = logging.getLogger(__name__)

DEFAULT_FPS = 15.0  # JRDB's frame rate, used when a sequence has no timestamps


NONFINITE_POINTS = "nonfinite_points"  # the skips key: points, not frames


class JrdbFolderSource:
    """Frames of sequence ``sequence`` under JRDB-format ``root``.

    on_bad_frame: "skip" (counted, logged) or "raise" for a frame whose image does not decode
    or whose point cloud cannot be read. A frame whose point cloud file is missing is kept
    without that scan (its detections may stay 2D-only) and counted as ``no_pointcloud``.
    calibration_dir: defaults to ``<root>/calibration``. LiDAR points with a non-finite
    coordinate are dropped and counted, per point, as ``nonfinite_points`` in ``skips``.
    """

    def __init__(
        self,
        root: str | Path,
        sequence: str,
        *,
        calibration_dir: str | Path | None = None,
        on_bad_frame: Literal["skip", "raise"] = "skip",
        frames: list[int] | None = None,
    ) -> None:
        from tracking.io.jrdb import JRDBDataset, read_jrdb_calibration

        self.root = Path(root)
        self.name = sequence
        self.dataset = JRDBDataset(self.root)
        try:
            self.seq = self.dataset.sequence(sequence)
        except FileNotFoundError as err:
            known = ", ".join(self.dataset.sequences()) if self.root.is_dir() else "none"
            raise SourceError(f"{self.root}: field 'sequence': {err}; sequences: {known}") from err
        calib = Path(calibration_dir) if calibration_dir else self.dataset.calibration_dir
        if not calib.is_dir():
            raise SourceError(f"{calib}: field 'calibration': folder not found")
        self.calibration = read_jrdb_calibration(calib)
        self.camera = self.calibration.stitched_camera()
        self.lidar_to_base = {k: self.calibration.lidar_to_base(k) for k in LIDARS}
        self.on_bad_frame = on_bad_frame
        self.frame_ids = list(self.seq.frame_ids) if frames is None else list(frames)
        self.skips = SkipCounter()

    def _timestamp(self, index: int, frame: int) -> float:
        try:
            t = self.seq.timestamp(frame)
        except KeyError:
            t = None
        # by the frame index, not the position: a subset of frames keeps its gaps in time
        return float(t) if t is not None else frame / DEFAULT_FPS

    def _clouds(self, frame: int, where: str) -> dict:
        clouds = {}
        for lidar in LIDARS:
            path = self.seq.pointcloud_path(frame, lidar)
            if not path.exists():
                self.skips.skip("no_pointcloud", f"{where}: no {lidar} scan ({path})")
                continue
            cloud = self.seq.pointcloud(frame, lidar)
            inten = cloud.columns.get("intensity")
            inten = (
                np.zeros(len(cloud)) if inten is None else np.asarray(inten, np.float64).reshape(-1)
            )
            pts = np.column_stack([cloud.xyz(), inten])
            finite = np.isfinite(pts[:, :3]).all(axis=1)
            if not finite.all():  # no-return points: dropped, counted per point for the report
                self.skips.counts[NONFINITE_POINTS] += int((~finite).sum())
            clouds[lidar] = pts[finite]
        return clouds

    def points_base(self, frame: int) -> FloatArray:
        """(N, 4) float64 [x, y, z, intensity] of frame ``frame``'s scans in the base frame, as
        the detection block sees them (``SensorFrame.points_base``), without reading the image.
        A missing scan is skipped and counted, as in iteration."""
        where = f"{self.root}/{self.name}: frame {frame}"
        blank = np.zeros((1, 1, 3), np.uint8)
        clouds = self._clouds(frame, where)
        return SensorFrame(self.name, frame, 0.0, blank, clouds).points_base(self.lidar_to_base)

    def __iter__(self) -> Iterator[SensorFrame]:
        for index, frame in enumerate(self.frame_ids):
            path = Path(self.seq.image_path(frame, "stitched"))
            where = f"{path}: frame {frame}"
            try:
                if not path.exists():
                    raise SourceError(f"{where}: field 'image': file not found")
                data = path.read_bytes()
                image = decode_image(data, where)
                clouds = self._clouds(frame, f"{self.root}/{self.name}: frame {frame}")
            except ValueError as err:  # SourceError and the readers' JRDBError
                if self.on_bad_frame == "raise":
                    raise
                self.skips.skip("bad_frame", str(err))
                continue
            yield SensorFrame(self.name, frame, self._timestamp(index, frame), image, clouds, data)
        if self.skips.counts[NONFINITE_POINTS]:
            log.warning(
                "%s/%s: dropped %d LiDAR points with a non-finite coordinate (%s)",
                self.root,
                self.name,
                self.skips.counts[NONFINITE_POINTS],
                NONFINITE_POINTS,
            )

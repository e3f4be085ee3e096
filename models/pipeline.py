"""JRMOT as a Python object: an exported bundle's detection block and the JPDA tracker, frame by frame.

    pipeline = Pipeline.from_bundle("bundle", calibration="data/sample_jrdb/calibration")
    for frame in source:              # tracking.sources.frame.SensorFrame (panorama + LiDAR scans)
        tracks = pipeline.step(frame)  # tracking.types.TrackSet: ids, boxes (base frame), ...

The same stages as ``jrmot-track raw`` (``models.stages.build_block`` and
``tracking.pipeline.tracker_setup.make_tracker``), for a robot's loop or a notebook instead of
files. One pipeline tracks one sequence at a time; ``reset()`` starts the next.
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import torch

from models.fusion.calibration import calibrated_preset
from models.stages import build_block, resolve_device
from tracking.geometry.projection import CylindricalCamera
from tracking.geometry.transforms import RigidTransform
from tracking.io.jrdb import JRDBCalibration, read_jrdb_calibration
from tracking.pipeline.detection_block import DetectionBlock, FrameDetections, PipelineError
from tracking.pipeline.stages import Detector2D, FrameDetector2D, StageTimer
from tracking.pipeline.tracker_setup import make_tracker
from tracking.sources.frame import LIDARS, SensorFrame
from tracking.tracker import Tracker
from tracking.types import TrackSet

# a JRDB calibration folder (``<root>/calibration``) or the calibration read from one
Calibration = JRDBCalibration | str | os.PathLike[str]


def read_calibration(calibration: Calibration) -> JRDBCalibration:
    if isinstance(calibration, JRDBCalibration):
        return calibration
    path = Path(calibration)
    if not path.is_dir():
        raise PipelineError(
            f"{path}: field 'calibration': folder not found (a JRDB calibration folder, "
            f"e.g. <root>/calibration with cameras.yaml and lidars.yaml)"
        )
    return read_jrdb_calibration(path)


@dataclass
class Pipeline:
    """Detection block + tracker of one rig (the stitched panorama and the two LiDARs).

    camera: the panorama's cylindrical model; lidar_to_base: each LiDAR's frame -> the base
    frame (x forward, y left, z up, metres). timer: per-stage latency over every ``step``.
    """

    block: DetectionBlock
    tracker: Tracker
    camera: CylindricalCamera
    lidar_to_base: Mapping[str, RigidTransform]
    device: torch.device
    timer: StageTimer = field(default_factory=StageTimer)

    @classmethod
    def from_bundle(
        cls,
        bundle_dir: str | os.PathLike[str],
        calibration: Calibration,
        *,
        device: str | torch.device = "auto",
        preset: str | os.PathLike[str] = "jrdb",
        overrides: Mapping[str, Any] | None = None,
        score_threshold: float | None = None,
        appearance: str = "fused",
        detector: Detector2D | FrameDetector2D | None = None,
    ) -> Pipeline:
        """The bundle's detector, re-id, F-PointNet and fusion models on ``device`` ("auto": the
        GPU when torch sees one) and a tracker from ``preset`` (``tracking/presets`` name or a
        YAML path) with dotted ``overrides`` ({"lifecycle.n_init": 2}); a preset with
        ``association.appearance_calibration: bundle`` takes the appearance cost's numbers from
        the bundle's fit for ``appearance`` (``models.fusion.calibration``).

        appearance: the feature 3D detections carry, "fused" (the paper), "reid" or "f3d".
        detector: your own 2D detector instead of the bundle's (``image -> (boxes (N, 4) xyxy
            panorama pixels, scores (N,))``, a ``tracking.pipeline.stages.Detector2D``); the bundle
            then needs no detector.
        """
        calib = read_calibration(calibration)
        dev = resolve_device(device) if isinstance(device, str) else device
        block = build_block(
            Path(bundle_dir),
            device=dev,
            detector="bundle" if detector is None else "labels",  # "labels": a placeholder
            appearance=appearance,
            score_threshold=score_threshold,
        )
        if detector is not None:
            block.detector = detector
        camera = calib.stitched_camera()
        _, ov = calibrated_preset(preset, overrides, bundle_dir, appearance)
        tracker = make_tracker(camera, str(preset), ov)
        lidar_to_base = {k: calib.lidar_to_base(k) for k in LIDARS}
        return cls(block, tracker, camera, lidar_to_base, dev)

    def detect(self, frame: SensorFrame) -> FrameDetections:
        """The detection block alone on one frame (panorama pixels, base-frame 3D boxes).

        It draws F-PointNet's point samples from the pipeline's generator as ``step`` does, so
        calling both on a frame changes what later frames sample."""
        points = frame.points_base(self.lidar_to_base)
        where = f"{frame.sequence}: frame {frame.frame}"
        return self.block(frame.image, points, self.camera, self.timer, where, frame.frame)

    def step(self, frame: SensorFrame) -> TrackSet:
        """Detect and track one frame (frame indices strictly increase within a sequence)."""
        with self.timer.time("frame"):
            detections = self.detect(frame)
            with self.timer.time("track"):
                return self.tracker.step(detections.to_frame_input(frame.frame, frame.timestamp))

    def reset(self) -> None:
        """Start a new sequence: no tracks, ids from 1 again; the models stay loaded."""
        self.tracker.reset()

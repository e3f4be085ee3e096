"""Run the detection block and the tracker over one frame source; collect and write the tracks.

Outputs of a sequence are written atomically (temporary file, then rename) once the sequence is
done, so a crash in sequence k leaves sequences 0..k-1 complete and nothing half-written.
"""

from __future__ import annotations

import json
import logging
import os
import tempfile
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Protocol

import numpy as np

from tracking.geometry.transforms import FloatArray
from tracking.pipeline.detection_block import DetectionBlock
from tracking.pipeline.panorama_check import check_panorama_size, frame_image_name
from tracking.pipeline.stages import StageTimer
from tracking.progress import progress_bar
from tracking.sources.frame import FrameSource

log = logging.getLogger(__name__)


class StreamingTracker(Protocol):
    """``tracking.tracker.Tracker``: ``step(FrameInput) -> TrackSet``."""

    def step(self, frame): ...


@dataclass
class SequenceTracks:
    """All output tracks of a sequence, one row per (frame, track), base frame.

    frames, ids: (R,) int64. boxes: (R, 7) float64 [x, y, z, l, w, h, yaw]. boxes2d: (R, 4) float64
    panorama xyxy (NaN where not projectable). scores: (R,) float64.
    """

    sequence: str
    frames: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))
    ids: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))
    boxes: FloatArray = field(default_factory=lambda: np.zeros((0, 7)))
    boxes2d: FloatArray = field(default_factory=lambda: np.zeros((0, 4)))
    scores: FloatArray = field(default_factory=lambda: np.zeros(0))
    frame_ids: list[int] = field(
        default_factory=list
    )  # every frame processed, with or without tracks

    @staticmethod
    def from_tracksets(sequence: str, tracksets: Iterable, frame_ids: list[int]) -> SequenceTracks:
        ts = list(tracksets)
        if not ts:
            return SequenceTracks(sequence, frame_ids=list(frame_ids))
        return SequenceTracks(
            sequence,
            np.concatenate([np.full(len(t), t.frame, np.int64) for t in ts]),
            np.concatenate([np.asarray(t.ids, np.int64) for t in ts]),
            np.concatenate([np.asarray(t.boxes, np.float64).reshape(-1, 7) for t in ts]),
            np.concatenate([np.asarray(t.boxes2d, np.float64).reshape(-1, 4) for t in ts]),
            np.concatenate([np.asarray(t.scores, np.float64) for t in ts]),
            list(frame_ids),
        )

    def at(self, frame: int) -> np.ndarray:
        return np.flatnonzero(self.frames == frame)

    def save_npz(self, path: Path) -> None:
        def write(p: Path) -> None:
            with open(p, "wb") as f:
                np.savez(
                    f,
                    sequence=self.sequence,
                    frames=self.frames,
                    ids=self.ids,
                    boxes=self.boxes,
                    boxes2d=self.boxes2d,
                    scores=self.scores,
                    frame_ids=np.asarray(self.frame_ids, np.int64),
                )

        atomic_write(path, write)

    @staticmethod
    def load_npz(path: Path) -> SequenceTracks:
        with np.load(path) as z:
            return SequenceTracks(
                str(z["sequence"]),
                z["frames"],
                z["ids"],
                z["boxes"],
                z["boxes2d"],
                z["scores"],
                z["frame_ids"].tolist(),
            )


def _umask() -> int:
    """The process umask (reading it means setting it: put straight back)."""
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def atomic_write(path: Path, write: Callable[[Path], object]) -> None:
    """Call ``write(tmp)`` on a temporary file next to ``path``, then rename it over ``path``
    (whatever ``write`` returns, e.g. a byte count, is ignored). The file gets the mode a plain
    ``open`` would give (0666 less the umask), not mkstemp's 0600."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", dir=path.parent)
    os.close(fd)
    try:
        os.chmod(tmp, 0o666 & ~_umask())  # mkstemp makes 0600; a result file is 0644-ish
        write(Path(tmp))
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)


def atomic_write_text(path: Path, text: str) -> None:
    atomic_write(path, lambda p: p.write_text(text))


@dataclass
class SequenceReport:
    """What happened in one sequence: frame/detection counts, skips, per-stage latency."""

    sequence: str
    frames: int
    detections: int
    detections_3d: int
    tracks_out: int
    skips: dict[str, int]
    latency_ms: dict[str, dict[str, float]]
    seconds: float

    def as_dict(self) -> dict:
        d = dict(self.__dict__)
        d["fps"] = self.frames / self.seconds if self.seconds > 0 else None
        return d


def run_sequence(
    source: FrameSource,
    block: DetectionBlock,
    tracker: StreamingTracker,
    *,
    pictures: Callable | None = None,
    timer: StageTimer | None = None,
    keep_detections: bool = False,
    progress: bool = False,
) -> tuple[SequenceTracks, SequenceReport, list | None]:
    """Detect and track every frame of ``source``; ``pictures(frame, image, points, trackset)`` per frame.

    ``progress``: a per-frame bar with the frame rate on stderr (``tracking.progress``; drawn only
    when stderr is a terminal).

    A panorama of another size than ``source.camera`` is a ``PanoramaCalibrationError`` naming
    the image (whatever ``on_bad_frame`` says: it is the calibration that does not fit).

    Returns the tracks, the report and (with ``keep_detections``) each frame's ``FrameDetections``.
    """
    import time

    timer = timer or StageTimer()
    tracksets, frame_ids, kept = [], [], []
    n_det = n_det3 = 0
    t0 = time.perf_counter()
    with progress_bar(_frame_count(source), source.name, "frames", enabled=progress) as advance:
        for sf in source:
            where = f"{source.name}: frame {sf.frame}"
            # frames of another size than calibrated would put every 3D box off: refuse them
            check_panorama_size(
                sf.image, source.camera, frame_image_name(source, sf.sequence, sf.frame)
            )
            with timer.time("frame"):
                points = sf.points_base(source.lidar_to_base)
                dets = block(sf.image, points, source.camera, timer, where, sf.frame)
                with timer.time("track"):
                    ts = tracker.step(dets.to_frame_input(sf.frame, sf.timestamp))
            n_det += len(dets)
            n_det3 += int(dets.has3d.sum())
            tracksets.append(ts)
            frame_ids.append(sf.frame)
            if keep_detections:
                kept.append(replace(dets, timestamp=sf.timestamp))
            if pictures is not None:
                pictures(sf.frame, sf.image, points, ts)
            advance()
    seconds = time.perf_counter() - t0
    tracks = SequenceTracks.from_tracksets(source.name, tracksets, frame_ids)
    report = SequenceReport(
        source.name,
        len(frame_ids),
        n_det,
        n_det3,
        len(tracks.ids),
        source.skips.as_dict(),
        timer.summary_ms(),
        seconds,
    )
    log.info(
        "%s: %d frames, %d detections (%d 3D), %.1f fps",
        source.name,
        report.frames,
        n_det,
        n_det3,
        report.frames / max(seconds, 1e-9),
    )
    return tracks, report, (kept if keep_detections else None)


def _frame_count(source) -> int | None:
    """The source's frame count when it knows it (a JRDB folder lists its ``frame_ids``; a bag
    does not: the bar then counts without a total)."""
    frame_ids = getattr(source, "frame_ids", None)
    return len(frame_ids) if frame_ids is not None else None


def write_report(path: Path, reports: list[SequenceReport], extra: dict | None = None) -> None:
    """timings.json: per-sequence reports (latency per stage in ms) and totals."""
    frames = sum(r.frames for r in reports)
    secs = sum(r.seconds for r in reports)
    body = {
        "sequences": [r.as_dict() for r in reports],
        "total": {"frames": frames, "seconds": secs, "fps": frames / secs if secs > 0 else None},
        **(extra or {}),
    }
    atomic_write_text(path, json.dumps(body, indent=2))

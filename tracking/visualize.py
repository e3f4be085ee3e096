"""Pictures of tracks: a bird's-eye view over the LiDAR points, and the panorama with 2D boxes.

Bird's-eye view: base frame (x forward, y left), the robot at the image centre, x pointing up the
image and y to the left; ``extent_m`` metres from the centre to each edge. Colours follow track
ids. Images are (H, W, 3) uint8 RGB; written as PNG (and optionally an mp4 through OpenCV).
"""

from __future__ import annotations

import colorsys
import logging
from collections import deque
from dataclasses import dataclass, field
from pathlib import Path

import cv2
import numpy as np
from numpy.typing import NDArray

from tracking.geometry.boxes import bev_corners
from tracking.geometry.transforms import FloatArray

log = logging.getLogger(__name__)


def id_colour(track_id: int) -> tuple[int, int, int]:
    """A stable, well-spread RGB colour per id (golden-ratio hue steps)."""
    hue = (int(track_id) * 0.618033988749895) % 1.0
    r, g, b = colorsys.hsv_to_rgb(hue, 0.85, 1.0)
    return int(r * 255), int(g * 255), int(b * 255)


@dataclass
class TrailBook:
    """The last ``length`` bird's-eye positions (x, y) per track id, for trails."""

    length: int = 30
    trails: dict[int, deque] = field(default_factory=dict)

    def update(self, ids: NDArray, xy: FloatArray) -> None:
        for i, p in zip(np.asarray(ids).tolist(), np.asarray(xy).reshape(-1, 2), strict=True):
            self.trails.setdefault(int(i), deque(maxlen=self.length)).append(
                (float(p[0]), float(p[1]))
            )


@dataclass(frozen=True)
class BevView:
    """Metric bird's-eye raster: base-frame (x, y) metres -> pixel (col, row)."""

    extent_m: float = 15.0
    px_per_m: float = 25.0

    @property
    def size(self) -> int:
        return int(round(2 * self.extent_m * self.px_per_m))

    def to_px(self, xy: FloatArray) -> NDArray[np.int32]:
        xy = np.asarray(xy, dtype=np.float64).reshape(-1, 2)
        c = self.size / 2.0
        col = c - xy[:, 1] * self.px_per_m
        row = c - xy[:, 0] * self.px_per_m
        return np.round(np.stack([col, row], axis=1)).astype(np.int32)


def render_bev(
    points: FloatArray,
    ids: NDArray,
    boxes: FloatArray,
    trails: TrailBook | None = None,
    view: BevView | None = None,
    title: str = "",
) -> NDArray[np.uint8]:
    """Points (P, C>=3, xyz first) and track boxes (K, 7), both base frame, -> (S, S, 3) uint8 RGB."""
    view = view or BevView()
    s = view.size
    img = np.full((s, s, 3), 18, np.uint8)
    for r in range(5, int(view.extent_m) + 1, 5):  # range rings every 5 m
        cv2.circle(img, (s // 2, s // 2), int(r * view.px_per_m), (45, 45, 45), 1, cv2.LINE_AA)
    pts = np.asarray(points, dtype=np.float64)
    pts = pts[:, :3] if pts.ndim == 2 else pts.reshape(-1, 3)
    if len(pts):
        px = view.to_px(pts[:, :2])
        ok = (px >= 0).all(axis=1) & (px < s).all(axis=1)
        z = np.clip((pts[ok, 2] + 1.0) / 3.0, 0.0, 1.0)
        shade = (90 + 150 * z).astype(np.uint8)
        img[px[ok, 1], px[ok, 0]] = np.stack([shade, shade, shade], axis=1)
    cv2.drawMarker(img, (s // 2, s // 2), (255, 255, 255), cv2.MARKER_TRIANGLE_UP, 12, 2)
    b = np.asarray(boxes, dtype=np.float64).reshape(-1, 7)
    for tid, corners in zip(np.asarray(ids).tolist(), bev_corners(b), strict=True):
        col = id_colour(tid)
        if trails is not None and tid in trails.trails and len(trails.trails[tid]) > 1:
            tr = view.to_px(np.asarray(trails.trails[tid]))
            cv2.polylines(img, [tr.reshape(-1, 1, 2)], False, col, 1, cv2.LINE_AA)
        poly = view.to_px(corners)
        cv2.polylines(img, [poly.reshape(-1, 1, 2)], True, col, 2, cv2.LINE_AA)
        head = view.to_px(corners[[0, 3]].mean(axis=0, keepdims=True))[0]  # front edge midpoint
        cv2.line(img, tuple(poly.mean(axis=0).astype(int)), tuple(head), col, 1, cv2.LINE_AA)
        x0, y0 = poly.min(axis=0)
        cv2.putText(
            img,
            str(tid),
            (int(x0), int(y0) - 3),
            cv2.FONT_HERSHEY_SIMPLEX,
            0.45,
            col,
            1,
            cv2.LINE_AA,
        )
    if title:
        cv2.putText(
            img, title, (8, 20), cv2.FONT_HERSHEY_SIMPLEX, 0.55, (230, 230, 230), 1, cv2.LINE_AA
        )
    return img


def render_panorama(
    image: NDArray[np.uint8], ids: NDArray, boxes2d: FloatArray, title: str = ""
) -> NDArray[np.uint8]:
    """Panorama (H, W, 3) RGB with (K, 4) xyxy boxes and ids; a box across the seam is drawn on both sides."""
    img = np.ascontiguousarray(image.copy())
    w = img.shape[1]
    for tid, box in zip(
        np.asarray(ids).tolist(), np.asarray(boxes2d, dtype=np.float64).reshape(-1, 4), strict=True
    ):
        if not np.isfinite(box).all():
            continue
        col = id_colour(tid)
        for shift in (0.0, -float(w)) if box[2] > w else (0.0,):
            x1, y1, x2, y2 = (box + [shift, 0, shift, 0]).round().astype(int)
            cv2.rectangle(img, (x1, y1), (x2, y2), col, 2)
            cv2.putText(
                img,
                str(tid),
                (x1 + 2, max(y1 - 4, 12)),
                cv2.FONT_HERSHEY_SIMPLEX,
                0.5,
                col,
                1,
                cv2.LINE_AA,
            )
    if title:
        cv2.putText(
            img, title, (8, 20), cv2.FONT_HERSHEY_SIMPLEX, 0.6, (255, 255, 255), 2, cv2.LINE_AA
        )
    return img


class VideoSink:
    """An mp4 (``mp4v``) written through OpenCV; if the codec is unavailable, logs once and does nothing."""

    def __init__(self, path: str | Path, fps: float) -> None:
        self.path = Path(path)
        self.fps = fps
        self.writer: cv2.VideoWriter | None = None
        self.failed = False
        self.frames = 0

    def write(self, image_rgb: NDArray[np.uint8]) -> None:
        if self.failed:
            return
        h, w = image_rgb.shape[:2]
        if self.writer is None:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            self.writer = cv2.VideoWriter(
                str(self.path), cv2.VideoWriter.fourcc(*"mp4v"), self.fps, (w, h)
            )
            if not self.writer.isOpened():
                log.warning("%s: OpenCV cannot write mp4 here; PNGs only", self.path)
                self.failed, self.writer = True, None
                return
        self.writer.write(np.ascontiguousarray(image_rgb[:, :, ::-1]))
        self.frames += 1

    def close(self) -> Path | None:
        if self.writer is not None:
            self.writer.release()
            self.writer = None
        return self.path if self.frames and not self.failed else None


def write_png(path: Path, image_rgb: NDArray[np.uint8]) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    if not cv2.imwrite(str(path), np.ascontiguousarray(image_rgb[:, :, ::-1])):
        raise OSError(f"{path}: OpenCV could not write the PNG")


@dataclass
class PictureWriter:
    """Writes per-frame pictures of one sequence under ``out_dir`` (flags choose which).

    bev/NNNNNN.png, panorama/NNNNNN.png and, with ``mp4``, bev.mp4 / panorama.mp4.
    """

    out_dir: Path
    bev: bool = True
    panorama: bool = True
    mp4: bool = False
    fps: float = 15.0
    view: BevView = field(default_factory=BevView)
    trails: TrailBook = field(default_factory=TrailBook)
    _videos: dict[str, VideoSink] = field(default_factory=dict)

    def __call__(self, frame: int, image: NDArray[np.uint8], points: FloatArray, tracks) -> None:
        """tracks: a ``TrackSet`` (ids (K,), boxes (K, 7) base frame, boxes2d (K, 4))."""
        self.trails.update(tracks.ids, tracks.boxes[:, :2])
        pics = {}
        if self.bev:
            pics["bev"] = render_bev(
                points, tracks.ids, tracks.boxes, self.trails, self.view, f"frame {frame}"
            )
        if self.panorama:
            pics["panorama"] = render_panorama(image, tracks.ids, tracks.boxes2d, f"frame {frame}")
        for kind, pic in pics.items():
            write_png(Path(self.out_dir) / kind / f"{frame:06d}.png", pic)
            if self.mp4:
                self._videos.setdefault(
                    kind, VideoSink(Path(self.out_dir) / f"{kind}.mp4", self.fps)
                ).write(pic)

    def close(self) -> list[Path]:
        return [p for p in (v.close() for v in self._videos.values()) if p is not None]

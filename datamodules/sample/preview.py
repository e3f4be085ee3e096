"""A picture of one generated frame: the panorama with 2D boxes and ids over a bird's-eye view of
both LiDAR scans (base frame) with the 3D boxes."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

from datamodules.sample.rig import JRDB_LIDARS
from datamodules.sample.sequence import FrameData
from tracking.geometry.boxes import bev_corners


def _colour(pid: int) -> tuple[int, int, int]:
    rng = np.random.default_rng(int(pid))
    c = rng.integers(60, 256, 3)
    return int(c[0]), int(c[1]), int(c[2])


def panorama_with_boxes(frame: FrameData, scale: float = 1.0) -> np.ndarray:
    """(H, W, 3) BGR panorama with each 2D box (drawn twice across the seam) and its id."""
    img = frame.image
    if scale != 1.0:
        img = cv2.resize(img, None, fx=scale, fy=scale, interpolation=cv2.INTER_NEAREST)
    img = img.copy()
    w = frame.image.shape[1]
    lab = frame.labels_2d
    for pid, box, occ in zip(lab.ids, lab.boxes, lab.occlusion, strict=True):
        for shift in (0.0, -w) if box[2] > w else (0.0,):
            x1, y1, x2, y2 = ((box + [shift, 0, shift, 0]) * scale).round().astype(int)
            cv2.rectangle(img, (x1, y1), (x2 - 1, y2 - 1), _colour(pid), 1)
            cv2.putText(
                img, f"{pid}{'*' * int(occ)}", (x1, max(y1 - 2, 9)), cv2.FONT_HERSHEY_SIMPLEX,
                0.35, _colour(pid), 1, cv2.LINE_AA,
            )  # fmt: skip
    return img


def birds_eye(frame: FrameData, width: int = 1200, height: int = 600, px_per_m: float = 20.0):
    """(height, width, 3) BGR bird's-eye view of the base frame: x forward is up, y left is left.

    Points are grey (upper scanner) / blue (lower), red/green where they hit a labelled person.
    """
    img = np.full((height, width, 3), 25, np.uint8)
    cx, cy = width / 2, height / 2

    def to_px(xy: np.ndarray) -> np.ndarray:
        return np.stack([cx - xy[..., 1] * px_per_m, cy - xy[..., 0] * px_per_m], axis=-1)

    for r in (5, 10, 15, 20, 25):
        cv2.circle(img, (int(cx), int(cy)), int(r * px_per_m), (55, 55, 55), 1)
    for mount, base_col in zip(JRDB_LIDARS, ((170, 170, 170), (230, 150, 60)), strict=True):
        s = frame.scans[mount.name]
        pts = mount.to_base().apply(s.points)
        px = to_px(pts[:, :2]).round().astype(int)
        ok = (px[:, 0] >= 0) & (px[:, 0] < width) & (px[:, 1] >= 0) & (px[:, 1] < height)
        col = np.where((s.owner > 0)[:, None], (60, 60, 255), base_col).astype(np.uint8)
        img[px[ok, 1], px[ok, 0]] = col[ok]
    lab = frame.labels_3d
    for pid, corners in zip(lab.ids, bev_corners(lab.boxes), strict=True):
        poly = to_px(corners).round().astype(np.int32)
        cv2.polylines(img, [poly], True, _colour(pid), 1, cv2.LINE_AA)
        front = to_px(corners[[0, 3]].mean(axis=0)).round().astype(int)
        centre = to_px(corners.mean(axis=0)).round().astype(int)
        cv2.line(img, tuple(centre), tuple(front), _colour(pid), 1)
        cv2.putText(
            img, str(pid), (int(poly[:, 0].max()) + 2, int(poly[:, 1].min())),
            cv2.FONT_HERSHEY_SIMPLEX, 0.4, _colour(pid), 1, cv2.LINE_AA,
        )  # fmt: skip
    cv2.drawMarker(img, (int(cx), int(cy)), (0, 255, 255), cv2.MARKER_TRIANGLE_UP, 10, 2)
    return img


def write_preview(path: str | Path, frame: FrameData) -> Path:
    """Write the panorama (scaled to 1200 px wide) above the bird's-eye view as a PNG."""
    pano = panorama_with_boxes(frame, scale=1200 / frame.image.shape[1])
    bev = birds_eye(frame, width=pano.shape[1])
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    if not cv2.imwrite(str(out), np.concatenate([pano, bev], axis=0)):
        raise OSError(f"could not write the preview PNG {out}")
    return out

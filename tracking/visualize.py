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


GT_COLOUR = (255, 255, 255)  # ground truth overlays (RGB)
DET_COLOUR = (255, 170, 0)  # raw detections overlays (RGB)
MISS_COLOUR = (110, 30, 30)  # id timeline: a ground-truth person no track covers
ABSENT_COLOUR = (18, 18, 18)  # background of the BEV and of the id timeline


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
    gt_boxes: FloatArray | None = None,
    det_boxes: FloatArray | None = None,
) -> NDArray[np.uint8]:
    """Points (P, C>=3, xyz first) and track boxes (K, 7), both base frame, -> (S, S, 3) uint8 RGB.

    On request, ground-truth boxes (G, 7) in ``GT_COLOUR`` and raw detections (D, 7) in
    ``DET_COLOUR`` (base frame, 1 px outlines under the tracks; NaN rows are skipped).
    """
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
    for extra, colour in ((gt_boxes, GT_COLOUR), (det_boxes, DET_COLOUR)):
        if extra is not None:
            _outline_bev(img, view, extra, colour)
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


def _outline_bev(img: NDArray[np.uint8], view: BevView, boxes: FloatArray, colour) -> None:
    b = np.asarray(boxes, dtype=np.float64).reshape(-1, 7)
    b = b[np.isfinite(b).all(axis=1)]
    for corners in bev_corners(b):
        poly = view.to_px(corners)
        cv2.polylines(img, [poly.reshape(-1, 1, 2)], True, colour, 1, cv2.LINE_8)


def render_panorama(
    image: NDArray[np.uint8],
    ids: NDArray,
    boxes2d: FloatArray,
    title: str = "",
    gt_boxes2d: FloatArray | None = None,
    det_boxes2d: FloatArray | None = None,
) -> NDArray[np.uint8]:
    """Panorama (H, W, 3) RGB with (K, 4) xyxy boxes and ids; a box across the seam is drawn on both sides.

    On request, ground-truth (G, 4) and raw-detection (D, 4) xyxy boxes as 1 px outlines in
    ``GT_COLOUR`` / ``DET_COLOUR`` under the tracks (NaN rows skipped).
    """
    img = np.ascontiguousarray(image.copy())
    w = img.shape[1]
    for extra, colour in ((gt_boxes2d, GT_COLOUR), (det_boxes2d, DET_COLOUR)):
        for box in np.asarray(extra if extra is not None else [], np.float64).reshape(-1, 4):
            if np.isfinite(box).all():
                for shift in (0.0, -float(w)) if box[2] > w else (0.0,):
                    x1, y1, x2, y2 = (box + [shift, 0, shift, 0]).round().astype(int)
                    cv2.rectangle(img, (x1, y1), (x2, y2), colour, 1, cv2.LINE_8)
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


# H.264 first (plays in browsers); OpenCV's pip wheels often lack an encoder for it, then MPEG-4
VIDEO_CODECS = ("avc1", "mp4v")


class VideoSink:
    """An mp4 written through OpenCV: H.264 (``avc1``) where the codec is available, else
    ``mp4v`` (logged once); if neither opens, logs once and does nothing.

    ``codec`` says which fourcc was used (None before the first frame or when none opened).
    """

    def __init__(
        self, path: str | Path, fps: float, codecs: tuple[str, ...] = VIDEO_CODECS
    ) -> None:
        self.path = Path(path)
        self.fps = fps
        self.codecs = codecs
        self.codec: str | None = None
        self.writer: cv2.VideoWriter | None = None
        self.failed = False
        self.frames = 0

    def _open(self, w: int, h: int) -> None:
        self.path.parent.mkdir(parents=True, exist_ok=True)
        for codec in self.codecs:
            writer = cv2.VideoWriter(
                str(self.path), cv2.VideoWriter.fourcc(*codec), self.fps, (w, h)
            )
            if writer.isOpened():
                if codec != self.codecs[0]:
                    log.warning(
                        "%s: no %s encoder in this OpenCV; writing %s instead",
                        self.path,
                        self.codecs[0],
                        codec,
                    )
                self.writer, self.codec = writer, codec
                return
            writer.release()
        log.warning(
            "%s: OpenCV cannot write mp4 here (tried %s); PNGs only", self.path, self.codecs
        )
        self.failed = True

    def write(self, image_rgb: NDArray[np.uint8]) -> None:
        if self.failed:
            return
        h, w = image_rgb.shape[:2]
        if self.writer is None:
            self._open(w, h)
            if self.writer is None:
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


# --------------------------------------------------------------------- whole-sequence pictures


def positions_by_id(frames: NDArray, ids: NDArray, xy: FloatArray) -> dict[int, FloatArray]:
    """{id: (N, 2) base-frame (x, y) in frame order} from per-row (frame, id, xy)."""
    frames, ids = np.asarray(frames, np.int64), np.asarray(ids, np.int64)
    xy = np.asarray(xy, np.float64).reshape(-1, 2)
    order = np.lexsort((frames, ids))
    out: dict[int, FloatArray] = {}
    for i in np.unique(ids):
        rows = order[ids[order] == i]
        out[int(i)] = xy[rows]
    return out


def render_trajectories(
    tracks: dict[int, FloatArray],
    gt: dict[int, FloatArray] | None = None,
    view: BevView | None = None,
    title: str = "",
) -> NDArray[np.uint8]:
    """Whole-sequence paths in the base frame (BEV raster of ``view``): ground truth as 3 px grey
    lines, tracks as 1 px lines in their id colour with a dot at the start and the id at the end.
    With ego-motion the base frame moves: paths are where people were relative to the robot."""
    view = view or BevView()
    s = view.size
    img = np.full((s, s, 3), ABSENT_COLOUR[0], np.uint8)
    for r in range(5, int(view.extent_m) + 1, 5):
        cv2.circle(img, (s // 2, s // 2), int(r * view.px_per_m), (45, 45, 45), 1, cv2.LINE_8)
    for xy in (gt or {}).values():
        if len(xy) > 1:
            cv2.polylines(
                img, [view.to_px(xy).reshape(-1, 1, 2)], False, GT_TRAJ_COLOUR, 3, cv2.LINE_8
            )
    for tid, xy in tracks.items():
        col = id_colour(tid)
        px = view.to_px(xy)
        if len(px) > 1:
            cv2.polylines(img, [px.reshape(-1, 1, 2)], False, col, 1, cv2.LINE_8)
        if len(px):
            cv2.circle(img, (int(px[0, 0]), int(px[0, 1])), 3, col, -1, cv2.LINE_8)
            cv2.putText(img, str(tid), (int(px[-1, 0]) + 3, int(px[-1, 1])),
                        cv2.FONT_HERSHEY_SIMPLEX, 0.35, col, 1, cv2.LINE_AA)  # fmt: skip
    cv2.drawMarker(img, (s // 2, s // 2), (255, 255, 255), cv2.MARKER_TRIANGLE_UP, 12, 2)
    if title:
        cv2.putText(img, title, (8, 20), cv2.FONT_HERSHEY_SIMPLEX, 0.55, (230, 230, 230), 1,
                    cv2.LINE_AA)  # fmt: skip
    return img


GT_TRAJ_COLOUR = (120, 120, 120)
TIMELINE_MISS = -1  # id timeline cell: the person is labelled, no track covers them
TIMELINE_ABSENT = -2  # id timeline cell: no label of the person in this frame


def match_tracks_to_gt(
    gt_ids: NDArray, gt_xy: FloatArray, track_ids: NDArray, track_xy: FloatArray, max_dist: float
) -> dict[int, int]:
    """{gt id: track id} of one frame: Hungarian on bird's-eye centre distance (metres, base
    frame), pairs farther than ``max_dist`` left out. A picture aid, not the metrics' matching
    (those use 3D IoU over the whole sequence)."""
    from scipy.optimize import linear_sum_assignment

    g = np.asarray(gt_xy, np.float64).reshape(-1, 2)
    t = np.asarray(track_xy, np.float64).reshape(-1, 2)
    if not len(g) or not len(t):
        return {}
    cost = np.linalg.norm(g[:, None] - t[None], axis=2)
    rows, cols = linear_sum_assignment(np.where(cost <= max_dist, cost, 1e6))
    ok = cost[rows, cols] <= max_dist
    gi, ti = np.asarray(gt_ids), np.asarray(track_ids)
    return {int(gi[r]): int(ti[c]) for r, c in zip(rows[ok], cols[ok], strict=True)}


def id_timeline(
    frames: list[int],
    gt: dict[int, tuple[NDArray, FloatArray]],
    tracks: dict[int, tuple[NDArray, FloatArray]],
    max_dist: float = 1.0,
) -> tuple[list[int], NDArray[np.int64]]:
    """Which track covers which ground-truth person when.

    gt / tracks: frame -> (ids (N,), base-frame xy (N, 2)). Returns the ground-truth ids ordered
    by first appearance and a (G, F) grid over ``frames``: the covering track id, TIMELINE_MISS
    or TIMELINE_ABSENT.
    """
    empty = (np.zeros(0, np.int64), np.zeros((0, 2)))
    first: dict[int, int] = {}
    for k, f in enumerate(frames):
        for i in gt.get(f, empty)[0]:
            first.setdefault(int(i), k)
    order = sorted(first, key=lambda i: (first[i], i))
    row = {i: r for r, i in enumerate(order)}
    grid = np.full((len(order), len(frames)), TIMELINE_ABSENT, np.int64)
    for k, f in enumerate(frames):
        gi, gxy = gt.get(f, empty)
        ti, txy = tracks.get(f, empty)
        match = match_tracks_to_gt(gi, gxy, ti, txy, max_dist)
        for i in np.asarray(gi).tolist():
            grid[row[int(i)], k] = match.get(int(i), TIMELINE_MISS)
    return order, grid


def render_id_timeline(
    gt_ids: list[int],
    grid: NDArray[np.int64],
    cell_w: int = 2,
    row_h: int = 8,
    margin: int = 44,
    title: str = "",
) -> NDArray[np.uint8]:
    """The id timeline as an image: one row per ground-truth person (its id in the left margin),
    one ``cell_w`` px column per frame, ``row_h`` px rows below a ``margin`` px header. A cell is
    the covering track's colour, MISS_COLOUR when no track covers a labelled person, the
    background when the person is not labelled; a 1 px white tick marks an identity switch (the
    covering track differs from the previous covering track)."""
    g, f = grid.shape
    h, w = margin + g * row_h, margin + f * cell_w
    img = np.full((h, w, 3), ABSENT_COLOUR[0], np.uint8)
    for r in range(g):
        y0 = margin + r * row_h
        last = None
        for k in range(f):
            v = int(grid[r, k])
            if v == TIMELINE_ABSENT:
                continue
            x0 = margin + k * cell_w
            colour = MISS_COLOUR if v == TIMELINE_MISS else id_colour(v)
            img[y0 : y0 + row_h - 1, x0 : x0 + cell_w] = colour
            if v >= 0:
                if last is not None and v != last:
                    img[y0 : y0 + row_h - 1, x0] = 255
                last = v
        cv2.putText(img, str(gt_ids[r]), (2, y0 + row_h - 1), cv2.FONT_HERSHEY_PLAIN, 0.6,
                    (200, 200, 200), 1, cv2.LINE_8)  # fmt: skip
    if title:
        cv2.putText(img, title, (4, 16), cv2.FONT_HERSHEY_SIMPLEX, 0.45, (230, 230, 230), 1,
                    cv2.LINE_AA)  # fmt: skip
    return img


def review_sequence(
    source,
    tracks,
    out_dir: Path,
    detections: dict | None = None,
    frames: bool = False,
    mp4: bool = False,
    title: str = "",
    view: BevView | None = None,
) -> list[Path]:
    """Pictures of one tracked sequence: trajectories.png and id_timeline.png, and with
    ``frames`` per-frame bev/ and panorama/ PNGs (+ mp4) with ground truth and raw detections.

    source: a ``JrdbFolderSource`` (labels and frames); tracks: its ``SequenceTracks``;
    detections: {"frame" (R,), "boxes3d" (R, 7) base frame, "boxes2d" (R, 4) xyxy} or None.
    """
    out_dir = Path(out_dir)
    view = view or BevView()
    seq = source.seq
    l3, l2 = seq.labels_3d(), seq.labels_2d()
    fids = list(source.frame_ids)
    gt = {f: (l3[f].track_id, l3[f].boxes[:, :2]) for f in fids if f in l3}
    rows = {f: tracks.at(f) for f in fids}
    tr = {f: (tracks.ids[r], tracks.boxes[r, :2]) for f, r in rows.items()}
    gt_rows = [(f, i, b) for f in gt for i, b in zip(gt[f][0], gt[f][1], strict=True)]
    gt_paths = positions_by_id(
        np.array([r[0] for r in gt_rows], np.int64),
        np.array([r[1] for r in gt_rows], np.int64),
        np.array([r[2] for r in gt_rows]).reshape(-1, 2),
    )
    written = [out_dir / "trajectories.png", out_dir / "id_timeline.png"]
    traj = positions_by_id(tracks.frames, tracks.ids, tracks.boxes[:, :2])
    write_png(written[0], render_trajectories(traj, gt_paths, view, title))
    order, grid = id_timeline(fids, gt, tr)
    write_png(written[1], render_id_timeline(order, grid, title=title))
    if not frames:
        return written
    videos = {k: VideoSink(out_dir / f"{k}.mp4", 15.0) for k in ("bev", "panorama")} if mp4 else {}
    trails = TrailBook()
    for sf in source:
        f = sf.frame
        r = rows.get(f, np.zeros(0, np.int64))
        trails.update(tracks.ids[r], tracks.boxes[r, :2])
        d3 = d2 = None
        if detections is not None:
            at = detections["frame"] == f
            d3, d2 = detections["boxes3d"][at], detections["boxes2d"][at]
        g3 = l3[f].boxes if f in l3 else None
        g2 = l2[f].boxes if f in l2 else None
        pics = {
            "bev": render_bev(sf.points_base(source.lidar_to_base), tracks.ids[r],
                              tracks.boxes[r], trails, view, f"{title} frame {f}", g3, d3),
            "panorama": render_panorama(sf.image, tracks.ids[r], tracks.boxes2d[r],
                                        f"{title} frame {f}", g2, d2),
        }  # fmt: skip
        for kind, pic in pics.items():
            write_png(out_dir / kind / f"{f:06d}.png", pic)
            if kind in videos:
                videos[kind].write(pic)
    written += [p for p in (v.close() for v in videos.values()) if p is not None]
    return written

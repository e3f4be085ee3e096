"""Draw a JRDB frame's LiDAR points on its stitched panorama and on each single camera, coloured
by range, to check the projections by eye.

    python scripts/jrdb_overlay.py --root ../shared/data/jrdb/sample_frame --out /tmp/overlay
    (options: --seq NAME  --frame 0  --cameras 0 2 4 6 8  --max-range 10)

Writes ``stitched.png`` and ``image_<k>.png`` under --out and prints JSON with, per image, how many
points landed inside it. Each lidar's points go through that lidar's own camera fit.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import cv2
import numpy as np

from tracking.io.images import read_image_rgb
from tracking.io.jrdb import LIDARS, JRDBDataset


def range_colours(ground_range: np.ndarray, max_range: float) -> np.ndarray:
    """(N,) metres -> (N, 3) uint8 BGR: red near, blue at ``max_range`` and beyond."""
    t = np.clip(ground_range / max_range, 0.0, 1.0)
    lut = cv2.applyColorMap(np.arange(256, dtype=np.uint8).reshape(-1, 1), cv2.COLORMAP_JET)
    return lut[(255 * (1.0 - t)).astype(np.int64), 0]


def draw_points(image_rgb: np.ndarray, uv: np.ndarray, colours: np.ndarray) -> np.ndarray:
    """BGR copy of ``image_rgb`` with one 2x2 dot per (u, v) inside the image."""
    out = cv2.cvtColor(image_rgb, cv2.COLOR_RGB2BGR)
    h, w = out.shape[:2]
    px = np.floor(uv).astype(np.int64)
    inside = (px[:, 0] >= 0) & (px[:, 0] < w - 1) & (px[:, 1] >= 0) & (px[:, 1] < h - 1)
    for du in (0, 1):
        for dv in (0, 1):
            out[px[inside, 1] + dv, px[inside, 0] + du] = colours[inside]
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--root", type=Path, required=True)
    ap.add_argument("--out", type=Path, required=True)
    ap.add_argument("--seq", default=None, help="sequence (default: the first)")
    ap.add_argument("--frame", type=int, default=None, help="frame (default: the first)")
    ap.add_argument("--cameras", type=int, nargs="*", default=[0, 2, 4, 6, 8])
    ap.add_argument("--max-range", type=float, default=10.0)
    args = ap.parse_args()

    data = JRDBDataset(args.root)
    seq = data.sequence(args.seq or data.sequences()[0])
    frame = seq.frame_ids[0] if args.frame is None else args.frame
    calib = data.calibration()
    points = seq.frame_points(frame, calib)  # (N, 5) base frame, column 4 = lidar index
    colours = range_colours(np.hypot(points[:, 0], points[:, 1]), args.max_range)
    args.out.mkdir(parents=True, exist_ok=True)
    report = {"sequence": seq.name, "frame": frame, "points": len(points), "inside": {}}

    uv, ok = calib.stitched.project(points[:, :3])
    image = draw_points(read_image_rgb(seq.image_path(frame)), uv[ok], colours[ok])
    cv2.imwrite(str(args.out / "stitched.png"), image)
    report["inside"]["stitched"] = int(ok.sum())

    for k in args.cameras:
        rgb = read_image_rgb(seq.image_path(frame, str(k)))
        uv_all, ok_all = np.zeros((0, 2)), np.zeros(0, bool)
        for index, lidar in enumerate(LIDARS):
            mine = points[:, 4] == index
            uv, ok = calib.camera(k, lidar).project(points[mine, :3])
            uv_all, ok_all = np.concatenate([uv_all, uv]), np.concatenate([ok_all, ok])
        order = np.concatenate([np.flatnonzero(points[:, 4] == i) for i in range(len(LIDARS))])
        inside = (
            ok_all
            & (uv_all[:, 0] >= 0)
            & (uv_all[:, 0] < rgb.shape[1])
            & (uv_all[:, 1] >= 0)
            & (uv_all[:, 1] < rgb.shape[0])
        )
        image = draw_points(rgb, uv_all[inside], colours[order][inside])
        cv2.imwrite(str(args.out / f"image_{k}.png"), image)
        report["inside"][f"image_{k}"] = int(inside.sum())
    print(json.dumps(report))


if __name__ == "__main__":
    main()

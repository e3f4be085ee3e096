"""Reader throughput on the real data: the whole KITTI tracking split and the JRDB frame.

Prints one JSON object. Run from the project root:
``PYTHONPATH=. python scripts/bench_readers.py [--data ../shared/data] [--repeats 5]``
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import time
from pathlib import Path


def _median_seconds(fn, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__)
    default = Path(
        os.environ.get("JRMOT_SHARED_DATA", Path(__file__).resolve().parents[2] / "shared" / "data")
    )
    parser.add_argument("--data", type=Path, default=default)
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args(argv)

    from tracking.io.jrdb import JRDBDataset
    from tracking.io.jrdb.pcd import read_pcd
    from tracking.io.kitti import (
        KittiTrackingLayout,
        load_kitti_sequence,
        read_pointrcnn_detections,
        read_rrc_detections,
        read_tracking_file,
    )

    layout = KittiTrackingLayout(args.data / "kitti_tracking")
    seqs = layout.sequences()
    rows = {"labels": 0, "rrc": 0, "pointrcnn": 0}

    def read_split() -> None:
        for s in seqs:
            rows["labels"] = len(read_tracking_file(layout.labels(s.name)))
            for cls in ("Car", "Pedestrian"):
                rows["rrc"] = len(read_rrc_detections(layout.detections_2d(cls, s.name)))
                rows["pointrcnn"] = len(
                    read_pointrcnn_detections(layout.detections_3d(cls, s.name))
                )

    n_rows = sum(len(read_tracking_file(layout.labels(s.name))) for s in seqs)
    n_dets = sum(
        len(read_rrc_detections(layout.detections_2d(c, s.name)))
        + len(read_pointrcnn_detections(layout.detections_3d(c, s.name)))
        for s in seqs
        for c in ("Car", "Pedestrian")
    )
    split_s = _median_seconds(read_split, args.repeats)

    frames = sum(s.n_frames for s in seqs)

    def serve_frames() -> None:
        for s in seqs:
            for _ in load_kitti_sequence(layout, s.name, "Car").frames():
                pass

    serve_s = _median_seconds(serve_frames, args.repeats)

    data = JRDBDataset(args.data / "jrdb/sample_frame")
    seq = data.sequence(data.sequences()[0])
    calib = data.calibration()
    pcd_path = seq.pointcloud_path(0, "upper")
    n_points = len(read_pcd(pcd_path))
    pcd_s = _median_seconds(lambda: read_pcd(pcd_path), args.repeats * 4)
    frame_s = _median_seconds(lambda: seq.frame_points(0, calib), args.repeats * 4)

    print(
        json.dumps(
            {
                "kitti_split": {
                    "sequences": len(seqs),
                    "label_rows": n_rows,
                    "detection_rows": n_dets,
                    "read_all_s": round(split_s, 4),
                    "rows_per_s": round((n_rows + n_dets) / split_s),
                },
                "kitti_car_frames_served": {
                    "frames": frames,
                    "load_and_iterate_s": round(serve_s, 4),
                    "frames_per_s": round(frames / serve_s),
                },
                "jrdb_pcd_binary_compressed": {
                    "points": n_points,
                    "read_ms": round(pcd_s * 1e3, 3),
                    "points_per_s": round(n_points / pcd_s),
                },
                "jrdb_frame_points_both_lidars_ms": round(frame_s * 1e3, 3),
            },
            indent=1,
        )
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

"""End-to-end latency of the detection block + tracker on CPU (or GPU), printed as JSON.

    python scripts/bench_e2e.py --bundle outputs/demo/<run>/bundle [--frames 20] [--device cpu]

For each resolution it generates one short JRDB-format sequence (the sample-set generator) and
runs ``jrmot-track raw``'s pipeline on it: the generated set's resolution (--width, default 1128)
and the real JRDB resolution (3760 x 480 panorama, two 16-beam scans at JRDB's 0.2 degree
azimuth step). Prints per-stage milliseconds per frame (mean / median / p90) and frames per second.
Without --bundle it builds an untrained bundle per resolution (same compute, meaningless
detections: the detector is then given --score-threshold 0 and about --boxes boxes a frame,
spread over its tiles): the default
recipes' architectures for the generated set, the jrdb_* recipes' at JRDB resolution (the
jrdb_detector input size and tiling, the jrdb_reid backbone and crop size). Every stage runs on
--device (auto: the GPU when torch sees one).
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))


def _jrdb_recipe_changes(conf: Path) -> tuple[dict, dict, dict, list[int]]:
    """What the jrdb_* recipes change: detector net and tiling, re-id net, re-id crop size."""
    import yaml

    det = yaml.safe_load((conf / "experiment" / "jrdb_detector.yaml").read_text())["model"]
    reid_exp = yaml.safe_load((conf / "experiment" / "jrdb_reid.yaml").read_text())
    reid_model = next(d["override /model"] for d in reid_exp["defaults"] if "override /model" in d)
    reid_net = yaml.safe_load((conf / "model" / f"{reid_model}.yaml").read_text())["net"]
    data = yaml.safe_load((conf / "data" / "jrdb_reid.yaml").read_text())
    return det["net"], det["tiling"], reid_net, list(data["input_hw"])


def untrained_bundle(out: Path, width: int, boxes: int = 20, jrdb: bool = False) -> Path:
    """The default recipes' architectures with random weights (the recipes' model configs);
    ``jrdb``: as the jrdb_* recipes change them. The detector keeps about ``boxes`` boxes on a
    panorama ``width`` pixels wide (its per-tile cap: ``boxes`` over the tile count)."""
    import torch
    import yaml

    from models.bundle import ExportArtifact, write_bundle
    from models.detection import build_detector
    from models.detection.tiling import TilingConfig, tile_layout
    from models.fpointnet import build_fpointnet
    from models.fusion import build_fusion
    from models.reid import build_reid
    from tracking.pipeline.crops import IMAGENET_MEAN, IMAGENET_STD, PIXEL_RANGE

    root = Path(__file__).resolve().parents[1] / "conf"
    conf = root / "model"
    torch.manual_seed(0)
    det_yaml = yaml.safe_load((conf / "detector_yolo.yaml").read_text())
    det_cfg = {k: v for k, v in det_yaml["net"].items()}
    tiling = dict(det_yaml["tiling"])
    reid_net = yaml.safe_load((conf / "reid.yaml").read_text())["net"]
    input_hw = [128, 64]
    if jrdb:
        det_net, det_tiling, jrdb_reid_net, input_hw = _jrdb_recipe_changes(root)
        det_cfg.update(det_net)
        tiling.update(det_tiling)
        reid_net = {**reid_net, **jrdb_reid_net}
    tiles = len(tile_layout(width, TilingConfig(**tiling))[0])
    det_cfg.update(weights=None, score_thresh=0.0, max_detections=max(1, -(-boxes // tiles)))
    reid_cfg = {
        k: v for k, v in reid_net.items() if not isinstance(v, str) or not v.startswith("${")
    }
    reid_cfg.update(weights=None, num_classes=0)
    reid = build_reid(**reid_cfg).eval()
    with torch.no_grad():
        dim_2d = int(reid(torch.zeros(1, 3, *input_hw)).global_features.shape[1])
    fp_cfg = {"class_names": ["pedestrian"], "size_clusters": [[0.6, 0.6, 1.7]], "in_channels": 4}
    fp = build_fpointnet(**fp_cfg)
    fus_cfg = {"dim_2d": dim_2d, "dim_3d": fp.feature_dim}
    arts = [
        ExportArtifact(
            "detector",
            "detector",
            det_cfg,
            build_detector(**dict(det_cfg)).state_dict(),
            {"tiling": tiling},
        ),
        ExportArtifact(
            "reid",
            "reid",
            reid_cfg,
            reid.state_dict(),
            {
                "input_hw": input_hw,
                "mean": list(IMAGENET_MEAN),
                "std": list(IMAGENET_STD),
                "pixel_range": PIXEL_RANGE,
            },
        ),
        ExportArtifact(
            "fpointnet",
            "fpointnet",
            fp_cfg,
            fp.state_dict(),
            {"num_points": 1024, "min_points": 5, "intensity_scale": 1 / 255},
        ),
        ExportArtifact("fusion", "fusion", fus_cfg, build_fusion(**fus_cfg).state_dict(), {}),
    ]
    return write_bundle(out, arts)


def bench_one(root: Path, bundle: Path, device: str, score_threshold: float | None) -> dict:
    from models.detection.tiling import tile_layout
    from models.stages import build_block, resolve_device
    from tracking.pipeline.run import run_sequence
    from tracking.pipeline.stages import StageTimer
    from tracking.pipeline.tracker_setup import make_tracker
    from tracking.sources.jrdb_folder import JrdbFolderSource

    dev = resolve_device(device)
    block = build_block(bundle, device=dev, score_threshold=score_threshold)
    src = JrdbFolderSource(root, "sample-000_0")
    frames = list(src)  # decoded up front: the benchmark measures the pipeline, not the disk
    warm = StageTimer()
    block(frames[0].image, frames[0].points_base(src.lidar_to_base), src.camera, warm)

    class Memory:
        name, camera, lidar_to_base, skips = src.name, src.camera, src.lidar_to_base, src.skips

        def __iter__(self):
            return iter(frames)

    timer = StageTimer()
    tracker = make_tracker(src.camera, "jrdb")
    t0 = time.perf_counter()
    _, report, _ = run_sequence(Memory(), block, tracker, timer=timer)
    secs = time.perf_counter() - t0
    h, w = frames[0].image.shape[:2]
    tiling = getattr(block.detector, "tiling", None)
    pts = [len(f.points_base(src.lidar_to_base)) for f in frames]
    return {
        "panorama": [w, h],
        "points_per_frame": int(sum(pts) / len(pts)),
        "frames": report.frames,
        "detections_per_frame": report.detections / max(report.frames, 1),
        "detections_3d_per_frame": report.detections_3d / max(report.frames, 1),
        "fps": report.frames / secs,
        "latency_ms": {
            k: {m: round(v[m], 2) for m in ("mean_ms", "median_ms", "p90_ms")}
            for k, v in report.latency_ms.items()
        },
        "device": str(dev),
        "detector_tiles": len(tile_layout(w, tiling)[0]) if tiling is not None else None,
        "reid_input_hw": list(getattr(block.appearance_encoder, "input_hw", ())),
    }


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    p.add_argument("--bundle", type=Path, default=None)
    p.add_argument("--frames", type=int, default=15)
    p.add_argument("--width", type=int, default=1128, help="the generated set's panorama width")
    p.add_argument("--device", default="cpu", help="cpu | cuda | cuda:N | auto")
    p.add_argument("--threads", type=int, default=1)
    p.add_argument("--boxes", type=int, default=20, help="untrained detector: boxes per frame")
    p.add_argument("--skip-full", action="store_true", help="only the generated set's resolution")
    p.add_argument("--skip-generated", action="store_true", help="only JRDB's resolution")
    args = p.parse_args(argv)
    import torch

    from datamodules.sample.config import SampleSetConfig
    from datamodules.sample.generate import generate_sample_set

    torch.set_num_threads(args.threads)
    tmp = Path(tempfile.mkdtemp(prefix="bench_e2e_"))
    sizes = {} if args.skip_generated else {"generated": {"width": args.width}}
    if not args.skip_full:
        # JRDB: 3760 x 480 stitched panorama, VLP-16 pair at ~0.2 degree azimuth steps
        sizes["jrdb_full"] = {"width": 3760, "lidar_azimuth_step_deg": 0.2}
    out = {
        "bundle": str(args.bundle) if args.bundle else "untrained (default / jrdb_* recipes)",
        "threads": args.threads,
        "results": {},
    }
    for name, fields in sizes.items():
        root = tmp / name
        cfg = SampleSetConfig(sequences=1, frames=args.frames, seed=1, **fields)
        generate_sample_set(root, cfg)
        bundle, score = args.bundle, None
        if bundle is None:
            jrdb = name == "jrdb_full"
            bundle = untrained_bundle(tmp / f"bundle_{name}", cfg.width, args.boxes, jrdb)
            score = 0.0
        out["results"][name] = bench_one(root, bundle, args.device, score)
    print(json.dumps(out, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

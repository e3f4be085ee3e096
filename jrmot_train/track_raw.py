"""``jrmot-track raw``: raw JRDB-format sensor data (folder or rosbag) + an exported bundle -> 3D tracks.

Runs the detection block (detector -> re-id -> F-PointNet -> fusion) and the JPDA tracker on every
frame, and writes, per sequence, atomically once the sequence is done:

    OUT/tracks/<seq>.npz      every output track row (base frame), reloadable
    OUT/jrdb/<seq>.txt        JRDB tracking results (3D, base frame)      [--formats jrdb]
    OUT/kitti/<seq>.txt       KITTI tracking result format                [--formats kitti]
    OUT/leaderboard/{3d,2d}/CIWT/data/NNNN.txt   the JRDB leaderboard's 3D and 2D tracking
                              submissions (NNNN: the sequence's index in JRDB's test list; the
                              test sequences not tracked get empty files)   [--formats leaderboard]
    OUT/detections/<seq>.npz  the detection block's output, for `jrmot-track npz` [--save-detections]
    OUT/pictures/<seq>/       bird's-eye view / panorama PNGs (+ mp4)     [--bev --panorama --mp4]
    OUT/evaluate_tracking.seqmap  the sequences tracked and their frame counts (KITTI seqmap rows;
                              jrmot-eval --mode jrdb3d --seqmap scores exactly these)
    OUT/timings.json          per-stage latency (ms per frame) and frames per second
    OUT/run_manifest.json     command line, settings, preset, bundle sha256, versions, times

The run is staged beside OUT and swapped in whole once it succeeds: OUT never mixes two runs'
files; a failed run leaves OUT as it was (partial results in the staging folder, logged); a
non-empty OUT that is not an earlier jrmot-track output is refused.

Bring-your-own-detector: precomputed detections go through `jrmot-track npz|jrdb|kitti` instead.
"""

from __future__ import annotations

import argparse
import logging
import sys
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    import torch

    from tracking.io.kitti.layout import SeqmapEntry
    from tracking.pipeline.detection_block import DetectionBlock
    from tracking.pipeline.run import SequenceReport
    from tracking.sources.frame import FrameSource

from tracking.config import parse_overrides

log = logging.getLogger("jrmot.track_raw")


def build_parser(prog: str = "jrmot-track raw") -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog=prog, description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    _add_input_args(p.add_argument_group("input (a JRDB-format root, or a rosbag)"))
    _add_model_args(
        p.add_argument_group("models (each stage from the bundle, or model-free for ablations)")
    )
    _add_tracker_args(p.add_argument_group("tracker"))
    _add_output_args(p.add_argument_group("outputs"))
    p.add_argument("--threads", type=int, default=None, help="torch CPU threads (default: torch's)")
    p.add_argument("-v", "--verbose", action="store_true")
    return p


def _add_input_args(src) -> None:
    src.add_argument(
        "--root", type=Path, help="JRDB-format dataset root (images/, pointclouds/, calibration/)"
    )
    src.add_argument(
        "--sequences", nargs="*", default=None, help="sequence names (default: --split, else all)"
    )
    src.add_argument(
        "--split",
        default=None,
        help="a split of <root>/splits.json, e.g. test; a JRDB root without one has the official "
        "splits (train/val on train_dataset_with_activity, test on test_dataset_without_labels)",
    )
    src.add_argument("--rosbag", type=Path, help="a ROS1 .bag file or a ROS2 bag folder")
    src.add_argument("--calibration", type=Path, help="JRDB calibration folder for --rosbag")
    src.add_argument(
        "--image-topic", default=None, help="panorama topic (Image or CompressedImage)"
    )
    src.add_argument(
        "--cloud-topic",
        action="append",
        default=None,
        metavar="LIDAR=TOPIC",
        help="PointCloud2 topic per LiDAR, e.g. upper=/upper_velodyne/velodyne_points (repeat)",
    )
    src.add_argument(
        "--max-frames", type=int, default=None, help="only the first N frames of each sequence"
    )
    src.add_argument(
        "--on-bad-frame",
        choices=("skip", "raise"),
        default="skip",
        help="a frame that cannot be read: skip it (counted, in timings.json) or stop",
    )
    src.add_argument(
        "--strict", action="store_true", help="any skipped frame is an error (--on-bad-frame raise)"
    )


def _add_model_args(mdl) -> None:
    mdl.add_argument("--bundle", type=Path, default=None, help="exported bundle (jrmot-export)")
    mdl.add_argument("--device", default="auto", help="auto (GPU when present), cpu, cuda, cuda:1")
    mdl.add_argument(
        "--score-threshold", type=float, default=None, help="2D detection score threshold (0.3)"
    )
    mdl.add_argument(
        "--detector",
        choices=("bundle", "labels"),
        default="bundle",
        help="labels: the sequence's 2D labels as detections (oracle; folders only)",
    )
    mdl.add_argument(
        "--reid",
        choices=("bundle", "histogram"),
        default="bundle",
        help="histogram: stripe colour histograms instead of Aligned-ReID",
    )
    mdl.add_argument(
        "--box3d",
        choices=("fpointnet", "centroid"),
        default="fpointnet",
        help="centroid: a fixed-size box at the frustum's nearest cluster instead of F-PointNet",
    )
    mdl.add_argument(
        "--fusion",
        choices=("bundle", "concat"),
        default="bundle",
        help="concat: [f2D, f3D] concatenated instead of the fusion MLP",
    )
    mdl.add_argument(
        "--appearance",
        choices=("fused", "reid", "f3d"),
        default="fused",
        help="feature of 3D detections: fused (paper), 2D re-id only, 3D only (ablations)",
    )


def _add_tracker_args(trk) -> None:
    trk.add_argument(
        "--preset", default="jrdb", help="tracker preset (tracking/presets) or YAML path"
    )
    trk.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="tracker config override (repeat)",
    )
    trk.add_argument(
        "--scores", type=Path, default=None,
        help="score calibration YAML of your detector (jrmot-track npz --fit-scores on its saved "
        "detections): replaces the preset's scores section",
    )  # fmt: skip


def _add_output_args(out) -> None:
    from tracking.pipeline.output_dir import OUT_HELP

    out.add_argument("--out", type=Path, required=True, help=OUT_HELP)
    out.add_argument(
        "--formats",
        default="jrdb,kitti",
        help="comma list of jrdb, kitti, leaderboard (the JRDB leaderboard's 3D and 2D "
        "submission folders under OUT/leaderboard/; JRDB test sequences only); npz is always "
        "written",
    )
    out.add_argument("--save-detections", action="store_true")
    out.add_argument("--bev", action="store_true", help="bird's-eye-view PNGs with ids and trails")
    out.add_argument("--panorama", action="store_true", help="panorama PNGs with 2D boxes and ids")
    out.add_argument("--mp4", action="store_true", help="also mp4 videos of the pictures")
    out.add_argument("--no-progress", action="store_true", help="no per-frame progress bar")


def _sequences(args) -> list[str]:
    if args.sequences:
        return list(args.sequences)
    from tracking.io.jrdb import JRDBDataset

    if args.split:
        from tracking.io.jrdb.splits import read_split

        try:
            return read_split(args.root, args.split)
        except (FileNotFoundError, ValueError) as err:
            raise SystemExit(f"--split {args.split}: {err}") from err
    return JRDBDataset(args.root).sequences()


def make_sources(args):
    """Yield one frame source per sequence (folder) or the single bag."""
    from tracking.pipeline.panorama_check import require_panorama_size_calibration
    from tracking.sources.jrdb_folder import JrdbFolderSource

    if args.rosbag is not None:
        from tracking.sources.frame import LIDARS
        from tracking.sources.rosbag import DEFAULT_CLOUD_TOPICS, DEFAULT_IMAGE_TOPIC, RosbagSource

        if args.calibration is None:
            raise SystemExit("--rosbag needs --calibration (a JRDB calibration folder)")
        from tracking.io.jrdb import JRDBCalibration

        calib = JRDBCalibration.from_dir(args.calibration)
        require_panorama_size_calibration(args.calibration)
        topics = dict(DEFAULT_CLOUD_TOPICS)
        if args.cloud_topic:
            topics = {}
            for item in args.cloud_topic:
                lidar, sep, topic = item.partition("=")
                if not sep or lidar not in LIDARS:
                    raise SystemExit(
                        f"--cloud-topic {item!r}: expected LIDAR=TOPIC with LIDAR in {LIDARS}"
                    )
                topics[lidar] = topic
        yield RosbagSource(
            args.rosbag,
            camera=calib.stitched_camera(),
            lidar_to_base={k: calib.lidar_to_base(k) for k in LIDARS},
            image_topic=args.image_topic or DEFAULT_IMAGE_TOPIC,
            cloud_topics=topics,
            on_bad_frame=args.on_bad_frame,
        )
        return
    if args.root is None:
        raise SystemExit("give --root (a JRDB-format folder) or --rosbag")
    for name in _sequences(args):
        src = JrdbFolderSource(args.root, name, on_bad_frame=args.on_bad_frame)
        require_panorama_size_calibration(src.calibration.source)
        if args.max_frames is not None:
            src.frame_ids = src.frame_ids[: args.max_frames]
        yield src


def main(argv: list[str] | None = None) -> int:
    from tracking.pipeline.output_dir import run_into_out

    argv = list(sys.argv[1:] if argv is None else argv)
    args = build_parser().parse_args(argv)
    if args.strict:
        args.on_bad_frame = "raise"
    logging.basicConfig(
        level=logging.INFO if args.verbose else logging.WARNING,
        format="%(levelname)s %(name)s: %(message)s",
    )
    return run_into_out(args, argv, "raw", _run)


def _run(args: argparse.Namespace) -> int:
    """The run itself, writing under ``args.out`` (the staging folder ``main`` gives it)."""
    from models.stages import resolve_device
    from tracking.pipeline.run import write_report

    formats = _output_formats(args.formats)
    overrides = _tracker_overrides(args)
    if args.threads is not None:
        import torch

        torch.set_num_threads(args.threads)
    device = resolve_device(args.device)
    if "leaderboard" in formats:
        _require_leaderboard_input(args)
    block = _detection_block(args, device)
    reports = []
    seqmap: list[SeqmapEntry] = []
    args.out.mkdir(parents=True, exist_ok=True)
    for source in make_sources(args):
        report, marks = track_source(args, source, block, overrides, formats)
        reports.append(report)
        _add_seqmap_row(args.out / SEQMAP_NAME, seqmap, source)
        # rewritten after every sequence: a later failure keeps what is done (in the staging folder)
        write_report(
            args.out / "timings.json", reports, {"device": str(device), "bundle": str(args.bundle)}
        )
        print(_summary_line(source.name, report, marks))
    if "leaderboard" in formats:
        from tracking.pipeline.results import LEADERBOARD_DIRS, complete_leaderboard

        filled = complete_leaderboard(args.out)
        print(
            f"leaderboard: {len(reports)} sequences tracked, {len(filled)} test sequences written "
            f"empty; submit {', '.join(str(p / 'CIWT') for p in LEADERBOARD_DIRS.values())} "
            "(each zipped) under the output folder"
        )
    return 0


FORMATS = ("jrdb", "kitti", "leaderboard")
SEQMAP_NAME = "evaluate_tracking.seqmap"


def _add_seqmap_row(path: Path, rows: list[SeqmapEntry], source: FrameSource) -> None:
    """Append the source's row (frames 0 .. last + 1, JRDB numbering from 0) and rewrite the
    seqmap; a source without frame numbers (a bag) gets none."""
    from tracking.io.kitti.layout import SeqmapEntry, write_seqmap

    frames = list(getattr(source, "frame_ids", []) or [])
    if frames:
        rows.append(SeqmapEntry(source.name, 0, int(max(frames)) + 1))
        write_seqmap(path, rows)


def _output_formats(text: str) -> list[str]:
    """--formats "jrdb,kitti" -> ["jrdb", "kitti"]; exits naming an unknown one."""
    formats = [f for f in text.split(",") if f]
    bad = sorted(set(formats) - set(FORMATS))
    if bad:
        raise SystemExit(f"--formats: unknown {bad}; known: {', '.join(FORMATS)}")
    return formats


def _require_leaderboard_input(args: argparse.Namespace) -> None:
    """Exit before any work unless every sequence to track is a JRDB 2019 test sequence."""
    from tracking.pipeline.results import check_leaderboard_sequences

    if args.rosbag is not None or args.root is None:
        raise SystemExit("--formats leaderboard needs --root (the JRDB test root), not a rosbag")
    try:
        check_leaderboard_sequences(_sequences(args))
    except ValueError as err:
        raise SystemExit(f"--formats leaderboard: {err}") from err


def _stand_ins(args: argparse.Namespace) -> list[str]:
    """The flags that replace a bundle stage the ``--appearance`` feature is made of."""
    uses = {"fused": ("reid", "box3d", "fusion"), "reid": ("reid",), "f3d": ("box3d",)}
    trained = {"reid": "bundle", "box3d": "fpointnet", "fusion": "bundle"}
    return [
        f"--{k} {getattr(args, k)}" for k in uses[args.appearance] if getattr(args, k) != trained[k]
    ]


def _tracker_overrides(args: argparse.Namespace) -> dict:
    """--set overrides, with the bundle's appearance fit beneath them where the preset asks for
    it (``association.appearance_calibration: bundle``); exits when that fit cannot describe
    the features this run makes (a stand-in stage replaced a trained one)."""
    from models.fusion.calibration import calibrated_overrides
    from tracking.config import load_preset
    from tracking.scores import calibration_overrides

    overrides = parse_overrides(args.set)
    if args.scores is not None:
        overrides.update(calibration_overrides(args.scores))
    cfg = load_preset(args.preset).override(overrides)
    stand_ins = _stand_ins(args)
    if cfg.association.appearance_calibration == "bundle" and stand_ins:
        raise SystemExit(
            f"--preset {args.preset}: association.appearance_calibration=bundle fits the bundle's "
            f"trained features, but {', '.join(stand_ins)} replaces one of them; add "
            "--set association.appearance_calibration=preset"
        )
    return calibrated_overrides(cfg, overrides, args.bundle, args.appearance)


def _detection_block(args: argparse.Namespace, device: torch.device) -> DetectionBlock:
    """The detection block the --bundle / stage flags choose."""
    from models.stages import build_block

    return build_block(
        args.bundle,
        device=device,
        detector=args.detector,
        reid=args.reid,
        box3d=args.box3d,
        fusion=args.fusion,
        appearance=args.appearance,
        score_threshold=args.score_threshold,
    )


def track_source(
    args: argparse.Namespace,
    source: FrameSource,
    block: DetectionBlock,
    overrides: dict,
    formats: list[str],
) -> tuple[SequenceReport, list[str]]:
    """One sequence (or bag) through the block and a fresh tracker; writes its outputs under
    --out (tracks, result files, detections, pictures) and returns its ``SequenceReport`` and
    the marks for its summary line: ``NO_TRACK`` when it came out without a track despite 3D
    detections (logged with the reason, ``tracking.empty_output``), ``OFF_SCALE`` when its raw
    3D scores did not fit the preset's score table (logged by ``tracking.scores``)."""
    from tracking.empty_output import no_track_reason
    from tracking.pipeline.reference import LabelDetector
    from tracking.pipeline.results import write_sequence_outputs
    from tracking.pipeline.run import run_sequence
    from tracking.pipeline.stages import StageTimer
    from tracking.pipeline.tracker_setup import make_tracker
    from tracking.visualize import PictureWriter

    if args.detector == "labels":
        if not hasattr(source, "seq"):
            raise SystemExit("--detector labels needs a JRDB-format folder with labels (not a bag)")
        block.detector = LabelDetector(source.seq.labels_2d())
    tracker = make_tracker(source.camera, args.preset, overrides)
    pictures = None
    if args.bev or args.panorama:
        pictures = PictureWriter(
            args.out / "pictures" / source.name,
            bev=args.bev,
            panorama=args.panorama,
            mp4=args.mp4,
        )
    timer = StageTimer()
    tracks, report, dets = run_sequence(
        source,
        block,
        tracker,
        pictures=pictures,
        timer=timer,
        keep_detections=args.save_detections,
        progress=not getattr(args, "no_progress", False),
    )
    if pictures is not None:
        pictures.close()
    reason = no_track_reason(source.name, tracker.stats, tracker.cfg, len(tracks.ids))
    if reason is not None:
        log.warning("%s", reason)
    marks = [NO_TRACK] if reason is not None else []
    if tracker.stats.scores_off_scale:
        marks.append(OFF_SCALE)
    write_sequence_outputs(
        args.out,
        tracks,
        source.camera,
        formats,
        detections=dets if args.save_detections else None,
    )
    return report, marks


# what a sequence's summary line ends with when the tracker warned about it
NO_TRACK = "NO TRACK REPORTED (the warning above says why)"
OFF_SCALE = "SCORES OFF THE PRESET'S DETECTOR SCALE (the warning above says which; --scores)"


def _summary_line(name: str, report: SequenceReport, marks: list[str]) -> str:
    return (
        f"{name}: {report.frames} frames, {report.detections} detections "
        f"({report.detections_3d} with 3D), {report.frames / max(report.seconds, 1e-9):.1f} fps"
        + (f", skipped {report.skips}" if report.skips else "")
        + "".join(f", {m}" for m in marks)
    )


if __name__ == "__main__":
    sys.exit(main())

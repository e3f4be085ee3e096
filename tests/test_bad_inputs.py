"""The bad-input matrix: every reader and CLI against the bad files it must survive.

Each row of ``CASES`` says how to make one bad input under ``tmp_path``, what to run on it (a
reader, or a CLI through its ``main(argv)``), and what must come out: an error of a given type
whose message holds given fragments (``Raises``), a CLI exit status with a one-line message and
no traceback (``Exits``), a run that goes on past a counted, named skip (``Skips``), or an
odd but valid input read in full (``Accepts``). A new reader or CLI gets its rows here.
(Installed console scripts are run elsewhere.)

Behaviour that is not "bad input in, clear outcome out" (the bundle swap after a crash, result
file modes, ids reused across classes scoring as distinct ids) has its own tests below.
"""

from __future__ import annotations

import json
import logging
import os
import shutil
import struct
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from tracking.io.errors import DataFormatError

# ---------------------------------------------------------------------------------------------
# Outcomes


@dataclass(frozen=True)
class Raises:
    """``run`` raises ``error`` (or a subclass); its message holds every fragment, none of
    ``absent``."""

    error: type[BaseException] | str  # a type, or "module.Name" imported when the row runs
    fragments: tuple[str, ...]
    absent: tuple[str, ...] = ()

    def error_type(self) -> type[BaseException]:
        if not isinstance(self.error, str):
            return self.error
        import importlib

        module, _, name = self.error.rpartition(".")
        return getattr(importlib.import_module(module), name)


@dataclass(frozen=True)
class Exits:
    """``run`` (a CLI ``main``) returns ``rc``; stderr holds every fragment and no traceback."""

    rc: int
    fragments: tuple[str, ...]
    absent: tuple[str, ...] = ("Traceback",)


@dataclass(frozen=True)
class Skips:
    """``run`` goes on; ``count(made, returned)`` equals ``n``; the log's warnings hold every
    fragment (the skip is named)."""

    count: Callable[[Any, Any], int]
    n: int
    fragments: tuple[str, ...]


@dataclass(frozen=True)
class Accepts:
    """An input that looks odd but is valid: ``run`` goes on and ``count(made, returned)``
    equals ``n`` (e.g. the frames read)."""

    count: Callable[[Any, Any], int]
    n: int


@dataclass(frozen=True)
class Case:
    name: str
    make: Callable[[Path], Any]  # tmp_path -> whatever ``run`` needs
    run: Callable[[Any], Any]
    expect: Raises | Exits | Skips | Accepts


# ---------------------------------------------------------------------------------------------
# Makers: JRDB files


def _pcd(tmp: Path) -> Path:
    from tracking.io.jrdb.pcd import write_pcd

    rng = np.random.default_rng(0)
    cols = {k: rng.normal(size=200).astype(np.float32) for k in "xyz"}
    write_pcd(tmp / "ok.pcd", cols)
    return tmp / "ok.pcd"


def _pcd_body(blob: bytes) -> int:
    return blob.index(b"DATA binary_compressed\n") + len(b"DATA binary_compressed\n")


def make_lzf_overrun(tmp: Path) -> Path:
    """A valid header and size fields, but an LZF stream that decodes to more bytes than the
    header promises (the reader's lzf returns None for it)."""
    blob = _pcd(tmp).read_bytes()
    at = _pcd_body(blob)
    _, uncompressed = struct.unpack("<II", blob[at : at + 8])
    payload = (b"\x1f" + b"x" * 32) * (uncompressed // 32 + 2)  # literal runs, too many bytes
    (tmp / "bad.pcd").write_bytes(
        blob[:at] + struct.pack("<II", len(payload), uncompressed) + payload
    )
    return tmp / "bad.pcd"


def make_truncated_pcd(tmp: Path) -> Path:
    blob = _pcd(tmp).read_bytes()
    (tmp / "bad.pcd").write_bytes(blob[: len(blob) - 40])
    return tmp / "bad.pcd"


def make_truncated_jpeg(tmp: Path) -> Path:
    import cv2

    ok, jpg = cv2.imencode(".jpg", np.full((40, 60, 3), 128, np.uint8))
    assert ok
    (tmp / "cut.jpg").write_bytes(jpg.tobytes()[:100])  # the header and no scan data
    return tmp / "cut.jpg"


def _person_labels(frames: int, duplicate_in: int | None = None) -> dict:
    from tracking.io.jrdb.labels import JRDBBoxes3D

    out = {}
    for f in range(frames):
        ids = [0, 0] if f == duplicate_in else [0]
        n = len(ids)
        out[f] = JRDBBoxes3D(
            np.array([f"pedestrian:{i}" for i in ids]),
            np.array(ids, np.int64),
            np.tile([2.0, 1.0, 0.0, 0.6, 0.5, 1.7, 0.0], (n, 1)),
            np.full(n, 50, np.int64),
            np.full(n, np.nan),
        )
    return out


def make_truncated_labels_json(tmp: Path) -> Path:
    from tracking.io.jrdb.labels import write_labels_3d

    path = tmp / "labels_3d" / "s.json"
    write_labels_3d(path, _person_labels(3))
    path.write_text(path.read_text()[:-20])
    return path


def _jrdb_eval_layout(tmp: Path, result_frames: range, duplicate_in: int | None = None) -> list:
    """GT: JRDB JSON labels of one person over frames 0..2; results: that person in
    ``result_frames``. Returns jrmot-eval's argv."""
    from tracking.io.jrdb.labels import write_labels_3d
    from tracking.io.jrdb.results import JRDBTracks, write_jrdb_tracking_file

    write_labels_3d(
        tmp / "root" / "labels" / "labels_3d" / "s.json", _person_labels(3, duplicate_in)
    )
    frames = list(result_frames)
    boxes = [[2.0, 1.0, 0.0, 0.6, 0.5, 1.7, 0.0]] * len(frames)
    write_jrdb_tracking_file(
        tmp / "res" / "s.txt", JRDBTracks.from_arrays(frames, [7] * len(frames), boxes)
    )
    return ["--mode", "jrdb3d", "--gt-dir", str(tmp / "root"), "--results", str(tmp / "res")]


# ---------------------------------------------------------------------------------------------
# Makers: the generated sample set (one tiny set per module, copied per case)


@pytest.fixture(scope="module")
def sample_root(tmp_path_factory) -> Path:
    from datamodules.sample import SampleSetConfig, generate_sample_set

    root = tmp_path_factory.mktemp("sample") / "set"
    generate_sample_set(root, SampleSetConfig(sequences=1, frames=2, width=128))
    return root


_SAMPLE: dict[str, Path] = {}  # "root": the module's sample set, set by the test for jrdb_ rows


def _sample_copy(tmp: Path) -> tuple[Path, str]:
    root = tmp / "set"
    shutil.copytree(_SAMPLE["root"], root)
    seq = json.loads((root / "splits.json").read_text())
    return root, sorted(sum(seq.values(), []))[0]


def _stitched(root: Path, seq: str) -> Path:
    return root / "images" / "image_stitched" / seq


def make_png_panoramas(tmp: Path) -> tuple[Path, str]:
    import cv2

    root, seq = _sample_copy(tmp)
    for jpg in sorted(_stitched(root, seq).glob("*.jpg")):
        cv2.imwrite(str(jpg.with_suffix(".png")), cv2.imread(str(jpg)))
        jpg.unlink()
    return root, seq


def make_upper_case_jpg(tmp: Path) -> tuple[Path, str]:
    root, seq = _sample_copy(tmp)
    for jpg in sorted(_stitched(root, seq).glob("*.jpg")):
        jpg.rename(jpg.with_suffix(".JPG"))
    return root, seq


def make_no_image_files(tmp: Path) -> tuple[Path, str]:
    root, seq = _sample_copy(tmp)
    for jpg in sorted(_stitched(root, seq).glob("*.jpg")):
        jpg.rename(jpg.with_suffix(".gif"))
    return root, seq


def make_nonfinite_points(tmp: Path) -> tuple[Path, str]:
    from tracking.io.jrdb.pcd import read_pcd, write_pcd

    root, seq = _sample_copy(tmp)
    path = root / "pointclouds" / "upper_velodyne" / seq / "000000.pcd"
    cols = {k: v.copy() for k, v in read_pcd(path).columns.items()}
    cols["x"][:3] = np.nan
    cols["z"][3] = np.inf
    write_pcd(path, cols)
    return root, seq


def run_folder_source(made: tuple[Path, str]):
    from tracking.sources.jrdb_folder import JrdbFolderSource

    src = JrdbFolderSource(*made, on_bad_frame="raise")
    return src, [f.frame for f in src]


# ---------------------------------------------------------------------------------------------
# Makers: KITTI


_CALIB = {
    "P0": "721.5 0 609.5 44.8 0 721.5 172.8 0.2 0 0 1 0.003",
    "P1": "721.5 0 609.5 -339.5 0 721.5 172.8 2.2 0 0 1 0.003",
    "P2": "721.5 0 609.5 44.8 0 721.5 172.8 0.2 0 0 1 0.003",
    "P3": "721.5 0 609.5 -339.5 0 721.5 172.8 2.2 0 0 1 0.003",
    "R0_rect": "1 0 0 0 1 0 0 0 1",
    "Tr_velo_to_cam": "0 -1 0 0 0 0 -1 0 1 0 0 0",
}


def _calib_text(drop: str | None = None) -> str:
    return "".join(f"{k}: {v}\n" for k, v in _CALIB.items() if k != drop)


def make_calib_without_r0(tmp: Path) -> Path:
    (tmp / "calib.txt").write_text(_calib_text(drop="R0_rect"))
    return tmp / "calib.txt"


def _pointrcnn_rows(frames: int) -> list[str]:
    # one car 15 m ahead, drifting right: frame,type,x1,y1,x2,y2,score,h,w,l,x,y,z,rot_y,alpha
    return [
        f"{f},2,{560 + 2 * f},{150},{660 + 2 * f},{230},5.0,1.5,1.6,4.0,{0.1 * f},1.6,15.0,0.0,0.0"
        for f in range(frames)
    ]


def make_kitti_root(tmp: Path, bad_line: str | None = None, extra: list[str] = ()) -> Path:
    root = tmp / "kitti"
    (root / "calib").mkdir(parents=True)
    (root / "calib" / "0000.txt").write_text(_calib_text())
    (root / "seqmaps").mkdir()
    (root / "seqmaps" / "train.seqmap").write_text("0000 empty 000000 000005\n")
    rows = _pointrcnn_rows(5)
    if bad_line is not None:
        rows.insert(2, bad_line)  # file line 3
    det = root / "detections_3d_pointrcnn" / "Car" / "0000.txt"
    det.parent.mkdir(parents=True)
    det.write_text("\n".join([*rows, *extra]) + "\n")
    return root


def _track_kitti(*extra: str) -> Callable[[Path], int]:
    from jrmot_train.track import main

    return lambda root: main(
        ["kitti", "--root", str(root), "--out", str(root.parent / "out"), "--classes", "Car",
         "--no-rrc", *extra]
    )  # fmt: skip


def _summary_skips(root: Path, rc: int) -> int:
    assert rc == 0
    summary = json.loads((root.parent / "out" / "summary.json").read_text())
    return int(summary["skipped_detection_lines"])


def make_empty_seqmap(tmp: Path) -> list[str]:
    (tmp / "label_02").mkdir()
    (tmp / "res").mkdir()
    row = "0 0 Car 0 0 0.0 100 100 200 200 1.5 1.6 4.0 0.0 1.5 10.0 0.0"
    (tmp / "label_02" / "0000.txt").write_text(row + "\n")
    (tmp / "res" / "0000.txt").write_text(row + " 1\n")
    (tmp / "empty.seqmap").write_text("\n")
    return [
        "--gt-dir",
        str(tmp),
        "--results",
        str(tmp / "res"),
        "--seqmap",
        str(tmp / "empty.seqmap"),
    ]


# ---------------------------------------------------------------------------------------------
# Makers: NPZ detections, bundles, bags, generated sets


def make_truncated_npz(tmp: Path) -> Path:
    from tracking.runners.npz import write_detections_npz
    from tracking.types import Detections3D, FrameInput

    boxes = np.tile([5.0, 1, 0, 1, 1, 1, 0.2], (50, 1))
    frames = [FrameInput(f, Detections3D(boxes, np.full(50, 0.9))) for f in range(4)]
    path = tmp / "dets" / "seq.npz"
    path.parent.mkdir()
    write_detections_npz(path, frames, "seq")
    path.write_bytes(path.read_bytes()[: path.stat().st_size // 2])
    return path


def _bundle(tmp: Path) -> Path:
    import torch

    from models.bundle import ExportArtifact, write_bundle

    art = ExportArtifact("m", "reid", {}, {"w": torch.arange(4.0)})
    return write_bundle(tmp / "bundle", [art])


def _point_weights_at(tmp: Path, target: str) -> Path:
    """Move the bundle's weights to ``target`` (relative to the bundle) and the manifest too,
    checksums intact: only the path is wrong."""
    bundle = _bundle(tmp)
    manifest = json.loads((bundle / "manifest.json").read_text())
    dest = (bundle / target).resolve() if not os.path.isabs(target) else Path(target)
    shutil.move(bundle / "m.safetensors", dest)
    manifest["models"]["m"]["weights_file"] = target
    (bundle / "manifest.json").write_text(json.dumps(manifest))
    return bundle


def make_weights_outside_relative(tmp: Path) -> Path:
    return _point_weights_at(tmp, "../outside.safetensors")


def make_weights_outside_absolute(tmp: Path) -> Path:
    return _point_weights_at(tmp, str(tmp / "elsewhere.safetensors"))


def make_changed_weights(tmp: Path) -> Path:
    bundle = _bundle(tmp)
    blob = bytearray((bundle / "m.safetensors").read_bytes())
    blob[-1] ^= 0xFF
    (bundle / "m.safetensors").write_bytes(bytes(blob))
    return bundle


def run_load_bundle(path: Path):
    from models.bundle import load_bundle

    return load_bundle(path)


def make_bag(tmp: Path) -> Path:
    from tracking.sources.frame import SensorFrame
    from tracking.sources.images import encode_jpeg
    from tracking.sources.rosbag import write_rosbag

    img = np.full((40, 200, 3), 90, np.uint8)
    clouds = {k: np.ones((10, 4)) for k in ("upper", "lower")}
    write_rosbag(tmp / "b.bag", [SensorFrame("s", 0, 1000.0, img, clouds, encode_jpeg(img))])
    return tmp / "b.bag"


def run_bag_missing_topic(path: Path):
    from tracking.geometry.projection import CylindricalCamera
    from tracking.geometry.transforms import RigidTransform
    from tracking.sources.rosbag import RosbagSource

    l2b = {k: RigidTransform(np.eye(3), np.zeros(3)) for k in ("upper", "lower")}
    cam = CylindricalCamera(200, 40, 20.0, 20.0)
    return list(RosbagSource(path, camera=cam, lidar_to_base=l2b, image_topic="/no/such/topic"))


_GEN = ["--sequences", "2", "--frames", "3", "--width", "128", "--quiet"]


def make_generated_set(tmp: Path) -> Path:
    from datamodules.sample.cli import main

    assert main(["--out", str(tmp / "set"), *_GEN]) == 0
    return tmp / "set"


def make_foreign_folder(tmp: Path) -> Path:
    (tmp / "thesis").mkdir()
    (tmp / "thesis" / "thesis.tex").write_text("x")
    return tmp / "thesis"


def _generate(*extra: str) -> Callable[[Path], int]:
    from datamodules.sample.cli import main

    return lambda out: main(["--out", str(out), "--sequences", "1", "--frames", "2", "--width",
                             "128", "--quiet", *extra])  # fmt: skip


def _eval(argv: list[str]) -> int:
    from tracking.evaluation.cli import main

    return main(argv)


def _read(reader: str) -> Callable[[Path], Any]:
    """A reader by dotted name, imported when the case runs."""
    module, _, name = reader.rpartition(".")

    def run(path: Path) -> Any:
        import importlib

        return getattr(importlib.import_module(module), name)(path)

    return run


# ---------------------------------------------------------------------------------------------
# The matrix

CASES = [
    # readers: JRDB
    Case("pcd_corrupt_lzf_payload", make_lzf_overrun, _read("tracking.io.jrdb.pcd.read_pcd"),
         Raises(DataFormatError, ("bad.pcd", "field 'DATA'", "LZF data is corrupt"))),
    Case("pcd_truncated", make_truncated_pcd, _read("tracking.io.jrdb.pcd.read_pcd"),
         Raises(DataFormatError, ("bad.pcd", "field 'DATA'", "file truncated"))),
    Case("jpeg_truncated", make_truncated_jpeg, _read("tracking.io.images.read_image_rgb"),
         Raises(DataFormatError, ("cut.jpg", "not a decodable"))),
    Case("labels_json_truncated", make_truncated_labels_json,
         _read("tracking.io.jrdb.labels.read_labels_3d"),
         Raises(DataFormatError, ("s.json", "not valid JSON"))),
    Case("kitti_calib_missing_key", make_calib_without_r0,
         _read("tracking.io.kitti.calib.read_kitti_calib"),
         Raises(DataFormatError, ("calib.txt", "field 'R0_rect'", "missing calibration key"))),
    # sources: JRDB folder (the generated set, altered)
    Case("jrdb_png_panoramas", make_png_panoramas, run_folder_source,
         Accepts(lambda made, out: len(out[1]), 2)),
    Case("jrdb_upper_case_jpg", make_upper_case_jpg, run_folder_source,
         Accepts(lambda made, out: len(out[1]), 2)),
    Case("jrdb_zero_frames", make_no_image_files, run_folder_source,
         Raises(DataFormatError, ("image_stitched", "sequence has 0 frames"))),
    Case("jrdb_nonfinite_lidar_points", make_nonfinite_points, run_folder_source,
         Skips(lambda made, out: out[0].skips.as_dict().get("nonfinite_points", 0), 4,
               ("dropped 4 LiDAR points with a non-finite coordinate",))),
    # sources: rosbag
    Case("rosbag_missing_topic", make_bag, run_bag_missing_topic,
         Raises("tracking.sources.frame.SourceError",
                ("'/no/such/topic' not in the bag", "velodyne_points"))),
    # models: bundle
    Case("bundle_weights_outside_relative", make_weights_outside_relative, run_load_bundle,
         Raises("models.bundle.BundleError",
                ("models.m.weights_file", "../outside.safetensors", "outside the bundle"))),
    Case("bundle_weights_outside_absolute", make_weights_outside_absolute, run_load_bundle,
         Raises("models.bundle.BundleError",
                ("models.m.weights_file", "elsewhere.safetensors", "outside the bundle"))),
    Case("bundle_changed_weights", make_changed_weights, run_load_bundle,
         Raises("models.bundle.BundleError", ("m.safetensors", "does not match the manifest"))),
    # runners: NPZ and KITTI detections
    Case("npz_truncated_reader", make_truncated_npz, _read("tracking.runners.npz.read_detections_npz"),
         Raises("tracking.runners.npz.DetectionsFileError", ("seq.npz", "not a readable NPZ file"))),
    Case("npz_truncated_cli", make_truncated_npz,
         lambda p: __import__("jrmot_train.track", fromlist=["main"]).main(
             ["npz", "--detections", str(p), "--out", str(p.parent.parent / "out")]),
         Exits(2, ("jrmot-track: error:", "seq.npz", "not a readable NPZ file"))),
    Case("kitti_detection_bad_line_skipped",
         lambda t: make_kitti_root(t, bad_line="2,2,abc,150,660,230,5.0,1.5,1.6,4.0,0,1.6,15,0,0"),
         _track_kitti(),
         Skips(lambda root, rc: _summary_skips(root, rc), 1,
               ("skipped 1 bad detection lines", "Car/0000.txt:line 3", "field 'x1'"))),
    Case("kitti_detection_short_line_skipped",
         lambda t: make_kitti_root(t, bad_line="2,2,560,150"), _track_kitti(),
         Skips(lambda root, rc: _summary_skips(root, rc), 1,
               ("Car/0000.txt:line 3", "expected 15 columns"))),
    Case("kitti_detection_past_the_end_skipped",
         lambda t: make_kitti_root(t, extra=_pointrcnn_rows(7)[5:]), _track_kitti(),
         Skips(lambda root, rc: _summary_skips(root, rc), 2,
               ("2 detections at frames past the sequence's 0..4",))),
    Case("kitti_detection_bad_line_strict",
         lambda t: make_kitti_root(t, bad_line="2,2,abc,150,660,230,5.0,1.5,1.6,4.0,0,1.6,15,0,0"),
         _track_kitti("--strict"),
         Exits(2, ("jrmot-track: error:", "Car/0000.txt:line 3", "field 'x1'"))),
    Case(
        "track_raw_missing_bundle",
        lambda t: t,
        lambda t: __import__("jrmot_train.track", fromlist=["main"]).main(
            ["raw", "--root", str(t / "none"), "--out", str(t / "out"), "--bundle", str(t / "nob")]
        ),
        Exits(2, ("jrmot-track: error:", "nob", "no manifest.json")),
    ),
    # evaluation CLI
    Case("eval_jrdb3d_results_shifted_one_frame", lambda t: _jrdb_eval_layout(t, range(1, 4)),
         _eval, Exits(2, ("jrmot-eval: error:", "s.txt:line 3", "frame 3 outside the ground "
                          "truth's frames 0..2", "--seqmap"))),
    Case("eval_jrdb3d_json_duplicate_id", lambda t: _jrdb_eval_layout(t, range(3), duplicate_in=1),
         _eval, Exits(2, ("s.json", "track id 0 appears twice in frame 1"),
                      ("Traceback", "line -1"))),
    Case("eval_empty_seqmap", make_empty_seqmap, _eval,
         Exits(2, ("jrmot-eval: error:", "empty.seqmap", "lists no sequences"))),
    # generator CLI
    Case("generate_into_generated_set", make_generated_set, _generate(),
         Exits(2, ("holds a generated sample set", "--overwrite"))),
    Case("generate_overwrite_foreign_folder", make_foreign_folder, _generate("--overwrite"),
         Exits(2, ("thesis", "not a generated sample set", "nothing was removed"))),
]  # fmt: skip


@pytest.mark.parametrize("case", CASES, ids=[c.name for c in CASES])
def test_bad_input(case: Case, tmp_path: Path, capsys, caplog, request):
    if case.name.startswith("jrdb_"):  # rows on a copy of the generated sample set
        _SAMPLE["root"] = request.getfixturevalue("sample_root")
    made = case.make(tmp_path)
    capsys.readouterr()
    caplog.clear()
    expect = case.expect
    if isinstance(expect, Raises):
        with pytest.raises(expect.error_type()) as info:
            case.run(made)
        message = str(info.value)
        assert not isinstance(info.value, TypeError | AttributeError | IndexError | KeyError)
        for fragment in expect.fragments:
            assert fragment in message, (fragment, message)
        for fragment in expect.absent:
            assert fragment not in message, (fragment, message)
    elif isinstance(expect, Exits):
        rc = case.run(made)
        err = capsys.readouterr().err
        assert rc == expect.rc, err
        for fragment in expect.fragments:
            assert fragment in err, (fragment, err)
        for fragment in expect.absent:
            assert fragment not in err, (fragment, err)
    elif isinstance(expect, Accepts):
        assert expect.count(made, case.run(made)) == expect.n
    else:
        with caplog.at_level(logging.WARNING):
            out = case.run(made)
        assert expect.count(made, out) == expect.n
        warnings = "\n".join(r.getMessage() for r in caplog.records if r.levelno >= logging.WARNING)
        for fragment in expect.fragments:
            assert fragment in warnings, (fragment, warnings)


def test_every_row_has_a_unique_name():
    names = [c.name for c in CASES]
    assert len(set(names)) == len(names)


# ---------------------------------------------------------------------------------------------
# Behaviour beyond one bad file


def test_generate_overwrite_replaces_the_old_set_whole(tmp_path, capsys):
    """Case 2: 2 sequences x 3 frames, then 1 x 2 with --overwrite: nothing old is left."""
    out = make_generated_set(tmp_path)
    assert _generate("--overwrite")(out) == 0
    splits = json.loads((out / "splits.json").read_text())
    seqs = sorted(sum(splits.values(), []))
    assert len(seqs) == 1
    assert sorted(p.name for p in (out / "images" / "image_stitched").iterdir()) == seqs
    assert sorted(p.stem for p in (out / "labels" / "labels_3d").glob("*.json")) == seqs
    images = sorted((out / "images" / "image_stitched" / seqs[0]).glob("*.jpg"))
    labels = json.loads((out / "labels" / "labels_3d" / f"{seqs[0]}.json").read_text())["labels"]
    assert len(images) == len(labels) == 2
    for lidar in ("upper_velodyne", "lower_velodyne"):
        assert sorted((out / "pointclouds" / lidar).iterdir()) == [
            out / "pointclouds" / lidar / seqs[0]
        ]


def test_foreign_folder_survives_overwrite(tmp_path, capsys):
    folder = make_foreign_folder(tmp_path)
    assert _generate("--overwrite")(folder) == 2
    assert (folder / "thesis.tex").read_text() == "x"


def _kitti_eval_layout(tmp: Path, pedestrian_id: int) -> list[str]:
    """One car (id 0) and one pedestrian (id 1) in ground truth, over 3 frames; the tracker
    finds both, the car as id 5 and the pedestrian as ``pedestrian_id``."""

    def row(f, tid, typ, box, score=None):
        x1, y1, x2, y2 = box
        line = f"{f} {tid} {typ} 0 0 0.0 {x1} {y1} {x2} {y2} 1.5 1.6 4.0 0.0 1.5 10.0 0.0"
        return line + (f" {score}" if score is not None else "")

    car, ped = (100, 100, 200, 200), (400, 100, 450, 220)
    gt = [r for f in range(3) for r in (row(f, 0, "Car", car), row(f, 1, "Pedestrian", ped))]
    res = [
        r
        for f in range(3)
        for r in (row(f, 5, "Car", car, 1), row(f, pedestrian_id, "Pedestrian", ped, 1))
    ]
    res.append(
        row(2, 9, "Car", (600, 100, 700, 200), 1)
    )  # a false positive, to score non-trivially
    (tmp / "label_02").mkdir(parents=True)
    (tmp / "res").mkdir()
    (tmp / "label_02" / "0000.txt").write_text("\n".join(gt) + "\n")
    (tmp / "res" / "0000.txt").write_text("\n".join(res) + "\n")
    (tmp / "seqmap").write_text("0000 empty 000000 000003\n")
    return ["--gt-dir", str(tmp), "--results", str(tmp / "res"), "--seqmap", str(tmp / "seqmap"),
            "--classes", "car", "pedestrian", "--out", str(tmp / "m.json")]  # fmt: skip


def test_ids_reused_across_classes_score_as_distinct_ids(tmp_path, capsys):
    """Case 9: trackeval keeps ids per class; the same id on a car and a pedestrian is two
    tracks, and scores exactly as if the ids were distinct."""
    reused, distinct = tmp_path / "reused", tmp_path / "distinct"
    assert _eval(_kitti_eval_layout(reused, pedestrian_id=5)) == 0, capsys.readouterr().err
    assert _eval(_kitti_eval_layout(distinct, pedestrian_id=6)) == 0
    a = json.loads((reused / "m.json").read_text())
    b = json.loads((distinct / "m.json").read_text())
    assert a == b
    assert a["car"]["CLR_TP"] == 3 and a["car"]["CLR_FP"] == 1
    assert a["pedestrian"]["CLR_TP"] == 3 and a["pedestrian"]["IDSW"] == 0


def test_id_twice_within_one_class_is_still_refused(tmp_path, capsys):
    argv = _kitti_eval_layout(tmp_path, pedestrian_id=5)
    res = tmp_path / "res" / "0000.txt"
    rows = res.read_text().splitlines()
    res.write_text(
        "\n".join([*rows, rows[0].replace(" 100 100 200 200 ", " 800 100 900 200 ")]) + "\n"
    )
    assert _eval(argv) == 2
    assert "track id 5 appears twice in frame 0" in capsys.readouterr().err


def test_jrdb3d_with_a_seqmap_takes_its_frame_count(tmp_path, capsys):
    """With --seqmap the count is the seqmap's: a result at frame 3 of a 4-frame sequence is
    scored (a false positive), not refused."""
    argv = _jrdb_eval_layout(tmp_path, range(4))
    (tmp_path / "seqmap").write_text("s empty 000000 000004\n")
    assert (
        _eval([*argv, "--seqmap", str(tmp_path / "seqmap"), "--out", str(tmp_path / "m.json")]) == 0
    )
    m = json.loads((tmp_path / "m.json").read_text())["pedestrian"]
    assert (m["CLR_TP"], m["CLR_FP"], m["CLR_FN"]) == (3, 1, 0)


def test_jrdb3d_frame_range_from_timestamps(tmp_path, capsys):
    """The image timestamps give the sequence length: a result in a trailing frame without
    labels is inside the range and scores as a false positive."""
    from tracking.io.jrdb.dataset import write_image_timestamps

    argv = _jrdb_eval_layout(tmp_path, range(4))
    write_image_timestamps(
        tmp_path / "root" / "timestamps" / "s" / "frames_img.json",
        "s",
        {f: f / 15 for f in range(4)},
    )
    assert _eval([*argv, "--out", str(tmp_path / "m.json")]) == 0, capsys.readouterr().err
    m = json.loads((tmp_path / "m.json").read_text())["pedestrian"]
    assert (m["CLR_TP"], m["CLR_FP"]) == (3, 1)


# ---------------------------------------------------------------------------------------------
# The bundle swap (case 13)


def test_bundle_write_killed_between_renames_recovers_the_old_bundle(tmp_path, monkeypatch, caplog):
    """Kill the write after the old bundle is renamed away and before the new one is renamed
    in: the next load puts the old bundle back and says so; the next write leaves no staging."""
    import torch

    from models.bundle import ExportArtifact, load_bundle, write_bundle

    bundle = _bundle(tmp_path)
    old_sha = load_bundle(bundle).entries["m"].sha256
    real_rename = Path.rename

    def rename(self, target):
        if Path(self).name.startswith(".bundle.tmp-"):
            raise KeyboardInterrupt  # the process dies here
        return real_rename(self, target)

    monkeypatch.setattr(Path, "rename", rename)
    new = ExportArtifact("m", "reid", {}, {"w": torch.arange(4.0) + 1})
    with pytest.raises(KeyboardInterrupt):
        write_bundle(bundle, [new])
    monkeypatch.setattr(Path, "rename", real_rename)
    assert not bundle.exists()
    assert [p.name.split("-")[0] for p in tmp_path.glob(".bundle.*")] == [".bundle.old"]
    with caplog.at_level(logging.WARNING):
        again = load_bundle(bundle)
    assert again.entries["m"].sha256 == old_sha
    assert "restored the previous bundle" in caplog.text
    assert not list(tmp_path.glob(".bundle.*"))


def test_bundle_write_removes_stale_staging_folders(tmp_path):
    import torch

    from models.bundle import ExportArtifact, load_bundle, write_bundle

    bundle = _bundle(tmp_path)
    for stale in (".bundle.tmp-deadbeef", ".bundle.old-cafef00d"):
        (tmp_path / stale).mkdir()
        (tmp_path / stale / "m.safetensors").write_bytes(b"x" * 1000)
    write_bundle(bundle, [ExportArtifact("n", "reid", {}, {"w": torch.zeros(2)})])
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bundle"]
    assert load_bundle(bundle).names == ["m", "n"]


# ---------------------------------------------------------------------------------------------
# Result file modes (case 14)


def test_result_files_get_the_mode_of_a_plain_open(tmp_path):
    from tracking.pipeline.run import atomic_write_text

    old = os.umask(0o022)
    try:
        atomic_write_text(tmp_path / "a.txt", "x")
        os.umask(0o027)
        atomic_write_text(tmp_path / "b.txt", "x")
    finally:
        os.umask(old)
    assert (tmp_path / "a.txt").stat().st_mode & 0o777 == 0o644
    assert (tmp_path / "b.txt").stat().st_mode & 0o777 == 0o640

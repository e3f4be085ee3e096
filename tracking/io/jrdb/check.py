"""Check a JRDB download before training on it: one report of everything missing or wrong.

``check_jrdb_root(root)`` looks at a train root (``train_dataset_with_activity/``), a test root
(``test_dataset_without_labels/``) or the download folder holding both, and returns a
``CheckReport``; it never raises on bad data. Checked, per root:

* the folders the readers use: ``calibration/``, ``images/image_stitched/``,
  ``pointclouds/{upper,lower}_velodyne/``, ``timestamps/`` and, on a train root,
  ``labels/labels_3d/`` and ``labels/labels_2d_stitched/``;
* sequence names against JRDB 2019's (``tracking.io.jrdb.sequences``): each expected sequence
  present in every folder, no unknown ones; a test root given where a train root is expected
  (no labels, test sequence names) is named as such;
* frames per sequence: the same frame numbers in stitched images, both velodynes and both
  timestamp files;
* calibration: ``read_jrdb_calibration`` (the keys the readers need);
* labels: every 3D and stitched 2D label file parses (``read_labels_3d`` / ``read_labels_2d``).
"""

from __future__ import annotations

import os
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from functools import partial
from pathlib import Path

from tracking.io.errors import DataFormatError
from tracking.io.jrdb.calibration import LIDARS, read_jrdb_calibration
from tracking.io.jrdb.dataset import read_image_timestamps, read_pointcloud_timestamps
from tracking.io.jrdb.labels import read_labels_2d, read_labels_3d
from tracking.io.jrdb.sequences import (
    JRDB_TEST_SEQUENCES,
    JRDB_TRAIN_SEQUENCES,
    TEST_ROOT_NAME,
    TRAIN_ROOT_NAME,
)

KINDS = ("train", "test")


@dataclass(frozen=True)
class Problem:
    """One thing wrong: ``where`` (a path, or a sequence's name) and ``what``."""

    where: str
    what: str

    def __str__(self) -> str:
        return f"{self.where}: {self.what}"


@dataclass
class CheckReport:
    """What ``check_jrdb_root`` found: the roots it checked (kind -> path) and the problems."""

    root: str
    roots: dict[str, str] = field(default_factory=dict)
    sequences: dict[str, int] = field(default_factory=dict)  # name -> frames, checked sequences
    problems: list[Problem] = field(default_factory=list)

    @property
    def ok(self) -> bool:
        return not self.problems

    def add(self, where: str | Path, what: str) -> None:
        self.problems.append(Problem(str(where), what))

    def format(self) -> str:
        lines = [f"JRDB check of {self.root}"]
        for kind, path in self.roots.items():
            lines.append(f"  {kind} root: {path}")
        total = sum(self.sequences.values())
        lines.append(f"  {len(self.sequences)} sequences, {total} frames (stitched images)")
        if self.ok:
            lines.append("OK: nothing missing or wrong")
        else:
            lines.append(f"{len(self.problems)} problem(s):")
            lines += [f"  - {p}" for p in self.problems]
        return "\n".join(lines)


def check_jrdb_root(
    root: str | Path,
    expect: str | None = None,
    sequences: Sequence[str] | None = None,
) -> CheckReport:
    """Check ``root``: a train root, a test root, or the download folder holding both.

    expect: "train" or "test" when ``root`` is one root (default "train"); a download folder
    checks its train root as train and its test root as test.
    sequences: check only these names (a partial download; in a download folder each root
    checks those of its kind); default: all of JRDB 2019's for the root's kind.
    """
    base = Path(root)
    report = CheckReport(str(base))
    if not base.is_dir():
        report.add(base, "not a folder")
        return report
    if expect is not None and expect not in KINDS:
        raise ValueError(f"expect must be one of {KINDS}, got {expect!r}")
    sub = {k: base / name for k, name in (("train", TRAIN_ROOT_NAME), ("test", TEST_ROOT_NAME))}
    if any(p.is_dir() for p in sub.values()):
        kinds = [expect] if expect else list(KINDS)
        for name in sequences or []:
            if not any(name in _official(k) for k in kinds):
                report.add(name, f"not a JRDB 2019 {' or '.join(kinds)} sequence")
        for kind in kinds:
            if not sub[kind].is_dir():
                report.add(sub[kind], f"missing (the download's {kind} root)")
                continue
            mine = None if sequences is None else [n for n in sequences if n in _official(kind)]
            _check_one(report, sub[kind], kind, mine)
        return report
    _check_one(report, base, expect or "train", sequences)
    return report


def _official(kind: str) -> tuple[str, ...]:
    return JRDB_TRAIN_SEQUENCES if kind == "train" else JRDB_TEST_SEQUENCES


def _subfolders(folder: Path) -> set[str]:
    return {p.name for p in folder.iterdir() if p.is_dir()} if folder.is_dir() else set()


def _label_stems(folder: Path) -> set[str]:
    return {p.stem for p in folder.glob("*.json")} if folder.is_dir() else set()


def _check_one(report: CheckReport, root: Path, kind: str, only: Sequence[str] | None) -> None:
    report.roots[kind] = str(root)
    if _looks_like_test_root(root) and kind == "train":
        report.add(
            root,
            "this is a JRDB test root (no labels/, test sequence names); a train root is "
            f"expected: give .../{TRAIN_ROOT_NAME} or the download folder holding it (or pass "
            "--expect test)",
        )
        return
    if _looks_like_train_root(root) and kind == "test":
        report.add(
            root,
            f"this is a JRDB train root (labels/, train sequence names); a test root is expected: "
            f"give .../{TEST_ROOT_NAME}",
        )
        return
    expected = list(only) if only is not None else list(_official(kind))
    for name in expected:
        if name not in _official(kind):
            other = "test" if kind == "train" else "train"
            known = name in _official(other)
            report.add(
                name,
                f"not a JRDB 2019 {kind} sequence" + (f" (it is a {other} one)" if known else ""),
            )
    folders = {
        "images/image_stitched": root / "images" / "image_stitched",
        **{f"pointclouds/{lidar}": root / "pointclouds" / lidar for lidar in LIDARS},
    }
    labels = {}
    if kind == "train":
        labels = {
            "labels/labels_3d": root / "labels" / "labels_3d",
            "labels/labels_2d_stitched": root / "labels" / "labels_2d_stitched",
        }
    for rel, path in {**folders, **labels, "timestamps": root / "timestamps"}.items():
        if not path.is_dir():
            report.add(path, f"missing folder ({rel})")
    _check_calibration(report, root)
    listed = {rel: _subfolders(path) for rel, path in folders.items()}
    listed["timestamps"] = _subfolders(root / "timestamps")
    listed.update({rel: _label_stems(path) for rel, path in labels.items()})
    for rel, names in listed.items():
        where = root / rel
        if not where.is_dir():
            continue
        for name in expected:
            if name not in names:
                report.add(where, f"sequence {name} missing")
        if only is None:
            for name in sorted(names - set(expected)):
                report.add(where / name, f"unknown sequence (not a JRDB 2019 {kind} sequence)")
    for name in expected:
        _check_sequence(report, root, name, kind)


def _root_sequences(root: Path) -> set[str]:
    return _subfolders(root / "images" / "image_stitched") | _subfolders(
        root / "pointclouds" / LIDARS[0]
    )


def _looks_like_test_root(root: Path) -> bool:
    names = _root_sequences(root)
    return not (root / "labels").is_dir() and bool(names) and names <= set(JRDB_TEST_SEQUENCES)


def _looks_like_train_root(root: Path) -> bool:
    names = _root_sequences(root)
    return (root / "labels").is_dir() and bool(names) and names <= set(JRDB_TRAIN_SEQUENCES)


def _check_calibration(report: CheckReport, root: Path) -> None:
    folder = root / "calibration"
    if not folder.is_dir():
        hint = (
            " (found calib/: JRDB's readers expect calibration/)"
            if (root / "calib").is_dir()
            else ""
        )
        report.add(folder, "missing folder" + hint)
        return
    _guard(report, folder, lambda: read_jrdb_calibration(folder))


def _guard(report: CheckReport, where: Path, read: Callable[[], object]) -> object | None:
    """Run one reader; its error becomes a problem (the readers' errors name file and field)."""
    try:
        return read()
    except DataFormatError as err:
        report.add(err.path, str(err).removeprefix(err.path).lstrip(":").strip())
    except (OSError, ValueError, KeyError, TypeError) as err:
        report.add(where, str(err))
    return None


def _frames(folder: Path, ext: str) -> set[int]:
    out = set()
    with os.scandir(folder) as entries:
        for e in entries:
            stem, dot, suffix = e.name.partition(".")
            if dot and suffix == ext and stem.isdigit():
                out.add(int(stem))
    return out


def _describe(frames: set[int], ref: set[int]) -> str:
    missing, extra = sorted(ref - frames), sorted(frames - ref)
    parts = [f"{len(frames)} frames"]
    if missing:
        parts.append(f"missing {len(missing)} (first {missing[0]:06d})")
    if extra:
        parts.append(f"{len(extra)} extra (first {extra[0]:06d})")
    return ", ".join(parts)


def _check_sequence(report: CheckReport, root: Path, name: str, kind: str) -> None:
    sources: dict[str, set[int]] = {}
    image_dir = root / "images" / "image_stitched" / name
    if image_dir.is_dir():
        sources["images/image_stitched"] = _frames(image_dir, "jpg")
    for lidar in LIDARS:
        cloud_dir = root / "pointclouds" / lidar / name
        if cloud_dir.is_dir():
            sources[f"pointclouds/{lidar}"] = _frames(cloud_dir, "pcd")
    stamps = root / "timestamps" / name
    img_json, pc_json = stamps / "frames_img.json", stamps / "frames_pc.json"
    if stamps.is_dir():
        for path in (img_json, pc_json):
            if not path.is_file():
                report.add(path, "missing")
    if img_json.is_file():
        got = _guard(report, img_json, lambda: read_image_timestamps(img_json))
        if isinstance(got, dict):
            sources["timestamps/frames_img.json"] = set(got)
    if pc_json.is_file():
        got = _guard(report, pc_json, lambda: read_pointcloud_timestamps(pc_json))
        if isinstance(got, dict):
            for lidar, stamps_of in got.items():
                sources[f"timestamps/frames_pc.json ({lidar})"] = set(stamps_of)
    ref_key = next(iter(sources), None)
    if ref_key is not None:
        ref = sources[ref_key]
        report.sequences[name] = len(sources.get("images/image_stitched", ref))
        if not ref:
            report.add(name, f"no frames in {ref_key}")
        if any(frames != ref for frames in sources.values()):
            detail = "; ".join(f"{k}: {_describe(v, ref)}" for k, v in sources.items())
            report.add(name, f"frame counts differ across sensors ({detail})")
    if kind == "train":
        path_3d = root / "labels" / "labels_3d" / f"{name}.json"
        path_2d = root / "labels" / "labels_2d_stitched" / f"{name}.json"
        if path_3d.is_file():
            _guard(report, path_3d, partial(read_labels_3d, path_3d))
        if path_2d.is_file():
            _guard(report, path_2d, partial(read_labels_2d, path_2d))

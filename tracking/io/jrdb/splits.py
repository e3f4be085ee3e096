"""The splits of a JRDB-layout root (JRDB itself or the generated sample set). The one reader.

``<root>/splits.json`` (``{"train": [sequence, ...], "val": [...], "test": [...]}``) wins when
present: the generated sample set writes one, and a JRDB user may add one to override. A JRDB
download ships none: a train root (``train_dataset_with_activity/``) then gets JRDB 2019's
official train/val split, a test root (``test_dataset_without_labels/``) the official test list
(``tracking.io.jrdb.sequences``). A partial download (some official sequences absent) gets the
official splits restricted to the sequences it has, the absent ones counted in a log warning."""

from __future__ import annotations

import json
import logging
from pathlib import Path

from tracking.io.errors import DataFormatError
from tracking.io.jrdb.sequences import (
    JRDB_TEST_SEQUENCES,
    JRDB_TRAIN_SEQUENCES,
    TRAIN_ROOT_NAME,
    official_split,
)

SPLITS_FILE = "splits.json"

log = logging.getLogger(__name__)


def read_splits(root: str | Path) -> dict[str, list[str]]:
    """Every split of the root: split name -> sequence names, in file order.

    ``<root>/splits.json`` when present, else the official JRDB split when the root's sequences
    are JRDB 2019's (see the module docstring). Raises ``FileNotFoundError`` naming the path when
    neither applies, and ``DataFormatError`` (file, line, field) when the file is not JSON, not an
    object, or a split is not a list of sequence names. ``read_split`` asks for one split.
    """
    path = Path(root) / SPLITS_FILE
    if not path.is_file():
        return _official_splits_of(Path(root))
    try:
        splits = json.loads(path.read_text(encoding="utf-8"))
    except json.JSONDecodeError as err:
        raise DataFormatError(path, f"not JSON ({err.msg})", line=err.lineno) from err
    if not isinstance(splits, dict):
        raise DataFormatError(
            path, f"expected an object of split -> sequence names, got {type(splits).__name__}"
        )
    for key, names in splits.items():
        if not isinstance(names, list) or not all(isinstance(n, str) for n in names):
            raise DataFormatError(path, "must be a list of sequence names", field=str(key))
    return splits


def read_split(root: str | Path, split: str) -> list[str]:
    """The sequence names of one ``split``; ``DataFormatError`` naming the file and the split,
    and the splits it has, when it has no such split."""
    splits = read_splits(root)
    if split not in splits:
        raise DataFormatError(
            Path(root) / SPLITS_FILE, f"no such split (has {sorted(splits)})", field=split
        )
    return list(splits[split])


def _official_splits_of(base: Path) -> dict[str, list[str]]:
    """JRDB 2019's official splits for a root without ``splits.json`` whose sequence folders are
    all JRDB train (-> train, val) or all JRDB test (-> test) sequences."""
    present = _sequence_folders(base)
    if present and present <= set(JRDB_TRAIN_SEQUENCES):
        return _present(base, present, ("train", "val"))
    if present and present <= set(JRDB_TEST_SEQUENCES):
        return _present(base, present, ("test",))
    path = base / SPLITS_FILE
    if not present and (base / TRAIN_ROOT_NAME).is_dir():
        raise FileNotFoundError(
            f"{base} is the JRDB download folder, not a dataset root: use "
            f"{base / TRAIN_ROOT_NAME} (paths.jrdb_root={base} does that for every jrdb_* recipe)"
        )
    unknown = sorted(present - set(JRDB_TRAIN_SEQUENCES) - set(JRDB_TEST_SEQUENCES))
    raise FileNotFoundError(
        f"{path}: missing, and the root's sequences are not all JRDB 2019 train or test "
        f"sequences (found {len(present)}, unknown: {unknown[:3]}); add a {SPLITS_FILE} "
        '({"train": [...], "val": [...]}) or point the root at train_dataset_with_activity/'
    )


def _present(base: Path, present: set[str], names: tuple[str, ...]) -> dict[str, list[str]]:
    """The official splits ``names``, restricted to the sequences the root has (in index order);
    the absent ones are counted in a warning (a partial download)."""
    splits = {k: official_split(k) for k in names}
    absent = [n for k in names for n in splits[k] if n not in present]
    if absent:
        log.warning(
            "%s: partial JRDB root, %d official %s sequence(s) absent, left out of the splits "
            "(first: %s)", base, len(absent), "/".join(names), ", ".join(absent[:3]),
        )  # fmt: skip
    return {k: [n for n in v if n in present] for k, v in splits.items()}


def _sequence_folders(root: Path) -> set[str]:
    names: set[str] = set()
    for base in (root / "images" / "image_stitched", root / "pointclouds" / "upper_velodyne"):
        if base.is_dir():
            names.update(p.name for p in base.iterdir() if p.is_dir())
    return names

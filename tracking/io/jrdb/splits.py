"""``<root>/splits.json`` of a JRDB-layout root (JRDB itself or the generated sample set):
``{"train": [sequence, ...], "val": [...], "test": [...]}``. The one reader of that file."""

from __future__ import annotations

import json
from pathlib import Path

from tracking.io.errors import DataFormatError

SPLITS_FILE = "splits.json"


def read_splits(root: str | Path) -> dict[str, list[str]]:
    """Every split of ``<root>/splits.json``: split name -> sequence names, in file order.

    Raises ``FileNotFoundError`` naming the path when the file is missing, and
    ``DataFormatError`` (file, line, field) when it is not JSON, not an object, or a split is not
    a list of sequence names. No split is required here; ``read_split`` asks for one.
    """
    path = Path(root) / SPLITS_FILE
    if not path.is_file():
        raise FileNotFoundError(
            f"{path}: missing (a JRDB-layout root lists its sequences per split in {SPLITS_FILE})"
        )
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

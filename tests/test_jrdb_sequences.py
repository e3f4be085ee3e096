"""JRDB 2019's sequence lists, their indices and the default splits (tracking.io.jrdb.sequences)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from tracking.io.errors import DataFormatError
from tracking.io.jrdb.sequences import (
    JRDB_TEST_SEQUENCES,
    JRDB_TRAIN_SEQUENCES,
    JRDB_VAL_SEQUENCES,
    official_split,
    official_splits,
    sequence_index,
)
from tracking.io.jrdb.splits import read_splits


def test_the_lists_have_the_toolkit_shape() -> None:
    assert len(JRDB_TRAIN_SEQUENCES) == len(set(JRDB_TRAIN_SEQUENCES)) == 27
    assert len(JRDB_TEST_SEQUENCES) == len(set(JRDB_TEST_SEQUENCES)) == 27
    assert not set(JRDB_TRAIN_SEQUENCES) & set(JRDB_TEST_SEQUENCES)
    # the toolkit's index order is its lists' order, which is sorted by name
    assert list(JRDB_TRAIN_SEQUENCES) == sorted(JRDB_TRAIN_SEQUENCES)
    assert list(JRDB_TEST_SEQUENCES) == sorted(JRDB_TEST_SEQUENCES)


def test_indices_pinned_at_both_ends_and_in_the_middle() -> None:
    assert sequence_index("bytes-cafe-2019-02-07_0") == 0
    assert sequence_index("tressider-2019-04-26_2") == 26
    assert sequence_index("cubberly-auditorium-2019-04-22_1") == 0
    assert sequence_index("indoor-coupa-cafe-2019-02-06_0") == 12
    assert sequence_index("tressider-2019-04-26_3") == 26
    with pytest.raises(KeyError, match="not a JRDB 2019 sequence"):
        sequence_index("my-room_0")


def test_splits() -> None:
    val = official_split("val")
    train = official_split("train")
    assert len(val) == 7 and set(val) <= set(JRDB_TRAIN_SEQUENCES)
    assert len(train) == 20 and not set(train) & set(val)
    assert sorted(train + val) == sorted(JRDB_TRAIN_SEQUENCES)
    assert official_split("trainval") == list(JRDB_TRAIN_SEQUENCES)
    assert official_split("test") == list(JRDB_TEST_SEQUENCES)
    assert official_splits()["val"] == list(JRDB_VAL_SEQUENCES)
    with pytest.raises(ValueError, match="one of"):
        official_split("validation")


def _seq_folders(root: Path, names) -> Path:
    for n in names:
        (root / "images" / "image_stitched" / n).mkdir(parents=True)
    return root


def test_splits_for_root_defaults_and_override(tmp_path: Path) -> None:
    train = _seq_folders(tmp_path / "train", JRDB_TRAIN_SEQUENCES[:3])
    # a partial root: the official splits restricted to its sequences, in index order
    assert read_splits(train) == {
        "train": ["bytes-cafe-2019-02-07_0", "clark-center-2019-02-28_0"],
        "val": ["clark-center-2019-02-28_1"],
    }
    full = _seq_folders(tmp_path / "full", JRDB_TRAIN_SEQUENCES)
    assert read_splits(full) == {"train": official_split("train"), "val": official_split("val")}
    test = _seq_folders(tmp_path / "test", JRDB_TEST_SEQUENCES[:1])
    assert read_splits(test) == {"test": ["cubberly-auditorium-2019-04-22_1"]}
    (train / "splits.json").write_text(json.dumps({"train": ["a"], "val": ["b"]}))
    assert read_splits(train) == {"train": ["a"], "val": ["b"]}


def test_splits_for_root_errors(tmp_path: Path) -> None:
    own = _seq_folders(tmp_path / "own", ["my-room_0"])
    with pytest.raises(FileNotFoundError, match=r"splits.json: missing.*my-room_0"):
        read_splits(own)
    download = tmp_path / "download"
    (download / "train_dataset_with_activity").mkdir(parents=True)
    with pytest.raises(FileNotFoundError, match="is the JRDB download folder"):
        read_splits(download)
    (own / "splits.json").write_text('{"train": ["a"], "val": "b"}')
    with pytest.raises(DataFormatError, match="field 'val'"):
        read_splits(own)
    (own / "splits.json").write_text('{"train": [\n')
    with pytest.raises(DataFormatError, match="line 2"):
        read_splits(own)

"""JRDB 2019's sequence names, their leaderboard index, and the default train / val / test split.

Source: the JRDB toolkit (github.com/JRDB-dataset/jrdb_toolkit, commit 4fbf7d6), which lists the
27 labelled ("train") and 27 unlabelled ("test") sequences, in index order, in
``kitti_object_vis/kitti_object.py`` (``train`` / ``test``) and again in
``tracking_eval/convert_dataset_to_KITTI_tracking.py`` (``get_train_test_names``). A sequence's
index is its position in its list: the leaderboard's tracking files are ``%04d.txt`` by that
index (``tracking.io.jrdb.leaderboard``). Both lists happen to be sorted by name.

Validation: the seven sequences that ``detection_eval/README.md`` of the same toolkit suggests
("Suggested Validation Split"); ``train`` is the other 20 labelled sequences. JRDB's download
ships no split file; a ``splits.json`` at a dataset root overrides these (``tracking.io.jrdb.splits.read_splits``).
"""

from __future__ import annotations

# The download's two roots (JRDB 2019): the labelled train set and the unlabelled test set.
TRAIN_ROOT_NAME = "train_dataset_with_activity"
TEST_ROOT_NAME = "test_dataset_without_labels"

JRDB_TRAIN_SEQUENCES: tuple[str, ...] = (
    "bytes-cafe-2019-02-07_0",
    "clark-center-2019-02-28_0",
    "clark-center-2019-02-28_1",
    "clark-center-intersection-2019-02-28_0",
    "cubberly-auditorium-2019-04-22_0",
    "forbes-cafe-2019-01-22_0",
    "gates-159-group-meeting-2019-04-03_0",
    "gates-ai-lab-2019-02-08_0",
    "gates-basement-elevators-2019-01-17_1",
    "gates-to-clark-2019-02-28_1",
    "hewlett-packard-intersection-2019-01-24_0",
    "huang-2-2019-01-25_0",
    "huang-basement-2019-01-25_0",
    "huang-lane-2019-02-12_0",
    "jordan-hall-2019-04-22_0",
    "memorial-court-2019-03-16_0",
    "meyer-green-2019-03-16_0",
    "nvidia-aud-2019-04-18_0",
    "packard-poster-session-2019-03-20_0",
    "packard-poster-session-2019-03-20_1",
    "packard-poster-session-2019-03-20_2",
    "stlc-111-2019-04-19_0",
    "svl-meeting-gates-2-2019-04-08_0",
    "svl-meeting-gates-2-2019-04-08_1",
    "tressider-2019-03-16_0",
    "tressider-2019-03-16_1",
    "tressider-2019-04-26_2",
)

JRDB_TEST_SEQUENCES: tuple[str, ...] = (
    "cubberly-auditorium-2019-04-22_1",
    "discovery-walk-2019-02-28_0",
    "discovery-walk-2019-02-28_1",
    "food-trucks-2019-02-12_0",
    "gates-ai-lab-2019-04-17_0",
    "gates-basement-elevators-2019-01-17_0",
    "gates-foyer-2019-01-17_0",
    "gates-to-clark-2019-02-28_0",
    "hewlett-class-2019-01-23_0",
    "hewlett-class-2019-01-23_1",
    "huang-2-2019-01-25_1",
    "huang-intersection-2019-01-22_0",
    "indoor-coupa-cafe-2019-02-06_0",
    "lomita-serra-intersection-2019-01-30_0",
    "meyer-green-2019-03-16_1",
    "nvidia-aud-2019-01-25_0",
    "nvidia-aud-2019-04-18_1",
    "nvidia-aud-2019-04-18_2",
    "outdoor-coupa-cafe-2019-02-06_0",
    "quarry-road-2019-02-28_0",
    "serra-street-2019-01-30_0",
    "stlc-111-2019-04-19_1",
    "stlc-111-2019-04-19_2",
    "tressider-2019-03-16_2",
    "tressider-2019-04-26_0",
    "tressider-2019-04-26_1",
    "tressider-2019-04-26_3",
)

# detection_eval/README.md, "Suggested Validation Split" (all seven are train sequences).
JRDB_VAL_SEQUENCES: tuple[str, ...] = (
    "clark-center-2019-02-28_1",
    "gates-ai-lab-2019-02-08_0",
    "huang-2-2019-01-25_0",
    "meyer-green-2019-03-16_0",
    "nvidia-aud-2019-04-18_0",
    "tressider-2019-03-16_1",
    "tressider-2019-04-26_2",
)

SPLIT_NAMES = ("train", "val", "test", "trainval")


def official_split(name: str) -> list[str]:
    """Sequence names of split ``name``, in JRDB's index order.

    "train": the 20 labelled sequences outside ``val``; "val": the toolkit's suggested seven;
    "trainval": all 27 labelled sequences; "test": the 27 unlabelled leaderboard sequences.
    """
    if name == "train":
        val = set(JRDB_VAL_SEQUENCES)
        return [s for s in JRDB_TRAIN_SEQUENCES if s not in val]
    if name == "val":
        return list(JRDB_VAL_SEQUENCES)
    if name == "trainval":
        return list(JRDB_TRAIN_SEQUENCES)
    if name == "test":
        return list(JRDB_TEST_SEQUENCES)
    raise ValueError(f"JRDB split must be one of {SPLIT_NAMES}, got {name!r}")


def official_splits() -> dict[str, list[str]]:
    """{"train", "val", "test"} -> names: what a ``splits.json`` would hold for JRDB 2019."""
    return {k: official_split(k) for k in ("train", "val", "test")}


def sequence_index(name: str) -> int:
    """The sequence's index in its JRDB list (train or test): the leaderboard file's number."""
    for names in (JRDB_TRAIN_SEQUENCES, JRDB_TEST_SEQUENCES):
        if name in names:
            return names.index(name)
    raise KeyError(f"{name!r} is not a JRDB 2019 sequence (see tracking/io/jrdb/sequences.py)")


def is_test_sequence(name: str) -> bool:
    return name in JRDB_TEST_SEQUENCES

"""Score a folder of ``jrmot-track raw`` outputs against JRDB-format 3D labels (JRDB 3D mode).

Thin wrapper over the eval engineer's ``tracking.evaluation.jrdb`` protocol: pedestrians within
25 m, rotated 3D IoU with the vertical extents intersected (not the toolkit's union bug), CLEAR at
IoU 0.3, identity at 0.5, HOTA over its alphas. Results are the ``jrdb/<seq>.txt`` files; a
sequence without one (a partial run) is scored as empty output, with a warning naming it, as
``jrmot-eval`` and the JRDB leaderboard score it (``strict=True``: an error instead).
"""

from __future__ import annotations

import logging
from pathlib import Path

log = logging.getLogger(__name__)


def evaluate_run(
    data_root: Path,
    tracks_dir: Path,
    split: str | None = None,
    sequences: list[str] | None = None,
    strict: bool = False,
) -> dict[str, float]:
    """Pedestrian metrics (HOTA, DetA, AssA, MOTA, IDF1, IDSW, ...) over ``split``'s sequences
    (``tracking.io.jrdb.splits.read_split``), else ``sequences``, else all of the root's."""
    from tracking.evaluation.jrdb import evaluate_jrdb_tracks, read_jrdb_run
    from tracking.io.jrdb import JRDBDataset
    from tracking.io.jrdb.splits import read_split

    if sequences is None:
        if split is not None:
            sequences = read_split(data_root, split)
        else:
            sequences = JRDBDataset(data_root).sequences()
    n_frames = {s: len(JRDBDataset(data_root).sequence(s).frame_ids) for s in sequences}
    results = Path(tracks_dir) / "jrdb"
    gt, res, _, missing = read_jrdb_run(data_root, results, sequences=sequences, strict=strict)
    if missing:
        log.warning(
            "%d of %d sequences have no result file in %s, scored as empty output: %s",
            len(missing),
            len(sequences),
            results,
            ", ".join(missing),
        )
    return evaluate_jrdb_tracks(gt, res, n_frames)["pedestrian"]

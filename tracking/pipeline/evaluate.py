"""Score a folder of ``jrmot-track raw`` outputs against JRDB-format 3D labels (JRDB 3D mode).

Thin wrapper over the eval engineer's ``tracking.evaluation.jrdb`` protocol: pedestrians within
25 m, rotated 3D IoU with the vertical extents intersected (not the toolkit's union bug), CLEAR at
IoU 0.3, identity at 0.5, HOTA over its alphas. Results are the ``jrdb/<seq>.txt`` files.
"""

from __future__ import annotations

import json
from pathlib import Path


def evaluate_run(
    data_root: Path, tracks_dir: Path, split: str | None = None, sequences: list[str] | None = None
) -> dict[str, float]:
    """Pedestrian metrics (HOTA, DetA, AssA, MOTA, IDF1, IDSW, ...) over ``split``'s sequences."""
    from tracking.evaluation.jrdb import evaluate_jrdb_tracks, read_jrdb_layout
    from tracking.io.jrdb import JRDBDataset

    if sequences is None:
        if split is not None:
            splits = json.loads((Path(data_root) / "splits.json").read_text())
            if split not in splits:
                raise KeyError(
                    f"{data_root}/splits.json: no split {split!r}; it has {sorted(splits)}"
                )
            sequences = list(splits[split])
        else:
            sequences = JRDBDataset(data_root).sequences()
    n_frames = {s: len(JRDBDataset(data_root).sequence(s).frame_ids) for s in sequences}
    gt, res, _ = read_jrdb_layout(data_root, Path(tracks_dir) / "jrdb", sequences=sequences)
    return evaluate_jrdb_tracks(gt, res, n_frames)["pedestrian"]

"""Score a folder of ``jrmot-track raw`` outputs against JRDB-format 3D labels (JRDB 3D mode).

Similarity is 3D IoU in the base frame (vertical extents intersected, not JRDB's union bug);
metrics come from ``tracking.evaluation.evaluate_sequences`` (HOTA, CLEAR-MOT, identity).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from tracking.pipeline.run import SequenceTracks


def sequence_data(seq, tracks: SequenceTracks):
    """GT of a ``JRDBSequence`` and the tracks of the same frames -> ``SequenceData`` (3D IoU)."""
    from tracking.evaluation import SequenceData
    from tracking.geometry.iou import iou3d

    gt_ids, trk_ids, sims = [], [], []
    names: dict[str, int] = {}
    for f in seq.frame_ids:
        lab = seq.labels_3d(f)
        g = np.array([names.setdefault(i, len(names)) for i in lab.ids], np.int64)
        rows = tracks.at(f)
        gt_ids.append(g)
        trk_ids.append(tracks.ids[rows])
        if len(g) and len(rows):
            sims.append(np.clip(iou3d(lab.boxes, tracks.boxes[rows]), 0.0, 1.0))
        else:
            sims.append(np.zeros((len(g), len(rows))))
    return SequenceData(gt_ids, trk_ids, sims, name=seq.name)


def evaluate_run(
    data_root: Path, tracks_dir: Path, split: str | None = None, sequences: list[str] | None = None
) -> dict:
    """Metrics over the sequences of ``split`` (or ``sequences``) whose tracks exist in ``tracks_dir``."""
    from datamodules.jrdb import JRDBDataset
    from tracking.evaluation import evaluate_sequences

    ds = JRDBDataset(data_root)
    if sequences is None:
        sequences = (
            json.loads((Path(data_root) / "splits.json").read_text())[split]
            if split
            else ds.sequences()
        )
    data = []
    for name in sequences:
        path = Path(tracks_dir) / "tracks" / f"{name}.npz"
        if not path.exists():
            raise FileNotFoundError(f"{path}: no tracks for sequence {name} (was it tracked?)")
        data.append(sequence_data(ds.sequence(name), SequenceTracks.load_npz(path)))
    return evaluate_sequences(data)

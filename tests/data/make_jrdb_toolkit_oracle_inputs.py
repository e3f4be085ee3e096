"""Recreate the inputs of tests/data/jrdb_toolkit_oracle.json from their seeds.

    python tests/data/make_jrdb_toolkit_oracle_inputs.py OUT

writes, byte for byte what tests/data/jrdb_toolkit_oracle/ holds:

* ``OUT/root/labels/labels_3d/<seq>.json`` and ``OUT/root/splits.json`` (``{"val": [...]}``):
  the val sequences of a generated JRDB-layout set (``datamodules.sample``, ``SAMPLE``);
* ``OUT/results/<seq>.txt``: a noisy "tracker" in jrmot-track's JRDB format (the input of
  ``jrmot-eval --mode jrdb3d``), made from the ground truth with seed ``NOISE_SEED``: boxes
  jittered in position, size and yaw, detections dropped, ids switched and swapped, tracks
  fragmented, false positives added;
* ``OUT/results_labels_3d/<seq>.json``: the same tracker rows as JRDB ``labels_3d`` JSON with a
  ``score`` per box, the input the JRDB toolkit's converter reads for predictions. Its boxes are
  the ones read back from the ``.txt`` files, so both inputs hold the same numbers.

The oracle's "how" field says how the toolkit was run on these files.
"""

from __future__ import annotations

import json
import shutil
import sys
import tempfile
from pathlib import Path

import numpy as np

SAMPLE = {"sequences": 4, "frames": 40, "seed": 7, "width": 564}
SPLIT_FRACTIONS = {"val_fraction": 0.75, "test_fraction": 0.0}  # 3 val sequences, 1 train
NOISE_SEED = 20261217


def _noisy_tracker(gt, rng: np.random.Generator):
    """Tracker rows (frame, id, box, score) from ground truth ``JRDBTracks``."""
    from tracking.io.jrdb.results import JRDBTracks

    frames, ids, boxes, scores = [], [], [], []
    next_id = 100
    relabel: dict[int, int] = {}  # gt id -> current tracker id (changes at a switch)
    for t in range(int(gt.frame.max(initial=-1)) + 1):
        rows = np.flatnonzero(gt.frame == t)
        cur = {}
        for r in rows:
            g = int(gt.track_id[r])
            if g not in relabel or rng.random() < 0.03:  # a new id: a switch or a new track
                relabel[g] = next_id
                next_id += 1
            if rng.random() < 0.12:  # missed
                continue
            b = gt.boxes[r].copy()
            b[:2] += rng.normal(0.0, 0.12, 2)
            b[2] += rng.normal(0.0, 0.05)
            b[3:6] *= np.exp(rng.normal(0.0, 0.08, 3))
            b[6] += rng.normal(0.0, 0.2)
            cur[g] = (b, float(rng.uniform(0.3, 1.0)))
        # two people swap ids for this frame now and then
        keys = sorted(cur)
        swapped = {g: relabel[g] for g in keys}
        if len(keys) >= 2 and rng.random() < 0.1:
            a, c = rng.choice(len(keys), 2, replace=False)
            swapped[keys[a]], swapped[keys[c]] = swapped[keys[c]], swapped[keys[a]]
        for g in keys:
            b, s = cur[g]
            frames.append(t)
            ids.append(swapped[g])
            boxes.append(b)
            scores.append(s)
        for _ in range(rng.poisson(0.4)):  # false positives, some near a person
            if len(rows) and rng.random() < 0.5:
                b = gt.boxes[rng.choice(rows)].copy()
                b[:2] += rng.normal(0.0, 0.6, 2)
            else:
                b = np.array([*rng.uniform(-12, 12, 2), 0.0, 0.6, 0.5, 1.7, 0.0])
            b[6] = rng.uniform(-np.pi, np.pi)
            frames.append(t)
            ids.append(next_id)
            next_id += 1
            boxes.append(b)
            scores.append(float(rng.uniform(0.1, 0.6)))
    return JRDBTracks.from_arrays(
        frames, ids, np.reshape(boxes, (-1, 7)), np.asarray(scores, np.float64)
    )


def _labels_json_with_score(tracks, n_frames: int) -> dict:
    """JRDB labels_3d JSON of tracker rows, a ``score`` per box (the converter's prediction input)."""
    labels = {}
    for t in range(n_frames):
        objs = []
        for r in np.flatnonzero(tracks.frame == t):
            cx, cy, cz, l, w, h, yaw = (float(v) for v in tracks.boxes[r])
            objs.append(
                {
                    "label_id": f"pedestrian:{int(tracks.track_id[r])}",
                    "box": {"cx": cx, "cy": cy, "cz": cz, "l": l, "w": w, "h": h, "rot_z": yaw},
                    "score": float(tracks.score[r]),
                    "file_id": f"{t:06d}.pcd",
                }
            )
        labels[f"{t:06d}.pcd"] = objs
    return {"labels": labels}


def make_inputs(out: Path) -> list[str]:
    """Write the inputs under ``out`` (see the module docstring); returns the val sequences."""
    from datamodules.sample.config import SampleSetConfig
    from datamodules.sample.generate import generate_sample_set
    from tracking.io.jrdb.labels import read_labels_3d
    from tracking.io.jrdb.results import (
        read_jrdb_tracking_file,
        tracks_from_labels_3d,
        write_jrdb_tracking_file,
    )

    out = Path(out)
    with tempfile.TemporaryDirectory() as tmp:
        gen = Path(tmp) / "sample"
        generate_sample_set(gen, SampleSetConfig(**SAMPLE, **SPLIT_FRACTIONS))
        val = json.loads((gen / "splits.json").read_text())["val"]
        (out / "root" / "labels" / "labels_3d").mkdir(parents=True, exist_ok=True)
        for seq in val:
            shutil.copyfile(
                gen / "labels" / "labels_3d" / f"{seq}.json",
                out / "root" / "labels" / "labels_3d" / f"{seq}.json",
            )
    (out / "root" / "splits.json").write_text(json.dumps({"val": val}, indent=1) + "\n")
    rng = np.random.default_rng(NOISE_SEED)
    (out / "results_labels_3d").mkdir(parents=True, exist_ok=True)
    for seq in val:
        labels = read_labels_3d(out / "root" / "labels" / "labels_3d" / f"{seq}.json")
        n_frames = max(labels) + 1
        gt = tracks_from_labels_3d(labels)
        txt = out / "results" / f"{seq}.txt"
        write_jrdb_tracking_file(txt, _noisy_tracker(gt, rng))
        back = read_jrdb_tracking_file(txt)
        (out / "results_labels_3d" / f"{seq}.json").write_text(
            json.dumps(_labels_json_with_score(back, n_frames)) + "\n"
        )
    return val


if __name__ == "__main__":
    if len(sys.argv) != 2:
        sys.exit(__doc__)
    sys.path.insert(0, str(Path(__file__).resolve().parents[2]))
    print(make_inputs(Path(sys.argv[1])))

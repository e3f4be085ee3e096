"""A tiny JRDB-format panorama set for detector tests: bright 'people' on a noisy background,
one of them across the seam of every frame (written with the project's JRDB writers)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

WIDTH, HEIGHT = 576, 144


def synthetic_frame(rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """(H, W, 3) uint8 panorama and (N, 4) person boxes (x1 in [0, W), x2 > W at the seam)."""
    image = rng.integers(40, 90, (HEIGHT, WIDTH, 3)).astype(np.uint8)
    xs = [WIDTH - 12.0, *rng.uniform(20, WIDTH - 60, 2)]  # the first one crosses the seam
    boxes = []
    for x in xs:
        w, h = rng.uniform(18, 30), rng.uniform(50, 90)
        y = rng.uniform(10, HEIGHT - h - 2)
        colour = rng.integers(150, 255, 3)
        cols = np.mod(np.arange(int(x), int(x + w)), WIDTH)
        image[int(y) : int(y + h), cols] = colour
        image[int(y) : int(y + h / 5), cols] = (230, 190, 160)  # a head
        boxes.append([int(x), int(y), int(x + w), int(y + h)])
    return image, np.asarray(boxes, dtype=np.float64)


def write_synthetic_jrdb(root: Path, sequences: int = 3, frames: int = 3, seed: int = 0) -> Path:
    import cv2

    from tracking.io.jrdb import JRDBBoxes2D, write_labels_2d

    rng = np.random.default_rng(seed)
    names = [f"synth-{i:03d}_0" for i in range(sequences)]
    for name in names:
        folder = root / "images" / "image_stitched" / name
        folder.mkdir(parents=True)
        labels = {}
        for f in range(frames):
            image, boxes = synthetic_frame(rng)
            cv2.imwrite(str(folder / f"{f:06d}.jpg"), image[:, :, ::-1])
            n = len(boxes)
            labels[f] = JRDBBoxes2D(
                label_id=np.array([f"pedestrian:{k}" for k in range(n)]),
                track_id=np.arange(n, dtype=np.int64),
                boxes=boxes,
                occlusion=np.zeros(n, dtype=np.int64),
                truncated=np.zeros(n, dtype=bool),
            )
        out = root / "labels" / "labels_2d_stitched" / f"{name}.json"
        out.parent.mkdir(parents=True, exist_ok=True)
        write_labels_2d(out, labels)
    splits = {"train": names[:-1], "val": names[-1:], "test": []}
    (root / "splits.json").write_text(json.dumps(splits))
    return root

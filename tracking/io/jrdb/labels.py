"""JRDB label files: ``labels_3d/<seq>.json``, ``labels_2d_stitched/<seq>.json`` and the single
cameras' ``labels_2d/<seq>_image<k>.json`` (same schema as the stitched file, raw image pixels).

Both hold ``{"labels": {"<frame:06d>.<ext>": [object, ...]}}``; an object's ``label_id`` is
``"<category>:<id>"`` (``"pedestrian:12"``), the track identity across frames.
3D objects: ``box = {cx, cy, cz, l, w, h, rot_z}`` in the base frame (x forward, y left, z up;
the centre of the box; ``l`` along the heading ``rot_z`` about +z from +x), so a JRDB 3D box is
already the project's canonical ``[x, y, z, l, w, h, yaw]`` (yaw wrapped to [-pi, pi) on read).
2D stitched objects: ``box = [x, y, w, h]`` panorama pixels; read as ``[x1, y1, x2, y2]`` (a box
across the seam keeps x2 > image width).
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from tracking.geometry.transforms import FloatArray, wrap_angle
from tracking.io.errors import DataFormatError, require_file

OCCLUSION_LEVELS = ("Fully_visible", "Mostly_visible", "Severely_occluded", "Fully_occluded")
# in the order of the canonical box [x, y, z, l, w, h, yaw]
_BOX3D_KEYS = ("cx", "cy", "cz", "l", "w", "h", "rot_z")


@dataclass(frozen=True)
class JRDBBoxes3D:
    """3D labels of one frame. label_id: (N,) str; track_id: (N,) int64 (the number after ':');
    boxes: (N, 7) float64 [x, y, z, l, w, h, yaw], base frame; num_points: (N,) int64 (-1 when
    absent); observation_angle: (N,) float64 (NaN when absent)."""

    label_id: NDArray[np.str_]
    track_id: NDArray[np.int64]
    boxes: FloatArray
    num_points: NDArray[np.int64]
    observation_angle: FloatArray

    def __len__(self) -> int:
        return len(self.label_id)

    @staticmethod
    def empty() -> JRDBBoxes3D:
        return JRDBBoxes3D(
            np.zeros(0, np.str_), np.zeros(0, np.int64), np.zeros((0, 7)),
            np.zeros(0, np.int64), np.zeros(0),
        )  # fmt: skip


@dataclass(frozen=True)
class JRDBBoxes2D:
    """2D labels of one frame. boxes: (N, 4) float64 [x1, y1, x2, y2] pixels of the panorama
    (stitched files) or of one raw camera image (``labels_2d``); occlusion: (N,) int64 index into
    ``OCCLUSION_LEVELS`` (-1 when absent); truncated: (N,) bool."""

    label_id: NDArray[np.str_]
    track_id: NDArray[np.int64]
    boxes: FloatArray
    occlusion: NDArray[np.int64]
    truncated: NDArray[np.bool_]

    def __len__(self) -> int:
        return len(self.label_id)

    @staticmethod
    def empty() -> JRDBBoxes2D:
        return JRDBBoxes2D(
            np.zeros(0, np.str_), np.zeros(0, np.int64), np.zeros((0, 4)),
            np.zeros(0, np.int64), np.zeros(0, bool),
        )  # fmt: skip


def first_duplicate(label_ids: NDArray[np.str_]) -> str | None:
    """The first ``label_id`` (sorted) listed more than once, or None."""
    unique, counts = np.unique(label_ids, return_counts=True)
    return str(unique[counts > 1][0]) if (counts > 1).any() else None


def correspond_2d_3d(boxes_2d: JRDBBoxes2D, boxes_3d: JRDBBoxes3D) -> NDArray[np.int64]:
    """(M, 2) int64 rows ``[i_2d, i_3d]`` of the boxes of one frame with the same ``label_id``,
    ascending in ``i_2d``; boxes seen on one side only are left out. ``ValueError`` when a
    ``label_id`` appears twice on one side (the pairing would be ambiguous)."""
    for side, ids in (("2D", boxes_2d.label_id), ("3D", boxes_3d.label_id)):
        twice = first_duplicate(ids)
        if twice is not None:
            raise ValueError(f"label_id {twice!r} appears twice in the {side} boxes")
    index_3d = {str(label): j for j, label in enumerate(boxes_3d.label_id)}
    pairs = [
        (i, index_3d[str(label)])
        for i, label in enumerate(boxes_2d.label_id)
        if str(label) in index_3d
    ]
    return np.array(pairs, dtype=np.int64).reshape(-1, 2)


def frame_index(name: str, path: str | Path) -> int:
    """``"000123.pcd"`` -> 123; ``DataFormatError`` for other names."""
    stem = Path(name).stem
    if not stem.isdigit():
        raise DataFormatError(path, f"frame key {name!r} is not '<digits>.<ext>'", field="labels")
    return int(stem)


def _track_id(label_id: Any, path: Path, frame: int, k: int) -> int:
    if not isinstance(label_id, str) or ":" not in label_id:
        raise DataFormatError(
            path,
            f"object {k}: label_id {label_id!r} is not '<category>:<id>'",
            frame=frame,
            field="label_id",
        )
    number = label_id.rsplit(":", 1)[1]
    if not number.isdigit():
        raise DataFormatError(
            path,
            f"object {k}: label_id {label_id!r} has no integer id",
            frame=frame,
            field="label_id",
        )
    return int(number)


def _load_frames(path: str | Path, what: str) -> tuple[Path, dict[int, list]]:
    p = require_file(path, what)
    try:
        tree = json.loads(p.read_text(encoding="utf-8"))
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise DataFormatError(p, f"not valid JSON ({exc})") from None
    if not isinstance(tree, dict) or not isinstance(tree.get("labels"), dict):
        raise DataFormatError(p, "expected an object with a 'labels' object", field="labels")
    frames: dict[int, list] = {}
    for name, objects in tree["labels"].items():
        f = frame_index(name, p)
        if not isinstance(objects, list):
            raise DataFormatError(p, "expected a list of objects", frame=f, field="labels")
        frames[f] = objects
    return p, dict(sorted(frames.items()))


def _number(value: Any, path: Path, frame: int, field: str, k: int) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or not np.isfinite(value):
        raise DataFormatError(
            path, f"object {k}: expected a finite number, got {value!r}", frame=frame, field=field
        )
    return float(value)


def read_labels_3d(path: str | Path) -> dict[int, JRDBBoxes3D]:
    """{frame: 3D labels}, frames ascending (frames listed with no objects map to empty labels)."""
    p, frames = _load_frames(path, "JRDB 3D labels")
    out = {}
    for f, objects in frames.items():
        ids, tracks, boxes, npts, obs = [], [], [], [], []
        for k, obj in enumerate(objects):
            box = obj.get("box") if isinstance(obj, dict) else None
            if not isinstance(box, dict):
                raise DataFormatError(p, f"object {k}: no 'box' object", frame=f, field="box")
            row = []
            for key in _BOX3D_KEYS:
                if key not in box:
                    raise DataFormatError(p, f"object {k}: missing", frame=f, field=f"box.{key}")
                row.append(_number(box[key], p, f, f"box.{key}", k))
            for key, v in zip(("l", "w", "h"), row[3:6], strict=True):
                if v <= 0:
                    raise DataFormatError(
                        p, f"object {k}: size must be > 0, got {v}", frame=f, field=f"box.{key}"
                    )
            ids.append(obj.get("label_id"))
            tracks.append(_track_id(obj.get("label_id"), p, f, k))
            boxes.append(row)
            n = (obj.get("attributes") or {}).get("num_points", -1)
            npts.append(int(n) if isinstance(n, int | float) and np.isfinite(n) else -1)
            a = obj.get("observation_angle")
            obs.append(float(a) if isinstance(a, int | float) else np.nan)
        arr = np.array(boxes, dtype=np.float64).reshape(-1, 7)
        arr[:, 6] = wrap_angle(arr[:, 6])
        out[f] = JRDBBoxes3D(
            np.array(ids, dtype=np.str_).reshape(-1), np.array(tracks, np.int64), arr,
            np.array(npts, np.int64), np.array(obs, np.float64),
        )  # fmt: skip
    return out


def read_labels_2d(path: str | Path) -> dict[int, JRDBBoxes2D]:
    """{frame: 2D labels} of a stitched or single-camera file, frames ascending; boxes converted
    to [x1, y1, x2, y2]."""
    p, frames = _load_frames(path, "JRDB 2D labels")
    out = {}
    for f, objects in frames.items():
        ids, tracks, boxes, occ, trunc = [], [], [], [], []
        for k, obj in enumerate(objects):
            box = obj.get("box") if isinstance(obj, dict) else None
            if not isinstance(box, list) or len(box) != 4:
                raise DataFormatError(
                    p, f"object {k}: expected box [x, y, w, h], got {box!r}", frame=f, field="box"
                )
            x, y, w, h = (_number(v, p, f, f"box[{i}]", k) for i, v in enumerate(box))
            if w < 0 or h < 0:
                raise DataFormatError(
                    p, f"object {k}: negative width/height {w}, {h}", frame=f, field="box"
                )
            attrs = obj.get("attributes") or {}
            level = attrs.get("occlusion")
            if level is not None and level not in OCCLUSION_LEVELS:
                raise DataFormatError(
                    p,
                    f"object {k}: unknown occlusion {level!r}, expected one of {OCCLUSION_LEVELS}",
                    frame=f,
                    field="attributes.occlusion",
                )
            ids.append(obj.get("label_id"))
            tracks.append(_track_id(obj.get("label_id"), p, f, k))
            boxes.append([x, y, x + w, y + h])
            occ.append(OCCLUSION_LEVELS.index(level) if level is not None else -1)
            trunc.append(str(attrs.get("truncated", "false")).lower() == "true")
        out[f] = JRDBBoxes2D(
            np.array(ids, dtype=np.str_).reshape(-1), np.array(tracks, np.int64),
            np.array(boxes, dtype=np.float64).reshape(-1, 4), np.array(occ, np.int64), np.array(trunc, bool),
        )  # fmt: skip
    return out


def _dump(path: str | Path, labels: dict) -> None:
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    p.write_text(json.dumps({"labels": labels}, indent=1), encoding="utf-8")


def write_labels_3d(path: str | Path, frames: Mapping[int, JRDBBoxes3D]) -> None:
    """Write ``{frame: JRDBBoxes3D}`` as a JRDB ``labels_3d`` JSON (frame keys ``NNNNNN.pcd``)."""
    labels = {}
    for f in sorted(frames):
        b = frames[f]
        objs = []
        for k in range(len(b)):
            obj: dict[str, Any] = {
                "label_id": str(b.label_id[k]),
                "box": {key: float(v) for key, v in zip(_BOX3D_KEYS, b.boxes[k], strict=True)},
                "attributes": {"num_points": int(b.num_points[k])},
                "file_id": f"{f:06d}.pcd",
            }
            if np.isfinite(b.observation_angle[k]):
                obj["observation_angle"] = float(b.observation_angle[k])
            objs.append(obj)
        labels[f"{f:06d}.pcd"] = objs
    _dump(path, labels)


def write_labels_2d(path: str | Path, frames: Mapping[int, JRDBBoxes2D]) -> None:
    """Write ``{frame: JRDBBoxes2D}`` as a JRDB ``labels_2d_stitched`` or single-camera
    ``labels_2d`` JSON (frame keys ``NNNNNN.jpg``)."""
    labels = {}
    for f in sorted(frames):
        b = frames[f]
        objs = []
        for k in range(len(b)):
            x1, y1, x2, y2 = (float(v) for v in b.boxes[k])
            attrs: dict[str, Any] = {"truncated": "true" if b.truncated[k] else "false"}
            if b.occlusion[k] >= 0:
                attrs["occlusion"] = OCCLUSION_LEVELS[int(b.occlusion[k])]
            objs.append({
                "label_id": str(b.label_id[k]), "box": [x1, y1, x2 - x1, y2 - y1],
                "attributes": attrs, "file_id": f"{f:06d}.jpg",
            })  # fmt: skip
        labels[f"{f:06d}.jpg"] = objs
    _dump(path, labels)

"""Where the files of a KITTI tracking or object root live, and the tracking seqmap.

Tracking root (the devkit layout, plus the public detections used by JRMOT/AB3DMOT)::

    label_02/SSSS.txt  calib/SSSS.txt  image_02/SSSS/FFFFFF.png  velodyne/SSSS/FFFFFF.bin
    detections_2d_rrc/<Class>/SSSS.txt  detections_3d_pointrcnn/<Class>/SSSS.txt
    seqmaps/<split>.seqmap

Object root: ``<split>/{image_2,velodyne,calib,label_2}/NNNNNN.*`` with split training/testing.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from tracking.io.errors import DataFormatError
from tracking.io.text_table import read_text_table

SEQMAP_FIELDS = ("sequence", "empty", "first_frame", "end_frame")


@dataclass(frozen=True)
class SeqmapEntry:
    """One seqmap row of sequence ``name`` ("0000"): frames ``first_frame <= f < end_frame``.

    The fourth seqmap column is an exclusive end (the frame count when counting from 0):
    trackeval runs ``range(end_frame)`` and sequence 0000's labels end at frame 153 for "000154".
    """

    name: str
    first_frame: int
    end_frame: int

    @property
    def n_frames(self) -> int:
        return self.end_frame


def read_seqmap(path: str | Path) -> list[SeqmapEntry]:
    """A KITTI/trackeval seqmap (``SSSS empty 000000 END``, END exclusive)."""
    t = read_text_table(path, SEQMAP_FIELDS, what="KITTI seqmap")
    if len(t) == 0:  # scoring nothing would print all-zero metrics as if it were a result
        raise DataFormatError(t.path, "lists no sequences (empty seqmap)", field="sequence")
    first, end = t.ints(2), t.ints(3)
    for r in range(len(t)):
        if end[r] <= first[r]:
            t.fail(r, 3, f"end frame {end[r]} must be after first frame {first[r]}")
    return [SeqmapEntry(str(t.cells[r, 0]), int(first[r]), int(end[r])) for r in range(len(t))]


def write_seqmap(path: str | Path, entries: list[SeqmapEntry]) -> None:
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    lines = [f"{e.name} empty {e.first_frame:06d} {e.end_frame:06d}\n" for e in entries]
    p.write_text("".join(lines), encoding="utf-8")


@dataclass(frozen=True)
class KittiTrackingLayout:
    """Paths under a KITTI tracking root (see the module docstring)."""

    root: Path

    def __init__(self, root: str | Path) -> None:
        object.__setattr__(self, "root", Path(root))

    def labels(self, seq: str) -> Path:
        return self.root / "label_02" / f"{seq}.txt"

    def calib(self, seq: str) -> Path:
        return self.root / "calib" / f"{seq}.txt"

    def image(self, seq: str, frame: int) -> Path:
        return self.root / "image_02" / seq / f"{frame:06d}.png"

    def velodyne(self, seq: str, frame: int) -> Path:
        return self.root / "velodyne" / seq / f"{frame:06d}.bin"

    def detections_2d(self, cls: str, seq: str, source: str = "rrc") -> Path:
        return self.root / f"detections_2d_{source}" / cls / f"{seq}.txt"

    def detections_3d(self, cls: str, seq: str, source: str = "pointrcnn") -> Path:
        return self.root / f"detections_3d_{source}" / cls / f"{seq}.txt"

    def seqmap(self, split: str = "train") -> Path:
        return self.root / "seqmaps" / f"{split}.seqmap"

    def sequences(self, split: str = "train") -> list[SeqmapEntry]:
        """The seqmap's sequences; without a seqmap, those with a label file (frames from labels)."""
        if self.seqmap(split).is_file():
            return read_seqmap(self.seqmap(split))
        from tracking.io.kitti.labels import read_tracking_file

        entries = []
        for label in sorted((self.root / "label_02").glob("*.txt")):
            objs = read_tracking_file(label)
            if len(objs) == 0:
                raise DataFormatError(label, "empty label file and no seqmap to give its length")
            entries.append(SeqmapEntry(label.stem, 0, int(objs.frame.max()) + 1))
        if not entries:
            raise FileNotFoundError(
                f"no {self.seqmap(split)} and no label_02/*.txt under {self.root}"
            )
        return entries


@dataclass(frozen=True)
class KittiObjectLayout:
    """Paths under a KITTI object root (``split`` is "training" or "testing")."""

    root: Path
    split: str = "training"

    def __init__(self, root: str | Path, split: str = "training") -> None:
        object.__setattr__(self, "root", Path(root))
        object.__setattr__(self, "split", split)

    def _file(self, folder: str, index: int, ext: str) -> Path:
        return self.root / self.split / folder / f"{index:06d}.{ext}"

    def image(self, index: int) -> Path:
        return self._file("image_2", index, "png")

    def velodyne(self, index: int) -> Path:
        return self._file("velodyne", index, "bin")

    def calib(self, index: int) -> Path:
        return self._file("calib", index, "txt")

    def label(self, index: int) -> Path:
        return self._file("label_2", index, "txt")

    def indices(self) -> list[int]:
        """Frame indices that have a velodyne scan, sorted."""
        return sorted(int(p.stem) for p in (self.root / self.split / "velodyne").glob("*.bin"))

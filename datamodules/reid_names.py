"""Person re-identification crops named the Market-1501 / DukeMTMC-reID / MSMT17 way: identity
and camera from the file name, and a scan of a folder into labelled crops (numpy only).

Names (identities are per dataset: Market 0051 and Duke 0051 are different people):

* Market-1501 ``0051_c3s1_005551_00.jpg``: person 0051, camera 3 (0000 distractors and -1 junk
  are unlabelled);
* DukeMTMC-reID ``0001_c7_f0106449.jpg``: person 0001, camera 7;
* MSMT17 ``0367_010_10_0303noon_0606_2.jpg`` (optionally ``..._ex.jpg``): person 0367, camera 10.

Edited or generated crops (names starting ``b``, ``l`` or ``back`` before the identity, or
containing ``gan``) and names matching none of the patterns are unlabelled.
"""

from __future__ import annotations

import logging
import re
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

log = logging.getLogger(__name__)

_MARKET = re.compile(r"^(-1|\d{4})_c(\d)s(\d)_(\d{6})_(\d{2})$")
_DUKE = re.compile(r"^(\d{4})_c(\d)_f(\d{7})$")
_MSMT = re.compile(r"^(\d{4})_(\d{3})_(\d{2})_(\d{4})(morning|noon|afternoon)_(\d{4})_(\d+)(_ex)?$")
_EDITED = re.compile(r"^(back|b|l)\d")
IMAGE_SUFFIXES = (".jpg", ".jpeg", ".png")


@dataclass(frozen=True)
class ReidName:
    """dataset: "market" | "duke" | "msmt17"; person_id and camera as in the file name."""

    dataset: str
    person_id: int
    camera: int

    @property
    def identity(self) -> str:
        """A key unique across datasets, e.g. ``"market:0051"``."""
        return f"{self.dataset}:{self.person_id:04d}"


def unlabelled_reason(name: str) -> str | None:
    """Why a crop file name carries no usable identity, or None when it does."""
    stem = Path(name).stem
    if "gan" in stem.lower():
        return "generated"
    if _EDITED.match(stem):
        return "edited"
    m = _MARKET.match(stem)
    if m and m.group(1) in ("0000", "-1"):
        return "distractor"
    if not (m or _DUKE.match(stem) or _MSMT.match(stem)):
        return "unnamed"
    return None


def parse_reid_filename(name: str) -> ReidName | None:
    """The identity and camera in ``name`` (a file name or path); None when unlabelled."""
    if unlabelled_reason(name) is not None:
        return None
    stem = Path(name).stem
    if m := _MARKET.match(stem):
        return ReidName("market", int(m.group(1)), int(m.group(2)))
    if m := _DUKE.match(stem):
        return ReidName("duke", int(m.group(1)), int(m.group(2)))
    m = _MSMT.match(stem)
    assert m is not None  # unlabelled_reason returned None, so one pattern matched
    return ReidName("msmt17", int(m.group(1)), int(m.group(3)))


@dataclass(frozen=True)
class ReidCrops:
    """Labelled crops found under a folder, in sorted path order.

    paths: N files; label: (N,) int64 dense identity index into ``identities``; camera: (N,)
    int64; identities: the ``ReidName.identity`` of each label; skipped: {reason: count} of
    files left out ("generated", "edited", "distractor", "unnamed", "duplicate").
    """

    paths: list[Path]
    label: NDArray[np.int64]
    camera: NDArray[np.int64]
    identities: list[str]
    skipped: dict[str, int] = field(default_factory=dict)

    def __len__(self) -> int:
        return len(self.paths)


def scan_reid_crops(root: str | Path) -> ReidCrops:
    """Every labelled image under ``root`` (recursively). A file name seen twice (the same crop
    copied into two folders) is kept once. Unlabelled files are counted and logged, not read."""
    base = Path(root)
    if not base.is_dir():
        raise FileNotFoundError(f"re-id crop folder not found: {base}")
    skipped: Counter[str] = Counter()
    seen: set[str] = set()
    paths, names = [], []
    for p in sorted(base.rglob("*")):
        if not p.is_file() or p.suffix.lower() not in IMAGE_SUFFIXES:
            continue
        reason = unlabelled_reason(p.name)
        if reason is None and p.name in seen:
            reason = "duplicate"
        if reason is not None:
            skipped[reason] += 1
            continue
        seen.add(p.name)
        parsed = parse_reid_filename(p.name)
        assert parsed is not None
        paths.append(p)
        names.append(parsed)
    if skipped:
        log.info("%s: left out %s", base, dict(sorted(skipped.items())))
    identities = sorted({n.identity for n in names})
    index = {k: i for i, k in enumerate(identities)}
    return ReidCrops(
        paths=paths,
        label=np.array([index[n.identity] for n in names], dtype=np.int64),
        camera=np.array([n.camera for n in names], dtype=np.int64),
        identities=identities,
        skipped=dict(sorted(skipped.items())),
    )

"""PCD v0.7 point clouds (JRDB's LiDAR format): ``ascii``, ``binary`` and ``binary_compressed``
(LZF) data, any field layout. Points come back in the file's own frame (JRDB: the sensor frame
of ``upper_velodyne`` / ``lower_velodyne``; see ``tracking.io.jrdb.calibration``)."""

from __future__ import annotations

import struct
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import lzf
import numpy as np
from numpy.typing import NDArray

from tracking.geometry.transforms import FloatArray
from tracking.io.errors import DataFormatError, require_file

_HEADER_KEYS = (
    "VERSION",
    "FIELDS",
    "SIZE",
    "TYPE",
    "COUNT",
    "WIDTH",
    "HEIGHT",
    "VIEWPOINT",
    "POINTS",
)
_ENCODINGS = ("ascii", "binary", "binary_compressed")


@dataclass(frozen=True)
class PcdCloud:
    """A PCD cloud: ``columns[name]`` is ``(N,)`` (or ``(N, count)`` for multi-count fields) in
    the file's type; ``viewpoint`` (7,) is ``tx ty tz qw qx qy qz`` as stored; ``source`` the file."""

    columns: dict[str, NDArray]
    viewpoint: FloatArray
    source: str = ""

    @property
    def fields(self) -> tuple[str, ...]:
        return tuple(self.columns)

    def __len__(self) -> int:
        return len(next(iter(self.columns.values()))) if self.columns else 0

    def stack(self, names: Sequence[str]) -> FloatArray:
        """(N, len(names)) float64 of single-count fields, in the order given."""
        missing = [n for n in names if n not in self.columns]
        if missing:
            raise DataFormatError(
                self.source, f"missing (has {' '.join(self.fields)})", field=missing[0]
            )
        return np.stack([self.columns[n].astype(np.float64) for n in names], axis=1).reshape(
            len(self), len(names)
        )

    def xyz(self) -> FloatArray:
        """(N, 3) float64 x, y, z in the file's frame (metres)."""
        return self.stack(("x", "y", "z"))

    @property
    def points(self) -> FloatArray:
        """Same as ``xyz()``: (N, 3) float64 in the file's frame."""
        return self.xyz()


def _dtype(path: str, type_char: str, size: int, field: str) -> np.dtype:
    kind = {"F": "f", "I": "i", "U": "u"}.get(type_char)
    if kind is None or size not in ((4, 8) if kind == "f" else (1, 2, 4, 8)):
        raise DataFormatError(path, f"unsupported TYPE {type_char} with SIZE {size}", field=field)
    return np.dtype(f"<{kind}{size}")


def _parse_header(path: str, blob: bytes) -> tuple[dict[str, list[str]], str, int]:
    """Header tokens by key, the DATA encoding, and the byte offset where the data starts."""
    header: dict[str, list[str]] = {}
    offset = 0
    for number in range(1, 64):
        end = blob.find(b"\n", offset)
        if end < 0:
            raise DataFormatError(path, "header ends before a DATA line", line=number)
        text = blob[offset:end].decode("ascii", errors="replace").strip()
        offset = end + 1
        if not text or text.startswith("#"):
            continue
        key, *values = text.split()
        if key == "DATA":
            encoding = values[0].lower() if values else ""
            if encoding not in _ENCODINGS:
                raise DataFormatError(
                    path,
                    f"unknown DATA '{encoding}', expected one of {_ENCODINGS}",
                    line=number,
                    field="DATA",
                )
            for required in ("FIELDS", "SIZE", "TYPE", "POINTS"):
                if required not in header:
                    raise DataFormatError(path, "missing header line", field=required)
            return header, encoding, offset
        if key not in _HEADER_KEYS:
            raise DataFormatError(path, f"unknown header key '{key}'", line=number, field=key)
        header[key] = values
    raise DataFormatError(path, "no DATA line in the first 64 header lines")


def read_pcd(path: str | Path) -> PcdCloud:
    """Read a PCD file; ``DataFormatError`` names the file and the header key or field at fault."""
    p = require_file(path, "PCD point cloud")
    src = str(p)
    blob = p.read_bytes()
    header, encoding, offset = _parse_header(src, blob)
    names = header["FIELDS"]
    n_fields = len(names)
    for key in ("SIZE", "TYPE"):
        if len(header[key]) != n_fields:
            raise DataFormatError(
                src, f"{len(header[key])} entries for {n_fields} FIELDS", field=key
            )
    counts_raw = header.get("COUNT", ["1"] * n_fields)
    if len(counts_raw) != n_fields:
        raise DataFormatError(
            src, f"{len(counts_raw)} entries for {n_fields} FIELDS", field="COUNT"
        )
    try:
        sizes = [int(s) for s in header["SIZE"]]
        counts = [int(c) for c in counts_raw]
        n_points = int(header["POINTS"][0])
        viewpoint = np.array([float(v) for v in header.get("VIEWPOINT", "0 0 0 1 0 0 0".split())])
    except (ValueError, IndexError) as exc:
        raise DataFormatError(
            src, f"bad header number ({exc})", field="SIZE/COUNT/POINTS/VIEWPOINT"
        ) from None
    dtypes = [_dtype(src, t, s, f) for t, s, f in zip(header["TYPE"], sizes, names, strict=True)]
    if n_points < 0:
        raise DataFormatError(src, f"POINTS must be >= 0, got {n_points}", field="POINTS")
    if "WIDTH" in header and "HEIGHT" in header:
        try:
            area = int(header["WIDTH"][0]) * int(header["HEIGHT"][0])
        except (ValueError, IndexError):
            raise DataFormatError(src, "WIDTH/HEIGHT are not integers", field="WIDTH") from None
        if area != n_points:
            raise DataFormatError(
                src, f"WIDTH x HEIGHT = {area} but POINTS = {n_points}", field="POINTS"
            )
    body = blob[offset:]
    if encoding == "ascii":
        columns = _read_ascii(src, body, names, dtypes, counts, n_points)
    elif encoding == "binary":
        columns = _read_binary(src, body, names, dtypes, counts, n_points)
    else:
        columns = _read_compressed(src, body, names, dtypes, counts, n_points)
    return PcdCloud(columns, viewpoint, src)


def _struct_dtype(names: list[str], dtypes: list[np.dtype], counts: list[int]) -> np.dtype:
    return np.dtype(
        [(n, d, (c,)) if c > 1 else (n, d) for n, d, c in zip(names, dtypes, counts, strict=True)]
    )


def _read_binary(src, body, names, dtypes, counts, n_points) -> dict[str, NDArray]:
    record = _struct_dtype(names, dtypes, counts)
    need = record.itemsize * n_points
    if len(body) < need:
        raise DataFormatError(
            src, f"binary data holds {len(body)} bytes, {n_points} points need {need}", field="DATA"
        )
    arr = np.frombuffer(body[:need], dtype=record, count=n_points)
    return {n: np.ascontiguousarray(arr[n]) for n in names}


def _read_compressed(src, body, names, dtypes, counts, n_points) -> dict[str, NDArray]:
    if len(body) < 8:
        raise DataFormatError(
            src, "binary_compressed data lacks its 8-byte size header", field="DATA"
        )
    compressed, uncompressed = struct.unpack("<II", body[:8])
    expected = sum(d.itemsize * c for d, c in zip(dtypes, counts, strict=True)) * n_points
    if uncompressed != expected:
        raise DataFormatError(
            src,
            f"uncompressed size {uncompressed} != {expected} for {n_points} points",
            field="DATA",
        )
    if len(body) - 8 < compressed:
        raise DataFormatError(
            src, f"file truncated: {len(body) - 8} of {compressed} compressed bytes", field="DATA"
        )
    try:
        raw = lzf.decompress(body[8 : 8 + compressed], uncompressed) if uncompressed else b""
    except ValueError as exc:
        raise DataFormatError(src, f"LZF data is corrupt ({exc})", field="DATA") from None
    if raw is None:  # lzf's answer when the stream would decode to more than `uncompressed` bytes
        raise DataFormatError(
            src, f"LZF data is corrupt (decodes to more than {uncompressed} bytes)", field="DATA"
        )
    if len(raw) != uncompressed:
        raise DataFormatError(
            src, f"LZF data gave {len(raw)} bytes, expected {uncompressed}", field="DATA"
        )
    columns, at = {}, 0
    for name, d, c in zip(names, dtypes, counts, strict=True):
        size = d.itemsize * c * n_points
        col = np.frombuffer(raw[at : at + size], dtype=d).copy()  # field-major: one field at a time
        columns[name] = col.reshape(n_points, c) if c > 1 else col
        at += size
    return columns


def _read_ascii(src, body, names, dtypes, counts, n_points) -> dict[str, NDArray]:
    width = sum(counts)
    rows = [r.split() for r in body.decode("ascii", errors="replace").splitlines() if r.strip()]
    if len(rows) != n_points:
        raise DataFormatError(src, f"{len(rows)} ascii rows for POINTS {n_points}", field="DATA")
    for i, r in enumerate(rows):
        if len(r) != width:
            raise DataFormatError(
                src, f"point {i} has {len(r)} values, expected {width}", field="DATA"
            )
    table = np.array(rows, dtype=np.str_).reshape(n_points, width)
    columns, at = {}, 0
    for name, d, c in zip(names, dtypes, counts, strict=True):
        try:
            col = table[:, at : at + c].astype(np.float64).astype(d)
        except ValueError:
            raise DataFormatError(src, "non-numeric ascii value", field=name) from None
        columns[name] = col if c > 1 else col[:, 0]
        at += c
    return columns


def write_pcd(
    path: str | Path,
    columns: Mapping[str, NDArray],
    *,
    encoding: str = "binary_compressed",
    viewpoint: Sequence[float] = (0, 0, 0, 1, 0, 0, 0),
) -> None:
    """Write named columns (each ``(N,)`` or ``(N, count)``, numeric dtype) as PCD v0.7."""
    if encoding not in _ENCODINGS:
        raise ValueError(f"encoding must be one of {_ENCODINGS}, got {encoding!r}")
    names = list(columns)
    arrays = [np.asarray(columns[n]) for n in names]
    n = len(arrays[0]) if arrays else 0
    types, sizes, counts, dtypes = [], [], [], []
    for name, a in zip(names, arrays, strict=True):
        if len(a) != n or a.ndim not in (1, 2):
            raise ValueError(
                f"column '{name}' has shape {a.shape}, expected ({n},) or ({n}, count)"
            )
        if a.dtype.kind not in "fiu":
            raise ValueError(f"column '{name}' has dtype {a.dtype}, expected float/int/uint")
        d = a.dtype.newbyteorder("<")
        types.append(a.dtype.kind.upper())
        sizes.append(d.itemsize)
        counts.append(a.shape[1] if a.ndim == 2 else 1)
        dtypes.append(d)
    header = (
        "# .PCD v0.7 - Point Cloud Data file format\nVERSION 0.7\n"
        f"FIELDS {' '.join(names)}\nSIZE {' '.join(map(str, sizes))}\n"
        f"TYPE {' '.join(types)}\nCOUNT {' '.join(map(str, counts))}\n"
        f"WIDTH {n}\nHEIGHT 1\nVIEWPOINT {' '.join(repr(float(v)) for v in viewpoint)}\n"
        f"POINTS {n}\nDATA {encoding}\n"
    )
    if encoding == "ascii":
        flat = [a.reshape(n, c) for a, c in zip(arrays, counts, strict=True)]
        body = "".join(
            " ".join(repr(v.item()) for a in flat for v in a[i]) + "\n" for i in range(n)
        ).encode("ascii")
    elif encoding == "binary":
        record = _struct_dtype(names, dtypes, counts)
        arr = np.empty(n, dtype=record)
        for name, a in zip(names, arrays, strict=True):
            arr[name] = a
        body = arr.tobytes()
    else:
        raw = b"".join(
            np.ascontiguousarray(a, dtype=d).tobytes() for a, d in zip(arrays, dtypes, strict=True)
        )
        # lzf returns None when the data would not shrink; a bound above LZF's worst case avoids it
        packed = lzf.compress(raw, len(raw) + len(raw) // 16 + 64) if raw else b""
        body = struct.pack("<II", len(packed), len(raw)) + packed
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    p.write_bytes(header.encode("ascii") + body)

"""The deployment bundle: exported weights (safetensors) plus a checksummed ``manifest.json``.

Written by ``jrmot-export`` from training checkpoints and read by the tracker with torch and
safetensors only (no Lightning, no pickle). Layout::

    bundle/
      manifest.json          schema version, one entry per model, sha256 of every weights file
      <name>.safetensors     the model's state dict

A bundle is written to a temporary sibling folder, then swapped in by two renames (old away, new
in); a write killed between them leaves the previous bundle as ``.<name>.old-*``, which
``load_bundle`` and the next ``write_bundle`` restore. Stale staging folders are removed after
each write. Writes merge into an existing bundle, so models can be exported one at a time. ``load_bundle`` verifies the schema
version and every checksum before anything is built; ``Bundle.model(name)`` rebuilds the module
through ``models.registry.build_model(kind, config)`` and returns it in eval mode.
"""

from __future__ import annotations

import json
import logging
import os
import shutil
import uuid
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import torch
from safetensors.torch import save_file

from models.weights import read_state_dict, sha256_of

log = logging.getLogger(__name__)

SCHEMA_VERSION = 1
BUNDLE_FORMAT = "jrmot-bundle"
MANIFEST_NAME = "manifest.json"


class BundleError(ValueError):
    """A bundle that cannot be trusted: missing file, bad checksum, other schema, bad entry."""


@dataclass(frozen=True)
class ExportArtifact:
    """One model as it leaves training.

    name: the key the tracker asks for (``"reid"``, ``"reid_vehicle"``, ``"detector"``...).
    kind: a ``models.registry`` kind; ``config`` holds the keyword arguments of its builder
        (JSON-serialisable, pretrained-weight options set to ``None``: the bundle has the weights).
    state_dict: tensor name -> tensor, as ``module.state_dict()``.
    normalisation: how to prepare inputs, e.g. ``{"mean": [...], "std": [...], "input_hw": [256,
        128], "pixel_range": 255}`` for images (RGB order).
    class_names: output classes (detector categories, or the training identities' count only).
    metrics: validation metrics of the source checkpoint, name -> value.
    """

    name: str
    kind: str
    config: Mapping[str, Any]
    state_dict: Mapping[str, torch.Tensor]
    normalisation: Mapping[str, Any] = field(default_factory=dict)
    class_names: tuple[str, ...] = ()
    metrics: Mapping[str, float] = field(default_factory=dict)


@dataclass(frozen=True)
class BundleEntry:
    """A model's manifest entry (everything but the weights)."""

    name: str
    kind: str
    config: dict[str, Any]
    weights_file: str
    sha256: str
    normalisation: dict[str, Any]
    class_names: tuple[str, ...]
    metrics: dict[str, float]
    source_checkpoint: str | None
    exported_at: str


def _check_json(value: Any, where: str) -> None:
    try:
        json.dumps(value, allow_nan=False)
    except (TypeError, ValueError) as err:
        raise BundleError(f"{where} is not JSON-serialisable ({err})") from err


def _entry_to_json(entry: BundleEntry) -> dict[str, Any]:
    return {
        "kind": entry.kind,
        "config": entry.config,
        "weights_file": entry.weights_file,
        "sha256": entry.sha256,
        "normalisation": entry.normalisation,
        "class_names": list(entry.class_names),
        "metrics": entry.metrics,
        "source_checkpoint": entry.source_checkpoint,
        "exported_at": entry.exported_at,
    }


_ENTRY_FIELDS = ("kind", "config", "weights_file", "sha256", "normalisation", "class_names")


def _is_plain_name(name: str) -> bool:
    """A bare file name: no folder part, not absolute, not '.' or '..' (so it stays inside)."""
    return (
        bool(name)
        and name not in (".", "..")
        and "/" not in name
        and "\\" not in name
        and not os.path.isabs(name)
        and "\0" not in name
    )


def _entry_from_json(name: str, raw: Any, manifest: Path) -> BundleEntry:
    if not isinstance(raw, dict):
        raise BundleError(f"{manifest}: models.{name} must be an object, got {type(raw).__name__}")
    missing = [key for key in _ENTRY_FIELDS if key not in raw]
    if missing:
        raise BundleError(f"{manifest}: models.{name} lacks field(s) {missing}")
    weights_file = str(raw["weights_file"])
    if not _is_plain_name(weights_file):
        raise BundleError(
            f"{manifest}: models.{name}.weights_file {weights_file!r} points outside the bundle "
            "folder; it must be a file name inside it (e.g. 'reid.safetensors')"
        )
    return BundleEntry(
        name=name,
        kind=str(raw["kind"]),
        config=dict(raw["config"]),
        weights_file=weights_file,
        sha256=str(raw["sha256"]),
        normalisation=dict(raw["normalisation"]),
        class_names=tuple(raw["class_names"]),
        metrics={k: float(v) for k, v in dict(raw.get("metrics", {})).items()},
        source_checkpoint=raw.get("source_checkpoint"),
        exported_at=str(raw.get("exported_at", "")),
    )


def read_manifest(directory: str | os.PathLike[str]) -> dict[str, BundleEntry]:
    """The manifest's entries (configs, metrics, checksums), without reading or verifying the
    weights (``load_bundle`` does both); BundleError naming the manifest and field."""
    directory = Path(directory)
    manifest = directory / MANIFEST_NAME
    if not manifest.is_file():
        raise BundleError(f"{directory}: no {MANIFEST_NAME}; not an exported bundle")
    try:
        raw = json.loads(manifest.read_text())
    except json.JSONDecodeError as err:
        raise BundleError(f"{manifest}: invalid JSON at line {err.lineno}: {err.msg}") from err
    if not isinstance(raw, dict) or raw.get("format") != BUNDLE_FORMAT:
        raise BundleError(f"{manifest}: field 'format' must be {BUNDLE_FORMAT!r}")
    version = raw.get("schema_version")
    if version != SCHEMA_VERSION:
        raise BundleError(
            f"{manifest}: schema_version {version!r}, this code reads {SCHEMA_VERSION}; "
            "re-export the bundle with this version of jrmot"
        )
    models = raw.get("models")
    if not isinstance(models, dict):
        raise BundleError(f"{manifest}: field 'models' must be an object")
    return {name: _entry_from_json(name, value, manifest) for name, value in models.items()}


def _write_manifest(directory: Path, entries: Mapping[str, BundleEntry]) -> None:
    payload = {
        "format": BUNDLE_FORMAT,
        "schema_version": SCHEMA_VERSION,
        "models": {name: _entry_to_json(entries[name]) for name in sorted(entries)},
    }
    (directory / MANIFEST_NAME).write_text(json.dumps(payload, indent=2, allow_nan=False) + "\n")


def _plain_state_dict(artifact: ExportArtifact) -> dict[str, torch.Tensor]:
    # safetensors refuses shared or non-contiguous storage: give every tensor its own copy.
    tensors = {}
    for key, value in artifact.state_dict.items():
        if not isinstance(value, torch.Tensor):
            raise BundleError(f"artifact {artifact.name!r}: state_dict[{key!r}] is not a tensor")
        tensors[key] = value.detach().to("cpu").contiguous().clone()
    return tensors


def write_bundle(
    directory: str | os.PathLike[str],
    artifacts: Iterable[ExportArtifact],
    source_checkpoint: str | os.PathLike[str] | None = None,
) -> Path:
    """Write (or merge into) the bundle at ``directory``; returns its path.

    Models already in the bundle and not among ``artifacts`` are kept (their files verified and
    carried over); a model of the same name is replaced. The old bundle stays intact until the
    new one is complete.
    """
    directory = Path(directory)
    _recover_interrupted_swap(directory)
    artifacts = list(artifacts)
    names = [a.name for a in artifacts]
    if len(set(names)) != len(names):
        raise BundleError(f"duplicate artifact names {names}")
    # A non-empty folder that is not a bundle is refused (load_bundle says why), never replaced.
    fresh = not directory.exists() or (directory.is_dir() and not any(directory.iterdir()))
    existing = {} if fresh else load_bundle(directory).entries

    directory.parent.mkdir(parents=True, exist_ok=True)
    staging = directory.parent / f".{directory.name}.tmp-{uuid.uuid4().hex[:8]}"
    staging.mkdir()
    try:
        entries: dict[str, BundleEntry] = {}
        for name, entry in existing.items():
            if name not in names:
                shutil.copy2(directory / entry.weights_file, staging / entry.weights_file)
                entries[name] = entry
        stamp = datetime.now(UTC).isoformat(timespec="seconds")
        for artifact in artifacts:
            config = dict(artifact.config)
            _check_json(config, f"artifact {artifact.name!r} config")
            _check_json(dict(artifact.normalisation), f"artifact {artifact.name!r} normalisation")
            weights_file = f"{artifact.name}.safetensors"
            save_file(_plain_state_dict(artifact), str(staging / weights_file))
            entries[artifact.name] = BundleEntry(
                name=artifact.name,
                kind=artifact.kind,
                config=config,
                weights_file=weights_file,
                sha256=sha256_of(staging / weights_file),
                normalisation=dict(artifact.normalisation),
                class_names=tuple(str(c) for c in artifact.class_names),
                metrics={k: float(v) for k, v in artifact.metrics.items()},
                source_checkpoint=None if source_checkpoint is None else str(source_checkpoint),
                exported_at=stamp,
            )
        _write_manifest(staging, entries)
        if directory.exists():
            # No rename swaps two folders at once: between these two renames only the old
            # bundle exists (as .old-*), and a loader finding it alone restores it.
            retired = directory.parent / f".{directory.name}{_OLD}{uuid.uuid4().hex[:8]}"
            directory.rename(retired)
            staging.rename(directory)
        else:
            staging.rename(directory)
    except BaseException:
        shutil.rmtree(staging, ignore_errors=True)
        raise
    _remove_stale_staging(directory)
    return directory


_TMP, _OLD = ".tmp-", ".old-"  # staging and retired folders: .<bundle name>.tmp-XXXXXXXX


def _staging_folders(directory: Path, kind: str) -> list[Path]:
    """Sibling ``.<name>.tmp-*`` / ``.<name>.old-*`` folders of ``directory``, oldest first."""
    if not directory.parent.is_dir():
        return []
    found = [p for p in directory.parent.glob(f".{directory.name}{kind}*") if p.is_dir()]
    return sorted(found, key=lambda p: p.stat().st_mtime)


def _remove_stale_staging(directory: Path) -> None:
    """Delete the staging and retired folders left by this or an interrupted write (each holds
    a full copy of the weights). Writes to one bundle are not meant to run concurrently."""
    for stale in _staging_folders(directory, _TMP) + _staging_folders(directory, _OLD):
        shutil.rmtree(stale, ignore_errors=True)
        log.info("removed stale bundle staging folder %s", stale)


def _recover_interrupted_swap(directory: Path) -> None:
    """A write killed between its two renames leaves no ``directory`` but the previous bundle as
    ``.<name>.old-*``: put that back (the interrupted export did not finish) and say so."""
    if directory.exists():
        return
    retired = _staging_folders(directory, _OLD)
    if not retired:
        return
    previous = retired[-1]
    try:
        previous.rename(directory)
    except OSError as err:
        raise BundleError(
            f"{directory}: missing; an interrupted bundle write left the previous bundle in "
            f"{previous}, which could not be restored ({err}); rename it to {directory.name}"
        ) from err
    log.warning(
        "%s: a bundle write was interrupted; restored the previous bundle from %s "
        "(re-run the export that was cut off)",
        directory,
        previous.name,
    )


@dataclass(frozen=True)
class Bundle:
    """A verified bundle on disk. ``entries``: model name -> manifest entry."""

    directory: Path
    entries: dict[str, BundleEntry]

    @property
    def names(self) -> list[str]:
        return sorted(self.entries)

    def entry(self, name: str) -> BundleEntry:
        if name not in self.entries:
            raise BundleError(f"{self.directory}: no model {name!r}; it holds {self.names}")
        return self.entries[name]

    def state_dict(self, name: str) -> dict[str, torch.Tensor]:
        return read_state_dict(self.directory / self.entry(name).weights_file)

    def model(self, name: str, device: str | torch.device = "cpu") -> torch.nn.Module:
        """The model rebuilt from its manifest config, weights loaded strictly, in eval mode."""
        from models.registry import build_model

        entry = self.entry(name)
        module = build_model(entry.kind, entry.config)
        try:
            module.load_state_dict(self.state_dict(name), strict=True)
        except RuntimeError as err:
            raise BundleError(
                f"{self.directory / entry.weights_file}: weights do not fit a {entry.kind!r} "
                f"built from the manifest config: {err}"
            ) from err
        return module.to(device).eval()


def load_bundle(directory: str | os.PathLike[str]) -> Bundle:
    """Read and verify a bundle: schema version, every weights file present with its sha256."""
    directory = Path(directory)
    _recover_interrupted_swap(directory)
    entries = read_manifest(directory)
    for entry in entries.values():
        path = directory / entry.weights_file
        if not path.is_file():
            raise BundleError(f"{path}: weights of model {entry.name!r} missing")
        actual = sha256_of(path)
        if actual != entry.sha256:
            raise BundleError(
                f"{path}: sha256 {actual} does not match the manifest's {entry.sha256} "
                f"(model {entry.name!r}); the file was changed or truncated"
            )
    return Bundle(directory=directory, entries=entries)

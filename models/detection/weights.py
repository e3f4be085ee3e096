"""Reading model weights from local files (safetensors or a torch state dict)."""

from __future__ import annotations

from pathlib import Path

import torch


def load_state_dict_file(path: str | Path) -> dict[str, torch.Tensor]:
    """A state dict from ``.safetensors`` or a torch file (read with ``weights_only=True``).

    A torch file holding ``{"state_dict": ...}`` or ``{"model": ...}`` gives that inner dict.
    """
    path = Path(path).expanduser()
    if not path.exists():
        raise FileNotFoundError(f"weights file not found: {path}")
    if path.suffix == ".safetensors":
        from safetensors.torch import load_file

        return load_file(str(path))
    obj = torch.load(path, map_location="cpu", weights_only=True)
    for key in ("state_dict", "model"):
        if isinstance(obj, dict) and isinstance(obj.get(key), dict):
            obj = obj[key]
    if not isinstance(obj, dict):
        raise ValueError(f"{path}: expected a state dict, got {type(obj).__name__}")
    return obj


def weights_cache_dir() -> Path:
    """Where fetched weights live: ``$JRMOT_CACHE/weights`` (default ``~/.cache/jrmot/weights``)."""
    import os

    return Path(os.environ.get("JRMOT_CACHE", Path.home() / ".cache" / "jrmot")) / "weights"


def resolve_weights(value: str | None) -> str | None:
    """``cache:NAME`` -> a path in ``weights_cache_dir()``; anything else unchanged."""
    if value is not None and str(value).startswith("cache:"):
        path = weights_cache_dir() / str(value)[len("cache:") :]
        if not path.exists():
            raise FileNotFoundError(
                f"{path} not found: fetch it first (python scripts/fetch_weights.py) or give a path"
            )
        return str(path)
    return value

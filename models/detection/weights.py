"""Reading model weights from local files (safetensors or a torch state dict)."""

from __future__ import annotations

from pathlib import Path
from typing import overload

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


@overload
def resolve_weights(value: str) -> str: ...
@overload
def resolve_weights(value: None) -> None: ...
def resolve_weights(value: str | None) -> str | None:
    """``"jrmot:<release>"`` -> its cached file (``models.backbones``); other values unchanged."""
    if value is not None and str(value).startswith("jrmot:"):
        from models.backbones import resolve_weights_file

        return str(resolve_weights_file(value))
    return value

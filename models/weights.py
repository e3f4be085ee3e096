"""Reading a state dict from a local weights file: the one reader every model builder uses.

Formats: ``.safetensors``; a torch file (``.pt``, ``.pth``, a Lightning ``.ckpt``...) read with
``weights_only=True`` (no arbitrary unpickling), holding either the state dict itself or a dict
with it under ``"state_dict"`` (Lightning checkpoints) or ``"model"`` (common release files).
"""

from __future__ import annotations

import hashlib
import pickle
from collections.abc import Mapping
from pathlib import Path

import torch

# the keys under which checkpoint files nest their state dict, tried in this order
NESTED_STATE_KEYS = ("state_dict", "model")


class WeightsError(ValueError):
    """Weights that cannot be found, read, or do not fit the architecture."""


def sha256_of(path: str | Path) -> str:
    """Hex sha256 of a file, read in 1 MiB chunks (bundle manifests, fetched releases)."""
    digest = hashlib.sha256()
    with open(path, "rb") as handle:
        for chunk in iter(lambda: handle.read(1 << 20), b""):
            digest.update(chunk)
    return digest.hexdigest()


def read_state_dict(path: str | Path) -> dict[str, torch.Tensor]:
    """The ``{name: tensor}`` state dict in ``path`` (on the CPU); see the module docstring.

    Raises ``FileNotFoundError`` (a ``WeightsError`` would hide that the path is wrong) when the
    file is missing and ``WeightsError`` naming the file when it cannot be read or holds no
    state dict.
    """
    path = Path(path).expanduser()
    if not path.is_file():
        raise FileNotFoundError(f"{path}: weights file not found")
    if path.suffix == ".safetensors":
        from safetensors import SafetensorError
        from safetensors.torch import load_file

        try:
            return load_file(str(path))
        except SafetensorError as err:
            raise WeightsError(f"{path}: not a readable safetensors file ({err})") from err
    try:
        obj = torch.load(path, map_location="cpu", weights_only=True)
    except (pickle.UnpicklingError, RuntimeError, EOFError) as err:
        raise WeightsError(
            f"{path}: not a torch state dict readable with weights_only=True ({_reason(err)}); "
            "a full training checkpoint is exported with jrmot-export instead"
        ) from err
    for key in NESTED_STATE_KEYS:
        if isinstance(obj, Mapping) and isinstance(obj.get(key), Mapping):
            obj = obj[key]
            break
    if not isinstance(obj, Mapping):
        raise WeightsError(f"{path}: expected a state dict, got {type(obj).__name__}")
    bad = [str(k) for k, v in obj.items() if not isinstance(v, torch.Tensor)]
    if bad:
        raise WeightsError(f"{path}: {len(bad)} entries are not tensors, e.g. {bad[:3]}")
    return dict(obj)


def _reason(err: BaseException) -> str:
    """The line of torch's long multi-line unpickling message that says what was refused."""
    lines = [line.strip() for line in str(err).splitlines() if line.strip()]
    return next((line for line in lines if "Unpickler error" in line), lines[0] if lines else "")

"""Model kind -> builder, as import strings (a static table, no mutable global registry).

A builder is a function ``build_X(**config) -> nn.Module``; ``config`` is the JSON-serialisable
dict an exported bundle stores, so the tracker can rebuild a model with only torch installed.
Builders must build offline: pretrained-weight options default to ``None``.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable, Mapping
from types import MappingProxyType
from typing import Any

from torch import nn

BUILDERS: Mapping[str, str] = MappingProxyType(
    {
        "detector": "models.detection:build_detector",
        "reid": "models.reid:build_reid",
        "fpointnet": "models.fpointnet:build_fpointnet",
        "fusion": "models.fusion:build_fusion",
    }
)


def resolve_builder(kind: str) -> Callable[..., nn.Module]:
    """The builder function of ``kind``; ``KeyError`` names the known kinds."""
    if kind not in BUILDERS:
        raise KeyError(f"unknown model kind {kind!r}; known kinds: {sorted(BUILDERS)}")
    module_name, _, function_name = BUILDERS[kind].partition(":")
    try:
        module = importlib.import_module(module_name)
    except ImportError as err:
        raise ImportError(f"model kind {kind!r}: cannot import {module_name} ({err})") from err
    return getattr(module, function_name)


def build_model(kind: str, config: Mapping[str, Any]) -> nn.Module:
    """Build a model of ``kind`` from its builder keyword arguments."""
    return resolve_builder(kind)(**dict(config))

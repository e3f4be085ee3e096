"""Naming detector weights: ``"jrmot:<release>"`` or a path (read by ``models.weights``)."""

from __future__ import annotations

from typing import overload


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

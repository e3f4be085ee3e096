"""Darknet ``.cfg`` / ``.weights`` files as a PyTorch module (YOLOv3-tiny and relatives).

The cfg is a list of ``[section]`` blocks; the supported layers are ``convolutional``,
``maxpool``, ``upsample``, ``route`` and ``yolo`` (enough for yolov3-tiny). The ``.weights`` file
is an int32 header ``major, minor, revision``, then ``seen`` (int64 when ``major*10+minor >= 2``,
else int32), then float32 parameters of each convolution in cfg order: with batch norm
``beta, gamma, running_mean, running_var, kernel``; without ``bias, kernel``.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch
from torch import Tensor, nn
from torch.nn import functional as F

SUPPORTED_LAYERS = ("convolutional", "maxpool", "upsample", "route", "yolo")


class DarknetError(ValueError):
    """A Darknet cfg or weights file that cannot be read; the message names file and line/layer."""


@dataclass
class CfgSection:
    """One ``[name]`` block of a Darknet cfg, ``line`` its 1-based line number."""

    name: str
    options: dict[str, str]
    line: int


def parse_darknet_cfg(text: str, source: str = "<cfg>") -> list[CfgSection]:
    """Sections of a Darknet cfg in file order (the ``[net]`` block included)."""
    sections: list[CfgSection] = []
    for lineno, raw in enumerate(text.splitlines(), start=1):
        line = raw.split("#", 1)[0].strip()
        if not line:
            continue
        if line.startswith("["):
            if not line.endswith("]"):
                raise DarknetError(f"{source}:{lineno}: unterminated section header {line!r}")
            sections.append(CfgSection(line[1:-1].strip(), {}, lineno))
            continue
        if "=" not in line:
            raise DarknetError(f"{source}:{lineno}: expected 'key=value', got {line!r}")
        if not sections:
            raise DarknetError(f"{source}:{lineno}: option {line!r} before any [section]")
        key, value = (s.strip() for s in line.split("=", 1))
        sections[-1].options[key] = value
    if not sections or sections[0].name not in ("net", "network"):
        raise DarknetError(f"{source}: the first section must be [net]")
    return sections


def read_darknet_cfg(path: str | Path) -> list[CfgSection]:
    path = Path(path)
    return parse_darknet_cfg(path.read_text(), source=str(path))


def _int(section: CfgSection, key: str, default: int | None, source: str) -> int:
    if key not in section.options:
        if default is None:
            raise DarknetError(f"{source}:{section.line}: [{section.name}] needs '{key}'")
        return default
    try:
        return int(section.options[key])
    except ValueError as err:
        raise DarknetError(
            f"{source}:{section.line}: [{section.name}] '{key}' is not an integer: "
            f"{section.options[key]!r}"
        ) from err


def _ints(section: CfgSection, key: str, source: str) -> list[int]:
    try:
        return [int(v) for v in section.options[key].split(",") if v.strip()]
    except (KeyError, ValueError) as err:
        raise DarknetError(
            f"{source}:{section.line}: [{section.name}] '{key}' must be a list of integers"
        ) from err


class MaxPoolSame(nn.Module):
    """Darknet max-pool: window starts at the pixel and may run past the right/bottom edge."""

    def __init__(self, size: int, stride: int) -> None:
        super().__init__()
        self.size, self.stride = size, stride

    def forward(self, x: Tensor) -> Tensor:
        if self.stride == 1:
            # out-of-image cells are ignored by Darknet: replicate padding has the same maximum
            x = F.pad(x, (0, self.size - 1, 0, self.size - 1), mode="replicate")
        return F.max_pool2d(x, self.size, self.stride)


@dataclass(frozen=True)
class YoloHeadSpec:
    """One ``[yolo]`` layer: anchors (A, 2) in network-input pixels, and the layer feeding it."""

    anchors: tuple[tuple[float, float], ...]
    num_classes: int
    ignore_thresh: float
    source_layer: int


class DarknetNet(nn.Module):
    """The layers of a Darknet cfg; ``forward`` returns the raw map of each yolo layer.

    Raw map: ``(B, A * (5 + C), H, W)`` holding ``tx, ty, tw, th, objectness, classes...`` per
    anchor, as Darknet lays them out.
    """

    def __init__(
        self, sections: list[CfgSection], source: str = "<cfg>", bn_momentum: float = 0.01
    ) -> None:
        super().__init__()
        net = sections[0]
        self.in_channels = _int(net, "channels", 3, source)
        self.net_size = (_int(net, "height", 416, source), _int(net, "width", 416, source))
        self.layers = nn.ModuleList()
        self.kinds: list[str] = []
        self.routes: dict[int, list[int]] = {}
        self.heads: list[YoloHeadSpec] = []
        channels: list[int] = []
        in_ch = self.in_channels
        for index, sec in enumerate(sections[1:]):
            if sec.name not in SUPPORTED_LAYERS:
                raise DarknetError(
                    f"{source}:{sec.line}: layer {index} [{sec.name}] is not supported "
                    f"(supported: {', '.join(SUPPORTED_LAYERS)})"
                )
            if sec.name == "convolutional":
                filters = _int(sec, "filters", None, source)
                size = _int(sec, "size", 1, source)
                stride = _int(sec, "stride", 1, source)
                pad = size // 2 if _int(sec, "pad", 0, source) else _int(sec, "padding", 0, source)
                bn = bool(_int(sec, "batch_normalize", 0, source))
                act = sec.options.get("activation", "linear")
                if act not in ("leaky", "linear"):
                    raise DarknetError(f"{source}:{sec.line}: activation {act!r} not supported")
                block = nn.Sequential()
                block.add_module("conv", nn.Conv2d(in_ch, filters, size, stride, pad, bias=not bn))
                if bn:
                    block.add_module("bn", nn.BatchNorm2d(filters, momentum=bn_momentum, eps=1e-5))
                if act == "leaky":
                    block.add_module("act", nn.LeakyReLU(0.1))
                layer: nn.Module = block
                out_ch = filters
            elif sec.name == "maxpool":
                layer = MaxPoolSame(_int(sec, "size", 2, source), _int(sec, "stride", 2, source))
                out_ch = in_ch
            elif sec.name == "upsample":
                layer = nn.Upsample(scale_factor=_int(sec, "stride", 2, source), mode="nearest")
                out_ch = in_ch
            elif sec.name == "route":
                refs = [r if r >= 0 else index + r for r in _ints(sec, "layers", source)]
                if any(r < 0 or r >= index for r in refs):
                    raise DarknetError(f"{source}:{sec.line}: route to a missing layer {refs}")
                self.routes[index] = refs
                layer = nn.Identity()
                out_ch = sum(channels[r] for r in refs)
            else:  # yolo
                mask = _ints(sec, "mask", source)
                flat = _ints(sec, "anchors", source)
                pairs = [
                    (float(flat[2 * i]), float(flat[2 * i + 1])) for i in range(len(flat) // 2)
                ]
                num_classes = _int(sec, "classes", None, source)
                if in_ch != len(mask) * (5 + num_classes):
                    raise DarknetError(
                        f"{source}:{sec.line}: yolo layer {index} gets {in_ch} channels, expected "
                        f"{len(mask)} anchors x (5 + {num_classes} classes)"
                    )
                self.heads.append(
                    YoloHeadSpec(
                        tuple(pairs[m] for m in mask),
                        num_classes,
                        float(sec.options.get("ignore_thresh", 0.7)),
                        index - 1,
                    )
                )
                layer = nn.Identity()
                out_ch = in_ch
            self.layers.append(layer)
            self.kinds.append(sec.name)
            channels.append(out_ch)
            in_ch = out_ch

    def forward(self, x: Tensor) -> list[Tensor]:
        outputs: list[Tensor] = []
        raw: list[Tensor] = []
        for index, (kind, layer) in enumerate(zip(self.kinds, self.layers, strict=True)):
            if kind == "route":
                x = torch.cat([outputs[r] for r in self.routes[index]], dim=1)
            elif kind == "yolo":
                raw.append(x)
            else:
                x = layer(x)
            outputs.append(x)
        return raw

    def head_convs(self) -> list[nn.Conv2d]:
        """The 1x1 convolution feeding each yolo layer (the class-dependent part)."""
        return [_block_conv(self.layers[h.source_layer]) for h in self.heads]

    def replace_heads(self, num_classes: int) -> None:
        """New randomly initialised prediction convs for ``num_classes`` (backbone kept)."""
        new_heads = []
        for head in self.heads:
            old = _block_conv(self.layers[head.source_layer])
            conv = nn.Conv2d(old.in_channels, len(head.anchors) * (5 + num_classes), 1)
            nn.init.normal_(conv.weight, std=0.01)
            assert conv.bias is not None  # nn.Conv2d's default bias=True
            with torch.no_grad():
                conv.bias.zero_()
                bias = conv.bias.view(len(head.anchors), 5 + num_classes)
                bias[:, 4] = -4.6  # objectness prior 0.01: few cells hold a person
            self.layers[head.source_layer].conv = conv
            new_heads.append(
                YoloHeadSpec(head.anchors, num_classes, head.ignore_thresh, head.source_layer)
            )
        self.heads = new_heads


def _block_conv(layer: nn.Module) -> nn.Conv2d:
    """The ``conv`` of a ``convolutional`` block as ``DarknetNet`` builds it."""
    conv = layer.get_submodule("conv")
    assert isinstance(conv, nn.Conv2d), f"not a Darknet convolutional block: {layer}"
    return conv


def _block_params(layer: nn.Module) -> list[tuple[str, Tensor]]:
    """The tensors of a ``convolutional`` block in ``.weights`` file order, with their names:
    ``bn.bias, bn.weight, bn.running_mean, bn.running_var, conv.weight`` with batch norm,
    ``conv.bias, conv.weight`` without."""
    conv = _block_conv(layer)
    if hasattr(layer, "bn"):
        bn = layer.get_submodule("bn")
        assert isinstance(bn, nn.BatchNorm2d), f"not a Darknet batch norm: {bn}"
        # DarknetNet builds its batch norms with running statistics, so none of these is None
        assert bn.running_mean is not None and bn.running_var is not None
        params = [
            ("bn.bias", bn.bias),
            ("bn.weight", bn.weight),
            ("bn.running_mean", bn.running_mean),
            ("bn.running_var", bn.running_var),
        ]
    else:
        assert conv.bias is not None, "a convolution without batch norm has a bias"
        params = [("conv.bias", conv.bias)]
    return [*params, ("conv.weight", conv.weight)]


def load_darknet_weights(net: DarknetNet, path: str | Path) -> dict[str, int]:
    """Fill ``net`` from a Darknet ``.weights`` file; returns the header fields."""
    path = Path(path)
    data = path.read_bytes()
    if len(data) < 16:
        raise DarknetError(f"{path}: {len(data)} bytes is too short for a Darknet header")
    major, minor, revision = np.frombuffer(data, dtype=np.int32, count=3)
    wide_seen = major * 10 + minor >= 2 and major < 1000 and minor < 1000
    offset = 12 + (8 if wide_seen else 4)
    seen = int(
        np.frombuffer(data, dtype=np.int64 if wide_seen else np.int32, count=1, offset=12)[0]
    )
    if (len(data) - offset) % 4:
        raise DarknetError(f"{path}: parameter block is not a whole number of float32 values")
    params = np.frombuffer(data, dtype=np.float32, offset=offset)
    pos = 0

    def take(tensor: Tensor, what: str) -> None:
        nonlocal pos
        n = tensor.numel()
        if pos + n > len(params):
            raise DarknetError(
                f"{path}: file ends at value {len(params)} while reading {what} "
                f"({n} values from {pos}); the cfg does not match these weights"
            )
        chunk = torch.from_numpy(params[pos : pos + n].copy()).view_as(tensor)
        with torch.no_grad():
            tensor.copy_(chunk)
        pos += n

    for index, (kind, layer) in enumerate(zip(net.kinds, net.layers, strict=True)):
        if kind != "convolutional":
            continue
        for name, tensor in _block_params(layer):
            take(tensor, f"layer {index} {name}")
    if pos != len(params):
        raise DarknetError(
            f"{path}: {len(params) - pos} values left after the last layer; "
            "the cfg does not match these weights"
        )
    return {"major": int(major), "minor": int(minor), "revision": int(revision), "seen": seen}


def save_darknet_weights(net: DarknetNet, path: str | Path, seen: int = 0) -> None:
    """Write ``net`` as a Darknet 0.2.0 ``.weights`` file (the layout ``load_darknet_weights``
    reads), so trained weights can go back to Darknet tools."""
    chunks = [np.array([0, 2, 0], dtype=np.int32).tobytes(), np.array([seen], np.int64).tobytes()]
    for kind, layer in zip(net.kinds, net.layers, strict=True):
        if kind != "convolutional":
            continue
        for _, t in _block_params(layer):
            chunks.append(t.detach().cpu().numpy().astype(np.float32).tobytes())
    Path(path).write_bytes(b"".join(chunks))

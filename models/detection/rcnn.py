"""torchvision Faster R-CNN / Mask R-CNN person detectors with selectable backbones.

Weights: ``weights=None`` builds offline (random heads); a local file path loads a state dict of
this detector (or of the bare torchvision model); ``"torchvision:<Enum>.<NAME>"`` (or
``"torchvision:DEFAULT"``) is a named torchvision release, fetched through torch hub's cache (needs
the file there or internet), its COCO heads replaced for ``num_classes``. ``weights_backbone``
works the same way for the backbone alone (ImageNet releases).

Mask R-CNN needs instance masks and our labels have none: ``RCNNDetector`` fills each box as its
mask (``box_masks``), so the mask head learns box-shaped masks and the box branch trains as usual.
Only boxes are used downstream (the tracker's 2D measurement is the box).
"""

from __future__ import annotations

import torch
from torch import Tensor, nn
from torchvision.models import detection as tvd
from torchvision.models.detection.anchor_utils import AnchorGenerator
from torchvision.models.detection.backbone_utils import mobilenet_backbone
from torchvision.models.detection.faster_rcnn import FastRCNNPredictor
from torchvision.models.detection.mask_rcnn import MaskRCNNPredictor
from torchvision.ops import MultiScaleRoIAlign

from models.backbones import downloading_release
from models.detection.weights import resolve_weights
from models.weights import read_state_dict

_BUILDERS = {
    ("fasterrcnn", "mobilenet_v3_large_320"): tvd.fasterrcnn_mobilenet_v3_large_320_fpn,
    ("fasterrcnn", "mobilenet_v3_large"): tvd.fasterrcnn_mobilenet_v3_large_fpn,
    ("fasterrcnn", "resnet50"): tvd.fasterrcnn_resnet50_fpn,
    ("fasterrcnn", "resnet50_v2"): tvd.fasterrcnn_resnet50_fpn_v2,
    ("maskrcnn", "resnet50"): tvd.maskrcnn_resnet50_fpn,
    ("maskrcnn", "resnet50_v2"): tvd.maskrcnn_resnet50_fpn_v2,
}
ARCHS = ("fasterrcnn", "maskrcnn")
BACKBONES = ("mobilenet_v3_large_320", "mobilenet_v3_large", "resnet50", "resnet50_v2")


def _release_name(value: str | None) -> str | None:
    """``"torchvision:<Enum>.<NAME>"`` (or ``"torchvision:DEFAULT"``) -> the release name."""
    if value is not None and str(value).startswith("torchvision:"):
        return str(value).removeprefix("torchvision:")
    return None


def box_masks(boxes: Tensor, height: int, width: int) -> Tensor:
    """(N, H, W) uint8 masks filling each (N, 4) xyxy box."""
    ys = torch.arange(height, device=boxes.device)[None, :, None] + 0.5
    xs = torch.arange(width, device=boxes.device)[None, None, :] + 0.5
    b = boxes[:, :, None, None]
    inside = (xs >= b[:, 0]) & (xs <= b[:, 2]) & (ys >= b[:, 1]) & (ys <= b[:, 3])
    return inside.to(torch.uint8)


class RCNNDetector(nn.Module):
    """A torchvision two-stage detector; same forward API (losses / per-image dicts)."""

    person_label: int  # the person class id; set by ``models.detection.build_detector``

    def __init__(self, model: nn.Module, arch: str) -> None:
        super().__init__()
        self.model = model
        self.arch = arch

    def forward(
        self, images: list[Tensor], targets: list[dict[str, Tensor]] | None = None
    ) -> dict[str, Tensor] | list[dict[str, Tensor]]:
        if self.training and self.arch == "maskrcnn" and targets is not None:
            targets = [
                t if "masks" in t else {**t, "masks": box_masks(t["boxes"], *img.shape[1:])}
                for t, img in zip(targets, images, strict=True)
            ]
        out = self.model(images, targets)
        if not self.training:
            out = [{k: v for k, v in o.items() if k != "masks"} for o in out]
        return out


def _new_heads(model: nn.Module, arch: str, num_classes: int) -> None:
    """Replace the box (and mask) predictors of a torchvision R-CNN for ``num_classes``."""
    cls_score = model.get_submodule("roi_heads.box_predictor.cls_score")
    assert isinstance(cls_score, nn.Linear), f"unexpected box predictor {cls_score}"
    box_predictor = FastRCNNPredictor(cls_score.in_features, num_classes)
    model.set_submodule("roi_heads.box_predictor", box_predictor)
    if arch == "maskrcnn":
        conv5 = model.get_submodule("roi_heads.mask_predictor.conv5_mask")
        assert isinstance(conv5, nn.ConvTranspose2d), f"unexpected mask predictor {conv5}"
        mask_predictor = MaskRCNNPredictor(conv5.in_channels, 256, num_classes)
        model.set_submodule("roi_heads.mask_predictor", mask_predictor)


def build_rcnn(
    arch: str = "fasterrcnn",
    backbone: str = "mobilenet_v3_large_320",
    num_classes: int = 2,
    weights: str | None = None,
    weights_backbone: str | None = None,
    min_size: int = 320,
    max_size: int = 640,
    box_score_thresh: float = 0.05,
    box_detections_per_img: int = 100,
    trainable_backbone_layers: int | None = None,
) -> RCNNDetector:
    """Build a Faster/Mask R-CNN; ``num_classes`` counts the background (person only: 2)."""
    if arch not in ARCHS or backbone not in BACKBONES:
        raise ValueError(
            f"unknown R-CNN {arch!r}/{backbone!r}: archs {ARCHS}, backbones {BACKBONES}"
        )
    named = _release_name(weights)
    named_bb = _release_name(weights_backbone)
    kwargs = dict(
        min_size=min_size,
        max_size=max_size,
        box_score_thresh=box_score_thresh,
        box_detections_per_img=box_detections_per_img,
    )
    if trainable_backbone_layers is not None:
        kwargs["trainable_backbone_layers"] = trainable_backbone_layers
    builder = _BUILDERS.get((arch, backbone))
    if builder is not None:
        with downloading_release(" and ".join(n for n in (named, named_bb) if n) or None):
            model = builder(
                weights=named,
                weights_backbone=named_bb,
                num_classes=None if named else num_classes,
                **kwargs,
            )
        if named:
            _new_heads(model, arch, num_classes)
    else:  # Mask R-CNN on a MobileNetV3 FPN, which torchvision has no builder for
        if named:
            raise ValueError(f"no named torchvision release for {arch}/{backbone}")
        with downloading_release(named_bb):
            body = mobilenet_backbone(
                backbone_name="mobilenet_v3_large",
                weights=named_bb,
                fpn=True,
                trainable_layers=trainable_backbone_layers if trainable_backbone_layers else 6,
            )
        kwargs.pop("trainable_backbone_layers", None)
        # the MobileNet FPN gives two levels plus a pooled one; anchors as torchvision's
        # MobileNet Faster R-CNN, RoI pooling over the two real levels
        anchors = AnchorGenerator(((32, 64, 128, 256, 512),) * 3, ((0.5, 1.0, 2.0),) * 3)
        model = tvd.MaskRCNN(
            body,
            num_classes=num_classes,
            rpn_anchor_generator=anchors,
            box_roi_pool=MultiScaleRoIAlign(["0", "1"], 7, 2),
            mask_roi_pool=MultiScaleRoIAlign(["0", "1"], 14, 2),
            **kwargs,
        )
    if weights_backbone is not None and named_bb is None:
        state = read_state_dict(resolve_weights(weights_backbone))
        missing, _ = model.backbone.body.load_state_dict(state, strict=False)
        if len(missing) == len(model.backbone.body.state_dict()):
            raise ValueError(f"{weights_backbone}: no key matches the {backbone} backbone")
    detector = RCNNDetector(model, arch)
    if weights is not None and named is None:
        state = read_state_dict(resolve_weights(weights))
        if not any(k.startswith("model.") for k in state):
            state = {f"model.{k}": v for k, v in state.items()}
        detector.load_state_dict(state)
    return detector

"""A YOLOv3-style single-stage detector on a Darknet network, with its training loss.

``YoloDetector`` follows torchvision's detection API so the training module treats every detector
alike: ``forward(images, targets)`` returns a dict of losses in training mode and, in eval mode,
one ``{"boxes": (N, 4) xyxy pixels of the input image, "scores": (N,), "labels": (N,)}`` per image.
Images are ``(3, H, W)`` float RGB in [0, 1]; they are letterboxed (aspect kept, centred, grey
padding, as Darknet does) into ``input_size`` and boxes are mapped back.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import torch
from torch import Tensor, nn
from torch.nn import functional as F
from torchvision.ops import batched_nms, box_iou

from models.detection.darknet import (
    DarknetError,
    DarknetNet,
    YoloHeadSpec,
    load_darknet_weights,
    parse_darknet_cfg,
)
from models.detection.weights import resolve_weights
from models.weights import read_state_dict

YOLOV3_TINY_ANCHORS = ((10, 14), (23, 27), (37, 58), (81, 82), (135, 169), (344, 319))


def yolov3_tiny_cfg(
    num_classes: int = 80, anchors: tuple[tuple[int, int], ...] = YOLOV3_TINY_ANCHORS
) -> str:
    """The YOLOv3-tiny network as Darknet cfg text (same layer order as the original release,
    so the original ``.weights`` load into it); lets the model build with no file at hand."""
    flat = ", ".join(f"{w},{h}" for w, h in anchors)

    def conv(filters: int, size: int, bn: bool = True, act: str = "leaky") -> str:
        norm = "batch_normalize=1\n" if bn else ""
        return (
            f"[convolutional]\n{norm}filters={filters}\nsize={size}\nstride=1\npad=1\n"
            f"activation={act}\n"
        )

    def yolo(mask: str) -> str:
        return (
            f"[yolo]\nmask={mask}\nanchors={flat}\nclasses={num_classes}\nnum={len(anchors)}\n"
            "ignore_thresh=.7\n"
        )

    out = num_classes + 5
    parts = ["[net]\nwidth=416\nheight=416\nchannels=3\n"]
    for i, filters in enumerate((16, 32, 64, 128, 256, 512)):
        parts.append(conv(filters, 3))
        parts.append(f"[maxpool]\nsize=2\nstride={2 if i < 5 else 1}\n")
    parts += [conv(1024, 3), conv(256, 1), conv(512, 3), conv(3 * out, 1, False, "linear")]
    parts += [yolo("3,4,5"), "[route]\nlayers=-4\n", conv(128, 1), "[upsample]\nstride=2\n"]
    parts += ["[route]\nlayers=-1, 8\n", conv(256, 3), conv(3 * out, 1, False, "linear")]
    parts.append(yolo("0,1,2"))
    return "\n".join(parts)


@dataclass(frozen=True)
class YoloLossWeights:
    """Weights of the loss terms (Darknet sums them with weight 1)."""

    box: float = 1.0
    objectness: float = 1.0
    classes: float = 1.0


def decode_head(raw: Tensor, head: YoloHeadSpec, input_hw: tuple[int, int]) -> Tensor:
    """Raw map (B, A*(5+C), H, W) -> (B, H*W*A, 5+C): box xyxy in input pixels, then the
    objectness and class logits untouched."""
    b, _, gh, gw = raw.shape
    a = len(head.anchors)
    p = raw.view(b, a, 5 + head.num_classes, gh, gw).permute(0, 3, 4, 1, 2)
    ys, xs = torch.meshgrid(
        torch.arange(gh, device=raw.device, dtype=raw.dtype),
        torch.arange(gw, device=raw.device, dtype=raw.dtype),
        indexing="ij",
    )
    anchors = torch.tensor(head.anchors, device=raw.device, dtype=raw.dtype)
    cx = (torch.sigmoid(p[..., 0]) + xs[..., None]) * (input_hw[1] / gw)
    cy = (torch.sigmoid(p[..., 1]) + ys[..., None]) * (input_hw[0] / gh)
    w = torch.exp(p[..., 2].clamp(max=10.0)) * anchors[:, 0]
    h = torch.exp(p[..., 3].clamp(max=10.0)) * anchors[:, 1]
    boxes = torch.stack([cx - w / 2, cy - h / 2, cx + w / 2, cy + h / 2], dim=-1)
    return torch.cat([boxes, p[..., 4:]], dim=-1).reshape(b, gh * gw * a, 5 + head.num_classes)


class YoloDetector(nn.Module):
    """YOLOv3-style detector: Darknet network + letterbox + decode + NMS + YOLOv3 loss.

    ``keep_classes`` restricts the output to those class ids (COCO person = 0) and renumbers
    nothing: labels are the network's class ids.
    """

    person_label: int  # the person class id; set by ``models.detection.build_detector``

    def __init__(
        self,
        cfg_text: str,
        input_size: tuple[int, int] = (416, 416),
        num_classes: int | None = None,
        keep_classes: tuple[int, ...] | None = None,
        score_thresh: float = 0.05,
        nms_iou: float = 0.45,
        max_detections: int = 100,
        loss_weights: YoloLossWeights | None = None,
        cfg_source: str = "<cfg>",
        bn_momentum: float = 0.01,
    ) -> None:
        super().__init__()
        self.net = DarknetNet(parse_darknet_cfg(cfg_text, cfg_source), cfg_source, bn_momentum)
        if num_classes is not None and num_classes != self.net.heads[0].num_classes:
            self.net.replace_heads(num_classes)
        self.input_size = (int(input_size[0]), int(input_size[1]))
        if self.input_size[0] % 32 or self.input_size[1] % 32:
            raise ValueError(f"input_size {self.input_size} must be multiples of 32 (h, w)")
        self.keep_classes = tuple(keep_classes) if keep_classes is not None else None
        self.score_thresh = score_thresh
        self.nms_iou = nms_iou
        self.max_detections = max_detections
        self.loss_weights = loss_weights or YoloLossWeights()

    @property
    def num_classes(self) -> int:
        return self.net.heads[0].num_classes

    def load_darknet(self, path: str | Path) -> dict[str, int]:
        return load_darknet_weights(self.net, path)

    # -- letterbox -------------------------------------------------------------------------
    def _letterbox(self, images: list[Tensor]) -> tuple[Tensor, Tensor, Tensor]:
        """Images -> (B, 3, h, w) batch, per-image scale (B,) and offset (B, 2) [dx, dy]."""
        h_in, w_in = self.input_size
        batch = images[0].new_full((len(images), 3, h_in, w_in), 0.5)
        scales, offsets = [], []
        for i, img in enumerate(images):
            if img.ndim != 3 or img.shape[0] != 3:
                raise ValueError(f"image {i}: expected (3, H, W), got {tuple(img.shape)}")
            h, w = img.shape[1:]
            s = min(h_in / h, w_in / w)
            nh, nw = max(1, round(h * s)), max(1, round(w * s))
            dy, dx = (h_in - nh) // 2, (w_in - nw) // 2
            resized = F.interpolate(img[None], (nh, nw), mode="bilinear", align_corners=False)
            batch[i, :, dy : dy + nh, dx : dx + nw] = resized[0]
            scales.append(torch.tensor([nw / w, nh / h]))
            offsets.append(torch.tensor([dx, dy], dtype=torch.float32))
        return batch, torch.stack(scales).to(batch), torch.stack(offsets).to(batch)

    def forward(
        self, images: list[Tensor], targets: list[dict[str, Tensor]] | None = None
    ) -> dict[str, Tensor] | list[dict[str, Tensor]]:
        batch, scale, offset = self._letterbox(images)
        raw = self.net(batch)
        if self.training:
            if targets is None:
                raise ValueError("YoloDetector in training mode needs targets")
            boxes = [
                t["boxes"].to(batch) * scale[i].repeat(2) + offset[i].repeat(2)
                for i, t in enumerate(targets)
            ]
            labels = [t["labels"].long() for t in targets]
            return self.loss(raw, boxes, labels)
        return self.postprocess(raw, scale, offset, [img.shape[1:] for img in images])

    # -- inference -------------------------------------------------------------------------
    def postprocess(
        self, raw: list[Tensor], scale: Tensor, offset: Tensor, sizes: list[torch.Size]
    ) -> list[dict[str, Tensor]]:
        decoded = torch.cat(
            [decode_head(r, h, self.input_size) for r, h in zip(raw, self.net.heads, strict=True)],
            dim=1,
        )
        results = []
        for i in range(decoded.shape[0]):
            d = decoded[i]
            scores = torch.sigmoid(d[:, 4:5]) * torch.sigmoid(d[:, 5:])
            if self.keep_classes is not None:
                keep_cols = torch.tensor(self.keep_classes, device=d.device)
                scores, labels_col = scores[:, keep_cols], keep_cols
            else:
                labels_col = torch.arange(scores.shape[1], device=d.device)
            cand, cls = torch.nonzero(scores > self.score_thresh, as_tuple=True)
            boxes = (d[cand, :4] - offset[i].repeat(2)) / scale[i].repeat(2)
            h, w = sizes[i]
            boxes[:, 0::2] = boxes[:, 0::2].clamp(0, w)
            boxes[:, 1::2] = boxes[:, 1::2].clamp(0, h)
            sc = scores[cand, cls]
            labels = labels_col[cls]
            keep = batched_nms(boxes, sc, labels, self.nms_iou)[: self.max_detections]
            results.append({"boxes": boxes[keep], "scores": sc[keep], "labels": labels[keep]})
        return results

    # -- training --------------------------------------------------------------------------
    def loss(
        self, raw: list[Tensor], boxes: list[Tensor], labels: list[Tensor]
    ) -> dict[str, Tensor]:
        """YOLOv3 loss. ``boxes``: per image (N, 4) xyxy in letterboxed input pixels.

        Each ground-truth box is given to the anchor (over all heads) whose shape fits it best,
        at the grid cell holding its centre: BCE on the centre offsets, squared error on the log
        size ratios (weighted ``2 - area share`` for small boxes), BCE on objectness everywhere
        except at predictions overlapping a ground truth by more than ``ignore_thresh``, BCE on
        the classes. Sums are divided by the batch size, as in Darknet.
        """
        heads = self.net.heads
        dev, dt = raw[0].device, raw[0].dtype
        all_anchors = torch.tensor([a for h in heads for a in h.anchors], device=dev, dtype=dt)
        head_of = torch.tensor([hi for hi, h in enumerate(heads) for _ in h.anchors], device=dev)
        local_of = torch.tensor([ai for h in heads for ai in range(len(h.anchors))], device=dev)
        h_in, w_in = self.input_size
        bsz = raw[0].shape[0]
        counts = torch.tensor([len(b) for b in boxes], device=dev)
        gt = torch.cat([b.reshape(-1, 4) for b in boxes]).to(dt)  # (G, 4) all images
        gt_image = torch.repeat_interleave(torch.arange(bsz, device=dev), counts)
        gt_class = torch.cat([lab.reshape(-1) for lab in labels]).long().to(dev)
        wh = (gt[:, 2:] - gt[:, :2]).clamp(min=1e-3)
        inter = torch.minimum(wh[:, None], all_anchors[None]).prod(-1)
        best = (inter / (wh.prod(-1)[:, None] + all_anchors.prod(-1)[None] - inter)).argmax(1)
        zero = raw[0].sum() * 0.0
        loss_xy, loss_wh, loss_obj, loss_cls = zero, zero, zero, zero
        for hi, (r, head) in enumerate(zip(raw, heads, strict=True)):
            a = len(head.anchors)
            gh, gw = r.shape[2:]
            p = r.view(bsz, a, 5 + head.num_classes, gh, gw).permute(0, 1, 3, 4, 2)
            obj_target = torch.zeros_like(p[..., 4])
            obj_mask = torch.ones_like(p[..., 4], dtype=torch.bool)
            if len(gt):
                decoded = decode_head(r.detach(), head, self.input_size).view(bsz, gh, gw, a, -1)
                pred_boxes = decoded.permute(0, 3, 1, 2, 4)[..., :4].reshape(-1, 4)
                pred_image = torch.arange(bsz, device=dev).repeat_interleave(a * gh * gw)
                ious = box_iou(pred_boxes, gt)
                ious = ious.masked_fill(pred_image[:, None] != gt_image[None, :], 0.0)
                obj_mask &= (ious.amax(dim=1) <= head.ignore_thresh).view(bsz, a, gh, gw)
            mine = head_of[best] == hi
            if mine.any():
                g, g_wh, b_i = gt[mine], wh[mine], gt_image[mine]
                a_i = local_of[best[mine]]
                cx = (g[:, 0] + g[:, 2]) / 2 * gw / w_in
                cy = (g[:, 1] + g[:, 3]) / 2 * gh / h_in
                gi = cx.clamp(0, gw - 1e-3).long()
                gj = cy.clamp(0, gh - 1e-3).long()
                pred = p[b_i, a_i, gj, gi]  # (S, 5 + C)
                weight = (2.0 - g_wh.prod(-1) / (w_in * h_in))[:, None]
                txy = torch.stack([cx - gi, cy - gj], dim=1).clamp(0, 1)
                anchors = torch.tensor(head.anchors, device=dev, dtype=dt)
                twh = torch.log(g_wh / anchors[a_i])
                loss_xy = (
                    loss_xy
                    + (
                        weight
                        * F.binary_cross_entropy_with_logits(pred[:, :2], txy, reduction="none")
                    ).sum()
                )
                loss_wh = loss_wh + (weight * 0.5 * (pred[:, 2:4] - twh) ** 2).sum()
                cls_target = F.one_hot(gt_class[mine], head.num_classes).to(dt)
                loss_cls = loss_cls + F.binary_cross_entropy_with_logits(
                    pred[:, 5:], cls_target, reduction="sum"
                )
                obj_target[b_i, a_i, gj, gi] = 1.0
                obj_mask[b_i, a_i, gj, gi] = True
            loss_obj = loss_obj + F.binary_cross_entropy_with_logits(
                p[..., 4][obj_mask], obj_target[obj_mask], reduction="sum"
            )
        w = self.loss_weights
        return {
            "loss_box": w.box * (loss_xy + loss_wh) / bsz,
            "loss_objectness": w.objectness * loss_obj / bsz,
            "loss_classes": w.classes * loss_cls / bsz,
        }


def build_yolo(
    arch: str = "yolov3-tiny",
    cfg: str | None = None,
    weights: str | None = None,
    num_classes: int = 1,
    keep_classes: list[int] | None = None,
    input_size: tuple[int, int] | list[int] = (416, 416),
    score_thresh: float = 0.05,
    nms_iou: float = 0.45,
    max_detections: int = 100,
    cfg_text: str | None = None,
    bn_momentum: float = 0.01,
) -> YoloDetector:
    """Build a YOLO detector.

    ``cfg_text`` (exported configs carry it) or ``cfg`` (a Darknet cfg path) or ``arch``
    ("yolov3-tiny", generated) gives the network. ``weights``: None (random), a Darknet
    ``.weights`` file or ``"jrmot:yolov3_tiny_coco"`` (the cached COCO release; loaded before the
    heads are replaced for ``num_classes``, so it gives a pretrained backbone and neck), or a
    torch/safetensors state dict of this module.
    ``bn_momentum``: 0.01 is Darknet's rolling-average rate; short fine-tunes may want more.
    """
    if cfg_text is None:
        if cfg is not None:
            cfg_text, source = Path(cfg).read_text(), str(cfg)
        elif arch == "yolov3-tiny":
            cfg_text, source = yolov3_tiny_cfg(), "yolov3-tiny (generated)"
        else:
            raise ValueError(f"unknown YOLO arch {arch!r}: give cfg= (a Darknet cfg path)")
    else:
        source = "cfg_text"
    sections_classes = parse_darknet_cfg(cfg_text, source)
    cfg_classes = next(int(s.options["classes"]) for s in sections_classes if s.name == "yolo")
    weights = resolve_weights(weights)
    darknet_weights = weights is not None and str(weights).endswith(".weights")
    if len(input_size) != 2:
        raise ValueError(f"YOLO input_size must be (height, width), got {input_size!r}")
    model = YoloDetector(
        cfg_text,
        input_size=(input_size[0], input_size[1]),
        num_classes=cfg_classes if darknet_weights else num_classes,
        keep_classes=tuple(keep_classes) if keep_classes is not None else None,
        score_thresh=score_thresh,
        nms_iou=nms_iou,
        max_detections=max_detections,
        cfg_source=source,
        bn_momentum=bn_momentum,
    )
    if weights is not None:
        path = Path(weights).expanduser()  # already resolved above
        if not path.exists():
            raise FileNotFoundError(f"YOLO weights not found: {path}")
        if darknet_weights:
            model.load_darknet(path)
            if num_classes != cfg_classes:
                model.net.replace_heads(num_classes)
        else:
            model.load_state_dict(read_state_dict(path))
    return model


__all__ = [
    "DarknetError",
    "YOLOV3_TINY_ANCHORS",
    "YoloDetector",
    "YoloLossWeights",
    "build_yolo",
    "decode_head",
    "yolov3_tiny_cfg",
]

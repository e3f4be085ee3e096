"""The Darknet parser, the weights reader, the YOLO decode and loss (tiny networks, CPU)."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from torch.nn import functional as F
from torchvision.ops import box_iou

from models.detection.darknet import (
    DarknetError,
    DarknetNet,
    MaxPoolSame,
    load_darknet_weights,
    parse_darknet_cfg,
    save_darknet_weights,
)
from models.detection.yolo import YoloDetector, decode_head, yolov3_tiny_cfg

TINY_CFG = """
[net]
width=64
height=64
channels=3

[convolutional]
batch_normalize=1
filters=8
size=3
stride=1
pad=1
activation=leaky

[maxpool]
size=2
stride=2

[convolutional]
batch_normalize=1
filters=8
size=3
stride=2
pad=1
activation=leaky

[maxpool]
size=2
stride=1

[convolutional]
size=1
stride=1
pad=1
filters=12
activation=linear

[yolo]
mask = 0,1
anchors = 8,16, 16,32
classes=1

[route]
layers = -3

[upsample]
stride=2

[route]
layers = -1, 1

[convolutional]
size=1
stride=1
pad=1
filters=6
activation=linear

[yolo]
mask = 0
anchors = 4,8
classes=1
"""


def _randomise(net: torch.nn.Module, seed: int) -> None:
    g = torch.Generator().manual_seed(seed)
    with torch.no_grad():
        for name, t in net.state_dict().items():
            if t.dtype.is_floating_point:
                t.copy_(torch.rand(t.shape, generator=g) + (0.5 if "running_var" in name else -0.5))


def test_tiny_cfg_builds_and_heads_have_the_right_shapes() -> None:
    net = DarknetNet(parse_darknet_cfg(TINY_CFG)).eval()
    raw = net(torch.zeros(1, 3, 64, 64))
    # 64 -> /2 pool -> /2 conv stride 2 = 16; same-size pool keeps 16; upsample -> 32
    assert [tuple(r.shape) for r in raw] == [(1, 12, 16, 16), (1, 6, 32, 32)]
    assert [h.anchors for h in net.heads] == [((8.0, 16.0), (16.0, 32.0)), ((4.0, 8.0),)]


def test_weights_file_round_trip(tmp_path) -> None:
    a = DarknetNet(parse_darknet_cfg(TINY_CFG)).eval()
    _randomise(a, 0)
    save_darknet_weights(a, tmp_path / "tiny.weights", seen=1234)
    b = DarknetNet(parse_darknet_cfg(TINY_CFG)).eval()
    header = load_darknet_weights(b, tmp_path / "tiny.weights")
    assert header == {"major": 0, "minor": 2, "revision": 0, "seen": 1234}
    x = torch.rand(2, 3, 64, 64)
    for ra, rb in zip(a(x), b(x), strict=True):
        torch.testing.assert_close(ra, rb, rtol=0, atol=0)
    # the first values after the 20-byte header are layer 0's batch-norm beta (Darknet order)
    values = np.fromfile(tmp_path / "tiny.weights", dtype=np.float32, offset=20)
    np.testing.assert_array_equal(values[:8], a.layers[0].bn.bias.detach().numpy())


def test_weights_file_that_does_not_match_the_cfg(tmp_path) -> None:
    net = DarknetNet(parse_darknet_cfg(TINY_CFG))
    path = tmp_path / "tiny.weights"
    save_darknet_weights(net, path)
    data = path.read_bytes()
    (tmp_path / "short.weights").write_bytes(data[:-40])
    with pytest.raises(DarknetError, match=r"short.weights: file ends .* layer 9 conv.weight"):
        load_darknet_weights(net, tmp_path / "short.weights")
    (tmp_path / "long.weights").write_bytes(data + b"\0" * 8)
    with pytest.raises(DarknetError, match="2 values left"):
        load_darknet_weights(net, tmp_path / "long.weights")
    (tmp_path / "tiny_header.weights").write_bytes(b"\0" * 6)
    with pytest.raises(DarknetError, match="too short"):
        load_darknet_weights(net, tmp_path / "tiny_header.weights")


@pytest.mark.parametrize(
    ("text", "message"),
    [
        (
            "[net]\nwidth=1\n[shortcut]\nfrom=-1\n",
            r"my.cfg:3: layer 0 \[shortcut\] is not supported",
        ),
        ("[net]\nwidth\n", r"my.cfg:2: expected 'key=value'"),
        ("width=3\n[net]\n", r"my.cfg:1: option 'width=3' before any"),
        ("[net]\n[convolutional]\nsize=3\n", r"my.cfg:2: \[convolutional\] needs 'filters'"),
        ("[net]\n[convolutional]\nfilters=a\n", r"'filters' is not an integer"),
        ("[net]\n[route]\nlayers=-1\n", "route to a missing layer"),
    ],
)
def test_bad_cfg_names_file_and_line(text: str, message: str) -> None:
    with pytest.raises(DarknetError, match=message):
        DarknetNet(parse_darknet_cfg(text, "my.cfg"), "my.cfg")


def test_same_size_maxpool_matches_a_slow_window_maximum() -> None:
    x = torch.randn(1, 2, 5, 7)
    out = MaxPoolSame(2, 1)(x)
    slow = torch.empty_like(x)
    for i in range(5):
        for j in range(7):
            slow[..., i, j] = x[..., i : i + 2, j : j + 2].amax(dim=(-1, -2))
    torch.testing.assert_close(out, slow)


def test_decode_hand_case() -> None:
    net = DarknetNet(parse_darknet_cfg(TINY_CFG))
    head = net.heads[1]  # one anchor 4x8, 2x2 grid on a 64x64 input -> stride 32
    raw = torch.zeros(1, 6, 2, 2)
    raw[0, 2, 1, 0] = np.log(2.0)  # cell (row 1, col 0): width x2
    out = decode_head(raw, head, (64, 64))
    # cell order is row-major: index 2 = (row 1, col 0); centre (0.5 + 0) * 32, (0.5 + 1) * 32
    torch.testing.assert_close(out[0, 2, :4], torch.tensor([16.0 - 4, 48 - 4, 16 + 4, 48 + 4]))


def test_generated_yolov3_tiny_cfg_has_the_release_shapes() -> None:
    net = DarknetNet(parse_darknet_cfg(yolov3_tiny_cfg()))
    n_params = sum(p.numel() for p in net.parameters()) + sum(
        b.numel() for n, b in net.named_buffers() if "running" in n
    )
    assert n_params == (35_434_956 - 20) // 4  # the released file's float count
    raw = net(torch.zeros(1, 3, 416, 416))
    assert [tuple(r.shape) for r in raw] == [(1, 255, 13, 13), (1, 255, 26, 26)]


def test_letterbox_maps_boxes_back_to_the_image() -> None:
    model = YoloDetector(TINY_CFG, input_size=(64, 64)).eval()
    _randomise(model.net, 1)
    batch, scale, offset = model._letterbox([torch.rand(3, 20, 40)])
    assert tuple(batch.shape) == (1, 3, 64, 64)
    torch.testing.assert_close(scale, torch.tensor([[1.6, 1.6]]))
    torch.testing.assert_close(offset, torch.tensor([[0.0, 16.0]]))
    assert (batch[0, :, :16] == 0.5).all()
    out = model([torch.rand(3, 20, 40)])[0]
    assert ((out["boxes"][:, 0::2] <= 40) & (out["boxes"][:, 1::2] <= 20)).all()


def test_loss_learns_one_box() -> None:
    torch.manual_seed(0)
    model = YoloDetector(TINY_CFG, input_size=(64, 64), bn_momentum=0.3, score_thresh=0.0)
    image = torch.full((3, 64, 64), 0.2)
    image[:, 20:36, 28:36] = 0.9  # 8 x 16: the shape of anchor (8, 16) of the first head
    target = {"boxes": torch.tensor([[28.0, 20, 36, 36]]), "labels": torch.tensor([0])}
    model.eval()
    with torch.no_grad():
        start_score = float(model([image])[0]["scores"].max())
    model.train()
    opt = torch.optim.Adam(model.parameters(), lr=0.01)
    first = None
    for _ in range(100):
        loss = sum(model([image], [target]).values())
        first = float(loss) if first is None else first
        opt.zero_grad()
        loss.backward()
        opt.step()
    assert float(loss) < 0.05 * first
    model.eval()
    out = model([image])[0]
    best = out["boxes"][out["scores"].argmax()]
    assert float(box_iou(best[None], target["boxes"])[0, 0]) > 0.5
    away = box_iou(out["boxes"], target["boxes"])[:, 0] < 0.1
    # the object's cell now scores above every cell away from it
    assert float(out["scores"][away].max()) < float(out["scores"].max()) / 1.5
    assert start_score > 0.2  # random heads: every cell near 0.5 x 0.5 before training


def test_loss_with_an_empty_image_only_trains_objectness() -> None:
    model = YoloDetector(TINY_CFG, input_size=(64, 64))
    losses = model(
        [torch.rand(3, 64, 64)], [{"boxes": torch.zeros(0, 4), "labels": torch.zeros(0)}]
    )
    assert float(losses["loss_box"]) == 0.0 and float(losses["loss_classes"]) == 0.0
    assert float(losses["loss_objectness"]) > 0.0


def reference_loss(model: YoloDetector, raw, boxes, labels) -> dict[str, torch.Tensor]:
    """The YOLOv3 loss written as the obvious loop over images and ground truths."""
    heads = model.net.heads
    all_anchors = torch.tensor(
        [a for h in heads for a in h.anchors], device=raw[0].device, dtype=raw[0].dtype
    )
    owner = [(hi, ai) for hi, h in enumerate(heads) for ai in range(len(h.anchors))]
    h_in, w_in = model.input_size
    bsz = raw[0].shape[0]
    zero = raw[0].sum() * 0.0
    loss_xy, loss_wh, loss_obj, loss_cls = zero, zero, zero, zero
    for hi, (r, head) in enumerate(zip(raw, heads, strict=True)):
        a = len(head.anchors)
        gh, gw = r.shape[2:]
        p = r.view(bsz, a, 5 + head.num_classes, gh, gw).permute(0, 1, 3, 4, 2)
        decoded = decode_head(r, head, model.input_size).view(bsz, gh, gw, a, -1)
        decoded = decoded.permute(0, 3, 1, 2, 4)  # (B, A, H, W, 5+C)
        obj_target = torch.zeros_like(p[..., 4])
        obj_mask = torch.ones_like(p[..., 4], dtype=torch.bool)
        anchors = torch.tensor(head.anchors, device=r.device, dtype=r.dtype)
        for b in range(bsz):
            gt = boxes[b]
            if gt.numel() == 0:
                continue
            ious = box_iou(decoded[b, ..., :4].reshape(-1, 4), gt).amax(dim=1)
            obj_mask[b] &= (ious <= head.ignore_thresh).view(a, gh, gw)
            wh = (gt[:, 2:] - gt[:, :2]).clamp(min=1e-3)
            inter = torch.minimum(wh[:, None], all_anchors[None]).prod(-1)
            shape_iou = inter / (wh.prod(-1)[:, None] + all_anchors.prod(-1)[None] - inter)
            best = shape_iou.argmax(dim=1)
            for n in range(len(gt)):
                bh, ba = owner[int(best[n])]
                if bh != hi:
                    continue
                cx = (gt[n, 0] + gt[n, 2]) / 2 * gw / w_in
                cy = (gt[n, 1] + gt[n, 3]) / 2 * gh / h_in
                gi = int(cx.clamp(0, gw - 1e-3))
                gj = int(cy.clamp(0, gh - 1e-3))
                weight = 2.0 - wh[n].prod() / (w_in * h_in)
                pred = p[b, ba, gj, gi]
                txy = torch.stack([cx - gi, cy - gj]).clamp(0, 1)
                twh = torch.log(wh[n] / anchors[ba])
                loss_xy = loss_xy + weight * F.binary_cross_entropy_with_logits(
                    pred[:2], txy, reduction="sum"
                )
                loss_wh = loss_wh + weight * 0.5 * ((pred[2:4] - twh) ** 2).sum()
                cls_target = torch.zeros_like(pred[5:])
                cls_target[int(labels[b][n])] = 1.0
                loss_cls = loss_cls + F.binary_cross_entropy_with_logits(
                    pred[5:], cls_target, reduction="sum"
                )
                obj_target[b, ba, gj, gi] = 1.0
                obj_mask[b, ba, gj, gi] = True
        loss_obj = loss_obj + F.binary_cross_entropy_with_logits(
            p[..., 4][obj_mask], obj_target[obj_mask], reduction="sum"
        )
    w = model.loss_weights
    return {
        "loss_box": w.box * (loss_xy + loss_wh) / bsz,
        "loss_objectness": w.objectness * loss_obj / bsz,
        "loss_classes": w.classes * loss_cls / bsz,
    }


def test_vectorised_loss_matches_the_loop() -> None:
    torch.manual_seed(2)
    model = YoloDetector(
        TINY_CFG.replace("classes=1", "classes=3")
        .replace("filters=12", "filters=16")
        .replace("filters=6", "filters=8"),
        input_size=(64, 96),
    )
    _randomise(model.net, 3)
    raw = model.net(torch.rand(3, 3, 64, 96))
    boxes = [
        torch.tensor([[4.0, 4, 12, 20], [30, 10, 60, 60], [31, 11, 59, 58], [80, 2, 95, 9]]),
        torch.zeros(0, 4),
        torch.tensor([[0.0, 0, 96, 64], [50, 30, 54, 38]]),
    ]
    labels = [torch.tensor([0, 2, 1, 0]), torch.zeros(0), torch.tensor([1, 2])]
    fast = model.loss(raw, boxes, labels)
    slow = reference_loss(model, raw, boxes, labels)
    for key in fast:
        torch.testing.assert_close(fast[key], slow[key], rtol=1e-5, atol=1e-5)
    gf = torch.autograd.grad(sum(fast.values()), raw[0], retain_graph=True)[0]
    gs = torch.autograd.grad(sum(slow.values()), raw[0])[0]
    torch.testing.assert_close(gf, gs, rtol=1e-5, atol=1e-6)

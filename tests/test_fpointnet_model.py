"""F-PointNet: box coding, the model's heads and masking, the loss, and the box metrics."""

import math

import numpy as np
import pytest
import torch
from shapely.geometry import Polygon

from models.fpointnet import (
    FPointNetTargets,
    box_corners,
    build_fpointnet,
    decode_heading,
    encode_heading,
    fpointnet_loss,
)
from models.fpointnet.metrics import average_precision, box_metrics, paired_iou
from tracking.geometry.boxes import bev_corners, box3d_corners

CLUSTERS = [[0.8, 0.6, 1.7], [4.0, 1.6, 1.5]]


def _model(**kw):
    torch.manual_seed(0)
    return build_fpointnet(
        ["pedestrian", "car"], CLUSTERS, in_channels=4, num_object_points=32, **kw
    )


def test_heading_bins_exact_values_and_round_trip():
    nb = 12
    w = 2 * math.pi / nb
    yaw = torch.tensor([0.0, w / 2 - 1e-6, w / 2 + 1e-6, -w / 2 + 1e-6, math.pi - 1e-6, -math.pi])
    cls, res = encode_heading(yaw, nb)
    assert cls.tolist() == [0, 0, 1, 0, 6, 6]
    np.testing.assert_allclose(res[:2].numpy(), [0.0, w / 2 - 1e-6], atol=1e-5)
    yaws = torch.linspace(-math.pi, math.pi - 1e-4, 1000, dtype=torch.float64)
    c, r = encode_heading(yaws, nb)
    assert (r.abs() <= w / 2 + 1e-9).all()
    np.testing.assert_allclose(decode_heading(c, r, nb).numpy(), yaws.numpy(), atol=1e-9)


def test_torch_corners_match_the_shared_numpy_corners():
    rng = np.random.default_rng(0)
    boxes = np.column_stack(
        [rng.normal(0, 5, (20, 3)), rng.uniform(0.2, 4, (20, 3)), rng.uniform(-3, 3, 20)]
    )
    t = torch.tensor(boxes)
    np.testing.assert_allclose(
        box_corners(t[:, :3], t[:, 3:6], t[:, 6]).numpy(), box3d_corners(boxes), atol=1e-12
    )


def test_forward_shapes_decode_and_feature():
    model = _model().eval()
    pts = torch.randn(3, 64, 4)
    one_hot = torch.eye(2)[[0, 1, 0]]
    out = model(pts, one_hot)
    assert out.seg_logits.shape == (3, 64, 2)
    assert out.object_indices.shape == (3, 32)
    assert out.feature.shape == (3, 256)
    assert out.size_residuals.shape == (3, 2, 3)
    boxes, score = model.decode(out)
    assert boxes.shape == (3, 7) and (boxes[:, 3:6] > 0).all()
    assert ((score >= 0) & (score <= 1)).all()
    with pytest.raises(ValueError, match=r"expected points \(B, N, 4\)"):
        model(torch.randn(2, 64, 3), one_hot[:2])


def test_masked_object_points_match_a_slow_loop():
    model = _model()
    n, m = 40, model.num_object_points
    xyz = torch.randn(4, n, 3)
    logits = torch.randn(4, n, 2)
    logits[3, :, 1] = -10.0  # nothing predicted: all points are used
    idx, centroid = model._masked_object_points(xyz, logits)
    for b in range(4):
        score = logits[b, :, 1] - logits[b, :, 0]
        pos = [i for i in range(n) if score[i] > 0] or list(range(n))
        pos_sorted = sorted(pos, key=lambda i: -score[i].item())
        assert idx[b].tolist() == [pos_sorted[j % len(pos)] for j in range(m)]
        torch.testing.assert_close(centroid[b], xyz[b, pos].mean(0))


def test_size_clusters_are_checked():
    with pytest.raises(ValueError, match="one \\[l, w, h\\] per class"):
        build_fpointnet(["pedestrian", "car"], [[0.8, 0.6, 1.7]])
    with pytest.raises(ValueError, match="class 'car' needs positive"):
        build_fpointnet(["pedestrian", "car"], [[0.8, 0.6, 1.7], [4.0, -1.0, 1.5]])


def test_loss_is_finite_backpropagates_and_corner_term_vanishes_for_a_perfect_box():
    model = _model().train()
    pts = torch.randn(4, 64, 4)
    one_hot = torch.eye(2)[[0, 0, 1, 1]]
    target = FPointNetTargets(
        seg=(torch.rand(4, 64) > 0.5).long(),
        box=torch.tensor([[5.0, 0.1, 0.0, 0.8, 0.6, 1.7, 0.3]] * 4),
        size_class=torch.tensor([0, 0, 1, 1]),
    )
    out = model(pts, one_hot)
    terms = fpointnet_loss(out, target, model.size_clusters, model.num_heading_bins)
    assert torch.isfinite(terms["loss"])
    terms["loss"].backward()
    assert model.box.out.weight.grad.abs().sum() > 0

    # a perfect prediction: corner, centre and residual terms are zero
    nb = model.num_heading_bins
    h_cls, h_res = encode_heading(target.box[:, 6], nb)
    out.center = target.box[:, :3].clone()
    out.stage1_center = target.box[:, :3].clone()
    out.heading_residuals = torch.zeros(4, nb)
    out.heading_residuals[torch.arange(4), h_cls] = h_res
    out.heading_residuals_normalized = out.heading_residuals / (math.pi / nb)
    sizes = target.box[:, 3:6] - model.size_clusters[target.size_class]
    out.size_residuals = torch.zeros(4, 2, 3)
    out.size_residuals[torch.arange(4), target.size_class] = sizes
    out.size_residuals_normalized = out.size_residuals / model.size_clusters[None]
    t = fpointnet_loss(out, target, model.size_clusters, nb)
    for k in ("corner", "center", "stage1_center", "heading_res", "size_res"):
        assert t[k].item() == pytest.approx(0.0, abs=1e-10), k


def test_paired_iou_matches_shapely():
    rng = np.random.default_rng(3)
    a = np.column_stack(
        [rng.normal(0, 0.5, (60, 3)), rng.uniform(0.3, 3, (60, 3)), rng.uniform(-3, 3, 60)]
    )
    b = np.column_stack(
        [rng.normal(0, 0.5, (60, 3)), rng.uniform(0.3, 3, (60, 3)), rng.uniform(-3, 3, 60)]
    )
    bev, iou3 = paired_iou(a, b)
    for i in range(60):
        pa, pb = Polygon(bev_corners(a[i : i + 1])[0]), Polygon(bev_corners(b[i : i + 1])[0])
        inter = pa.intersection(pb).area
        assert bev[i] == pytest.approx(inter / (pa.area + pb.area - inter), abs=1e-9)
        dz = max(
            0.0,
            min(a[i, 2] + a[i, 5] / 2, b[i, 2] + b[i, 5] / 2)
            - max(a[i, 2] - a[i, 5] / 2, b[i, 2] - b[i, 5] / 2),
        )
        vi = inter * dz
        assert iou3[i] == pytest.approx(vi / (pa.area * a[i, 5] + pb.area * b[i, 5] - vi), abs=1e-9)
    same, same3 = paired_iou(a[:3], a[:3])
    np.testing.assert_allclose(same, 1.0)
    np.testing.assert_allclose(same3, 1.0)


def test_average_precision_hand_example():
    # ranked TP, FP, TP over 4 ground truths: P = 1, 1/2, 2/3 at recalls 1/4, 1/4, 1/2
    assert average_precision([0.9, 0.8, 0.7], [True, False, True], 4) == pytest.approx(
        0.25 * 1.0 + 0.25 * (2 / 3)
    )
    assert average_precision([0.1, 0.9], [True, True], 2) == pytest.approx(1.0)
    with pytest.raises(ValueError, match="ground-truth"):
        average_precision([], [], 0)
    m = box_metrics(
        np.array([[0, 0, 0, 1, 1, 1, 0.0]]), np.array([[0, 0, 0, 1, 1, 1, 0.0]]), [1.0], 9, 10
    )
    assert m.ap["3d@0.5"] == 1.0 and m.mean_iou3d == pytest.approx(1.0) and m.seg_accuracy == 0.9

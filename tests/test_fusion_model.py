"""Fusion MLP and the cross-frame retrieval metric."""

import numpy as np
import pytest
import torch

from models.fusion import build_fusion, cross_frame_retrieval


def test_fusion_embedding_is_unit_length_with_three_linear_layers(tmp_path):
    torch.manual_seed(0)
    model = build_fusion(dim_2d=8, dim_3d=5, hidden=[16, 12], out_dim=4).eval()
    emb = model(torch.randn(6, 8), torch.randn(6, 5))
    assert emb.shape == (6, 4)
    np.testing.assert_allclose(emb.norm(dim=1).detach().numpy(), 1.0, atol=1e-6)
    assert sum(isinstance(m, torch.nn.Linear) for m in model.modules()) == 3
    with pytest.raises(ValueError, match=r"expected f2d \(B, 8\)"):
        model(torch.randn(6, 7), torch.randn(6, 5))
    torch.save(model.state_dict(), tmp_path / "w.pt")
    again = build_fusion(8, 5, [16, 12], 4, weights=tmp_path / "w.pt").eval()
    x2, x3 = torch.randn(2, 8), torch.randn(2, 5)
    torch.testing.assert_close(again(x2, x3), model(x2, x3))
    with pytest.raises(ValueError, match="two sizes"):
        build_fusion(8, 5, hidden=[16])


def test_cross_frame_retrieval_hand_example():
    # frame 0: ids a, b; frame 1: ids a, b. 1D features.
    f = np.array([[0.0], [1.0], [0.9], [0.1]])
    ids = np.array(["a", "b", "a", "b"])
    frames = np.array([0, 0, 1, 1])
    m = cross_frame_retrieval(f, ids, frames)
    # query 0 (a@0): gallery frame 1 -> [b(0.1), a(0.9)] -> rank1 miss, AP 1/2
    # query 1 (b@0): gallery [a(0.1), b(0.9)] -> miss, AP 1/2 ; query 2, 3 symmetric
    assert m.rank1 == 0.0 and m.mAP == pytest.approx(0.5) and m.num_queries == 4
    perfect = cross_frame_retrieval(np.array([[0.0], [1.0], [0.05], [0.95]]), ids, frames)
    assert perfect.rank1 == 1.0 and perfect.mAP == 1.0
    # an identity seen in one frame only is skipped and counted
    s = cross_frame_retrieval(f[:3], ids[:3], frames[:3])
    assert s.num_skipped == 1 and s.num_queries == 2


def test_standardize_l2_matches_a_hand_computation_and_travels_in_the_state_dict():
    torch.manual_seed(1)
    model = build_fusion(3, 2, hidden=[8, 6], out_dim=4)
    model.train()
    data2, data3 = torch.rand(200, 3) * 5, torch.rand(200, 2)
    for _ in range(200):  # running statistics converge to the data's
        model(data2, data3)
    model.eval()
    x2, x3 = torch.rand(4, 3), torch.rand(4, 2)
    mean = model.standardize.running_mean
    std = (model.standardize.running_var + model.standardize.eps).sqrt()
    x = (torch.cat([x2, x3], 1) - mean) / std
    x = torch.cat(
        [
            x[:, :3] / x[:, :3].norm(dim=1, keepdim=True),
            x[:, 3:] / x[:, 3:].norm(dim=1, keepdim=True),
        ],
        1,
    )
    expected = model.layers(x)
    torch.testing.assert_close(model(x2, x3), expected / expected.norm(dim=1, keepdim=True))
    torch.testing.assert_close(mean, torch.cat([data2, data3], 1).mean(0), atol=0.05, rtol=0)
    assert "standardize.running_mean" in model.state_dict()
    with pytest.raises(ValueError, match="input_norm must be one of"):
        build_fusion(3, 2, input_norm="zscore")


def test_residual_path_at_init_is_the_normalised_2d_feature_and_its_exact_ranking():
    torch.manual_seed(2)
    model = build_fusion(6, 4, hidden=[8, 8], out_dim=None, residual="inputs")
    model.train()
    f2d, f3d = torch.rand(40, 6) * 3, torch.rand(40, 4)
    model(f2d, f3d)  # one training pass moves the running statistics: still the 2D feature
    model.eval()
    emb = model(f2d, f3d)
    assert emb.shape == (40, 10) and model.embedding_dim == 10
    n2d = f2d / f2d.norm(dim=1, keepdim=True)
    torch.testing.assert_close(emb, torch.cat([n2d, torch.zeros(40, 4)], 1))
    ids = np.repeat(np.arange(10), 4)
    frames = np.tile(np.arange(4), 10)
    fused = cross_frame_retrieval(emb.detach().numpy(), ids, frames)
    alone = cross_frame_retrieval(n2d.numpy(), ids, frames)
    assert (fused.rank1, fused.mAP) == (alone.rank1, alone.mAP)
    # the 3D gain and the MLP both receive gradient from the first step
    loss = (model(f2d, f3d)[:, 6:] - 0.1).pow(2).sum()
    loss.backward()
    assert model.gains.grad[1] != 0 and model.layers[-1].weight.grad.abs().sum() > 0
    assert sum(isinstance(m, torch.nn.Linear) for m in model.modules()) == 3


def test_residual_path_with_a_3d_gain_is_the_weighted_concatenation():
    model = build_fusion(3, 2, hidden=[4, 4], out_dim=None, residual="inputs", init_3d_gain=0.5)
    model.eval()
    f2d, f3d = torch.tensor([[3.0, 0.0, 4.0]]), torch.tensor([[0.0, 2.0]])
    expected = torch.tensor([[0.6, 0.0, 0.8, 0.0, 0.5]]) / (1.0 + 0.25) ** 0.5
    torch.testing.assert_close(model(f2d, f3d), expected)


def test_residual_options_are_checked():
    with pytest.raises(ValueError, match="set out_dim to None"):
        build_fusion(3, 2, out_dim=8, residual="inputs")
    with pytest.raises(ValueError, match="out_dim is required"):
        build_fusion(3, 2, out_dim=None)
    with pytest.raises(ValueError, match="residual must be one of"):
        build_fusion(3, 2, residual="skip")

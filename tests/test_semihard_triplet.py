"""Semi-hard triplet mining checked against the brute-force definition."""

import itertools

import pytest
import torch

from models.losses import SemiHardTripletLoss, mine_semihard, pairwise_distances


def _brute_force(dist, labels, margin):
    """{(a, p): n} with n the closest negative satisfying d_ap < d_an < d_ap + margin."""
    out = {}
    b = len(labels)
    for a, p in itertools.permutations(range(b), 2):
        if labels[a] != labels[p]:
            continue
        d_ap = dist[a][p]
        semi = [n for n in range(b) if labels[n] != labels[a] and d_ap < dist[a][n] < d_ap + margin]
        if semi:
            out[(a, p)] = min(semi, key=lambda n: dist[a][n])
    return out


@pytest.mark.parametrize("seed", [0, 1, 2, 3])
def test_mined_triplets_equal_the_brute_force_definition(seed):
    g = torch.Generator().manual_seed(seed)
    emb = torch.nn.functional.normalize(torch.randn(18, 4, generator=g, dtype=torch.float64), dim=1)
    labels = torch.randint(0, 5, (18,), generator=g)
    for squared, margin in [(True, 0.2), (False, 0.5)]:
        dist = pairwise_distances(emb, squared)
        t = mine_semihard(dist, labels, margin)
        got = {
            (a, p): n
            for a, p, n in zip(
                t.anchor.tolist(), t.positive.tolist(), t.negative.tolist(), strict=True
            )
        }
        expected = _brute_force(dist.tolist(), labels.tolist(), margin)
        assert got == expected
        assert len(expected) > 0


def test_loss_value_by_hand_and_gradient():
    # 1D embeddings: anchor 0 and positive 1 at d=0.1, negatives at d=0.25 (semi-hard) and 0.05 (hard)
    emb = torch.tensor([[0.0], [0.1], [0.25], [-0.05]], requires_grad=True)
    labels = torch.tensor([0, 0, 1, 2])
    loss_fn = SemiHardTripletLoss(margin=0.2, squared=False)
    loss, n = loss_fn(emb, labels)
    # pairs: (0,1): d_ap .1, negatives .25 (semi), .05 (hard) -> n=2, loss .1-.25+.2=.05
    #        (1,0): d_ap .1, negatives .15 (semi), .15 (semi) -> first closest n=2, loss .1-.15+.2=.15
    assert n == 2
    assert loss.item() == pytest.approx((0.05 + 0.15) / 2)
    loss.backward()
    assert emb.grad.abs().sum() > 0


def test_no_semihard_negative_gives_zero_loss_and_margin_is_checked():
    emb = torch.tensor([[0.0], [1.0], [5.0]], requires_grad=True)
    loss, n = SemiHardTripletLoss(0.2)(emb, torch.tensor([0, 0, 1]))
    assert n == 0 and loss.item() == 0.0
    with pytest.raises(ValueError, match="margin"):
        SemiHardTripletLoss(margin=0.0)


@pytest.mark.parametrize("squared", [True, False])
def test_pairwise_distances_match_the_explicit_differences_values_and_gradients(squared):
    g = torch.Generator().manual_seed(5)
    emb = torch.randn(12, 40, generator=g, dtype=torch.float64)
    emb[3] = emb[7]  # a duplicate row: distance exactly 0 off the diagonal too
    fast_in = emb.clone().requires_grad_(True)
    slow_in = emb.clone().requires_grad_(True)
    fast = pairwise_distances(fast_in, squared)
    diff = slow_in[:, None, :] - slow_in[None, :, :]
    d2 = (diff * diff).sum(-1)
    slow = d2 if squared else torch.sqrt(d2.clamp(min=1e-12)) * (d2 > 0)
    torch.testing.assert_close(fast, slow, atol=1e-9, rtol=1e-9)
    assert (fast.diagonal() == 0).all()
    w = torch.rand(12, 12, generator=g, dtype=torch.float64) * (1 - torch.eye(12)).double()
    w[3, 7] = w[7, 3] = 0.0  # the gradient at a zero distance is defined differently
    (fast * w).sum().backward()
    (slow * w).sum().backward()
    torch.testing.assert_close(fast_in.grad, slow_in.grad, atol=1e-8, rtol=1e-8)

"""rank-1 / mAP on hand-checkable rankings."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from jrmot_train.modules.reid import evaluate_retrieval, ranking_grid
from models.reid.metrics import retrieval_metrics


def test_hand_ranking():
    distances = np.array([[0.1, 0.2, 0.3, 0.4], [0.4, 0.3, 0.2, 0.1]])
    result = retrieval_metrics(distances, np.array(["a", "b"]), np.array(["b", "a", "b", "a"]))
    # query a: matches at ranks 2 and 4 -> AP (1/2 + 2/4) / 2 = 0.5, rank-1 miss
    # query b: order 3,2,1,0 = a,b,a,b -> matches at ranks 2 and 4 -> AP 0.5
    assert result.rank1 == 0.0
    assert result.mAP == pytest.approx(0.5)
    assert result.num_queries == 2


def test_exclusion_and_queries_without_match():
    distances = np.array([[0.1, 0.2, 0.3, 0.4], [0.1, 0.2, 0.3, 0.4]])
    excluded = np.array([[False, True, False, False], [False, False, False, False]])
    result = retrieval_metrics(
        distances, np.array(["a", "z"]), np.array(["b", "a", "b", "a"]), excluded
    )
    # query a without item 1: ranked b, b, a -> AP 1/3; query z has no match: skipped
    assert result.num_queries == 1
    assert result.rank1 == 0.0
    assert result.mAP == pytest.approx(1 / 3)
    assert result.ranking[0, -1] == 1  # excluded items rank last


def test_perfect_ranking():
    labels = np.array([0, 0, 1, 1])
    features = torch.tensor([[0.0, 0.0], [0.0, 0.1], [5.0, 0.0], [5.0, 0.1]])
    result = evaluate_retrieval(features, labels, groups=np.arange(4))
    assert (result.rank1, result.mAP, result.num_queries) == (1.0, 1.0, 4)
    # the same frame never matches: with both views of a person in one group, no queries left
    same_frame = evaluate_retrieval(features, labels, groups=np.array([0, 0, 1, 1]))
    assert same_frame.num_queries == 0


def test_ranking_grid_shape():
    thumbs = torch.rand(4, 3, 16, 8)
    labels = np.array([0, 0, 1, 1])
    result = evaluate_retrieval(torch.randn(4, 5), labels, np.arange(4))
    grid = ranking_grid(thumbs, labels, result.ranking, rows=2, top=3)
    # 2 rows of 4 tiles, 2 px padding
    assert grid.shape == (3, 2 * (16 + 2) + 2, 4 * (8 + 2) + 2)

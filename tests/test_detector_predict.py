"""predict / predict_panorama end to end with a transparent stand-in detector."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from torch import nn

from models.detection import TilingConfig, predict, predict_panorama, tiling_from_normalisation


class BrightBlobDetector(nn.Module):
    """Finds runs of bright columns (one box per run, rows of the bright pixels): a detector
    whose right answer is known, to test the panorama plumbing around a real one."""

    person_label = 1

    def __init__(self) -> None:
        super().__init__()
        self.dummy = nn.Parameter(torch.zeros(1))

    def forward(self, images: list[torch.Tensor]) -> list[dict[str, torch.Tensor]]:
        out = []
        for img in images:
            bright = img.mean(0) > 0.8
            cols = bright.any(0).numpy()
            edges = np.flatnonzero(np.diff(np.r_[0, cols.astype(int), 0]))
            boxes = []
            for s, e in zip(edges[::2], edges[1::2], strict=True):
                rows = np.flatnonzero(bright[:, int(s) : int(e)].any(1).numpy())
                boxes.append([s, rows[0], e, rows[-1] + 1])
            n = len(boxes)
            out.append(
                {
                    "boxes": torch.tensor(boxes, dtype=torch.float32).reshape(n, 4),
                    "scores": torch.full((n,), 0.9),
                    "labels": torch.tensor([1] * n, dtype=torch.int64),
                }
            )
        return out


def _panorama(width: int = 600) -> np.ndarray:
    image = np.full((60, width, 3), 40, dtype=np.uint8)
    image[10:50, width - 15 :] = 250  # a person across the seam: columns W-15 .. W+9
    image[10:50, :10] = 250
    image[20:40, 200:230] = 250  # a person in the middle
    return image


@pytest.mark.parametrize(
    "tiling",
    [TilingConfig(tile_width=200, overlap=60), TilingConfig(tile_width=0, overlap=60)],
    ids=["tiles", "one-strip"],
)
def test_predict_panorama_finds_the_seam_person_once(tiling: TilingConfig) -> None:
    det = predict_panorama(BrightBlobDetector(), _panorama(), tiling)
    order = np.argsort(det.boxes[:, 0])
    np.testing.assert_allclose(det.boxes[order], [[200, 20, 230, 40], [585, 10, 610, 50]])
    np.testing.assert_allclose(det.scores, [0.9, 0.9])


def test_plain_predict_does_not_wrap() -> None:
    det = predict(BrightBlobDetector(), [_panorama()])[0]
    np.testing.assert_allclose(det.boxes[np.argsort(det.boxes[:, 0])][[0, -1], 0], [0, 585])
    assert len(det.boxes) == 3  # the seam person is cut in two halves


def test_predict_rejects_a_float_image() -> None:
    with pytest.raises(ValueError, match=r"image 0: expected \(H, W, 3\) uint8"):
        predict(BrightBlobDetector(), [np.zeros((4, 4, 3))])


def test_tiling_from_normalisation_names_a_missing_entry() -> None:
    assert tiling_from_normalisation({"tiling": {"tile_width": 64, "overlap": 8}}).tile_width == 64
    with pytest.raises(KeyError, match="tiling"):
        tiling_from_normalisation({})

"""The Aligned-ReID recipe: batch-hard triplets (global + aligned local) and identity softmax
during training; rank-1 / mAP of held-out identities ranked across frames at validation."""

from __future__ import annotations

import functools
from collections.abc import Callable, Mapping
from typing import Any

import numpy as np
import torch
import torch.nn.functional as F
from lightning.pytorch.loggers import TensorBoardLogger
from torchvision.utils import make_grid

from jrmot_train.modules.base import ExportableModule, plain_config
from models.bundle import ExportArtifact
from models.reid import build_reid
from models.reid.distances import euclidean_distances
from models.reid.losses import ReIDLossWeights, aligned_reid_loss
from models.reid.metrics import RetrievalResult, retrieval_metrics


class ReIDModule(ExportableModule):
    """net: ``models.reid.build_reid`` keyword arguments (``num_classes`` comes from the data);
    loss: ``ReIDLossWeights`` fields; normalisation: the data's input normalisation (recorded in
    the bundle); export_name: the bundle key (``reid``, ``reid_vehicle``); ranking_rows: queries
    shown in the TensorBoard ranking grid (0 = none); trunk_lr_scale: the trunk's learning rate
    relative to the heads' (the paper trains all at one rate: 1.0); freeze_trunk_bn: keep the
    trunk's BatchNorm statistics fixed (fine-tuning pretrained weights with small batches);
    bn_momentum: BatchNorm running-statistics momentum, ``None`` = the cumulative average (short
    runs from scratch: after 40 steps at 0.1 the initial var = 1 still dominates and eval-mode
    features collapse)."""

    def __init__(
        self,
        net: Mapping[str, Any],
        optimizer: Callable[..., torch.optim.Optimizer],
        scheduler: Callable[..., Any] | None = None,
        loss: Mapping[str, Any] | None = None,
        normalisation: Mapping[str, Any] | None = None,
        export_name: str = "reid",
        ranking_rows: int = 4,
        ranking_top: int = 5,
        trunk_lr_scale: float = 1.0,
        freeze_trunk_bn: bool = False,
        bn_momentum: float | None = 0.1,
    ) -> None:
        super().__init__(optimizer=optimizer, scheduler=scheduler)
        self.save_hyperparameters(logger=False)
        self.net_config = dict(plain_config(net))
        self.net = build_reid(**self.net_config)
        self.loss_weights = ReIDLossWeights(**dict(plain_config(loss) or {}))
        self.normalisation = dict(plain_config(normalisation) or {})
        self.export_name = export_name
        self.ranking_rows, self.ranking_top = ranking_rows, ranking_top
        self.trunk_lr_scale, self.freeze_trunk_bn = trunk_lr_scale, freeze_trunk_bn
        for module in self.net.modules():
            if isinstance(module, torch.nn.modules.batchnorm._BatchNorm):
                module.momentum = bn_momentum
        self._val: list[dict[str, torch.Tensor]] = []

    def optimizer_parameters(self) -> Any:
        if self.trunk_lr_scale == 1.0:
            return super().optimizer_parameters()
        # the recipe's optimizer is a Hydra ``_partial_`` (functools.partial): its lr is a keyword
        if not isinstance(self.optimizer_factory, functools.partial):
            raise TypeError("trunk_lr_scale needs a partial optimizer (optimizer._partial_: true)")
        base_lr = self.optimizer_factory.keywords["lr"]
        trunk = [p for p in self.net.trunk.parameters() if p.requires_grad]
        trunk_ids = {id(p) for p in trunk}
        heads = [p for p in self.parameters() if p.requires_grad and id(p) not in trunk_ids]
        return [
            {"params": trunk, "lr": base_lr * self.trunk_lr_scale},
            {"params": heads, "lr": base_lr},
        ]

    def train(self, mode: bool = True) -> ReIDModule:
        super().train(mode)
        if mode:
            self._hold_trunk_bn()
        return self

    def on_train_batch_start(self, batch: Any, batch_idx: int) -> None:
        # Lightning sets module modes itself (not through train()): hold the trunk BN every batch.
        self._hold_trunk_bn()

    def _hold_trunk_bn(self) -> None:
        if self.freeze_trunk_bn:
            # Fine-tuning with small batches of small crops: keep the pretrained BN statistics.
            for module in self.net.trunk.modules():
                if isinstance(module, torch.nn.modules.batchnorm._BatchNorm):
                    module.eval()

    def forward(self, images: torch.Tensor) -> torch.Tensor:
        return self.net.embed(images)

    def training_step(self, batch: dict[str, torch.Tensor], batch_idx: int) -> torch.Tensor:
        terms = aligned_reid_loss(self.net(batch["image"]), batch["label"], self.loss_weights)
        size = len(batch["label"])
        for name, value in terms.items():
            self.log(f"train/{name}", value, prog_bar=name == "loss", batch_size=size)
        return terms["loss"]

    def validation_step(self, batch: dict[str, torch.Tensor], batch_idx: int) -> None:
        self._val.append(
            {
                "features": self.net.embed(batch["image"]).float().cpu(),
                "label": batch["label"].cpu(),
                "group": batch["group"].cpu(),
                # Small thumbnails only, for the ranking grid.
                "thumb": F.interpolate(batch["image"], scale_factor=0.5).cpu()
                if self.ranking_rows
                else torch.empty(0),
            }
        )

    def on_validation_epoch_start(self) -> None:
        self._val = []

    def on_validation_epoch_end(self) -> None:
        if not self._val:
            return
        features = torch.cat([v["features"] for v in self._val])
        labels = torch.cat([v["label"] for v in self._val]).numpy()
        groups = torch.cat([v["group"] for v in self._val]).numpy()
        result = evaluate_retrieval(features, labels, groups)
        metrics = {"val/rank1": result.rank1, "val/mAP": result.mAP}
        for name, value in metrics.items():
            self.log(name, value, prog_bar=True, sync_dist=True)
        self.log("val/num_queries", float(result.num_queries), sync_dist=True)
        if not self.trainer.sanity_checking:
            self.record_export_metrics(metrics)
            if self.ranking_rows:
                self._log_ranking_grid(torch.cat([v["thumb"] for v in self._val]), labels, result)
        self._val = []

    def _log_ranking_grid(
        self, thumbs: torch.Tensor, labels: np.ndarray, result: RetrievalResult
    ) -> None:
        loggers = [lg for lg in self.loggers if isinstance(lg, TensorBoardLogger)]
        if not loggers or result.num_queries == 0:
            return
        grid = ranking_grid(
            thumbs,
            labels,
            result.ranking,
            self.ranking_rows,
            self.ranking_top,
            self.normalisation.get("mean"),
            self.normalisation.get("std"),
        )
        for logger in loggers:
            logger.experiment.add_image("val/rankings", grid, self.global_step)

    def export_artifact(self) -> ExportArtifact:
        # The identity classifier only serves training: the deployed model has none.
        config = {**self.net_config, "num_classes": 0, "weights": None}
        state = {k: v for k, v in self.net.state_dict().items() if not k.startswith("classifier.")}
        return ExportArtifact(
            name=self.export_name,
            kind="reid",
            config=config,
            state_dict=state,
            normalisation=self.normalisation,
            metrics=self.export_metrics,
        )


def evaluate_retrieval(
    features: torch.Tensor, labels: np.ndarray, groups: np.ndarray
) -> RetrievalResult:
    """Every crop queries all others; crops of its own group (frame window) are excluded."""
    distances = euclidean_distances(features, features).numpy()
    excluded = groups[:, None] == groups[None, :]
    np.fill_diagonal(excluded, True)
    return retrieval_metrics(distances, labels, labels, excluded)


def ranking_grid(
    thumbs: torch.Tensor,
    labels: np.ndarray,
    ranking: np.ndarray,
    rows: int,
    top: int,
    mean: Any = None,
    std: Any = None,
) -> torch.Tensor:
    """(3, H, W) image: each row a query then its ``top`` nearest crops, framed green when the
    same identity, red otherwise (queries without a true match in the gallery are skipped)."""
    images = thumbs.clone()
    if mean is not None and std is not None:
        images = images * torch.tensor(std).view(1, 3, 1, 1) + torch.tensor(mean).view(1, 3, 1, 1)
    images = images.clamp(0, 1)
    has_match = np.array([(labels == labels[q]).sum() > 1 for q in range(len(labels))])
    queries = np.flatnonzero(has_match)[:rows]
    tiles = []
    for q in queries:
        tiles.append(_framed(images[q], (1.0, 1.0, 1.0)))
        for g in ranking[q, :top]:
            colour = (0.0, 0.8, 0.0) if labels[g] == labels[q] else (0.9, 0.0, 0.0)
            tiles.append(_framed(images[g], colour))
    return make_grid(torch.stack(tiles), nrow=top + 1, padding=2)


def _framed(
    image: torch.Tensor, colour: tuple[float, float, float], width: int = 2
) -> torch.Tensor:
    out = image.clone()
    c = torch.tensor(colour).view(3, 1, 1)
    out[:, :width], out[:, -width:] = c, c
    out[:, :, :width], out[:, :, -width:] = c, c
    return out

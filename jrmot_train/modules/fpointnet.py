"""The F-PointNet recipe: F-PointNet v1's multi-task loss on frustums of labelled 2D boxes;
validation reports the 3D IoU distribution, AP at 3D / bird's-eye IoU 0.3 and 0.5, and the
segmentation accuracy. Exports the model (boxes + the 3D shape feature) into the bundle."""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any

import numpy as np
import torch
from lightning.pytorch.loggers import TensorBoardLogger

from jrmot_train.modules.base import ExportableModule, plain_config
from models.bundle import ExportArtifact
from models.fpointnet import FPointNetLossWeights, FPointNetTargets, build_fpointnet, fpointnet_loss
from models.fpointnet.metrics import box_metrics, paired_iou

# metric name in the logs -> key of BoxMetrics.as_dict()
VAL_METRICS = {
    "val/ap3d_30": "ap_3d@0.3",
    "val/ap3d_50": "ap_3d@0.5",
    "val/apbev_30": "ap_bev@0.3",
    "val/apbev_50": "ap_bev@0.5",
    "val/mean_iou3d": "mean_iou3d",
    "val/mean_iou_bev": "mean_iou_bev",
    "val/seg_accuracy": "seg_accuracy",
}


class FPointNetModule(ExportableModule):
    """net: ``models.fpointnet.build_fpointnet`` keyword arguments (class names, size clusters and
    channels come from the data); loss: ``FPointNetLossWeights`` fields; num_points: frustum
    points per item (recorded in the bundle with ``normalisation``)."""

    def __init__(
        self,
        net: Mapping[str, Any],
        optimizer: Callable[..., torch.optim.Optimizer],
        scheduler: Callable[..., Any] | None = None,
        loss: Mapping[str, Any] | None = None,
        num_points: int = 1024,
        normalisation: Mapping[str, Any] | None = None,
        export_name: str = "fpointnet",
    ) -> None:
        super().__init__(optimizer=optimizer, scheduler=scheduler)
        self.save_hyperparameters(logger=False)
        self.net_config = dict(plain_config(net))
        self.net = build_fpointnet(**self.net_config)
        self.loss_weights = FPointNetLossWeights(**dict(plain_config(loss) or {}))
        self.num_points = num_points
        self.normalisation = dict(plain_config(normalisation) or {})
        self.export_name = export_name
        self._val: list[dict[str, np.ndarray]] = []

    def forward(self, points: torch.Tensor, one_hot: torch.Tensor):
        return self.net(points, one_hot)

    def _loss(self, batch: dict[str, torch.Tensor]) -> tuple[dict[str, torch.Tensor], Any]:
        out = self.net(batch["points"], batch["one_hot"])
        target = FPointNetTargets(batch["seg"], batch["box"], batch["size_class"])
        terms = fpointnet_loss(
            out, target, self.net.size_clusters, self.net.num_heading_bins, self.loss_weights
        )
        return terms, out

    def training_step(self, batch: dict[str, torch.Tensor], batch_idx: int) -> torch.Tensor:
        terms, _ = self._loss(batch)
        size = len(batch["points"])
        for name, value in terms.items():
            self.log(f"train/{name}", value, prog_bar=name == "loss", batch_size=size)
        return terms["loss"]

    def on_validation_epoch_start(self) -> None:
        self._val = []

    def validation_step(self, batch: dict[str, torch.Tensor], batch_idx: int) -> None:
        terms, out = self._loss(batch)
        self.log("val/loss", terms["loss"], batch_size=len(batch["points"]))
        boxes, score = self.net.decode(out)
        seg_ok = (out.seg_logits.argmax(dim=2) == batch["seg"]).sum()
        self._val.append(
            {
                "pred": boxes.double().cpu().numpy(),
                "gt": batch["box"].double().cpu().numpy(),
                "score": score.double().cpu().numpy(),
                "seg": np.array([seg_ok.item(), batch["seg"].numel()]),
            }
        )

    def on_validation_epoch_end(self) -> None:
        if not self._val:
            return
        pred = np.concatenate([v["pred"] for v in self._val])
        gt = np.concatenate([v["gt"] for v in self._val])
        seg = np.sum([v["seg"] for v in self._val], axis=0)
        score = np.concatenate([v["score"] for v in self._val])
        values = box_metrics(pred, gt, score, int(seg[0]), int(seg[1])).as_dict()
        metrics = {name: float(values[key]) for name, key in VAL_METRICS.items()}
        for name, value in metrics.items():
            self.log(name, value, prog_bar=name == "val/ap3d_50")
        if not self.trainer.sanity_checking:
            self.record_export_metrics(metrics)
            self._log_iou_histogram(pred, gt)
        self._val = []

    def _log_iou_histogram(self, pred: np.ndarray, gt: np.ndarray) -> None:
        loggers = [lg for lg in self.loggers if isinstance(lg, TensorBoardLogger)]
        if not loggers:
            return
        _, iou3 = paired_iou(pred, gt)
        for logger in loggers:
            logger.experiment.add_histogram("val/iou3d", iou3, self.global_step)

    def export_artifact(self) -> ExportArtifact:
        return ExportArtifact(
            name=self.export_name,
            kind="fpointnet",
            config={**self.net_config, "weights": None},
            state_dict=self.net.state_dict(),
            normalisation={**self.normalisation, "num_points": self.num_points},
            class_names=tuple(self.net.class_names),
            metrics=self.export_metrics,
        )

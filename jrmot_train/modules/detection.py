"""The person-detector recipe: train on wrap-around panorama tiles, validate COCO AP / AP50 on whole
panoramas detected the way the tracker will (tiles merged by seam-aware NMS)."""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Mapping
from typing import Any

import numpy as np
import torch
from lightning.pytorch.loggers import TensorBoardLogger

from datamodules.detection import PanoramaFrame
from jrmot_train.modules.base import ExportableModule, plain_config
from models.bundle import ExportArtifact
from models.detection import TilingConfig, build_detector, predict_panorama
from models.detection.draw import draw_detections
from models.detection.metrics import ImageEval, average_precision

# options naming pretrained files: the bundle carries the weights, so they are dropped on export
_PRETRAINED_KEYS = ("weights", "weights_backbone")


def export_config(net_config: Mapping[str, Any]) -> dict:
    """The builder config that rebuilds the trained network with no files at hand."""
    config = {k: v for k, v in net_config.items() if k not in _PRETRAINED_KEYS}
    if config.get("family", "yolo") == "yolo" and config.get("cfg"):
        with open(config.pop("cfg")) as fh:  # the network travels as text in the manifest
            config["cfg_text"] = fh.read()
    return config


def evaluate_panoramas(
    net: torch.nn.Module, frames: list[PanoramaFrame], tiling: TilingConfig
) -> dict[str, float]:
    """COCO AP / AP50 / AP75 of ``net`` over whole panoramas, detected as the tracker will."""
    evals = []
    for frame in frames:
        det = predict_panorama(net, frame.image, tiling)
        evals.append(ImageEval(det.boxes, det.scores, frame.boxes, frame.ignore))
    width = frames[0].image.shape[1] if frames else None
    return average_precision(evals, pano_width=width)


class DetectorModule(ExportableModule):
    """net: ``models.detection.build_detector`` keyword arguments; tiling: ``TilingConfig`` fields
    (validation and export: how the tracker must run the detector on a panorama);
    freeze_layers: YOLO only, the first n Darknet layers stay fixed (batch norm included) - a
    cheaper fine-tune of a pretrained backbone on CPU; image_frames: validation panoramas drawn
    into TensorBoard; export_name: the bundle key."""

    def __init__(
        self,
        net: Mapping[str, Any],
        optimizer: Callable[..., torch.optim.Optimizer],
        scheduler: Callable[..., Any] | None = None,
        scheduler_interval: str = "epoch",
        tiling: Mapping[str, Any] | None = None,
        freeze_layers: int = 0,
        image_frames: int = 2,
        image_min_score: float = 0.3,
        export_name: str = "detector",
    ) -> None:
        super().__init__(
            optimizer=optimizer, scheduler=scheduler, scheduler_interval=scheduler_interval
        )
        self.save_hyperparameters(logger=False)
        self.net_config = dict(plain_config(net))
        self.net = build_detector(**dict(self.net_config))
        self.tiling = TilingConfig(**dict(plain_config(tiling) or {}))
        self.freeze_layers = freeze_layers
        self.image_frames = image_frames
        self.image_min_score = image_min_score
        self.export_name = export_name
        self._frozen: list[torch.nn.Module] = []
        if freeze_layers:
            layers = getattr(getattr(self.net, "net", None), "layers", None)
            if layers is None:
                raise ValueError("freeze_layers applies to the YOLO family only")
            self._frozen = list(layers[:freeze_layers])
            for layer in self._frozen:
                layer.requires_grad_(False)
        self._val: list[ImageEval] = []
        self._images: list[np.ndarray] = []
        self._pano_width: int | None = None

    def on_train_epoch_start(self) -> None:
        datamodule = getattr(self.trainer, "datamodule", None)
        train_set = getattr(datamodule, "train_set", None)
        if train_set is not None and hasattr(train_set, "set_epoch"):
            train_set.set_epoch(self.current_epoch)  # a new random tile offset per epoch

    def on_train_batch_start(self, batch: Any, batch_idx: int) -> None:
        for layer in self._frozen:
            layer.eval()  # frozen batch norms keep their pretrained statistics

    def training_step(self, batch: tuple[list, list], batch_idx: int) -> torch.Tensor:
        images, targets = batch
        losses = self.net(images, targets)
        loss = sum(losses.values())
        size = len(images)
        for name, value in losses.items():
            self.log(f"train/{name}", value, batch_size=size)
        self.log("train/loss", loss, prog_bar=True, batch_size=size)
        return loss

    def on_validation_epoch_start(self) -> None:
        self._val, self._images = [], []

    def validation_step(self, batch: list[PanoramaFrame], batch_idx: int) -> None:
        for frame in batch:
            det = predict_panorama(self.net, frame.image, self.tiling)
            self._val.append(ImageEval(det.boxes, det.scores, frame.boxes, frame.ignore))
            self._pano_width = frame.image.shape[1]
            if len(self._images) < self.image_frames:
                self._images.append(
                    draw_detections(
                        frame.image, frame.boxes, det.boxes, det.scores, self.image_min_score
                    )
                )

    def on_validation_epoch_end(self) -> None:
        if not self._val:
            return
        result = average_precision(self._val, pano_width=self._pano_width)
        metrics = {"val/AP": result["AP"], "val/AP50": result["AP50"]}
        metrics = {k: (0.0 if np.isnan(v) else v) for k, v in metrics.items()}
        for name, value in metrics.items():
            self.log(name, value, prog_bar=True, sync_dist=True)
        self.log("val/AP75", 0.0 if np.isnan(result["AP75"]) else result["AP75"], sync_dist=True)
        self.log("val/num_gt", result["num_gt"], sync_dist=True)
        if not self.trainer.sanity_checking:
            self.record_export_metrics(metrics)
            self._log_images()
        self._val, self._images = [], []

    def _log_images(self) -> None:
        for logger in self.loggers:
            if isinstance(logger, TensorBoardLogger):
                for i, image in enumerate(self._images):
                    logger.experiment.add_image(
                        f"val/detections_{i}", image, self.global_step, dataformats="HWC"
                    )

    def export_artifact(self) -> ExportArtifact:
        return ExportArtifact(
            name=self.export_name,
            kind="detector",
            config=export_config(self.net_config),
            state_dict=self.net.state_dict(),
            normalisation={
                "input": "RGB float in [0, 1], (3, H, W); the detector resizes itself",
                "pixel_range": 255,
                "tiling": dataclasses.asdict(self.tiling),
                "person_label": int(self.net.person_label),
            },
            class_names=("person",),
            metrics=self.export_metrics,
        )

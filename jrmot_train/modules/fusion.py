"""The fusion recipe: JRMOT's 3-layer MLP on cached [f2D, f3D] features, trained with FaceNet's
semi-hard triplet loss on P identities x K detections batches. Validation ranks same-identity
detections across frames (rank-1 / mAP) with the fused embedding and with each input alone, and
fits the tracker's appearance cost for each of the three (``models.fusion.calibration``)."""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any

import torch
import torch.nn.functional as F

from jrmot_train.modules.base import ExportableModule, plain_config
from models.bundle import ExportArtifact
from models.fusion import build_fusion, cross_frame_retrieval
from models.fusion.calibration import llr_metrics
from models.losses import SemiHardTripletLoss


class FusionModule(ExportableModule):
    """net: ``models.fusion.build_fusion`` keyword arguments (input sizes come from the data);
    loss: ``margin`` (FaceNet 0.2) and ``squared`` (FaceNet: squared Euclidean distances)."""

    def __init__(
        self,
        net: Mapping[str, Any],
        optimizer: Callable[..., torch.optim.Optimizer],
        scheduler: Callable[..., Any] | None = None,
        loss: Mapping[str, Any] | None = None,
        export_name: str = "fusion",
    ) -> None:
        super().__init__(optimizer=optimizer, scheduler=scheduler)
        self.save_hyperparameters(logger=False)
        self.net_config = dict(plain_config(net))
        self.net = build_fusion(**self.net_config)
        loss_cfg = dict(plain_config(loss) or {})
        self.triplet = SemiHardTripletLoss(
            margin=float(loss_cfg.get("margin", 0.2)), squared=bool(loss_cfg.get("squared", True))
        )
        self.export_name = export_name
        self._val: list[dict[str, torch.Tensor]] = []

    def forward(self, f2d: torch.Tensor, f3d: torch.Tensor) -> torch.Tensor:
        return self.net(f2d, f3d)

    def training_step(self, batch: dict[str, torch.Tensor], batch_idx: int) -> torch.Tensor:
        emb = self.net(batch["f2d"], batch["f3d"])
        loss, mined = self.triplet(emb, batch["label"])
        size = len(batch["label"])
        self.log("train/loss", loss, prog_bar=True, batch_size=size)
        self.log("train/semihard_triplets", float(mined), batch_size=size)
        return loss

    def on_validation_epoch_start(self) -> None:
        self._val = []

    def validation_step(self, batch: dict[str, torch.Tensor], batch_idx: int) -> None:
        emb = self.net(batch["f2d"], batch["f3d"])
        self._val.append({k: v.cpu() for k, v in batch.items()} | {"emb": emb.cpu()})

    def on_validation_epoch_end(self) -> None:
        if not self._val:
            return
        cat = {k: torch.cat([v[k] for v in self._val]) for k in self._val[0]}
        ids, frames, seqs = (cat[k].numpy() for k in ("label", "frame", "sequence"))
        features = {
            "": cat["emb"],
            "_2d": F.normalize(cat["f2d"], dim=1),
            "_3d": F.normalize(cat["f3d"], dim=1),
        }
        metrics = {}
        for suffix, feats in features.items():
            unit = feats.double().numpy()
            r = cross_frame_retrieval(unit, ids, frames, seqs)
            metrics[f"val/rank1{suffix}"] = r.rank1
            metrics[f"val/mAP{suffix}"] = r.mAP
            # the tracker's appearance cost for this feature, shipped in the bundle's manifest
            metrics |= llr_metrics(unit, ids, frames, seqs, suffix)
        for name, value in metrics.items():
            self.log(name, value, prog_bar=name == "val/mAP")
        if not self.trainer.sanity_checking:
            self.record_export_metrics(metrics)
        self._val = []

    def export_artifact(self) -> ExportArtifact:
        return ExportArtifact(
            name=self.export_name,
            kind="fusion",
            config={**self.net_config, "weights": None},
            state_dict=self.net.state_dict(),
            normalisation={"inputs": ["reid global feature", "fpointnet feature"]},
            metrics=self.export_metrics,
        )

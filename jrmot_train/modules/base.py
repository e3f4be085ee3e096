"""What every recipe's LightningModule shares: optimizer/scheduler partials from the config, the
class path stored in checkpoints (so ``jrmot-export`` needs only the ``.ckpt``), validation
metrics carried in the checkpoint, and the ``export_artifact`` contract."""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any

import lightning as L
import torch
from omegaconf import DictConfig, ListConfig, OmegaConf

from models.bundle import ExportArtifact

CLASS_KEY = "jrmot_module_class"
METRICS_KEY = "jrmot_metrics"


def plain_config(value: Any) -> Any:
    """A Hydra/OmegaConf node as plain dicts and lists (interpolations resolved), so that it can
    be saved as hyperparameters and written into a bundle manifest; other values unchanged."""
    if isinstance(value, DictConfig | ListConfig):
        return OmegaConf.to_container(value, resolve=True)
    return value


class ExportableModule(L.LightningModule):
    """optimizer: ``torch.optim`` partial taking the parameters (``_partial_: true`` in YAML);
    scheduler: optional partial taking the optimizer; scheduler_interval: ``epoch`` or ``step``;
    monitor: the metric a ``ReduceLROnPlateau`` scheduler watches."""

    def __init__(
        self,
        optimizer: Callable[..., torch.optim.Optimizer],
        scheduler: Callable[..., Any] | None = None,
        scheduler_interval: str = "epoch",
        monitor: str | None = None,
    ) -> None:
        super().__init__()
        self.optimizer_factory = optimizer
        self.scheduler_factory = scheduler
        self.scheduler_interval = scheduler_interval
        self.scheduler_monitor = monitor
        self.export_metrics: dict[str, float] = {}

    def optimizer_parameters(self) -> Any:
        """What the optimizer gets: trainable parameters, or param groups (override for per-part
        learning rates)."""
        return [p for p in self.parameters() if p.requires_grad]

    def configure_optimizers(self) -> Any:
        optimizer = self.optimizer_factory(params=self.optimizer_parameters())
        if self.scheduler_factory is None:
            return optimizer
        scheduler = {
            "scheduler": self.scheduler_factory(optimizer=optimizer),
            "interval": self.scheduler_interval,
        }
        if self.scheduler_monitor:
            scheduler["monitor"] = self.scheduler_monitor
        return {"optimizer": optimizer, "lr_scheduler": scheduler}

    def record_export_metrics(self, metrics: Mapping[str, float]) -> None:
        """Metrics that travel with the checkpoint into the exported bundle's manifest."""
        self.export_metrics = {k: float(v) for k, v in metrics.items()}

    def on_save_checkpoint(self, checkpoint: dict[str, Any]) -> None:
        checkpoint[CLASS_KEY] = f"{type(self).__module__}:{type(self).__qualname__}"
        checkpoint[METRICS_KEY] = dict(self.export_metrics)

    def on_load_checkpoint(self, checkpoint: dict[str, Any]) -> None:
        self.export_metrics = dict(checkpoint.get(METRICS_KEY, {}))

    def export_artifact(self) -> ExportArtifact | list[ExportArtifact]:
        """The deployable model(s): a pure nn.Module's builder config and state dict."""
        raise NotImplementedError(f"{type(self).__name__} does not implement export_artifact")

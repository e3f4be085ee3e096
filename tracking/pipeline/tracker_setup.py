"""Build the JPDA tracker for a panorama camera from a preset plus dotted overrides."""

from __future__ import annotations

from typing import TYPE_CHECKING

from tracking.geometry.projection import CylindricalCamera

if TYPE_CHECKING:
    from tracking.config import TrackerConfig
    from tracking.tracker import Tracker


def jrdb_tracker(cfg: TrackerConfig, camera: CylindricalCamera | None) -> Tracker:
    """The tracker every JRDB path builds: the 2D update through the cylindrical panorama model
    (none without a ``camera``), and 3D scores mapped through ``cfg.scores`` on input (if the
    config has a table; ``Tracker(calibrate_scores=True)``)."""
    from tracking.box_models import CylindricalBoxModel
    from tracking.tracker import Tracker

    model = CylindricalBoxModel(camera) if camera is not None else None
    return Tracker(cfg, model, calibrate_scores=True)


def make_tracker(camera: CylindricalCamera, preset: str = "jrdb", overrides: dict | None = None):
    """``jrdb_tracker`` of a preset (name or YAML path) with dotted ``overrides``."""
    from tracking.config import load_preset

    cfg = load_preset(preset)
    if overrides:
        cfg = cfg.override(overrides)
    return jrdb_tracker(cfg, camera)

"""Build the JPDA tracker for a panorama camera from a preset plus dotted overrides."""

from __future__ import annotations

from tracking.geometry.projection import CylindricalCamera


def make_tracker(camera: CylindricalCamera, preset: str = "jrdb", overrides: dict | None = None):
    """``tracking.tracker.Tracker`` with the 2D update through the cylindrical panorama model;
    3D scores are mapped through the preset's ``scores`` calibration on input (if it has one)."""
    from tracking.box_models import CylindricalBoxModel
    from tracking.config import load_preset
    from tracking.tracker import Tracker

    cfg = load_preset(preset)
    if overrides:
        cfg = cfg.override(overrides)
    return Tracker(cfg, CylindricalBoxModel(camera), calibrate_scores=True)

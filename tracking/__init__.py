"""Inference-time tracker and the geometry every layer shares (numpy/scipy only).

Nothing in this package imports Lightning or Hydra; torch is used only to run exported models.
"""

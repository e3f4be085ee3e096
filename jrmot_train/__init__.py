"""Entry points and LightningModules: train, evaluate, export, track, and the end-to-end demo."""

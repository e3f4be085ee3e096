"""LightningModules: each wraps a pure ``nn.Module`` from ``models/`` and can export it."""

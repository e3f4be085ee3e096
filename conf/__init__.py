"""The Hydra configs of jrmot_train, shipped inside the installed package.

This folder is the source of truth in the repository and an importable package once installed
(the wheel carries every ``*.yaml`` under it), so the entry points find their configs as
``pkg://conf`` from any working directory, in a checkout and installed alike.
"""

from __future__ import annotations

from pathlib import Path

# the folder of train.yaml / eval.yaml / export.yaml and the config groups
CONF_DIR = Path(__file__).resolve().parent
# what the Hydra entry points pass as ``hydra.main(config_path=...)``
HYDRA_CONFIG_PATH = "pkg://conf"

"""The re-id recipe on a tiny generated JRDB-format sample set: crops from the generator's labels,
``fast_dev_run`` of ``experiment=sample_reid`` through the real configs."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import torch

from jrmot_train.train import train
from tests.test_framework_helpers import compose_config

# Small panorama (752 px wide, 96 px high): people are 20-60 px tall, so keep low boxes.
SMALL = [
    "data.source.min_height=12",
    "data.input_hw=[64,32]",
    "data.p=4",
    "data.k=2",
    "print_config=false",
]


@pytest.fixture(scope="module")
def tiny_sample_set(tmp_path_factory) -> Path:
    from datamodules.sample import generate
    from datamodules.sample.config import SampleSetConfig

    root = tmp_path_factory.mktemp("reid_sample") / "sample_jrdb"
    generate.generate_sample_set(
        root, SampleSetConfig(sequences=3, frames=6, width=752, seed=3, walkers=(6, 8))
    )
    return root


def test_sample_crops_follow_the_labels(tiny_sample_set):
    from datamodules.reid import JRDBCropSource
    from tracking.io.jrdb import JRDBDataset
    from tracking.io.jrdb.splits import read_splits

    train, val = JRDBCropSource(str(tiny_sample_set), min_height=12).load((64, 32))
    splits = read_splits(tiny_sample_set)
    assert {i.split("/")[0] for i in train.identities} <= set(splits["train"])
    assert {i.split("/")[0] for i in val.identities} <= set(splits["val"])
    # every kept crop is one label box of at least 12 px in its sequence
    expected = 0
    for name in splits["train"]:
        for boxes in JRDBDataset(tiny_sample_set).sequence(name).labels_2d().values():
            keep = [str(i).startswith("pedestrian") for i in boxes.label_id]
            expected += int(
                np.sum((boxes.boxes[:, 3] - boxes.boxes[:, 1] >= 12) & np.array(keep, bool))
            )
    assert len(train) == expected > 0


def test_sample_reid_fast_dev_run(tiny_sample_set, tmp_path):
    torch.set_num_threads(1)
    overrides = [
        "experiment=sample_reid",
        "debug=fast_dev_run",
        f"data.source.root={tiny_sample_set}",
        *SMALL,
    ]
    metrics, objects = train(compose_config(tmp_path, overrides))
    assert objects["trainer"].global_step == 1
    assert np.isfinite(float(metrics["train/loss"])) and 0.0 <= float(metrics["val/mAP"]) <= 1.0
    assert objects["model"].net.classifier.out_features == objects["datamodule"].num_classes

"""ReIDModule's fine-tuning options and its export artifact."""

from __future__ import annotations

import functools

import torch
from hydra.utils import instantiate

from jrmot_train.modules.reid import ReIDModule
from jrmot_train.utils import build_data_and_model
from tests.test_framework_helpers import compose_config

NET = {"num_classes": 5, "num_stripes": 4, "local_dim": 8}


def _module(**kwargs) -> ReIDModule:
    return ReIDModule(net=NET, optimizer=functools.partial(torch.optim.Adam, lr=1e-3), **kwargs)


def test_trunk_lr_scale_gives_two_param_groups():
    module = _module(trunk_lr_scale=0.1)
    groups = module.configure_optimizers().param_groups
    assert [g["lr"] for g in groups] == [1e-4, 1e-3]
    assert sum(len(g["params"]) for g in groups) == len(list(module.parameters()))
    assert len(_module().configure_optimizers().param_groups) == 1


def test_frozen_trunk_bn_keeps_its_statistics_in_training():
    module = _module(freeze_trunk_bn=True).train()
    before = module.net.trunk[0][1].running_mean.clone()
    module.net(torch.randn(4, 3, 64, 32) * 5 + 3)
    torch.testing.assert_close(module.net.trunk[0][1].running_mean, before)
    assert module.net.local_reduction[1].training  # the heads' BN still learns
    moving = _module().train()
    moving.net(torch.randn(4, 3, 64, 32) * 5 + 3)
    assert not torch.equal(moving.net.trunk[0][1].running_mean, before)


def test_export_artifact_drops_the_classifier():
    artifact = _module(normalisation={"input_hw": [64, 32]}).export_artifact()
    assert artifact.kind == "reid" and artifact.name == "reid"
    assert artifact.config["num_classes"] == 0 and artifact.config["weights"] is None
    assert not [k for k in artifact.state_dict if k.startswith("classifier.")]


def test_bn_momentum_reaches_every_batch_norm():
    module = _module(bn_momentum=None)
    norms = [m for m in module.net.modules() if isinstance(m, torch.nn.BatchNorm2d)]
    assert norms and all(m.momentum is None for m in norms)


def test_frozen_trunk_bn_holds_during_a_lightning_fit(tmp_path):
    overrides = ["experiment=synthetic_reid", "debug=fast_dev_run", "model.freeze_trunk_bn=true"]
    cfg = compose_config(tmp_path, overrides)
    datamodule, model = build_data_and_model(cfg)
    before = model.net.trunk[0][1].running_mean.clone()
    head_before = model.net.local_reduction[1].running_mean.clone()
    instantiate(cfg.trainer, logger=False).fit(model, datamodule=datamodule)
    torch.testing.assert_close(model.net.trunk[0][1].running_mean, before)
    assert not torch.equal(model.net.local_reduction[1].running_mean, head_before)

# Aligned-ReID on a MobileNetV2 trunk (fine-tuned from ImageNet when the cached weights exist:
# model.net.weights=jrmot:mobilenetv2_imagenet after `python scripts/fetch_weights.py`).
_target_: jrmot_train.modules.reid.ReIDModule
net:
  backbone: mobilenet_v2  # resnet18 | resnet34 | resnet50 | mobilenet_v2
  weights: null  # null | path | torchvision:<Enum.NAME> | jrmot:mobilenetv2_imagenet
  num_classes: 0  # set from the data (training identities)
  num_stripes: 8  # horizontal stripes of the aligned local feature
  local_dim: 128
  last_stride: 1
# AdamW, not the paper's Adam + L2: coupled L2 (5e-4) drags every weight with a small gradient
# toward zero at the full Adam step, which cost the ImageNet start 0.1 mAP in 40 sample-set steps.
optimizer:
  _target_: torch.optim.AdamW
  _partial_: true
  lr: 3.0e-4
  weight_decay: 5.0e-4
scheduler: null
loss:
  margin: 0.3
  global_triplet: 1.0
  local_triplet: 1.0
  identity: 1.0
  local_mining: global
normalisation: {}  # set from the data
export_name: reid
# Fine-tuning aids, off as in the paper: trunk learning rate = lr x trunk_lr_scale; BN stats fixed.
trunk_lr_scale: 1.0
freeze_trunk_bn: false
bn_momentum: 0.1  # null: cumulative average (short runs from scratch)
ranking_rows: 4
ranking_top: 5

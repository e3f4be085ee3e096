# @package _global_
# sample_reid fine-tuned from ImageNet (run `python scripts/fetch_weights.py mobilenetv2_imagenet`
# first): python -m jrmot_train.train experiment=sample_reid_finetune
defaults:
  - sample_reid
task_name: sample_reid_finetune
tags: [sample, reid, finetune]
model:
  net:
    weights: jrmot:mobilenetv2_imagenet
  # a pretrained trunk moves slower than the new heads, and keeps its BN statistics
  trunk_lr_scale: 0.1
  freeze_trunk_bn: true
  bn_momentum: 0.1
data:
  batches_per_epoch: 20
trainer:
  max_epochs: 8  # 160 steps of 8 x 4 crops: ~1-2.5 min on 2 CPU cores

# @package _global_
# Aligned-ReID on the generated sample set, CPU-sized: python -m jrmot_train.train experiment=sample_reid
defaults:
  - override /data: sample_reid
  - override /model: reid
task_name: sample_reid
tags: [sample, reid]
seed: 0
optimized_metric: val/mAP
model:
  net:
    weights: null  # jrmot:mobilenetv2_imagenet after scripts/fetch_weights.py (ImageNet start)
    num_stripes: 4  # a 64 x 32 input gives a 4 x 2 feature map at stride 16
  # 40 steps from scratch: BN running statistics as a cumulative average, or the initial var = 1
  # still dominates them at evaluation (momentum 0.1) and every feature collapses to one point
  bn_momentum: null
data:
  batches_per_epoch: 10
trainer:
  max_epochs: 4
  # the P x K sampler shards batches over ranks itself
  use_distributed_sampler: false
callbacks:
  model_checkpoint:
    monitor: val/mAP
    mode: max

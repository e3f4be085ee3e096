# Aligned-ReID as published: ResNet-50 trunk (ImageNet start: torchvision:ResNet50_Weights.IMAGENET1K_V2).
defaults:
  - reid
net:
  backbone: resnet50
scheduler:
  _target_: torch.optim.lr_scheduler.MultiStepLR
  _partial_: true
  milestones: [40, 60]
  gamma: 0.1

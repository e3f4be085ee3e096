# Frustum PointNet v1 (Qi et al., CVPR 2018): 3D box + 3D shape feature from a 2D box's frustum.
_target_: jrmot_train.modules.fpointnet.FPointNetModule
net:
  class_names: [pedestrian]  # set from the data
  size_clusters: null  # set from the data: mean [l, w, h] of each class's training boxes
  in_channels: 4  # set from the data: x, y, z, intensity
  num_heading_bins: 12  # F-PointNet v1
  num_object_points: 512  # masked points fed to the T-Net / box net (F-PointNet v1: 512)
  feature_dim: 256  # the box net's penultimate layer = the 3D shape feature JRMOT fuses
  dropout: 0.5
  width: 1.0  # channel multiplier of every hidden layer (1.0 = F-PointNet v1)
  weights: null  # null | path to a state dict / safetensors file
optimizer:
  _target_: torch.optim.Adam
  _partial_: true
  lr: 1.0e-3  # F-PointNet v1
  weight_decay: 0.0
scheduler:
  _target_: torch.optim.lr_scheduler.StepLR
  _partial_: true
  step_size: 20  # epochs; F-PointNet decays by 0.7 every ~800k samples
  gamma: 0.7
loss:  # F-PointNet v1's weights
  box: 1.0
  residual: 20.0
  corner: 10.0
num_points: 1024  # set from the data
normalisation: {}  # set from the data (channels, intensity scale, min points)
export_name: fpointnet

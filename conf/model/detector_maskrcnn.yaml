# Mask R-CNN (MobileNetV3-Large FPN) trained with box-filled masks; only its boxes are used.
defaults:
  - detector_frcnn
  - _self_
net:
  arch: maskrcnn
  backbone: mobilenet_v3_large

# Faster R-CNN with a MobileNetV3-Large 320 FPN backbone (torchvision), person vs background.
# Offline it trains from scratch; with the files in torch hub's cache (or internet) use e.g.
# model.net.weights=torchvision:FasterRCNN_MobileNet_V3_Large_320_FPN_Weights.COCO_V1 or
# model.net.weights_backbone=torchvision:MobileNet_V3_Large_Weights.IMAGENET1K_V1.
_target_: jrmot_train.modules.detection.DetectorModule
net:
  family: rcnn
  arch: fasterrcnn  # fasterrcnn | maskrcnn (box-filled masks: the labels have no masks)
  backbone: mobilenet_v3_large_320  # mobilenet_v3_large_320 | mobilenet_v3_large | resnet50 | resnet50_v2
  weights: null
  weights_backbone: null
  num_classes: 2  # background + person
  min_size: 224  # torchvision's own resize: the short side of a 288 x 144 tile -> 224
  max_size: 448
  box_score_thresh: 0.01
  box_detections_per_img: 100
tiling:
  tile_width: 288
  overlap: 96
  edge_margin: 2
  min_visible: 0.6
  nms_iou: 0.5
freeze_layers: 0
optimizer:
  _target_: torch.optim.SGD
  _partial_: true
  lr: 0.02
  momentum: 0.9
  weight_decay: 1.0e-4
scheduler: null
image_frames: 2
image_min_score: 0.3
export_name: detector

# YOLOv3-tiny person detector, fine-tuned from COCO: a new 1-class head on the COCO backbone/neck.
# The COCO weights come from `python scripts/fetch_weights.py` (jrmot:yolov3_tiny_coco);
# model.net.weights=null trains from scratch (offline tests).
_target_: jrmot_train.modules.detection.DetectorModule
net:
  family: yolo
  arch: yolov3-tiny  # generated cfg with the original layer order; or cfg: path/to/your.cfg
  weights: jrmot:yolov3_tiny_coco  # null | jrmot:yolov3_tiny_coco | a Darknet .weights | a state dict
  num_classes: 1  # person only: the COCO 80-class head is replaced
  input_size: [160, 320]  # (h, w) letterbox size, multiples of 32; matches a 288 x 144 tile
  score_thresh: 0.01  # low: AP needs the whole score range
  nms_iou: 0.45
  max_detections: 100
  bn_momentum: 0.03  # Darknet uses 0.01; a short CPU fine-tune needs the statistics to follow faster
tiling:
  tile_width: 288  # panorama pixels per tile (the sample set is 1128 x 144)
  overlap: 96  # wider than the widest person on the sample set
  edge_margin: 2
  min_visible: 0.6
  nms_iou: 0.5
freeze_layers: 0  # e.g. 13: only the neck and heads train (faster on CPU)
optimizer:
  _target_: torch.optim.Adam
  _partial_: true
  lr: 1.0e-3
  weight_decay: 5.0e-4
scheduler: null
image_frames: 2
image_min_score: 0.3
export_name: detector

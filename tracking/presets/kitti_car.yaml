# KITTI Car, tuned on the KITTI train split (scripts/tune_kitti.py) from the paper's set (kitti.yaml).
kalman:
  frame_period_s: 0.1
association:
  gate_probability: 0.95
  p_assn: 0.65
  # RRC car boxes at the image border still fit the visible part well enough to help (ablation:
  # HOTA 77.03 with, 76.72 without); for pedestrians skipping them is better
  skip_2d_update_if_truncated: false
lifecycle:
  n_init: 2
  # paper 2: PointRCNN misses objects for a few frames; deleting after 2 turns each gap into an ID switch
  n_term: 8
  birth_min_score: 1.0  # low-score PointRCNN boxes are mostly false positives
output:
  min_mean_score: 1.0  # AB3DMOT-style score rule on the reported tracks
  box2d: detection  # the RRC box localises better than the projected 3D hull (KITTI 2D metric)

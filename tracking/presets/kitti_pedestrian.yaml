# KITTI Pedestrian, tuned on the KITTI train split (scripts/tune_kitti.py) from the paper's set.
kalman:
  frame_period_s: 0.1
association:
  gate_probability: 0.95
  p_assn: 0.65
lifecycle:
  n_init: 2
  n_term: 8  # paper 2: see kitti_car.yaml
  birth_min_score: 2.0
output:
  min_mean_score: 2.0
  box2d: detection

# KITTI Pedestrian, tuned on the KITTI train split (scripts/tune_kitti.py) from the paper's set.
kalman:
  frame_period_s: 0.1
  # walkers: small initial velocity spread (a 10 m/s spread opens gates of metres around every
  # new track, which then swallow the births of people walking next to it)
  init_std: [0.3, 0.3, 0.3, 0.2, 0.2, 0.2, 0.3, 1.5, 1.5]
  process_std: [0.1, 0.1, 0.05, 0.05, 0.05, 0.05, 0.1, 0.5, 0.5]
  meas_std_3d: [0.15, 0.15, 0.15, 0.1, 0.1, 0.1, 0.3]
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

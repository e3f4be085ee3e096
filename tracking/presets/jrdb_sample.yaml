# JRMOT on the generated JRDB-format sample set (datamodules/sample), tuned on its VAL split with
# scripts/tune_jrdb.py from jrdb.yaml (paper: p_assn 0.6, n_init 3, n_term 5; kept). The demo's
# models are trained for minutes: noisy F-PointNet boxes (~44% of ground truth within IoU 0.3),
# a briefly trained 2D detector and a nearly collapsed fused embedding. Detector score threshold
# used with it: 0.1 (jrmot-track raw --score-threshold 0.1).
kalman:
  frame_period_s: 0.0666667
  init_std: [0.3, 0.3, 0.3, 0.2, 0.2, 0.2, 0.3, 1.5, 1.5]
  process_std: [0.1, 0.1, 0.05, 0.05, 0.05, 0.05, 0.1, 0.5, 0.5]
  meas_std_3d: [0.15, 0.15, 0.15, 0.1, 0.1, 0.1, 0.3]
  # the demo detector's 2D boxes scatter 5 px (u) to 12 px (v) around the ground truth on a
  # 144 px panorama, and an 8 px noise makes the EKF overconfident (gates shrink, tracks split)
  meas_std_2d_px: 16.0
  # detector box / projected 3D-box hull, median on val (TP detections, hull inside the
  # panorama): a person's box is ~0.55 of the hull's width (labels on train: 0.51, 0.92)
  hull_scale_2d: [0.55, 0.75]
association:
  gate_probability: 0.95
  p_assn: 0.6
  # a sharper IoU likelihood: the noisy boxes of neighbours overlap a track at IoU 0.2-0.4
  iou_temperature: 0.1
lifecycle:
  n_init: 3
  n_term: 5
output:
  # report a confirmed track through up to 3 missed frames (0.2 s at 15 fps): the detector
  # misses a person in about half the frames, the Kalman prediction stays on them
  max_misses: 3

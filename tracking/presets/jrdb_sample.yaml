# JRMOT on the generated JRDB-format sample set (datamodules/sample), tuned on its VAL split with
# scripts/tune_jrdb.py from jrdb.yaml (paper: p_assn 0.6, n_init 3, n_term 5; kept). Second
# round (docs/tune_jrdb.md), with the demo run 2026-12-13_07-45-52 bundle: informative fused
# embedding (val rank-1 0.88), detector val AP50 0.64, F-PointNet AP3D@0.3 0.73; the boxes stay
# noisy. Detector score threshold used with it: 0.1 (jrmot-track raw --score-threshold 0.1).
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
  # not the default 0.1: the score-0.1 detections hold as many false boxes as true ones, mostly
  # 0.25-2 m off a real person; a higher clutter term keeps them from taking a track's
  # probability (val: 0.1 / 0.2 / 0.25 / 0.3 -> HOTA 30.9 / 32.2 / 32.6 / 31.6, MOTA 27.9 /
  # 32.9 / 34.3 / 32.7). appearance_temperature stays the default 0.5 (val HOTA at 0.1 / 0.25 /
  # 0.5 / 1.0: 19.6 / 30.8 / 32.6 / 31.7).
  clutter_density: 0.25
  # a sharper IoU likelihood: the noisy boxes of neighbours overlap a track at IoU 0.2-0.4
  iou_temperature: 0.1
lifecycle:
  n_init: 3
  n_term: 5
  # a dropout of more than 1 s (15 frames at 15 fps; the JRDB/rosbag timestamps, else the frame
  # index difference) ends every track: a walker has moved ~1.4 m, a crowd's spacing, and the
  # stretched gates would merge the whole scene; n_term 5 (0.33 s) ends tracks before this
  # in a sequence without dropouts
  max_gap_s: 1.0
output:
  # report a confirmed track through up to 4 missed frames, i.e. until n_term deletes it (0.27 s
  # at 15 fps): the detector misses a person in about half the frames, the Kalman prediction
  # stays on them (val HOTA / MOTA at clutter 0.25: 2 misses 31.0 / 31.4, 3: 32.0 / 33.3, 4: 32.6
  # / 34.3; more equals 4 with n_term 5)
  max_misses: 4

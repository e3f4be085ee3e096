# JRMOT on JRDB, the paper's parameter set: p_assn 0.6, n_init 3, n_term 5; 15 fps.
kalman:
  frame_period_s: 0.0666667
  # the paper gives no noise values; these are the walkers' values tuned on KITTI Pedestrian
  # (kitti_pedestrian.yaml): a wide initial velocity spread opens gates that swallow the births
  # of people walking side by side
  init_std: [0.3, 0.3, 0.3, 0.2, 0.2, 0.2, 0.3, 1.5, 1.5]
  process_std: [0.1, 0.1, 0.05, 0.05, 0.05, 0.05, 0.1, 0.5, 0.5]
  meas_std_3d: [0.15, 0.15, 0.15, 0.1, 0.1, 0.1, 0.3]
association:
  gate_probability: 0.95
  p_assn: 0.6
lifecycle:
  n_init: 3
  n_term: 5
  # a dropout of more than 1 s (15 frames at 15 fps; the JRDB/rosbag timestamps, else the frame
  # index difference) ends every track: a walker has moved ~1.4 m, a crowd's spacing, and the
  # stretched gates would merge the whole scene; n_term 5 (0.33 s) ends tracks before this
  # in a sequence without dropouts
  max_gap_s: 1.0

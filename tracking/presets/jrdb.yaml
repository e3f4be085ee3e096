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

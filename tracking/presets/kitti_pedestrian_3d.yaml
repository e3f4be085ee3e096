# kitti_pedestrian.yaml for AB3DMOT's 3D protocol: its evaluator sweeps a threshold on the track
# scores itself, so every track is reported (no score rule on births or on the output).
kalman:
  frame_period_s: 0.1
  init_std: [0.3, 0.3, 0.3, 0.2, 0.2, 0.2, 0.3, 1.5, 1.5]
  process_std: [0.1, 0.1, 0.05, 0.05, 0.05, 0.05, 0.1, 0.5, 0.5]
  meas_std_3d: [0.15, 0.15, 0.15, 0.1, 0.1, 0.1, 0.3]
association:
  gate_probability: 0.95
  p_assn: 0.65
lifecycle:
  n_init: 2
  n_term: 8
output:
  box2d: detection

# kitti_car.yaml for AB3DMOT's 3D protocol: its evaluator sweeps a threshold on the track scores
# itself, so every track is reported (no score rule on births or on the output).
kalman:
  frame_period_s: 0.1
association:
  gate_probability: 0.95
  p_assn: 0.65
  # unlike kitti_car.yaml the 2D update of truncated hulls stays off: it pulls the 3D box toward
  # a clipped image box (sAMOTA 87.37 with it, 88.22 without)
  skip_2d_update_if_truncated: true
lifecycle:
  n_init: 2
  n_term: 8
output:
  box2d: detection

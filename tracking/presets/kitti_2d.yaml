# The KITTI 2D variant (tracking/tracker2d.py, `jrmot-track kitti --mode 2d`): RRC boxes only,
# pixel state. RRC scores lie in [0, 1], so the PointRCNN score rules of kitti_<class>.yaml do not
# apply; otherwise the paper's set with the longer n_term of the tuned presets. Not tuned.
kalman:
  frame_period_s: 0.1
association:
  gate_probability: 0.95
  p_assn: 0.65
lifecycle:
  n_init: 2
  n_term: 5

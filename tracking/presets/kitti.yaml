# JRMOT on KITTI, the paper's parameter set (Shenoi et al. 2020): p_assn 0.65, n_init 2, n_term 2.
kalman:
  frame_period_s: 0.1
association:
  gate_probability: 0.95
  p_assn: 0.65
lifecycle:
  n_init: 2
  n_term: 2

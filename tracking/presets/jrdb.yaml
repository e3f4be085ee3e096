# JRMOT on JRDB, the paper's parameter set: p_assn 0.6, n_init 3, n_term 5; 15 fps.
kalman:
  frame_period_s: 0.0666667
association:
  gate_probability: 0.95
  p_assn: 0.6
lifecycle:
  n_init: 3
  n_term: 5

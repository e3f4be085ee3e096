# KITTI Pedestrian, tuned on the KITTI train split (scripts/tune_kitti.py) from the paper's set.
kalman:
  frame_period_s: 0.1
  # walkers: small initial velocity spread (a 10 m/s spread opens gates of metres around every
  # new track, which then swallow the births of people walking next to it)
  init_std: [0.3, 0.3, 0.3, 0.2, 0.2, 0.2, 0.3, 1.5, 1.5]
  process_std: [0.1, 0.1, 0.05, 0.05, 0.05, 0.05, 0.1, 0.5, 0.5]
  meas_std_3d: [0.15, 0.15, 0.15, 0.1, 0.1, 0.1, 0.3]
association:
  # a detection inside any track's gate starts no track: 0.95 gates swallow the births of people
  # walking side by side (sequence 0017); 0.8: HOTA 47.97 -> 51.68, MOTA 50.53 -> 54.46
  gate_probability: 0.8
  p_assn: 0.65
lifecycle:
  n_init: 2
  n_term: 8  # paper 2: see kitti_car.yaml
  birth_min_score: 0.78  # calibrated (raw ~2.0)
output:
  # offline, whole tracks (like AB3DMOT's submission filter, tuned on train) instead of the online
  # mean-score rule: HOTA 54.33, MOTA 63.09 (online rule 0.78 kept too: 53.41 / 61.72)
  min_track_score: 0.8
  box2d: detection
# the score rules above are calibrated ranks (tracking/scores.py): the fraction of PointRCNN's
# Pedestrian boxes on the train split a score reaches; fitted with `jrmot-track kitti --fit-scores
# pointrcnn` (raw range [-0.8467, 7.0921]). Another detector: fit its own and pass --scores.
scores:
  detector: pointrcnn
  quantiles: [
    -0.8467, -0.8309, -0.8128, -0.7953, -0.7782, -0.761, -0.7405, -0.7219, -0.7055, -0.6916,
    -0.6751, -0.6588, -0.6425, -0.6229, -0.5999, -0.5795, -0.5551, -0.5384, -0.5177, -0.4948,
    -0.4744, -0.4581, -0.4386, -0.4186, -0.3958, -0.3827, -0.3606, -0.3416, -0.3232, -0.3042,
    -0.2781, -0.2614, -0.2434, -0.2221, -0.1998, -0.1781, -0.1569, -0.1335, -0.1131, -0.0889,
    -0.0631, -0.0337, -0.0065, 0.0163, 0.0381, 0.0642, 0.0915, 0.1139, 0.1411, 0.1719,
    0.204, 0.231, 0.2589, 0.2903, 0.3244, 0.3599, 0.3957, 0.4308, 0.4704, 0.5146,
    0.5528, 0.596, 0.6414, 0.686, 0.7431, 0.7998, 0.8589, 0.933, 0.9939, 1.0599,
    1.1229, 1.2086, 1.2932, 1.3911, 1.478, 1.5647, 1.6644, 1.7592, 1.8788, 2.0016,
    2.1329, 2.2625, 2.3939, 2.5677, 2.7778, 2.9901, 3.18, 3.4024, 3.5701, 3.755,
    3.9244, 4.0905, 4.2536, 4.3704, 4.5475, 4.7363, 4.9276, 5.0951, 5.3009, 5.5767,
    7.0921,
  ]

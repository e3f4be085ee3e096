# kitti_car.yaml for AB3DMOT's 3D protocol: its evaluator sweeps a threshold on the track scores
# itself, so every track is reported (no score rule on births or on the output).
kalman:
  frame_period_s: 0.1
association:
  # a detection inside any track's gate starts no track (see kitti_pedestrian.yaml): sAMOTA
  # 88.89 -> 91.29, MOTA 82.89 -> 85.28 (with track_score final)
  gate_probability: 0.8
  p_assn: 0.65
  # unlike kitti_car.yaml the 2D update of truncated hulls stays off: it pulls the 3D box toward
  # a clipped image box (sAMOTA 87.37 with it, 88.22 without, measured with an older evaluator)
  skip_2d_update_if_truncated: true
lifecycle:
  n_init: 2
  n_term: 8
output:
  box2d: detection
  # offline: every box carries its track's final mean calibrated score, so the evaluator's score
  # sweep keeps or drops whole tracks (fewer fragments at the best threshold)
  track_score: final
# the score rules above are calibrated ranks (tracking/scores.py): the fraction of PointRCNN's
# Car boxes on the train split a score reaches; fitted with `jrmot-track kitti --fit-scores
# pointrcnn` (raw range [-0.8471, 16.334]). Another detector: fit its own and pass --scores.
scores:
  detector: pointrcnn
  quantiles: [
    -0.8471, -0.7869, -0.7328, -0.6737, -0.6152, -0.557, -0.4993, -0.4347, -0.3752, -0.3154,
    -0.2524, -0.1934, -0.1175, -0.046, 0.025, 0.0905, 0.1693, 0.2513, 0.3326, 0.4109,
    0.4869, 0.5781, 0.6647, 0.7535, 0.8447, 0.9478, 1.0466, 1.1453, 1.2578, 1.3618,
    1.4793, 1.6054, 1.7308, 1.8534, 1.9836, 2.1113, 2.241, 2.3925, 2.5579, 2.7204,
    2.8864, 3.052, 3.2263, 3.3987, 3.6008, 3.788, 3.9928, 4.1813, 4.4035, 4.6004,
    4.826, 5.0566, 5.2729, 5.4748, 5.7107, 5.924, 6.1082, 6.292, 6.4785, 6.6829,
    6.8864, 7.0896, 7.3029, 7.495, 7.6812, 7.8648, 8.0556, 8.2494, 8.4342, 8.6315,
    8.8165, 9.0102, 9.1963, 9.3722, 9.5601, 9.7446, 9.9443, 10.1476, 10.3345, 10.5239,
    10.7041, 10.8762, 11.0506, 11.2139, 11.3849, 11.5594, 11.7212, 11.8699, 12.0371, 12.1938,
    12.366, 12.551, 12.7207, 12.9345, 13.1255, 13.3262, 13.5489, 13.7726, 14.0145, 14.4501,
    16.334,
  ]

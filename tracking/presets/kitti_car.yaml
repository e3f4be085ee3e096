# KITTI Car, tuned on the KITTI train split (scripts/tune_kitti.py) from the paper's set (kitti.yaml).
kalman:
  frame_period_s: 0.1
association:
  gate_probability: 0.95
  p_assn: 0.65
  # RRC car boxes at the image border still fit the visible part well enough to help (ablation:
  # HOTA 77.03 with, 76.72 without, before the score calibration); for pedestrians skipping them is
  # better
  skip_2d_update_if_truncated: false
lifecycle:
  n_init: 2
  # paper 2: PointRCNN misses objects for a few frames; deleting after 2 turns each gap into an ID switch
  n_term: 8
  birth_min_score: 0.25  # calibrated (raw ~1.0): the lowest-scored PointRCNN boxes are mostly false positives
output:
  min_mean_score: 0.25  # calibrated: AB3DMOT-style score rule on the reported tracks
  # offline, whole tracks (like AB3DMOT's submission filter, tuned on train): a track whose final
  # mean calibrated score is below 0.4 is dropped (HOTA 77.60 -> 78.64, MOTA 81.56 -> 83.97)
  min_track_score: 0.4
  box2d: detection  # the RRC box localises better than the projected 3D hull (KITTI 2D metric)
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

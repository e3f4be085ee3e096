# JRMOT on the benchmark split of the generated set (datamodules/sample/bench.py: 3760 x 480
# panoramas, two 16-beam scans), for the models the benchmark trains (scripts/bench_pipeline.py).
# jrdb_sample.yaml with three changes, chosen on the benchmark's VAL split only (training seed
# 0's bundle, scripts/tune_jrdb.py on its saved val detections; val HOTA 14.37 -> 20.33):
# - meas_std_2d_px 16 -> 53: jrdb_sample's 16 px were chosen on 144-row panoramas; a pixel
#   noise scales with the image, 16 x 480 / 144 = 53 (val: 16 px 14.55, 32 px 16.16, 64 px
#   17.71, no 2D update 17.30 HOTA at score 0.3)
# - clutter_density 0.25 -> 0.05 (val at 53 px: 0.25 16.56, 0.1 19.09, 0.05 20.33 HOTA)
# - lifecycle.min_det_score 0.3: 3D detections scoring below 0.3 are dropped on input, the
#   same as a detector score threshold of 0.3 (val: 0.1 14.37, 0.3 14.55 HOTA at jrdb_sample's
#   other settings; MOTA 10.45 -> 20.42)
# Two more, chosen on the same VAL split for the bench-budget bundle (training seed 0's bundle of
# the 2026-12-17 bench run, its saved val detections, scripts/tune_jrdb.py at detector score 0.1;
# COMBINED val HOTA 29.01 -> 35.24, MOTA 49.77 -> 49.92):
# - output.yaw_from_motion_speed 0.3: a track moving at 0.3 m/s or more reports its direction of
#   travel as its yaw. The F-PointNet's yaw is close to noise on people (error std 0.85 rad on
#   the test split; a uniform angle's is 0.91), and IoU counts it (val: none 29.01, 0.15 m/s
#   31.47, 0.3 31.42, 0.6 31.23 HOTA)
# - lifecycle.n_term 5 -> 10: the detector finds about 6 of 10 people in a crowd, so a track
#   must outlive runs of misses (val with the yaw rule: 5 31.42, 8 33.96, 10 35.24, 12 34.69,
#   16 35.29, 20 33.84 HOTA; MOTA 49.65, 50.16, 49.92, 48.97, 47.30, 43.57)
# Two more (2026-12-24), for the appearance cost, on the same VAL split with the run4 bundle of
# training seed 0 (tune_jrdb.py on its saved val detections, detector score 0.1):
# - association.cost sum, appearance_temperature 0.1656, appearance_offset 1.229: the fused
#   feature distance enters as a log-likelihood ratio added to the IoU cost instead of replacing
#   it per cluster by entropy. Both numbers are FITTED, not swept (tune_jrdb.py
#   --calibrate-appearance: same-person vs near other-person pairs, AUC 0.950); the fit on
#   training seed 1's val detections is in docs/benchmark.md (val with offset 1.24 and momentum
#   0.9 at T 0.12 / 0.17 / 0.25: 34.58 / 34.60 / 33.19 HOTA: the fit sits at the optimum)
# - association.appearance_momentum 0.9: the track feature is a running mean of its matches
#   (val with offset 1.24, T 0.17: 0 28.89, 0.5 31.96, 0.8 33.68, 0.9 34.60, 0.95 34.12,
#   0.98 32.94 HOTA; momentum alone under the entropy rule: 0 30.57, 0.8 31.70, 0.9 32.01).
#   Together, as in this file: val HOTA 30.57 -> 34.55, MOTA 44.32 -> 47.06, IDSW 272 -> 262
#   (AB3DMOT-style, which uses no appearance: 30.40 / 45.31)
# Two more (2026-12-24, stop 23; tracking/ground.py), on the same two val bundles (their saved
# val detections with the column-top height of each box added: the detection block now measures
# it, tracking.geometry.boxes.box_top_z):
# - ground: z_m -0.95, top_offset_m 0.114, heights 1.34-2.21 m: every 3D detection stands on the
#   ground, and its height is the highest LiDAR point in its column plus the offset. All four
#   numbers are FITTED on the TRAIN split's labels and scans, not swept (tune_jrdb.py
#   --calibrate-boxes: 6,007 boxes; the labels' bottoms have std 0.000 m, the column top misses
#   the head's top by 0.114 m median, robust std 0.071 m; the range is the labels' heights
#   widened by 3 of those std). Why: the F-PointNet height is close to noise (val: error std 0.13
#   m, the labels' own spread 0.14 m; the error persists along a track, lag-30 correlation 0.77,
#   so filtering cannot remove it), and its bottom is off by 0.12 m std. On val, replacing the
#   reported boxes' z and size by the labels' (an upper bound) was worth +3.75 HOTA
# - kalman.process_std of z, l, w, h 0.05 -> 0.01 per frame: a person's size does not change
#   (means of the two bundles with the ground rule: 0.05 44.55 / 59.31, 0.01 45.17 / 59.48,
#   0.003 45.07 / 59.47; without the rule 0.01 is worth +0.16 HOTA only)
# Together: val 42.01 / 57.51 -> 45.17 / 59.48, identity switches 303 -> 293 (AB3DMOT-style
# association, which uses the same boxes: 34.19 / 50.87 -> 37.52 / 52.91). The z and h rows of
# kalman.meas_std_3d stay (0.05 for z: 44.76, 0.3 for z and h: 44.23)
# and one more (stop 23; tracking/centroid.py), on the same dumps with the mean [x, y] of the
# LiDAR points inside each box added (tracking.geometry.boxes.box_centroid_xy):
# - centroid.radial_offset_m 0.091: every 3D detection's ground centre moves to the centroid of
#   its box's points pushed 0.091 m further along the sensor ray (the points lie on the near
#   surface). FITTED on the TRAIN split's labels and scans (tune_jrdb.py --calibrate-boxes: 5,632
#   labels with >= 20 points, robust std 0.025 m). Why: on val the shifted centroid is closer to
#   the label's centre than F-PointNet's own centre (radial error std 0.042 vs 0.059 m, lateral
#   0.038 vs 0.051 m); on val, the labels' x, y in the reported boxes (an upper bound) were
#   worth +5.8 HOTA. Means of the two bundles: 45.17 / 59.48 -> 48.14 / 62.55 (offset 0.07
#   47.05, 0.11 47.95; half F-PointNet's centre, weight 0.85, 47.45)
# - kalman.meas_std_3d x, y 0.15 -> 0.07 m: those centres are better measurements (0.15 48.14 /
#   62.55, 0.12 48.56, 0.1 48.95, 0.07 49.48 / 62.85, 0.05 49.31 / 62.98, 0.04 49.00 / 63.04);
#   the position process noise stays (0.05: 48.95)
# Together with the ground rule: val 42.01 / 57.51 -> 49.48 / 62.85 (without the ground rule
# 45.69 / 61.42); AB3DMOT-style association, which uses the same boxes: 34.19 / 50.87 -> 42.12
# / 59.72
kalman:
  frame_period_s: 0.0666667
  init_std: [0.3, 0.3, 0.3, 0.2, 0.2, 0.2, 0.3, 1.5, 1.5]
  process_std: [0.1, 0.1, 0.01, 0.01, 0.01, 0.01, 0.1, 0.1, 0.1]
  meas_std_3d: [0.07, 0.07, 0.15, 0.1, 0.1, 0.1, 0.3]
  meas_std_2d_px: 53.0
  hull_scale_2d: [0.55, 0.75]
# One more (2026-12-24, later): appearance_calibration bundle. The two numbers above were fitted
# once, on one bundle; a retrained model moves them. The fusion recipe now fits them on its val
# split for each feature (fused, re-id alone, F-PointNet alone; models/fusion/calibration.py)
# and the bundle carries the fit, which replaces the numbers here (kept for
# appearance_calibration=preset). Val HOTA with each bundle's own fit against these numbers:
# run5 seed 0 38.17 vs 38.22, run4 seed 1 38.13 vs 38.11, run4 seed 0 (where these numbers were
# fitted) 34.35 vs 34.55: the same within 0.2, with no number carried by hand
# Two more (2026-12-24, last), on the same VAL split with the run5 bundle of training seed 0 (its
# saved val detections, the LiDAR point count of each F-PointNet box added; tune_jrdb.py --bundle):
# - lifecycle.min_box_points 20: an F-PointNet box holding fewer than 20 LiDAR points overlaps a
#   person's label (3D IoU >= 0.5) 3% of the time on val (>= 40 points: 85%); such a detection
#   is a 2D-only detection (val HOTA 38.17 -> 38.39, MOTA 52.71 -> 54.53, false positives 2006
#   -> 1669; 10 points: 38.07 / 54.00)
# - association.second_round_2d false: given those 2D-only detections, the 2D-only round cost
#   0.29 HOTA and 2.45 MOTA on val (38.10 / 52.08 with it): it keeps tracks alive on 2D evidence
#   alone, false positives 1669 -> 2001, identity switches 245 -> 230. Before this rule every
#   detection had a 3D box and the round had nothing to do
# Three more (2026-12-24, stop 22), on two VAL bundles: run5 training seed 0 and run4 training
# seed 1 (their saved val detections with LiDAR point counts; tune_jrdb.py --bundle). Val HOTA /
# MOTA, mean of the two: 38.41 / 55.10 -> 40.84 / 57.38; AB3DMOT-style association under the same
# settings 34.58 / 52.38 -> 34.19 / 50.87, so the lead grows from +3.83 / +2.72 to +6.65 / +6.51:
# - lifecycle.hit_min_prob 0.5: a frame is a hit when the track's JPDA detection probability
#   1 - beta0 reaches 0.5, not only when its Hungarian match reaches p_assn: in a crowd two
#   close detections split one track's probability and each falls below p_assn, which counted as
#   a miss (mean of the two bundles at n_term 10: none 38.41 / 55.10, 0.4 39.43 / 55.26, 0.5
#   39.24 / 55.47, 0.6 38.60 / 55.25)
# - lifecycle.n_term 10 -> 14: with those hits a track outlives longer detector gaps, and the
#   appearance cost re-finds it (means: 10 39.24 / 55.47, 12 40.02 / 56.03, 14 40.49 / 55.95,
#   16 40.24 / 54.75, 20 41.09 / 53.83, 25 41.23 / 52.89: past 14 MOTA falls)
# - kalman.process_std velocity 0.5 -> 0.1 m/s per frame: FITTED, not swept: the per-frame change
#   of the labelled walkers' velocity on the TRAIN split has std 0.095 / 0.111 m/s (x / y); a
#   0.5 random walk lets a coasting track drift (means: 0.5 40.49 / 55.95, 0.3 41.09 / 56.24, 0.2
#   41.00 / 56.79, 0.1 40.84 / 57.38)
# and one for the 2D-only round, which stays off:
# - association.iou2d_temperature 0.25 -> 0.05, so that the with_2d_only_round variant measures
#   the round at its best: at 0.25 (the KITTI default) the round's 2D IoU cost is flat, and its
#   updates move tracks away from their people (run5 bundle, these settings: mean distance to
#   the nearest label 0.325 -> 0.340 m, 53% of updates worse, mean weight 0.38); the round costs
#   1.31 HOTA / 3.71 MOTA (means). At 0.1 the updates are neutral (0.288 -> 0.288 m) and it costs
#   0.45 / 1.43; at 0.05 it is nearly inert (mean weight 0.07) and costs 0.08 / 0.10. It stays
#   off: its detections are the thin boxes above, and only 44% of their 2D boxes overlap a
#   label's hull at 2D IoU >= 0.5 (81% of the other detections'), while a 2D box fixes azimuth,
#   not range
# And one new rule (2026-12-24, stop 22; tracking/lost_tracks.py), on the same two val bundles:
# - lifecycle.reid_window_s 5: a confirmed track that ends is kept 5 s; a newly confirmed track
#   takes its id when their features' LLR (the bundle's appearance fit) is at least 3 nats
#   (reid_min_llr) and it is within 1 m + 2 m/s x the time since the last match. Means of the
#   two bundles: off 40.84 / 57.38; LLR 2 41.48 / 57.52, 3 42.01 / 57.51, 4 41.44 / 57.45, 6 (no
#   pair passes) 40.84 / 57.38; at LLR 3 a window of 3 s 41.92 / 57.50, 10 s 41.99 / 57.51; LLR
#   2.5 41.95, 3.5 41.97 HOTA. Identity switches 354 -> 303. AB3DMOT-style and no_appearance use
#   no appearance, so the rule is off there
# And one more (stop 24; tracking/coincident.py), on the same two val bundles:
# - lifecycle.merge_within_m 0.2: of confirmed tracks whose ground centres are closer than 0.2 m,
#   all but the lowest id are deleted. JPDA lets two tracks share one person's detections, and
#   both were reported: on val (run5 bundle) 888 of the 2,249 false boxes lay within 0.3 m of a
#   person another reported box matched, and 1,056 pairs of reported boxes were closer than 0.3
#   m (exp/fpwhy.py); the labels' boxes are 0.62 m wide. Means of the two bundles: off 49.48 /
#   62.85, identity switches 294; 0.05 50.17 / 65.30; 0.075 50.26 / 65.63; 0.1 50.56 / 65.95;
#   0.125 50.22 / 65.98; 0.15 50.39 / 66.03; 0.2 50.27 / 66.09, 212; 0.25 50.34 / 65.96; 0.3
#   49.38 / 65.52 (a flat top from 0.075 to 0.25; 0.2 has the best MOTA and fewest switches).
#   Reporting only one of such boxes instead of deleting the others: 49.95 / 65.93, 344 switches.
#   AB3DMOT-style association, which shares the lifecycle: 42.12 / 59.72 -> 43.77 / 62.45
# - output.max_misses 4 -> 8: with the duplicates gone a coasting track's predicted box is more
#   often its person's (means of the two bundles: 4 50.27 / 66.09, 6 50.80 / 67.05, 8 50.94 /
#   67.19, 10 50.89 / 66.94; with it n_term 16 51.18 / 67.09, 18 51.25 / 67.04, 22 51.36 / 66.77:
#   n_term stays 14, MOTA falls past it). AB3DMOT-style association: 43.77 / 62.45 -> 44.58 / 63.98
# And two score rules together (stop 25), on the same two val bundles:
# - lifecycle.min_det_score 0.3 -> 0.1 with lifecycle.birth_min_score 0.5: every detection the
#   detection block passes (its 2D score threshold is 0.1) enters association, but only one scoring
#   0.5 or more starts a track. On val (run5 bundle, this preset; exp/fnwhy4.py), of the 4,560
#   missed labelled boxes 577 had a 3D detection within 0.5 m only below score 0.3, and 127 a 2D box
#   over their hull only below 0.3. Means of the two bundles (min_det / birth): 0.3 / none 50.94 /
#   67.19, identity switches 214; 0.1 / 0.3 53.04 / 68.47; 0.1 / 0.4 53.20 / 69.03; 0.1 / 0.5 53.38
#   / 69.34, 188; 0.1 / 0.6 53.22 / 69.38; 0.1 / 0.7 52.69 / 69.07; 0.15 / 0.5 52.82 / 69.27; 0.2 /
#   0.5 52.55 / 69.18. The rest stays (n_init 2 53.28, 4 52.83; hit_min_prob 0.4 53.31, 0.6 53.01;
#   clutter 0.1 52.33, 0.02 52.48; n_term 18 53.60 / 68.81, MOTA lower). Instead of this, a round
#   for the low-scored boxes after the main one, for unmatched confirmed tracks only: 52.47 / 68.56;
#   the same round accepting a box only at appearance LLR >= 3: 51.91 / 67.81. AB3DMOT-style
#   association, which shares the lifecycle: 44.58 / 63.98 -> 47.32 / 65.91
# Then the same two rules in calibrated ranks (stop 26, tracking/scores.py): the tracker maps each
# 3D detection score to its rank on the `scores:` table at the end of this file (the benchmark
# YOLO of run5 seed 0: its 20,539 val 3D detections, all >= the detection block's 0.1), so
# min_det_score 0.0 and birth_min_score 0.4 are the ranks of raw 0.1 and 0.5 (0.4 admits raw
# scores from 0.492, the 40th knot). Means of the two val bundles: 53.39 / 69.33 (raw rules 53.38
# / 69.34); ranks 0.35 53.21, 0.45 53.26, 0.5 52.86. Another detector: fit its own table
# (jrmot-track npz --fit-scores) and pass it with --scores. Not another seed of this YOLO: run4
# seed 1 with its own table 54.15 / 69.42 on its val split, with this one 54.42 / 69.65
association:
  second_round_2d: false
  iou2d_temperature: 0.05
  appearance_calibration: bundle
  gate_probability: 0.95
  p_assn: 0.6
  clutter_density: 0.05
  iou_temperature: 0.1
  cost: sum
  appearance_temperature: 0.1656
  appearance_offset: 1.229
  appearance_momentum: 0.9
lifecycle:
  n_init: 3
  n_term: 14
  max_gap_s: 1.0
  min_det_score: 0.0
  birth_min_score: 0.4
  min_box_points: 20
  hit_min_prob: 0.5
  reid_window_s: 5.0
  merge_within_m: 0.2
output:
  max_misses: 8
  yaw_from_motion_speed: 0.3
ground:
  z_m: -0.95
  top_offset_m: 0.114
  min_height_m: 1.34
  max_height_m: 2.21
centroid:
  radial_offset_m: 0.091
# raw scores of the benchmark YOLO (run5 seed 0, val split, score >= 0.1) at levels 0, 0.01, .., 1
scores:
  detector: bench_yolo_run5_seed0
  quantiles: [
    0.10000675171613693, 0.10337497293949127, 0.10696814954280853, 0.11027979850769043, 0.1136118620634079, 0.11729247123003006, 0.12126892805099487, 0.12540657818317413, 0.13047786056995392, 0.13513700664043427,
    0.14006105065345764, 0.14465856552124023, 0.14978785812854767, 0.15561632812023163, 0.1611742228269577, 0.16749310493469238, 0.1744341403245926, 0.18266554176807404, 0.18995796144008636, 0.19683317840099335,
    0.20500607788562775, 0.21473275125026703, 0.223041370511055, 0.2325645238161087, 0.24344131350517273, 0.2543192505836487, 0.2654295563697815, 0.27819958329200745, 0.28995946049690247, 0.3021458089351654,
    0.31573235988616943, 0.3316601812839508, 0.34825611114501953, 0.36498406529426575, 0.3822309076786041, 0.3975551128387451, 0.4164818525314331, 0.4357306957244873, 0.45462584495544434, 0.4730551540851593,
    0.4922938644886017, 0.5130404233932495, 0.529822051525116, 0.5503575801849365, 0.5672933459281921, 0.5867170095443726, 0.604308009147644, 0.6224965453147888, 0.6380833387374878, 0.6534016728401184,
    0.6717581152915955, 0.6869440674781799, 0.7036511898040771, 0.7198347449302673, 0.7342753410339355, 0.7470083832740784, 0.7602776288986206, 0.7737594246864319, 0.7878798842430115, 0.7998838424682617,
    0.810823380947113, 0.8233473300933838, 0.8348484635353088, 0.8457664251327515, 0.8547942638397217, 0.8654643893241882, 0.8760791420936584, 0.884697675704956, 0.8933916687965393, 0.9015751481056213,
    0.9092122912406921, 0.9152854681015015, 0.9221510291099548, 0.9272372722625732, 0.9325402975082397, 0.9375541806221008, 0.9425073862075806, 0.9471854567527771, 0.9519491791725159, 0.9559666514396667,
    0.9600511789321899, 0.9634033441543579, 0.967822790145874, 0.9714249968528748, 0.9745966196060181, 0.9775105118751526, 0.9801610112190247, 0.9825951457023621, 0.9850508570671082, 0.987058162689209,
    0.9890000224113464, 0.9904616475105286, 0.9920070171356201, 0.9933242201805115, 0.9946669340133667, 0.9956832528114319, 0.9967864751815796, 0.9977937340736389, 0.9986250996589661, 0.999282717704773,
    0.9999573230743408,
  ]

# Re-id crops from JRDB's stitched-panorama 2D labels (identities per sequence).
defaults:
  - sample_reid
source:
  root: ${paths.jrdb_train}  # docs/jrdb.md
  frame_stride: 3
  max_per_identity: 40
  group_frames: 15  # one second: neighbouring frames are near duplicates
input_hw: [256, 128]
p: 16
k: 4
num_workers: 4

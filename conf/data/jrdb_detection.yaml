# Person boxes on real JRDB stitched panoramas (3760 x 480) of the JRDB train root
# (paths.jrdb_train; set paths.jrdb_root to the download folder, docs/jrdb.md).
defaults:
  - sample_detection
  - _self_
root: ${paths.jrdb_train}
batch_size: 8
frame_stride: 5
max_val_frames: 200
ignore_occlusion: 3
min_height: 20

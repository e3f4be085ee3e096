# Person boxes on real JRDB stitched panoramas (3760 x 480): point data.root at the JRDB train root
# holding splits.json ({"train": [...], "val": [...]}).
defaults:
  - sample_detection
  - _self_
root: ${paths.data_dir}/jrdb
batch_size: 8
frame_stride: 5
max_val_frames: 200
ignore_occlusion: 3
min_height: 20

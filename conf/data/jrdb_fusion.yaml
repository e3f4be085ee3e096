defaults:
  - sample_fusion
root: ${paths.data_dir}/jrdb
frame_stride: 3  # 15 fps: neighbouring frames are near-duplicates
p: 32

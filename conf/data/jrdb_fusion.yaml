defaults:
  - sample_fusion
root: ${paths.jrdb_train}  # docs/jrdb.md
# the feature cache is derived data: under paths.cache_dir, never inside the dataset
cache_dir: ${paths.cache_dir}/fusion/jrdb
frame_stride: 3  # 15 fps: neighbouring frames are near-duplicates
p: 32

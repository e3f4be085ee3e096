# Frustums of JRDB itself (same layout as the sample set): GPU recipe.
defaults:
  - sample_frustum
root: ${paths.data_dir}/jrdb
num_points: 1024  # F-PointNet v1
batch_size: 32
num_workers: 4

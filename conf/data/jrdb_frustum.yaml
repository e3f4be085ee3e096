# Frustums of JRDB itself (same layout as the sample set): GPU recipe.
defaults:
  - sample_frustum
root: ${paths.jrdb_train}  # docs/jrdb.md
num_points: 1024  # F-PointNet v1
batch_size: 32
num_workers: 4

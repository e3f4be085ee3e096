# Frustums of KITTI object frames (velodyne + camera 2, KITTI ground frame).
# train_split / val_split: a text file of frame indices (KITTI's train.txt / val.txt, relative
# to root or absolute) or comma-separated indices.
defaults:
  - sample_frustum
root: ${paths.data_dir}/kitti_object
source: kitti_object
class_names: [Pedestrian]  # KITTI types; add Car, Cyclist for the multi-class model
train_split: train.txt
val_split: val.txt
num_points: 1024
intensity_scale: 1.0  # KITTI reflectance is already in [0, 1]

"""Numpy-only readers and writers of the JRDB layout: PCD point clouds (LZF included),
calibration (panorama and single cameras), 3D / stitched 2D / per-camera 2D labels and their
correspondences, image and point-cloud timestamps (no torch, Lightning or Hydra). See
``docs/data.md``."""

from tracking.io.jrdb.calibration import (
    LIDARS,
    STITCHED_SOURCE_SENSORS,
    JRDBCalibration,
    JRDBCameraIntrinsics,
    read_jrdb_calibration,
    write_jrdb_calibration,
)
from tracking.io.jrdb.dataset import (
    JRDBDataset,
    JRDBError,
    JRDBLabelPairs,
    JRDBSequence,
    read_image_timestamps,
    read_pointcloud_timestamps,
    write_image_timestamps,
    write_pointcloud_timestamps,
)
from tracking.io.jrdb.kitti_like import boxes_to_jrdb_kitti_like, jrdb_kitti_like_to_boxes
from tracking.io.jrdb.labels import (
    OCCLUSION_LEVELS,
    JRDBBoxes2D,
    JRDBBoxes3D,
    correspond_2d_3d,
    read_labels_2d,
    read_labels_3d,
    write_labels_2d,
    write_labels_3d,
)
from tracking.io.jrdb.pcd import PcdCloud, read_pcd, write_pcd

__all__ = [
    "LIDARS",
    "OCCLUSION_LEVELS",
    "STITCHED_SOURCE_SENSORS",
    "JRDBBoxes2D",
    "JRDBBoxes3D",
    "JRDBCalibration",
    "JRDBCameraIntrinsics",
    "JRDBDataset",
    "JRDBError",
    "JRDBLabelPairs",
    "JRDBSequence",
    "PcdCloud",
    "boxes_to_jrdb_kitti_like",
    "correspond_2d_3d",
    "jrdb_kitti_like_to_boxes",
    "read_image_timestamps",
    "read_jrdb_calibration",
    "read_labels_2d",
    "read_labels_3d",
    "read_pcd",
    "read_pointcloud_timestamps",
    "write_image_timestamps",
    "write_jrdb_calibration",
    "write_labels_2d",
    "write_labels_3d",
    "write_pcd",
    "write_pointcloud_timestamps",
]

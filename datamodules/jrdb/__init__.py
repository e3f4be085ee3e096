"""Numpy-only readers and writers of the JRDB layout: PCD point clouds (LZF included),
calibration, 3D/2D stitched labels, timestamps (no torch, Lightning or Hydra). See
``docs/data.md``."""

from datamodules.jrdb.calibration import (
    LIDARS,
    STITCHED_SOURCE_SENSORS,
    JRDBCalibration,
    JRDBCameraIntrinsics,
    read_jrdb_calibration,
    write_jrdb_calibration,
)
from datamodules.jrdb.dataset import (
    JRDBDataset,
    JRDBError,
    JRDBSequence,
    read_image_timestamps,
    write_image_timestamps,
)
from datamodules.jrdb.kitti_like import boxes_to_jrdb_kitti_like, jrdb_kitti_like_to_boxes
from datamodules.jrdb.labels import (
    OCCLUSION_LEVELS,
    JRDBBoxes2D,
    JRDBBoxes3D,
    read_labels_2d,
    read_labels_3d,
    write_labels_2d,
    write_labels_3d,
)
from datamodules.jrdb.pcd import PcdCloud, read_pcd, write_pcd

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
    "JRDBSequence",
    "PcdCloud",
    "boxes_to_jrdb_kitti_like",
    "jrdb_kitti_like_to_boxes",
    "read_image_timestamps",
    "read_jrdb_calibration",
    "read_labels_2d",
    "read_labels_3d",
    "read_pcd",
    "write_image_timestamps",
    "write_jrdb_calibration",
    "write_labels_2d",
    "write_labels_3d",
    "write_pcd",
]

"""Numpy-only readers and writers of the JRDB layout: PCD point clouds (LZF included),
calibration, 3D/2D stitched labels (no torch, Lightning or Hydra). See ``docs/data.md``."""

from datamodules.jrdb.calibration import (
    LIDARS,
    STITCHED_SOURCE_SENSORS,
    JrdbCalibration,
    JrdbCameraIntrinsics,
    read_jrdb_calibration,
    write_jrdb_calibration,
)
from datamodules.jrdb.kitti_like import boxes_to_jrdb_kitti_like, jrdb_kitti_like_to_boxes
from datamodules.jrdb.labels import (
    OCCLUSION_LEVELS,
    JrdbBoxes2D,
    JrdbBoxes3D,
    read_labels_2d,
    read_labels_3d,
    write_labels_2d,
    write_labels_3d,
)
from datamodules.jrdb.layout import JrdbLayout, read_frame_points
from datamodules.jrdb.pcd import PcdCloud, read_pcd, write_pcd

__all__ = [
    "LIDARS",
    "OCCLUSION_LEVELS",
    "STITCHED_SOURCE_SENSORS",
    "JrdbBoxes2D",
    "JrdbBoxes3D",
    "JrdbCalibration",
    "JrdbCameraIntrinsics",
    "JrdbLayout",
    "PcdCloud",
    "boxes_to_jrdb_kitti_like",
    "jrdb_kitti_like_to_boxes",
    "read_frame_points",
    "read_jrdb_calibration",
    "read_labels_2d",
    "read_labels_3d",
    "read_pcd",
    "write_jrdb_calibration",
    "write_labels_2d",
    "write_labels_3d",
    "write_pcd",
]

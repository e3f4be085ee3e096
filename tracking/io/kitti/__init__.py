"""Numpy-only readers and writers of KITTI tracking/object files (no torch, Lightning or Hydra).

Boxes are returned as stored (KITTI rectified camera frame) with ``boxes3d()`` methods giving the
project's canonical ``(N, 7) [x, y, z, l, w, h, yaw]`` in the KITTI ground frame. See
``docs/data.md``.
"""

from tracking.io.kitti.calib import KittiCalib, read_kitti_calib, write_kitti_calib
from tracking.io.kitti.detections import (
    POINTRCNN_CLASSES,
    Detections2DTable,
    Detections3DTable,
    detections3d_from_boxes,
    read_pointrcnn_detections,
    read_rrc_detections,
    write_pointrcnn_detections,
    write_rrc_detections,
)
from tracking.io.kitti.labels import (
    KittiObjects,
    read_object_label,
    read_tracking_file,
    write_object_label,
    write_tracking_file,
)
from tracking.io.kitti.layout import (
    KittiObjectLayout,
    KittiTrackingLayout,
    SeqmapEntry,
    read_seqmap,
    write_seqmap,
)
from tracking.io.kitti.sequence import KittiDetectionFrame, KittiSequence, load_kitti_sequence
from tracking.io.kitti.velodyne import read_velodyne, write_velodyne

__all__ = [
    "POINTRCNN_CLASSES",
    "Detections2DTable",
    "Detections3DTable",
    "KittiCalib",
    "KittiObjectLayout",
    "KittiDetectionFrame",
    "KittiObjects",
    "KittiSequence",
    "KittiTrackingLayout",
    "SeqmapEntry",
    "detections3d_from_boxes",
    "load_kitti_sequence",
    "read_kitti_calib",
    "read_object_label",
    "read_pointrcnn_detections",
    "read_rrc_detections",
    "read_seqmap",
    "read_tracking_file",
    "read_velodyne",
    "write_kitti_calib",
    "write_object_label",
    "write_pointrcnn_detections",
    "write_rrc_detections",
    "write_seqmap",
    "write_tracking_file",
    "write_velodyne",
]

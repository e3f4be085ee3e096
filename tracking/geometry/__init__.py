"""Geometry written once: rigid transforms, 3D/2D boxes, camera projections, frustums.

Conventions used everywhere in the project (state them again at every boundary):

* 3D boxes are ``(N, 7) float64 [x, y, z, l, w, h, yaw]`` in a right-handed **z-up ground
  frame**: (x, y, z) is the geometric centre, ``l`` runs along the heading, ``w`` across it,
  ``h`` is vertical, ``yaw`` is the heading about +z measured from +x, wrapped to [-pi, pi).
  For JRDB this frame is the robot's base frame (x forward, y left, z up). For KITTI it is
  the rectified camera-0 frame rotated to z-up (``KITTI_CAM_TO_GROUND``); see ``boxes.py``.
* 2D boxes are ``(N, 4) float64 [x1, y1, x2, y2]`` in pixels unless a name says ``xywh``.
* Points are ``(N, 3) float64`` in the frame a function's docstring names.
"""

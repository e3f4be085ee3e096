"""Ground-truth labels of one generated frame, derived from the simulation and the z-buffers.

3D boxes are in JRDB's base frame; 2D boxes are on the stitched panorama, ``[x1, y1, x2, y2]``
pixel edges with x1 in [0, width) and x2 > width for a box across the seam.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from datamodules.sample.raycast import RayHits
from datamodules.sample.scene import Primitives
from tracking.geometry.projection import CylindricalCamera
from tracking.geometry.transforms import RigidTransform, wrap_angle

OCCLUSION_LEVELS = ("Fully_visible", "Mostly_visible", "Severely_occluded", "Fully_occluded")


@dataclass
class FrameLabels3D:
    """ids: (N,) person ids; boxes: (N, 7) [x, y, z, l, w, h, yaw] base frame; num_points: (N,)
    LiDAR returns on the person (both scanners); distance: (N,) metres from the base origin."""

    ids: np.ndarray
    boxes: np.ndarray
    num_points: np.ndarray
    distance: np.ndarray


@dataclass
class FrameLabels2D:
    """ids: (N,); boxes: (N, 4) xyxy stitched pixels (seam-aware); occlusion: (N,) index into
    OCCLUSION_LEVELS; visible_fraction: (N,); truncated: (N,) bool (cut by the image's top/bottom)."""

    ids: np.ndarray
    boxes: np.ndarray
    occlusion: np.ndarray
    visible_fraction: np.ndarray
    truncated: np.ndarray


def label_id(person_id: int) -> str:
    """JRDB's label id of a generated person."""
    return f"pedestrian:{int(person_id)}"


def boxes_world_to_base(boxes_world: np.ndarray, world_from_base: RigidTransform) -> np.ndarray:
    """(N, 7) canonical boxes from the world frame to the base frame (rotation about z only)."""
    b = np.asarray(boxes_world, dtype=np.float64).reshape(-1, 7).copy()
    base_from_world = world_from_base.inverse()
    yaw = np.arctan2(world_from_base.rotation[1, 0], world_from_base.rotation[0, 0])
    b[:, :3] = base_from_world.apply(b[:, :3])
    b[:, 6] = wrap_angle(b[:, 6] - yaw)
    return b


def occlusion_level(
    visible_fraction: np.ndarray, thresholds: tuple[float, float, float]
) -> np.ndarray:
    """(N,) index into OCCLUSION_LEVELS: >= t0 fully visible, >= t1 mostly, >= t2 severely."""
    f = np.asarray(visible_fraction, dtype=np.float64)
    t0, t1, t2 = thresholds
    return np.where(f >= t0, 0, np.where(f >= t1, 1, np.where(f >= t2, 2, 3))).astype(np.int64)


def owner_image(hits: RayHits, prims: Primitives) -> np.ndarray:
    """(H, W) id of the person seen at each pixel (0 = none)."""
    if len(prims) == 0:
        return np.zeros(hits.index.shape, dtype=np.int64)
    safe = np.where(hits.index >= 0, hits.index, 0)
    return np.where(hits.index >= 0, prims.owner[safe], 0)


def silhouette_box(
    camera: CylindricalCamera, cols: np.ndarray, mask: np.ndarray, u_centre: float
) -> tuple[np.ndarray, int] | None:
    """Tight seam-aware [x1, y1, x2, y2] around a silhouette, and its pixel count (None if empty)."""
    used = mask.any(axis=0)
    if not used.any():
        return None
    rows = np.flatnonzero(mask.any(axis=1))
    u = camera.unwrap_near(cols[used] + 0.5, u_centre)
    x1, x2 = u.min() - 0.5, u.max() + 0.5
    shift = np.floor(x1 / camera.width) * camera.width
    box = np.array([x1 - shift, rows.min(), x2 - shift, rows.max() + 1.0])
    return box, int(mask.sum())


def frame_labels_2d(
    camera: CylindricalCamera,
    hits: RayHits,
    prims: Primitives,
    ids: np.ndarray,
    centres_base: np.ndarray,
    min_pixels: int,
    thresholds: tuple[float, float, float],
    eligible: np.ndarray,
    extent: str = "full",
) -> FrameLabels2D:
    """2D labels of the people in ``ids`` (centres_base: (N, 3) base-frame box centres) whose
    unoccluded silhouette covers at least ``min_pixels`` pixels; ``eligible``: (N,) bool mask.

    extent: "full" boxes the whole silhouette, "visible" only its unoccluded pixels."""
    owners = owner_image(hits, prims)
    visible = np.bincount(owners.ravel(), minlength=int(max(ids.max(initial=0), owners.max())) + 1)
    uc, _ = camera.project(centres_base)
    out_ids, boxes, frac, trunc = [], [], [], []
    h = camera.height
    for k, pid in enumerate(ids):
        sil = hits.silhouettes.get(int(pid))
        if sil is None or not eligible[k]:
            continue
        res = silhouette_box(camera, sil.cols, sil.mask, float(uc[k, 0]))
        if res is None or res[1] < min_pixels:
            continue
        box, own = res
        if extent == "visible":
            seen = silhouette_box(
                camera, sil.cols, sil.mask & (owners[:, sil.cols] == pid), float(uc[k, 0])
            )
            if seen is None:
                continue
            box = seen[0]
        f = min(1.0, visible[pid] / own)
        out_ids.append(int(pid))
        boxes.append(box)
        frac.append(f)
        trunc.append(bool(box[1] <= 0 or box[3] >= h))
    frac_arr = np.array(frac, dtype=np.float64)
    occ = occlusion_level(frac_arr, thresholds)
    return FrameLabels2D(
        ids=np.array(out_ids, dtype=np.int64),
        boxes=np.array(boxes, dtype=np.float64).reshape(-1, 4),
        occlusion=occ,
        visible_fraction=frac_arr,
        truncated=np.array(trunc, dtype=bool),
    )

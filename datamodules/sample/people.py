"""People's bodies as vertical primitives, and their label boxes (world frame)."""

from __future__ import annotations

import numpy as np

from datamodules.sample.scene import (
    KIND_ELLIPSE,
    PART_ARM,
    PART_HEAD,
    PART_LEG,
    PART_TORSO,
    PATTERN_HEAD,
    PATTERN_TWOTONE,
    PersonLook,
    Primitives,
)

LEG_TOP = 0.48  # fractions of the person's height
TORSO_BOTTOM, TORSO_TOP = 0.45, 0.82
ARM_BOTTOM, ARM_TOP = 0.47, 0.8
TORSO_WIDTH = (
    0.78  # torso semi-axis across, as a fraction of the shoulder half-width (arms outside)
)
HEAD_BOTTOM = 0.81
MAX_STRIDE = 0.22  # metres, leg swing amplitude at full walking speed


def stride_amplitude(speed: np.ndarray) -> np.ndarray:
    """Forward swing of each leg (metres) at walking ``speed`` (m/s)."""
    return np.clip(np.asarray(speed, dtype=np.float64) / 1.4, 0.0, 1.0) * MAX_STRIDE


def people_primitives(
    ids: np.ndarray,
    looks: list[PersonLook],
    xy: np.ndarray,
    heading: np.ndarray,
    leg_phase: np.ndarray,
    speed: np.ndarray,
) -> Primitives:
    """6 primitives per person (two legs, torso, head, two arms), world frame.

    ids: (N,) person ids; looks: N looks in the same order; xy: (N, 2) floor position;
    heading: (N,) yaw; leg_phase: (N,) radians of the gait cycle; speed: (N,) m/s.
    """
    n = len(ids)
    if n == 0:
        return Primitives.empty()
    h = np.array([lk.height for lk in looks])
    shoulder = np.array([lk.shoulder for lk in looks])
    depth = np.array([lk.depth for lk in looks])
    head = np.array([lk.head for lk in looks])
    leg = np.array([lk.leg for lk in looks])
    amp = stride_amplitude(speed)
    c, s = np.cos(heading), np.sin(heading)
    fwd, left = np.stack([c, s], 1), np.stack([-s, c], 1)
    sep = 0.5 * shoulder
    swing = amp * np.sin(leg_phase)
    leg_l = xy + fwd * swing[:, None] + left * sep[:, None]
    leg_r = xy - fwd * swing[:, None] - left * sep[:, None]
    head_xy = xy + fwd * (0.02 * h)[:, None]
    arm = np.array([lk.arm for lk in looks])
    arm_out = TORSO_WIDTH * shoulder + arm
    arm_l = xy - fwd * (0.5 * swing)[:, None] + left * arm_out[:, None]
    arm_r = xy + fwd * (0.5 * swing)[:, None] - left * arm_out[:, None]

    def stack4(a, b, c_, d, e, f):
        return np.concatenate([a, b, c_, d, e, f])

    zeros = np.zeros(n)
    shirt = np.array([lk.shirt for lk in looks])
    shirt2 = np.array([lk.shirt2 for lk in looks])
    trousers = np.array([lk.trousers for lk in looks])
    trousers2 = np.array([lk.trousers2 for lk in looks])
    skin = np.array([lk.skin for lk in looks])
    hair = np.array([lk.hair for lk in looks])
    refl = np.array([lk.reflect for lk in looks])
    tp = np.array([lk.trousers_pattern for lk in looks])
    sp = np.array([lk.shirt_pattern for lk in looks])
    sf = np.array([lk.shirt_freq for lk in looks])
    forearm = np.where(np.array([lk.short_sleeves for lk in looks])[:, None], skin, shirt)
    arm_h = np.stack([arm, arm], 1)
    ids = np.asarray(ids, dtype=np.int64)
    twotone = np.full(n, PATTERN_TWOTONE)
    return Primitives(
        kind=np.full(6 * n, KIND_ELLIPSE),
        centre=stack4(leg_l, leg_r, xy, head_xy, arm_l, arm_r),
        z0=stack4(zeros, zeros, TORSO_BOTTOM * h, HEAD_BOTTOM * h, ARM_BOTTOM * h, ARM_BOTTOM * h),
        z1=stack4(LEG_TOP * h, LEG_TOP * h, TORSO_TOP * h, h, ARM_TOP * h, ARM_TOP * h),
        half=stack4(
            np.stack([leg, leg], 1),
            np.stack([leg, leg], 1),
            np.stack([depth, TORSO_WIDTH * shoulder], 1),
            np.stack([head * 1.05, head * 0.92], 1),
            arm_h,
            arm_h,
        ),
        yaw=stack4(heading, heading, heading, heading, heading, heading),
        owner=stack4(ids, ids, ids, ids, ids, ids),
        part=np.repeat([PART_LEG, PART_LEG, PART_TORSO, PART_HEAD, PART_ARM, PART_ARM], n),
        colour=stack4(trousers, trousers, shirt, skin, shirt, shirt),
        colour2=stack4(trousers2, trousers2, shirt2, hair, forearm, forearm),
        pattern=stack4(tp, tp, sp, np.full(n, PATTERN_HEAD), twotone, twotone),
        freq=stack4(np.full(n, 6.0), np.full(n, 6.0), sf, zeros, zeros, zeros),
        reflect=stack4(refl, refl, refl, refl * 0.8, refl, refl),
    )


def person_boxes_world(
    looks: list[PersonLook], xy: np.ndarray, heading: np.ndarray, margin: float
) -> np.ndarray:
    """(N, 7) canonical boxes [x, y, z, l, w, h, yaw] enclosing each body (any gait) plus margin.

    World frame (floor z = 0); ``l`` runs along the heading.
    """
    n = len(looks)
    if n == 0:
        return np.zeros((0, 7))
    h = np.array([lk.height for lk in looks])
    shoulder = np.array([lk.shoulder for lk in looks])
    depth = np.array([lk.depth for lk in looks])
    leg = np.array([lk.leg for lk in looks])
    head = np.array([lk.head for lk in looks])
    arm = np.array([lk.arm for lk in looks])
    half_l = np.maximum.reduce(
        [depth, np.full(n, MAX_STRIDE) + leg, 0.5 * MAX_STRIDE + arm, 0.02 * h + head * 1.05]
    )
    half_w = np.maximum(TORSO_WIDTH * shoulder + 2 * arm, 0.5 * shoulder + leg)
    box_h = h + margin
    return np.stack(
        [
            xy[:, 0],
            xy[:, 1],
            box_h / 2.0,
            2 * (half_l + margin),
            2 * (half_w + margin),
            box_h,
            heading,
        ],
        axis=1,
    )

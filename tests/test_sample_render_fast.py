"""The panorama shader's per-pattern fast path equals the plain whole-array formulas it replaced."""

from __future__ import annotations

import numpy as np

from datamodules.sample import render
from datamodules.sample.config import SampleSetConfig
from datamodules.sample.people import people_primitives
from datamodules.sample.raycast import cast_fan
from datamodules.sample.rig import base_to_world, panorama_fan, stitched_camera
from datamodules.sample.scene import (
    KIND_BOX,
    PART_LEG,
    PATTERN_CHECKER,
    PATTERN_HEAD,
    PATTERN_HSTRIPES,
    PATTERN_TWOTONE,
    PATTERN_VSTRIPES,
    Primitives,
)
from datamodules.sample.sequence import sequence_rng, simulate_sequence


def _slow_primitive_colour(prims, idx, cap, pts, fan_dir):
    """Every pattern's test on every pixel, then blended (the obvious formulation)."""
    c, s = np.cos(prims.yaw[idx]), np.sin(prims.yaw[idx])
    d = pts[:, :2] - prims.centre[idx]
    la, lb = c * d[:, 0] + s * d[:, 1], -s * d[:, 0] + c * d[:, 1]
    ha, hb = prims.half[idx, 0], prims.half[idx, 1]
    theta = np.arctan2(lb / hb, la / ha)
    z = pts[:, 2]
    z0, z1 = prims.z0[idx], prims.z1[idx]
    frac = (z - z0) / np.maximum(z1 - z0, 1e-6)
    pattern, freq = prims.pattern[idx], prims.freq[idx]
    second = np.zeros(len(idx), dtype=bool)
    second |= (pattern == PATTERN_HSTRIPES) & (np.sin(2 * np.pi * freq * z) > 0)
    second |= (pattern == PATTERN_VSTRIPES) & (np.sin(np.round(freq) * theta) > 0)
    checker = (
        np.floor(z * freq) + np.floor((theta + np.pi) / (2 * np.pi) * 2 * np.round(freq))
    ) % 2
    second |= (pattern == PATTERN_CHECKER) & (checker > 0)
    second |= (pattern == PATTERN_TWOTONE) & ~cap & (frac < 0.6)
    second |= (pattern == PATTERN_HEAD) & (cap | (frac > 0.62) | (np.abs(theta) > 1.9))
    albedo = np.where(second[:, None], prims.colour2[idx], prims.colour[idx])
    shoe = (prims.part[idx] == PART_LEG) & (z < render.SHOE_HEIGHT)
    albedo = np.where(shoe[:, None], 0.12, albedo)
    is_box = prims.kind[idx] == KIND_BOX
    ga, gb = la / ha**2, lb / hb**2
    box_a = np.abs(la) / ha >= np.abs(lb) / hb
    ga = np.where(is_box, np.where(box_a, np.sign(la), 0.0), ga)
    gb = np.where(is_box, np.where(box_a, 0.0, np.sign(lb)), gb)
    nx, ny = c * ga - s * gb, s * ga + c * gb
    norm = np.maximum(np.hypot(nx, ny), 1e-9)
    normal = np.stack([nx / norm, ny / norm, np.zeros_like(nx)], axis=1)
    up = np.where(fan_dir[:, 2] < 0, 1.0, -1.0)
    normal = np.where(cap[:, None], np.stack([0 * up, 0 * up, up], axis=1), normal)
    return albedo, normal


def test_fast_shader_equals_the_whole_array_formulas_bit_for_bit():
    cfg = SampleSetConfig(sequences=1, frames=2, width=752, seed=11, walkers=(14, 16))
    rng = sequence_rng(cfg.seed, 0)
    sim = simulate_sequence(rng, cfg)
    cam = stitched_camera(cfg)
    st = sim.crowd.frames[0]
    looks = [sim.crowd.looks[int(i)] for i in st.ids]
    people = people_primitives(st.ids, looks, st.xy, st.heading, st.leg_phase, st.speed)
    prims = Primitives.concat([sim.scene.static, people])
    origin, az, slope = panorama_fan(cam, base_to_world(sim.crowd.robot[0], cfg.base_height))
    hits = cast_fan(prims, sim.scene.room, origin, az, slope)
    on = hits.index >= 0
    rows, cols = np.nonzero(on)
    t = hits.t[on]
    pts = np.stack(
        [origin[0] + t * np.cos(az[cols]), origin[1] + t * np.sin(az[cols]),
         origin[2] + t * slope[rows]], axis=1)  # fmt: skip
    fan_dir = np.stack([np.cos(az[cols]), np.sin(az[cols]), slope[rows]], axis=1)
    idx, cap = hits.index[on], hits.cap[on]
    assert len(set(prims.pattern[idx].tolist())) >= 4 and cap.any()  # the case covers patterns
    fast = render._primitive_colour(prims, idx, cap, pts, fan_dir)
    slow = _slow_primitive_colour(prims, idx, cap, pts, fan_dir)
    for a, b in zip(fast, slow, strict=True):
        assert a.dtype == b.dtype and np.array_equal(a, b)

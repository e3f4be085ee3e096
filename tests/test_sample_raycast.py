"""Ray casting of the sample-set generator against slow, obvious marching along each ray."""

from __future__ import annotations

import numpy as np
import pytest

from datamodules.sample.config import SampleSetConfig
from datamodules.sample.raycast import (
    BG_CEILING,
    BG_FLOOR,
    BG_SKY,
    BG_WALL,
    cast_fan,
    horizontal_intervals,
)
from datamodules.sample.rig import base_to_world, panorama_fan, stitched_camera
from datamodules.sample.scene import KIND_BOX, KIND_ELLIPSE, Primitives, Room


def _prims(rows: list[tuple]) -> Primitives:
    """rows: (kind, cx, cy, z0, z1, half_a, half_b, yaw, owner)."""
    a = np.array(rows, dtype=np.float64)
    n = len(a)
    return Primitives(
        kind=a[:, 0].astype(np.int64), centre=a[:, 1:3], z0=a[:, 3], z1=a[:, 4], half=a[:, 5:7],
        yaw=a[:, 7], owner=a[:, 8].astype(np.int64), part=np.zeros(n, np.int64),
        colour=np.full((n, 3), 0.5), colour2=np.full((n, 3), 0.2), pattern=np.zeros(n, np.int64),
        freq=np.ones(n), reflect=np.full(n, 0.3),
    )  # fmt: skip


def _room(ceiling: bool = False) -> Room:
    c = np.full(3, 0.5)
    return Room(
        half_x=6.0, half_y=5.0, height=3.0, ceiling=ceiling, doors=np.zeros((0, 3)),
        floor_colours=np.stack([c, c]), tile=1.0, wall_colour=c, wall_colour2=c, wall_panel=1.0,
        ceiling_colour=c, sky_colour=c,
    )  # fmt: skip


def _inside(prims: Primitives, p: int, pts: np.ndarray) -> np.ndarray:
    d = pts[:, :2] - prims.centre[p]
    c, s = np.cos(prims.yaw[p]), np.sin(prims.yaw[p])
    a, b = c * d[:, 0] + s * d[:, 1], -s * d[:, 0] + c * d[:, 1]
    ha, hb = prims.half[p]
    if prims.kind[p] == KIND_BOX:
        flat = (np.abs(a) <= ha) & (np.abs(b) <= hb)
    else:
        flat = (a / ha) ** 2 + (b / hb) ** 2 <= 1.0
    return flat & (pts[:, 2] >= prims.z0[p]) & (pts[:, 2] <= prims.z1[p])


SCENE = _prims(
    [
        (KIND_ELLIPSE, 3.0, 0.5, 0.0, 1.7, 0.15, 0.25, 0.4, 1),
        (KIND_BOX, 2.0, -1.0, 0.0, 0.75, 0.6, 0.35, 1.1, 0),
        (KIND_ELLIPSE, -2.5, 2.0, 0.0, 3.0, 0.3, 0.3, 0.0, 0),
        (KIND_BOX, 4.5, 1.0, 0.2, 1.2, 0.3, 0.3, -0.3, 2),
    ]
)


def test_horizontal_intervals_match_marching():
    origin = np.array([0.1, -0.2])
    az = np.linspace(-np.pi, np.pi, 721)[:-1]
    t_in, t_out = horizontal_intervals(SCENE, origin, az)
    step = 0.002
    ts = np.arange(0.0, 12.0, step)
    for w in range(0, len(az), 7):
        pts = np.zeros((len(ts), 3))
        pts[:, 0] = origin[0] + ts * np.cos(az[w])
        pts[:, 1] = origin[1] + ts * np.sin(az[w])
        for p in range(len(SCENE)):
            pts[:, 2] = 0.5 * (SCENE.z0[p] + SCENE.z1[p])
            inside = _inside(SCENE, p, pts)
            if inside.any():
                assert t_in[w, p] == pytest.approx(ts[inside][0], abs=1.5 * step)
                assert t_out[w, p] == pytest.approx(ts[inside][-1], abs=1.5 * step)
            else:
                assert not np.isfinite(t_in[w, p]) or t_out[w, p] - t_in[w, p] < step


@pytest.mark.parametrize("ceiling", [False, True])
def test_cast_fan_zbuffer_matches_marching(ceiling):
    room = _room(ceiling)
    origin = np.array([0.1, -0.2, 0.95])
    az = np.linspace(-np.pi, np.pi, 61)[:-1] + 0.01
    slope = np.linspace(-0.9, 0.6, 15)
    hits = cast_fan(SCENE, room, origin, az, slope, silhouettes=True)
    step = 0.004
    ts = np.arange(step, 14.0, step)
    for h in range(len(slope)):
        for w in range(len(az)):
            ray = np.array([np.cos(az[w]), np.sin(az[w]), slope[h]])
            pts = origin + ts[:, None] * ray

            def pts_at(t, ray=ray):
                return origin + t * ray

            first, who = np.inf, None
            for p in range(len(SCENE)):
                inside = _inside(SCENE, p, pts)
                if inside.any() and ts[inside][0] < first:
                    first, who = ts[inside][0], p
            out = (np.abs(pts[:, 0]) > room.half_x) | (np.abs(pts[:, 1]) > room.half_y)
            out |= pts[:, 2] < 0
            out |= pts[:, 2] > room.height
            room_t = ts[out][0] if out.any() else np.inf
            if first <= room_t:
                assert hits.index[h, w] == who
                assert hits.t[h, w] == pytest.approx(first, abs=1.5 * step)
            else:
                z_at = origin[2] + room_t * slope[h]
                x_at, y_at = pts_at(room_t)[:2]
                wall_gap = min(room.half_x - abs(x_at), room.half_y - abs(y_at))
                if wall_gap > 0.01 and z_at > room.height:
                    assert hits.index[h, w] == (BG_CEILING if ceiling else BG_SKY)
                elif wall_gap > 0.01 and z_at < 0:
                    assert hits.index[h, w] == BG_FLOOR
                elif wall_gap < 0 and 0.01 < z_at < room.height - 0.01:
                    assert hits.index[h, w] == BG_WALL
                if hits.index[h, w] != BG_SKY:
                    assert hits.t[h, w] == pytest.approx(room_t, abs=1.5 * step)
    # silhouettes cover each person's visible pixels and ignore occluders
    for pid in (1, 2):
        sil = hits.silhouettes[pid]
        owners = SCENE.owner[np.where(hits.index >= 0, hits.index, 0)] * (hits.index >= 0)
        full = np.zeros(hits.t.shape, dtype=bool)
        full[:, sil.cols] = sil.mask
        assert (full | (owners != pid)).all()


def test_panorama_fan_inverts_cylindrical_projection():
    cfg = SampleSetConfig(width=376)
    cam = stitched_camera(cfg)
    assert (cam.width, cam.height) == (376, 48)
    assert cam.focal_v == pytest.approx(48.2924) and cam.v0 == pytest.approx(20.9383)
    world_from_base = base_to_world(np.array([1.0, -2.0, 0.7]), cfg.base_height)
    origin, az, slope = panorama_fan(cam, world_from_base)
    rows, cols = np.meshgrid(np.arange(cam.height), np.arange(cam.width), indexing="ij")
    r = 3.7
    world = np.stack(
        [
            origin[0] + r * np.cos(az)[cols],
            origin[1] + r * np.sin(az)[cols],
            origin[2] + r * slope[rows],
        ],
        axis=-1,
    ).reshape(-1, 3)
    uv, ok = cam.project(world_from_base.inverse().apply(world))
    assert ok.all()
    np.testing.assert_allclose(uv[:, 0], cols.ravel() + 0.5, atol=1e-9)
    np.testing.assert_allclose(uv[:, 1], rows.ravel() + 0.5, atol=1e-9)

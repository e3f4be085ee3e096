"""Labels of generated frames agree with the sensor data they describe (in memory, tiny frames)."""

from __future__ import annotations

import numpy as np
import pytest

from datamodules.sample.config import SampleSetConfig
from datamodules.sample.labels import OCCLUSION_LEVELS, frame_labels_2d, occlusion_level
from datamodules.sample.people import people_primitives, person_boxes_world
from datamodules.sample.raycast import cast_fan
from datamodules.sample.rig import JRDB_LIDARS, base_to_world, panorama_fan, stitched_camera
from datamodules.sample.scene import Primitives, sample_look, sample_scene
from datamodules.sample.sequence import render_frames, sequence_rng, simulate_sequence
from tracking.geometry.boxes import points_in_boxes3d
from tracking.geometry.frustum import cylindrical_frustum_mask
from tracking.geometry.projection import project_boxes3d_cylindrical

EXACT = SampleSetConfig(
    width=564, frames=5, walkers=(8, 10), groups=(1, 1), lidar_range_noise=0.0, lidar_dropout=0.0
)


@pytest.fixture(scope="module")
def exact_frames():
    rng = sequence_rng(11, 0)
    sim = simulate_sequence(rng, EXACT)
    return sim, list(render_frames(rng, EXACT, sim))


def _person_points(frame, pid):
    pts = [
        m.to_base().apply(frame.scans[m.name].points[frame.scans[m.name].owner == pid])
        for m in JRDB_LIDARS
    ]
    return np.concatenate(pts)


def test_lidar_points_of_a_person_lie_in_their_3d_box(exact_frames):
    _, frames = exact_frames
    checked = 0
    for frame in frames:
        lab = frame.labels_3d
        for pid, box, n in zip(lab.ids, lab.boxes, lab.num_points, strict=True):
            pts = _person_points(frame, pid)
            assert len(pts) == n >= EXACT.min_points_3d
            assert points_in_boxes3d(pts, box[None]).all(), f"person {pid}"
            checked += len(pts)
    assert checked > 200


def test_2d_boxes_hold_the_persons_projected_points_and_sit_in_the_3d_box_projection(exact_frames):
    sim, frames = exact_frames
    cam = stitched_camera(EXACT)
    n_boxes = 0
    for frame in frames:
        l3, l2 = frame.labels_3d, frame.labels_2d
        present = set(sim.crowd.frames[frame.index].ids.tolist())
        assert set(l3.ids.tolist()) <= present and set(l2.ids.tolist()) <= present
        for pid, box in zip(l2.ids, l2.boxes, strict=True):
            assert 0 <= box[0] < cam.width and box[2] > box[0] and box[3] > box[1]
            pts = _person_points(frame, pid)
            loose = box + np.array([-1.0, -1.0, 1.0, 1.0])
            assert cylindrical_frustum_mask(cam, pts, loose).all(), f"person {pid}"
            if pid in l3.ids:
                b3 = l3.boxes[l3.ids == pid]
                hull = project_boxes3d_cylindrical(cam, b3)[0]
                du = np.mod(box[0] - hull[0] + cam.width / 2, cam.width) - cam.width / 2
                assert du >= -1.0 and du + (box[2] - box[0]) <= hull[2] - hull[0] + 1.0
                assert box[1] >= min(hull[1], 0) - 1 and box[3] <= hull[3] + 1
            n_boxes += 1
    assert n_boxes >= 20


def test_frustum_of_a_2d_box_catches_the_persons_points_among_others(exact_frames):
    _, frames = exact_frames
    cam = stitched_camera(EXACT)
    frame = frames[2]
    all_pts = np.concatenate([m.to_base().apply(frame.scans[m.name].points) for m in JRDB_LIDARS])
    owner = np.concatenate([frame.scans[m.name].owner for m in JRDB_LIDARS])
    for pid, box in zip(frame.labels_2d.ids, frame.labels_2d.boxes, strict=True):
        inside = cylindrical_frustum_mask(cam, all_pts, box + np.array([-1.0, -1.0, 1.0, 1.0]))
        mine = owner == pid
        if mine.sum() >= 5:
            assert inside[mine].mean() == 1.0
            assert inside.mean() < 0.2, "a frustum is a narrow slice of the scan"


def _two_people_scene(xy: np.ndarray, heading: np.ndarray, extent: str = "full"):
    cfg = SampleSetConfig(width=564, pillars=(0, 0), tables=(0, 0), crates=(0, 0))
    rng = np.random.default_rng(0)
    scene = sample_scene(rng, cfg)
    looks = [sample_look(rng, cfg) for _ in range(len(xy))]
    ids = np.arange(1, len(xy) + 1)
    zeros = np.zeros(len(xy))
    prims = Primitives.concat(
        [scene.static, people_primitives(ids, looks, xy, heading, zeros, zeros)]
    )
    world_from_base = base_to_world(np.zeros(3), cfg.base_height)
    cam = stitched_camera(cfg)
    o, az, sl = panorama_fan(cam, world_from_base)
    hits = cast_fan(prims, scene.room, o, az, sl, silhouettes=True)
    boxes = person_boxes_world(looks, xy, heading, cfg.box_margin)
    boxes[:, 2] -= cfg.base_height
    labels = frame_labels_2d(
        cam,
        hits,
        prims,
        ids,
        boxes[:, :3],
        4,
        cfg.occlusion_thresholds,
        np.ones(len(ids), bool),
        extent,
    )
    return cam, boxes, labels


def test_occlusion_from_the_zbuffer():
    cam, _, lab = _two_people_scene(np.array([[3.0, 0.0], [6.0, 0.1], [4.0, 3.0]]), np.zeros(3))
    np.testing.assert_array_equal(lab.ids, [1, 2, 3])
    assert lab.visible_fraction[0] == 1.0 and lab.visible_fraction[2] == 1.0
    assert lab.visible_fraction[1] < 0.5
    assert [OCCLUSION_LEVELS[i] for i in lab.occlusion][0] == "Fully_visible"
    assert OCCLUSION_LEVELS[lab.occlusion[1]] in ("Severely_occluded", "Fully_occluded")
    assert lab.truncated.tolist() == [False, False, False]


def test_visible_extent_boxes_shrink_only_for_occluded_people():
    xy = np.array([[3.0, 0.0], [6.0, 0.6], [4.0, 3.0]])
    _, _, full = _two_people_scene(xy, np.zeros(3))
    _, _, seen = _two_people_scene(xy, np.zeros(3), extent="visible")
    np.testing.assert_array_equal(full.boxes[[0, 2]], seen.boxes[[0, 2]])
    w_full, w_seen = np.diff(full.boxes[1, ::2]), np.diff(seen.boxes[1, ::2])
    assert 0 < w_seen < w_full
    assert full.boxes[1, 0] <= seen.boxes[1, 0] and seen.boxes[1, 2] <= full.boxes[1, 2]


def test_occlusion_levels_pinned():
    f = np.array([1.0, 0.9, 0.89, 0.5, 0.49, 1e-3, 0.0])
    np.testing.assert_array_equal(occlusion_level(f, (0.9, 0.5, 1e-9)), [0, 0, 1, 1, 2, 2, 3])


def test_box_across_the_panorama_seam():
    # straight behind the robot: azimuth pi is the panorama's seam (column 0 / width)
    cam, boxes, lab = _two_people_scene(np.array([[-4.0, 0.0]]), np.array([0.3]))
    box = lab.boxes[0]
    assert box[0] < cam.width < box[2], "the box runs past the seam"
    hull = project_boxes3d_cylindrical(cam, boxes)[0]
    assert hull[0] < cam.width < hull[2]
    assert hull[0] - 1 <= box[0] and box[2] <= hull[2] + 1
    assert (box[2] - box[0]) < 0.05 * cam.width


def test_close_person_is_truncated_by_the_image_border():
    _, _, lab = _two_people_scene(np.array([[0.9 + 0.6, 0.0]]), np.zeros(1))
    assert lab.truncated[0]


def test_same_persons_crops_are_closer_in_colour_than_other_peoples(exact_frames):
    _, frames = exact_frames

    def crops(frame):
        out = {}
        for pid, box, occ in zip(
            frame.labels_2d.ids, frame.labels_2d.boxes, frame.labels_2d.occlusion, strict=True
        ):
            x1, y1, x2, y2 = box.astype(int)
            if occ == 0 and y2 - y1 >= 10 and x2 <= frame.image.shape[1]:
                crop = frame.image[y1:y2, x1:x2].reshape(-1, 3) // 32
                hist = np.bincount(crop[:, 0] * 64 + crop[:, 1] * 8 + crop[:, 2], minlength=512)
                out[int(pid)] = hist / hist.sum()
        return out

    first, last = crops(frames[0]), crops(frames[-1])
    common = sorted(set(first) & set(last))
    assert len(common) >= 4
    a = np.array([first[i] for i in common])
    b = np.array([last[i] for i in common])
    dist = np.abs(a[:, None] - b[None]).sum(-1)  # L1 between histograms
    accuracy = (dist.argmin(axis=1) == np.arange(len(common))).mean()
    assert accuracy >= 0.8


def test_rendering_is_deterministic(exact_frames):
    _, frames = exact_frames
    rng = sequence_rng(11, 0)
    again = list(render_frames(rng, EXACT, simulate_sequence(rng, EXACT)))
    for f, g in zip(frames, again, strict=True):
        np.testing.assert_array_equal(f.image, g.image)
        np.testing.assert_array_equal(f.scans["upper"].points, g.scans["upper"].points)
        np.testing.assert_array_equal(f.labels_2d.boxes, g.labels_2d.boxes)


def test_labels_stay_in_the_base_frame_while_the_robot_drives():
    cfg = SampleSetConfig(
        width=376,
        frames=20,
        ego_motion=True,
        ego_speed=1.0,
        lidar_range_noise=0.0,
        lidar_dropout=0.0,
    )
    rng = sequence_rng(4, 0)
    sim = simulate_sequence(rng, cfg)
    assert np.hypot(*(sim.crowd.robot[-1, :2] - sim.crowd.robot[0, :2])) > 0.3
    frames = list(render_frames(rng, cfg, sim))
    for frame in (frames[0], frames[-1]):
        for pid, box in zip(frame.labels_3d.ids, frame.labels_3d.boxes, strict=True):
            assert points_in_boxes3d(_person_points(frame, pid), box[None]).all()

"""run_sequence end to end on a small synthetic world: detection block -> JPDA tracker -> files.

The world: people walking straight lines around the robot, seen by one LiDAR (points filling
their boxes) and the panorama (a coloured rectangle each). The 2D detector is an oracle that
projects the true boxes (the learned detector has its own tests); everything after it is real.
"""

from __future__ import annotations

import numpy as np
import pytest

from tracking.geometry.boxes import box3d_corners
from tracking.geometry.projection import CylindricalCamera, project_boxes3d_cylindrical
from tracking.geometry.transforms import RigidTransform
from tracking.pipeline.detection_block import DetectionBlock
from tracking.pipeline.reference import (
    ColourHistogramEncoder,
    ConcatFusion,
    FrustumCentroidEstimator,
)
from tracking.pipeline.run import SequenceTracks, run_sequence
from tracking.sources.frame import SensorFrame, SkipCounter

CAM = CylindricalCamera(width=720, height=120, focal_v=92.0, v0=40.0)
COLOURS = np.array([[220, 40, 40], [40, 200, 40], [40, 60, 230], [230, 200, 30]], np.uint8)


class World:
    """People i at p_i(t) = p0_i + v_i t (base frame), boxes 0.6 x 0.6 x 1.7 m, floor at z = -0.9."""

    def __init__(self, n_frames: int = 20, fps: float = 15.0, seed: int = 0) -> None:
        self.n_frames, self.dt = n_frames, 1.0 / fps
        self.p0 = np.array([[4.0, 0.0], [0.0, 5.0], [-4.5, -1.0], [2.0, -4.0]])
        self.v = np.array([[0.0, 0.8], [-0.7, 0.0], [0.0, 0.6], [0.6, 0.3]])
        self.rng = np.random.default_rng(seed)

    def boxes(self, f: int) -> np.ndarray:
        xy = self.p0 + self.v * f * self.dt
        n = len(xy)
        return np.column_stack(
            [xy, np.full(n, -0.05), np.full((n, 2), 0.6), np.full(n, 1.7), np.zeros(n)]
        )

    def frame(self, f: int) -> SensorFrame:
        b = self.boxes(f)
        img = np.full((CAM.height, CAM.width, 3), 90, np.uint8)
        for box2d, col in zip(project_boxes3d_cylindrical(CAM, b), COLOURS, strict=True):
            x1, y1, x2, y2 = box2d.round().astype(int)
            cols = np.mod(np.arange(x1, x2), CAM.width)
            img[max(y1, 0) : min(y2, CAM.height)][:, cols] = col
        pts = []
        for c in box3d_corners(b):
            lo, hi = c.min(axis=0), c.max(axis=0)
            pts.append(self.rng.uniform(lo, hi, size=(150, 3)))
        ground = np.column_stack([self.rng.uniform(-10, 10, (400, 2)), np.full(400, -0.9)])
        xyz = np.concatenate(pts + [ground])
        cloud = np.column_stack([xyz, np.full(len(xyz), 50.0)])
        return SensorFrame("synthetic", f, f * self.dt, img, {"upper": cloud})


class WorldSource:
    def __init__(self, world: World, name: str = "synthetic", fail_at: int | None = None) -> None:
        self.world, self.name, self.fail_at = world, name, fail_at
        self.camera = CAM
        self.lidar_to_base = {
            "upper": RigidTransform.identity(),
            "lower": RigidTransform.identity(),
        }
        self.skips = SkipCounter()

    def __iter__(self):
        for f in range(self.world.n_frames):
            if f == self.fail_at:
                raise OSError(f"{self.name}: frame {f}: disk gone")
            yield self.world.frame(f)


class OracleDetector:
    """Projects the world's true boxes, frame after frame (each call is the next frame)."""

    def __init__(self, world: World) -> None:
        self.world, self.f = world, 0

    def __call__(self, image):
        b = project_boxes3d_cylindrical(CAM, self.world.boxes(self.f))
        self.f += 1
        return b, np.full(len(b), 0.9)


def _run(world: World, **kw):
    from tracking.pipeline.tracker_setup import make_tracker

    block = DetectionBlock(
        OracleDetector(world), ColourHistogramEncoder(), FrustumCentroidEstimator(), ConcatFusion()
    )
    tracker = make_tracker(CAM, "jrdb", {"kalman.frame_period_s": world.dt})
    return run_sequence(WorldSource(world, **kw), block, tracker)


def test_four_people_keep_four_ids_and_their_places():
    world = World()
    tracks, report, _ = _run(world)
    assert report.frames == 20 and report.detections == 80 and report.detections_3d == 80
    assert set(report.latency_ms) >= {
        "detect",
        "crop",
        "reid",
        "frustum3d",
        "fusion",
        "track",
        "frame",
    }
    late = tracks.frames >= 5  # after n_init (3 in the JRDB preset) every person is confirmed
    assert len(np.unique(tracks.ids[late])) == 4
    for f in range(5, 20):
        rows = tracks.at(f)
        assert len(rows) == 4
        gt = world.boxes(f)
        d = np.linalg.norm(tracks.boxes[rows, None, :2] - gt[None, :, :2], axis=2)
        assert d.min(axis=0).max() < 0.3  # every person has a track within 30 cm
    # each person keeps one id: the nearest track to person i is the same id in every frame
    owner = [
        [
            tracks.ids[tracks.at(f)][
                np.argmin(np.linalg.norm(tracks.boxes[tracks.at(f), :2] - g[:2], axis=1))
            ]
            for g in world.boxes(f)
        ]
        for f in range(5, 20)
    ]
    assert all(row == owner[0] for row in owner) and len(set(owner[0])) == 4


def test_tracks_round_trip_through_npz_and_the_result_files(tmp_path):
    from tracking.io.jrdb.kitti_like import jrdb_kitti_like_to_boxes
    from tracking.io.kitti.labels import read_tracking_file
    from tracking.pipeline.results import write_sequence_outputs

    tracks, _, dets = _run(World(n_frames=8))
    written = write_sequence_outputs(tmp_path, tracks, CAM, ["jrdb", "kitti"])
    back = SequenceTracks.load_npz(written["npz"])
    np.testing.assert_array_equal(back.ids, tracks.ids)
    np.testing.assert_array_equal(back.boxes, tracks.boxes)
    assert back.frame_ids == list(range(8))
    rows = read_tracking_file(written["jrdb"])
    np.testing.assert_array_equal(rows.track_id, tracks.ids)
    np.testing.assert_allclose(jrdb_kitti_like_to_boxes(rows.hwl_xyz_ry), tracks.boxes, atol=1e-5)
    kitti = read_tracking_file(written["kitti"])
    np.testing.assert_allclose(kitti.boxes3d(), tracks.boxes, atol=1e-5)
    assert not list(tmp_path.rglob(".*"))  # no temporary files left


def test_a_failing_sequence_leaves_earlier_outputs_whole(tmp_path):
    from tracking.pipeline.results import write_sequence_outputs

    tracks, _, _ = _run(World(n_frames=6))
    write_sequence_outputs(tmp_path, tracks, CAM, ["kitti"])
    before = (tmp_path / "kitti" / "synthetic.txt").read_bytes()
    with pytest.raises(OSError, match="frame 3: disk gone"):
        _run(World(n_frames=6), name="second", fail_at=3)
    assert (tmp_path / "kitti" / "synthetic.txt").read_bytes() == before
    assert not (tmp_path / "kitti" / "second.txt").exists()

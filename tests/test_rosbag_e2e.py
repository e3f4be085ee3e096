"""A generated JRDB-format sequence, re-recorded as ROS1 and ROS2 bags, tracks exactly as from its files."""

from __future__ import annotations

import numpy as np
import pytest

from datamodules.sample.config import SampleSetConfig
from datamodules.sample.generate import generate_sample_set
from tracking.pipeline.detection_block import DetectionBlock
from tracking.pipeline.reference import (
    ColourHistogramEncoder,
    ConcatFusion,
    FrustumCentroidEstimator,
)
from tracking.pipeline.run import run_sequence
from tracking.pipeline.tracker_setup import make_tracker
from tracking.sources.jrdb_folder import JrdbFolderSource
from tracking.sources.rosbag import RosbagSource, write_rosbag


@pytest.fixture(scope="module")
def sample_root(tmp_path_factory):
    root = tmp_path_factory.mktemp("sample") / "sample_jrdb"
    generate_sample_set(root, SampleSetConfig(sequences=1, frames=10, width=752))
    return root


class LabelDetector:
    """The sequence's 2D labels, frame after frame: a stand-in detector both runs share."""

    def __init__(self, seq):
        self.labels = seq.labels_2d()
        self.frames = iter(seq.frame_ids)

    def __call__(self, image):
        lab = self.labels.get(next(self.frames))
        if lab is None or len(lab.boxes) == 0:
            return np.zeros((0, 4)), np.zeros(0)
        return lab.boxes, np.full(len(lab.boxes), 0.9)


def _track(source, seq):
    block = DetectionBlock(
        LabelDetector(seq), ColourHistogramEncoder(), FrustumCentroidEstimator(), ConcatFusion()
    )
    return run_sequence(source, block, make_tracker(source.camera, "jrdb"), keep_detections=True)


@pytest.mark.parametrize("ros_version", [1, 2])
def test_bag_tracks_equal_file_tracks(sample_root, tmp_path, ros_version):
    name = "sample-000_0"
    files = JrdbFolderSource(sample_root, name)
    bag = tmp_path / ("rec.bag" if ros_version == 1 else "rec")
    assert write_rosbag(bag, files, ros_version=ros_version) == 10
    rec = RosbagSource(bag, camera=files.camera, lidar_to_base=files.lidar_to_base, name=name)

    frames_a, frames_b = list(JrdbFolderSource(sample_root, name)), list(rec)
    assert [f.frame for f in frames_b] == [f.frame for f in frames_a]
    for a, b in zip(frames_a, frames_b, strict=True):
        np.testing.assert_array_equal(a.image, b.image)
        np.testing.assert_array_equal(
            a.points_base(files.lidar_to_base), b.points_base(rec.lidar_to_base)
        )
        assert a.timestamp == pytest.approx(b.timestamp, abs=1e-9)

    ta, _, da = _track(JrdbFolderSource(sample_root, name), files.seq)
    tb, _, db = _track(rec, files.seq)
    assert sum(int(d.has3d.sum()) for d in da) > 20  # real 3D detections were tracked
    assert len(np.unique(ta.ids)) >= 2
    np.testing.assert_array_equal(ta.frames, tb.frames)
    np.testing.assert_array_equal(ta.ids, tb.ids)
    np.testing.assert_array_equal(ta.boxes, tb.boxes)
    np.testing.assert_array_equal(ta.boxes2d, tb.boxes2d)

"""F-PointNet's JRDB frame adapter refuses a label_id that labels two objects of one frame."""

from __future__ import annotations

import json
import shutil

import pytest

from datamodules.frustum_frames import FrustumDataError, jrdb_frustum_frames
from datamodules.sample.config import SampleSetConfig
from datamodules.sample.generate import generate_sample_set

SEQ = "sample-000_0"


@pytest.fixture(scope="module")
def sample_root(tmp_path_factory):
    root = tmp_path_factory.mktemp("frustum_ids") / "jrdb"
    generate_sample_set(root, SampleSetConfig(sequences=1, frames=2, width=376))
    return root


def _duplicate_first_label(path, frame_key: str) -> str:
    """Give the second object of ``frame_key`` the first one's label_id; returns that id."""
    body = json.loads(path.read_text())
    objs = body["labels"][frame_key]
    assert len(objs) >= 2
    objs[1]["label_id"] = objs[0]["label_id"]
    path.write_text(json.dumps(body))
    return objs[0]["label_id"]


def test_clean_labels_pair_every_object_once(sample_root):
    frames = jrdb_frustum_frames(sample_root, [SEQ])
    assert len(frames) == 2
    for f in frames:
        assert len(set(f.identities.tolist())) == len(f.identities) > 0


@pytest.mark.parametrize(
    "labels,frame_key",
    [("labels_3d", "000001.pcd"), ("labels_2d_stitched", "000001.jpg")],
)
def test_a_duplicated_label_id_names_file_frame_and_id(sample_root, tmp_path, labels, frame_key):
    root = tmp_path / "jrdb"
    shutil.copytree(sample_root, root)
    path = root / "labels" / labels / f"{SEQ}.json"
    twice = _duplicate_first_label(path, frame_key)
    with pytest.raises(FrustumDataError) as err:
        jrdb_frustum_frames(root, [SEQ])
    msg = str(err.value)
    assert str(path) in msg and "frame 1" in msg and repr(twice) in msg and "label_id" in msg

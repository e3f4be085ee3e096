"""``jrmot-track raw`` refuses panoramas that the calibration does not describe (size, or no
stated size at all), instead of tracking with every 3D box metres off."""

from __future__ import annotations

import shutil

import cv2
import numpy as np
import pytest

from datamodules.sample.config import SampleSetConfig
from datamodules.sample.generate import generate_sample_set
from jrmot_train import track_raw
from tracking.geometry.projection import CylindricalCamera
from tracking.pipeline.panorama_check import (
    PanoramaCalibrationError,
    check_panorama_size,
    require_panorama_size_calibration,
)
from tracking.sources.frame import SourceError

SEQ = "sample-000_0"
MODEL_FREE = ["--detector", "labels", "--reid", "histogram", "--box3d", "centroid"]
MODEL_FREE += ["--fusion", "concat", "--appearance", "reid", "--device", "cpu"]


@pytest.fixture(scope="module")
def sample_root(tmp_path_factory):
    root = tmp_path_factory.mktemp("pano_check") / "jrdb"
    generate_sample_set(root, SampleSetConfig(sequences=1, frames=3, width=376))
    return root


def _copy(sample_root, tmp_path):
    root = tmp_path / "jrdb"
    shutil.copytree(sample_root, root)
    return root


def _run(root, out):
    return track_raw.main(["--root", str(root), "--sequences", SEQ, "--out", str(out), *MODEL_FREE])


def test_matching_size_runs(sample_root, tmp_path):
    assert _run(sample_root, tmp_path / "out") == 0
    assert (tmp_path / "out" / "tracks" / f"{SEQ}.npz").is_file()


def test_a_panorama_of_another_size_is_refused_naming_the_image(sample_root, tmp_path):
    root = _copy(sample_root, tmp_path)
    image = root / "images" / "image_stitched" / SEQ / "000001.jpg"
    bgr = cv2.imread(str(image))
    h, w = bgr.shape[:2]
    cv2.imwrite(str(image), cv2.resize(bgr, (w * 2, h * 2)))
    with pytest.raises(PanoramaCalibrationError) as err:
        _run(root, tmp_path / "out")
    msg = str(err.value)
    assert str(image) in msg and f"{2 * w}x{2 * h}" in msg and f"{w}x{h}" in msg
    assert isinstance(err.value, SourceError)  # a project error, whatever --on-bad-frame says


def test_a_calibration_without_the_panorama_size_is_refused(sample_root, tmp_path):
    root = _copy(sample_root, tmp_path)
    (root / "calibration" / "defaults.yaml").unlink()  # lidars.yaml still gives the lidars
    with pytest.raises(PanoramaCalibrationError, match=r"defaults\.yaml.*image\.width"):
        _run(root, tmp_path / "out")


def test_size_check_and_size_keys_name_what_is_wrong(tmp_path):
    cam = CylindricalCamera(width=40, height=10, focal_v=5.0, v0=5.0)
    check_panorama_size(np.zeros((10, 40, 3), np.uint8), cam, "a.jpg")
    with pytest.raises(PanoramaCalibrationError, match=r"a\.jpg.*40x11.*40x10"):
        check_panorama_size(np.zeros((11, 40, 3), np.uint8), cam, "a.jpg")
    (tmp_path / "defaults.yaml").write_text("image:\n  width: 40\n")
    with pytest.raises(PanoramaCalibrationError, match=r"defaults\.yaml: field 'image\.height'"):
        require_panorama_size_calibration(tmp_path)
    (tmp_path / "defaults.yaml").write_text("image:\n  width: 40\n  height: 10\n")
    assert require_panorama_size_calibration(tmp_path) == (40, 10)

"""Fusion feature cache, crops across the panorama seam, the identity batch sampler."""

import numpy as np
import pytest
import torch

from datamodules.fusion_features import (
    FeatureCache,
    FeatureCacheError,
    FPointNetShapeEncoder,
    FusionFeatureDataset,
    IdentityBatchSampler,
    cache_fusion_features,
    colour_histogram_encoder,
)
from models.fpointnet import build_fpointnet
from tests.test_frustum_dataset import synthetic_frame
from tracking.pipeline.crops import cut_crop


def test_crop_wraps_the_panorama_seam_and_clips_pinhole_boxes():
    img = np.arange(4 * 10 * 3, dtype=np.uint8).reshape(4, 10, 3)
    crop = cut_crop(img, [8, 1, 12, 3], wrap=True)
    np.testing.assert_array_equal(crop, img[1:3][:, [8, 9, 0, 1]])
    np.testing.assert_array_equal(cut_crop(img, [8, -2, 12, 3], wrap=False), img[0:3, 8:10])


def test_cache_round_trip_with_the_fpointnet_encoder(tmp_path):
    rng = np.random.default_rng(0)
    frames = []
    for i in range(3):
        f = synthetic_frame(rng, name=f"seq/{i:06d}")
        f.image = rng.integers(0, 255, (f.camera.height, f.camera.width, 3), dtype=np.uint8)
        frames.append(f)
    frames[2].identities[0] = ""  # unlabelled boxes are skipped
    torch.manual_seed(0)
    model = build_fpointnet(["pedestrian"], [[0.6, 0.5, 1.7]], num_object_points=32)
    enc = FPointNetShapeEncoder(model, num_points=64)
    cache = cache_fusion_features(frames, colour_histogram_encoder(4), enc)
    assert cache.f2d.shape == (11, 12) and cache.f3d.shape == (11, 256) and cache.has_3d.all()
    np.testing.assert_allclose(cache.f2d.reshape(11, 3, 4).sum(-1), 1.0, atol=1e-6)
    # repeatable: the same frame gives the same features
    np.testing.assert_array_equal(enc(frames[0]), enc(frames[0]))
    path = cache.save(tmp_path / "c.npz")
    again = FeatureCache.load(path)
    np.testing.assert_array_equal(again.f3d, cache.f3d)
    assert again.identity.tolist()[:4] == ["p0", "p1", "p2", "p3"]
    ds = FusionFeatureDataset(again)
    assert len(ds) == 11 and ds[0]["f2d"].shape == (12,)
    assert ds.labels[0] == ds.labels[4]  # the same identity in two frames


def test_bad_caches_name_the_field(tmp_path):
    np.savez(tmp_path / "bad.npz", f2d=np.zeros((2, 3)))
    with pytest.raises(FeatureCacheError, match="missing field"):
        FeatureCache.load(tmp_path / "bad.npz")
    c = FeatureCache(np.zeros((2, 3)), np.full((2, 2), np.nan), np.array(["a", "b"]),
                     np.array(["s/0", "s/1"]), np.array(["s", "s"]), np.ones(2, bool))  # fmt: skip
    c.save(tmp_path / "nan.npz")
    with pytest.raises(FeatureCacheError, match="field 'f3d' row 0 is not finite"):
        FeatureCache.load(tmp_path / "nan.npz")
    with pytest.raises(FileNotFoundError):
        FeatureCache.load(tmp_path / "none.npz")
    f = synthetic_frame(np.random.default_rng(0))
    with pytest.raises(FeatureCacheError, match="field 'image' is missing"):
        cache_fusion_features([f], colour_histogram_encoder(), lambda fr: np.zeros((4, 2)))


def test_identity_sampler_builds_p_by_k_batches_from_distinct_frames():
    labels = np.repeat(np.arange(6), 5)
    frames = np.tile(np.arange(5), 6)
    labels = np.append(labels, 99)  # seen once: never sampled
    frames = np.append(frames, 0)
    s = IdentityBatchSampler(labels, frames, p=3, k=4, seed=0)
    batches = list(s)
    assert len(batches) == 2
    seen = set()
    for b in batches:
        assert len(b) == 12
        lab = labels[b]
        assert len(set(lab.tolist())) == 3 and 99 not in lab
        for ident in set(lab.tolist()):
            rows = [i for i in b if labels[i] == ident]
            assert len(set(frames[rows].tolist())) == 4
        seen |= set(lab.tolist())
    assert seen == set(range(6))
    assert list(s) != batches  # a new order each epoch
    with pytest.raises(ValueError, match="need >= 2 identities"):
        IdentityBatchSampler(np.array([0, 0, 1]), np.array([0, 1, 0]))


def test_fusion_datamodule_names_a_model_missing_from_the_bundle(tmp_path):
    from datamodules.fusion_features import FusionDataModule
    from models.bundle import ExportArtifact, write_bundle

    cfg = {"class_names": ["pedestrian"], "size_clusters": [[0.6, 0.5, 1.7]], "width": 0.25,
           "num_object_points": 16, "feature_dim": 32}  # fmt: skip
    model = build_fpointnet(**cfg)
    write_bundle(
        tmp_path / "b", [ExportArtifact("fpointnet", "fpointnet", cfg, model.state_dict())]
    )
    dm = FusionDataModule(
        root=str(tmp_path), bundle_dir=str(tmp_path / "b"), cache_dir=str(tmp_path)
    )
    with pytest.raises(FeatureCacheError, match="the bundle has no 'reid' model"):
        dm.cache_path("train")
    hist = FusionDataModule(str(tmp_path), str(tmp_path / "b"), str(tmp_path), "colour_histogram")
    assert hist.cache_path("val").name.startswith("val-s1-") and "colour_histogram" in str(
        hist.cache_path("val")
    )
    with pytest.raises(ValueError, match="crop_encoder must be"):
        FusionDataModule(str(tmp_path), "b", "c", crop_encoder="sift")

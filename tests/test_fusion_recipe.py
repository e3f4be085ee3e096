"""The fusion recipe end to end on a tiny generated set: a bundle with (untrained) re-id and
F-PointNet models, the feature cache, fast_dev_run through Hydra, export, and a bundle that loads
all three models."""

import numpy as np
import torch

from models.bundle import ExportArtifact, load_bundle, write_bundle
from models.fpointnet import build_fpointnet
from models.reid import build_reid
from tests.test_fpointnet_recipe import compose_recipe, tiny_root  # noqa: F401 (fixture)

REID = {"backbone": "resnet18", "num_classes": 0, "num_stripes": 4, "local_dim": 32}
FPN = {"class_names": ["pedestrian"], "size_clusters": [[0.6, 0.5, 1.7]], "in_channels": 4,
       "num_object_points": 32, "feature_dim": 64, "width": 0.25}  # fmt: skip


def _bundle(path):
    torch.manual_seed(0)
    norm = {"mean": [0.485, 0.456, 0.406], "std": [0.229, 0.224, 0.225], "input_hw": [64, 32],
            "pixel_range": 255}  # fmt: skip
    write_bundle(
        path,
        [
            ExportArtifact("reid", "reid", REID, build_reid(**REID).state_dict(), norm),
            ExportArtifact(
                "fpointnet",
                "fpointnet",
                FPN,
                build_fpointnet(**FPN).state_dict(),
                {"num_points": 64, "min_points": 5},
                ("pedestrian",),
            ),  # fmt: skip
        ],
    )
    return path


def test_fusion_fast_dev_run_on_cached_features_export_and_bundle(tiny_root, tmp_path):  # noqa: F811
    from jrmot_train.train import train

    torch.set_num_threads(1)
    bundle_dir = _bundle(tmp_path / "bundle")
    cache_dir = tmp_path / "cache"
    overrides = [f"data.root={tiny_root}", f"data.bundle_dir={bundle_dir}",
                 f"data.cache_dir={cache_dir}", "data.p=4", "data.k=2"]  # fmt: skip
    cfg = compose_recipe("sample_fusion", tmp_path, overrides)
    metrics, objects = train(cfg)
    caches = sorted(p.name for p in cache_dir.glob("*.npz"))
    assert len(caches) == 2 and caches[0].startswith("train-") and caches[1].startswith("val-")
    assert np.isfinite(float(metrics["train/loss"]))
    for name in (
        "val/rank1",
        "val/mAP",
        "val/rank1_2d",
        "val/mAP_2d",
        "val/rank1_3d",
        "val/mAP_3d",
    ):
        assert 0.0 <= float(metrics[name]) <= 1.0, name
    # the tiny val split (one sequence, a few people) holds too little evidence for the
    # appearance fit: no val/llr_* metric rather than a wrong one (tests/test_fusion_calibration)
    assert not [k for k in objects["model"].export_metrics if "llr" in k]
    module = objects["model"].eval()
    assert module.net.dim_2d == 512 and module.net.dim_3d == 64  # resnet18 / F-PointNet features
    # a second setup reuses the cache instead of recomputing the features
    mtime = (cache_dir / caches[0]).stat().st_mtime_ns
    dm = objects["datamodule"].__class__(**{k: v for k, v in cfg.data.items() if k != "_target_"})
    dm.setup()
    assert (cache_dir / caches[0]).stat().st_mtime_ns == mtime

    write_bundle(bundle_dir, [module.export_artifact()])
    bundle = load_bundle(bundle_dir)
    assert sorted(bundle.entries) == ["fpointnet", "fusion", "reid"]
    fusion = bundle.model("fusion")
    f2d, f3d = torch.randn(5, 512), torch.randn(5, 64)
    with torch.no_grad():
        emb = fusion(f2d, f3d)
        torch.testing.assert_close(emb, module.net(f2d, f3d))
    np.testing.assert_allclose(emb.norm(dim=1).numpy(), 1.0, atol=1e-6)
    assert bundle.model("fpointnet").feature_dim == 64

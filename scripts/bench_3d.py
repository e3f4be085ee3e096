"""Benchmark of the 3D models on the generated sample set; prints one JSON object.

F-PointNet: AP at 3D / bird's-eye IoU 0.3 and 0.5, mean 3D IoU and segmentation accuracy on the
val split before and after a short CPU training (``--train-seconds``), and the training
throughput (frustums/s). Fusion: rank-1 / mAP of same-identity detections across val frames with
the fused embedding versus the 2D-only and 3D-only features. The 2D feature is the bundle's
re-id when ``--bundle`` holds one, else a colour histogram (the JSON says which).

    python scripts/bench_3d.py --root data/sample_jrdb [--bundle bundle] [--train-seconds 120]
    python scripts/bench_3d.py --caches <a --cache-out folder> [--fusion-residual none]
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np
import torch
import torch.nn.functional as F
from torch.utils.data import DataLoader

from datamodules.frustum import (
    FrustumDataset,
    JitterConfig,
    jrdb_frustum_frames,
)
from datamodules.fusion_features import (
    FeatureCache,
    FPointNetShapeEncoder,
    FusionFeatureDataset,
    IdentityBatchSampler,
    ReIDCropEncoder,
    cache_fusion_features,
    colour_histogram_encoder,
)
from models.fpointnet import FPointNetTargets, build_fpointnet, fpointnet_loss
from models.fpointnet.metrics import box_metrics
from models.fusion import build_fusion, cross_frame_retrieval
from models.losses import SemiHardTripletLoss
from tracking.io.jrdb.splits import read_split


def evaluate_fpointnet(model, dataset: FrustumDataset, batch_size: int = 64) -> dict:
    model.eval()
    pred, gt, score, ok, total = [], [], [], 0, 0
    with torch.no_grad():
        for b in DataLoader(dataset, batch_size=batch_size):
            out = model(b["points"], b["one_hot"])
            boxes, s = model.decode(out)
            pred.append(boxes.double().numpy())
            gt.append(b["box"].double().numpy())
            score.append(s.double().numpy())
            ok += int((out.seg_logits.argmax(2) == b["seg"]).sum())
            total += b["seg"].numel()
    m = box_metrics(np.concatenate(pred), np.concatenate(gt), np.concatenate(score), ok, total)
    return {k: (round(v, 4) if isinstance(v, float) else v) for k, v in m.as_dict().items()}


def train_fpointnet(model, dataset, seconds: float, batch_size: int, lr: float, seed: int) -> dict:
    opt = torch.optim.Adam(model.parameters(), lr=lr)
    loader = DataLoader(dataset, batch_size=batch_size, shuffle=True, drop_last=True,
                        generator=torch.Generator().manual_seed(seed))  # fmt: skip
    seen, steps, t0 = 0, 0, time.perf_counter()
    while time.perf_counter() - t0 < seconds:
        model.train()
        for b in loader:
            out = model(b["points"], b["one_hot"])
            target = FPointNetTargets(b["seg"], b["box"], b["size_class"])
            loss = fpointnet_loss(out, target, model.size_clusters, model.num_heading_bins)["loss"]
            opt.zero_grad()
            loss.backward()
            opt.step()
            seen += len(b["points"])
            steps += 1
            if time.perf_counter() - t0 >= seconds:
                break
    elapsed = time.perf_counter() - t0
    return {"seconds": round(elapsed, 1), "steps": steps, "frustums": seen,
            "frustums_per_s": round(seen / elapsed, 2), "last_loss": round(float(loss.detach()), 4)}  # fmt: skip


def train_fusion(train_cache, args) -> tuple:
    """The fusion MLP with the recipe's settings (conf/model/fusion.yaml, conf/data/
    sample_fusion.yaml; overridable on the command line), trained for ``args.fusion_epochs``."""
    torch.manual_seed(args.seed)
    train = FusionFeatureDataset(train_cache)
    residual = args.fusion_residual
    model = build_fusion(train_cache.f2d.shape[1], train_cache.f3d.shape[1],
                         out_dim=None if residual == "inputs" else 128, residual=residual)  # fmt: skip
    opt = torch.optim.Adam(model.parameters(), lr=args.fusion_lr, weight_decay=1e-5)
    loss_fn = SemiHardTripletLoss(margin=0.2, squared=True)
    sampler = IdentityBatchSampler(train.labels, train.frames, p=args.fusion_p, k=args.fusion_k,
                                   seed=args.seed)  # fmt: skip
    loader = DataLoader(train, batch_sampler=sampler)
    t0, steps = time.perf_counter(), 0
    for _ in range(args.fusion_epochs):
        model.train()
        for b in loader:
            loss, _ = loss_fn(model(b["f2d"], b["f3d"]), b["label"])
            opt.zero_grad()
            loss.backward()
            opt.step()
            steps += 1
    config = {"residual": residual, "p": args.fusion_p, "k": args.fusion_k, "lr": args.fusion_lr,
              "weight_decay": 1e-5, "margin": 0.2, "squared": True}  # fmt: skip
    return model.eval(), {"epochs": args.fusion_epochs, "steps": steps, "config": config,
                          "seconds": round(time.perf_counter() - t0, 1)}  # fmt: skip


def retrieval(model, cache) -> dict:
    """rank-1 / mAP across frames of the fused embedding and of each input alone."""
    ds = FusionFeatureDataset(cache)
    with torch.no_grad():
        fused = model(torch.from_numpy(cache.f2d), torch.from_numpy(cache.f3d)).numpy()
    feats = {
        "fused": fused,
        "2d_only": F.normalize(torch.from_numpy(cache.f2d), dim=1).numpy(),
        "3d_only": F.normalize(torch.from_numpy(cache.f3d), dim=1).numpy(),
    }
    result = {}
    for name, f in feats.items():
        r = cross_frame_retrieval(f, ds.labels, ds.frames, ds.sequences)
        result[name] = {"rank1": round(r.rank1, 4), "mAP": round(r.mAP, 4),
                        "num_queries": r.num_queries}  # fmt: skip
    return result


def fusion_scores(caches: dict, args) -> dict:
    """Train the fusion on the train split's cache, score it on every eval split's."""
    train_cache = caches[args.fusion_train_split]
    fusion, fusion_training = train_fusion(train_cache, args)
    eval_splits = [x for x in args.fusion_eval_split.split(",") if x]
    scores = {split: {"detections": len(caches[split].f2d), **retrieval(fusion, caches[split])}
              for split in eval_splits}  # fmt: skip
    return {"f2d_dim": int(train_cache.f2d.shape[1]), "f3d_dim": int(train_cache.f3d.shape[1]),
            "train_split": args.fusion_train_split, "training": fusion_training,
            "retrieval": scores}  # fmt: skip


def fusion_only(args) -> int:
    """The fusion part alone, on caches a ``--cache-out`` run saved (same F-PointNet, same re-id)."""
    splits = dict.fromkeys([args.fusion_train_split, *args.fusion_eval_split.split(",")])
    caches = {}
    for split in filter(None, splits):
        path = args.caches / f"{split}.npz"
        if not path.is_file():
            raise FileNotFoundError(
                f"bench_3d --caches: no feature cache for split {split}: {path}"
            )
        caches[split] = FeatureCache.load(path)
    print(json.dumps({"caches": str(args.caches), "fusion": fusion_scores(caches, args),
                      "threads": args.threads}, indent=2))  # fmt: skip
    return 0


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--root", default="data/sample_jrdb")
    ap.add_argument("--bundle", default=None, help="bundle with a `reid` model for f2D")
    ap.add_argument("--train-seconds", type=float, default=120.0)
    ap.add_argument("--fusion-epochs", type=int, default=30)
    ap.add_argument("--fusion-residual", default="inputs", choices=("none", "inputs"))
    ap.add_argument("--fusion-p", type=int, default=32, help="identities per fusion batch")
    ap.add_argument("--fusion-k", type=int, default=4, help="detections per identity")
    ap.add_argument("--fusion-lr", type=float, default=1e-4)
    ap.add_argument(
        "--caches",
        type=Path,
        default=None,
        help="reuse the <split>.npz feature caches a --cache-out run saved (skips F-PointNet)",
    )
    ap.add_argument("--num-points", type=int, default=256)
    ap.add_argument("--num-object-points", type=int, default=128)
    ap.add_argument("--width", type=float, default=0.25, help="F-PointNet channel multiplier")
    ap.add_argument("--batch-size", type=int, default=32)
    ap.add_argument("--frame-stride", type=int, default=1)
    ap.add_argument("--max-frames", type=int, default=None)
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--fusion-train-split", default="train", help="split the fusion MLP trains on")
    ap.add_argument("--fusion-eval-split", default="val,test",
                    help="comma-separated splits its retrieval is scored on")  # fmt: skip
    ap.add_argument(
        "--cache-out", type=Path, default=None, help="also save the feature caches here"
    )
    args = ap.parse_args(argv)
    torch.set_num_threads(args.threads)
    torch.manual_seed(args.seed)
    if args.caches is not None:
        return fusion_only(args)

    def frames(split: str):
        fr = jrdb_frustum_frames(args.root, read_split(args.root, split), ("pedestrian",),
                                 args.frame_stride, with_images=True)  # fmt: skip
        return fr if args.max_frames is None else fr[: args.max_frames]

    train_frames, val_frames = frames("train"), frames("val")
    train_ds = FrustumDataset(train_frames, 1, args.num_points, 4, 5, JitterConfig(), args.seed)
    val_ds = FrustumDataset(val_frames, 1, args.num_points, 4, 5, None, args.seed)
    clusters = train_ds.mean_sizes(["pedestrian"])
    model = build_fpointnet(["pedestrian"], clusters, in_channels=4, width=args.width,
                            num_object_points=args.num_object_points)  # fmt: skip
    before = evaluate_fpointnet(model, val_ds)
    training = train_fpointnet(
        model, train_ds, args.train_seconds, args.batch_size, 1e-3, args.seed
    )
    after = evaluate_fpointnet(model, val_ds)

    if args.bundle and (Path(args.bundle) / "manifest.json").is_file():
        from models.bundle import load_bundle

        bundle = load_bundle(args.bundle)
        crops = ReIDCropEncoder(bundle.model("reid"), bundle.entries["reid"].normalisation)
        f2d_name = "reid (bundle)"
    else:
        crops, f2d_name = colour_histogram_encoder(), "colour histogram (no re-id bundle given)"
    shape = FPointNetShapeEncoder(model, args.num_points, 5, args.seed)
    t0 = time.perf_counter()
    by_split = {"train": train_frames, "val": val_frames}
    eval_splits = [x for x in args.fusion_eval_split.split(",") if x]
    for split in (args.fusion_train_split, *eval_splits):
        if split not in by_split:
            by_split[split] = frames(split)
    caches = {split: cache_fusion_features(by_split[split], crops, shape)
              for split in dict.fromkeys([args.fusion_train_split, *eval_splits])}  # fmt: skip
    cache_s = time.perf_counter() - t0
    if args.cache_out is not None:
        for split, cache in caches.items():
            cache.save(args.cache_out / f"{split}.npz")

    print(json.dumps({
        "data": {"root": args.root, "train_frustums": len(train_ds), "val_frustums": len(val_ds),
                 "train_skipped": train_ds.skipped, "val_skipped": val_ds.skipped,
                 "num_points": args.num_points},
        "fpointnet_config": {"width": args.width, "num_object_points": args.num_object_points,
                             "batch_size": args.batch_size, "lr": 1e-3},
        "fpointnet": {"untrained": before, "trained": after, "training": training},
        "fusion": {"f2d": f2d_name, "feature_cache_seconds": round(cache_s, 1),
                   **fusion_scores(caches, args)},
        "threads": args.threads,
    }, indent=2))  # fmt: skip
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

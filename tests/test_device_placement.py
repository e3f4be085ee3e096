"""Every stage of the detection block (detector, re-id, F-PointNet, fusion) runs on the device
build_block is given: its model's parameters and its input tensors live there, its outputs come
back as numpy on the CPU.

There is no GPU here, so the GPU case runs under ``FakeCuda``: a torch function mode in which
"cuda" tensors are CPU tensors the mode remembers as being on cuda. It answers ``.device`` /
``.is_cuda`` for them, and raises as real CUDA does on an op that mixes cuda and CPU tensors or
on ``.numpy()`` of a cuda tensor. A stage that forgets the device therefore fails here.

The jrdb_* training recipes take the GPU when one is present (accelerator auto) and fall back to
the CPU here.
"""

from __future__ import annotations

import weakref
from collections import defaultdict
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import torch
from hydra.utils import instantiate
from lightning.pytorch.accelerators import CPUAccelerator, CUDAAccelerator
from torch.overrides import TorchFunctionMode
from torch.utils._pytree import tree_flatten, tree_map

from models.bundle import ExportArtifact, write_bundle
from models.registry import build_model
from models.stages import build_block, resolve_device
from tests.test_framework_helpers import CONF_DIR, compose_config
from tracking.geometry.projection import CylindricalCamera
from tracking.pipeline.stages import StageTimer

CUDA = torch.device("cuda")
CPU = torch.device("cpu")
CAMERA = CylindricalCamera(width=720, height=120, focal_v=90.0, v0=60.0)


class FakeCuda(TorchFunctionMode):
    """CUDA placement semantics on CPU storage (see the module docstring)."""

    def __init__(self) -> None:
        super().__init__()
        self._on_cuda: dict[int, weakref.ref[torch.Tensor]] = {}

    def on_cuda(self, t: Any) -> bool:
        ref = self._on_cuda.get(id(t))
        return ref is not None and ref() is t

    def mark(self, t: Any) -> Any:
        if isinstance(t, torch.Tensor):
            self._on_cuda[id(t)] = weakref.ref(t)
        return t

    def device_of(self, t: torch.Tensor) -> torch.device:
        return CUDA if self.on_cuda(t) else CPU

    def __torch_function__(self, func, types, args=(), kwargs=None):
        kwargs = dict(kwargs or {})
        if func == torch.Tensor.device.__get__:
            return self.device_of(args[0])
        if func == torch.Tensor.is_cuda.__get__:
            return self.on_cuda(args[0])
        if func in (torch.Tensor.numpy, torch.Tensor.__array__) and self.on_cuda(args[0]):
            raise TypeError("can't convert cuda:0 device type tensor to numpy (FakeCuda)")
        if func is torch.Tensor.to:
            return self._to(args[0], *args[1:], **kwargs)
        if func is torch.Tensor.cpu:
            return args[0].clone() if self.on_cuda(args[0]) else args[0]
        if func is torch.Tensor.cuda:
            return self.mark(args[0].clone())
        to_cuda = False
        if kwargs.get("device") is not None:  # factories: torch.zeros(..., device=...)
            to_cuda = torch.device(kwargs["device"]).type == "cuda"
            kwargs["device"] = CPU
        tensors = [t for t in tree_flatten((args, kwargs))[0] if isinstance(t, torch.Tensor)]
        cuda_in = any(self.on_cuda(t) for t in tensors)
        # as on a GPU, CPU scalars (0-dim) may join cuda tensors, nothing else may
        if cuda_in and any(t.dim() > 0 and not self.on_cuda(t) for t in tensors):
            raise RuntimeError(f"Expected all tensors to be on the same device (FakeCuda): {func}")
        out = func(*args, **kwargs)
        if to_cuda or cuda_in:
            tree_map(self.mark, out)
        return out

    def _to(self, src: torch.Tensor, *args, **kwargs) -> torch.Tensor:
        device, dtype, _, _ = torch._C._nn._parse_to(*args, **kwargs)
        if args and isinstance(args[0], torch.Tensor):  # .to(other): other's dtype and device
            device = self.device_of(args[0])
        out = src.to(dtype=dtype) if dtype is not None else src
        if device is None:  # a dtype change keeps the device
            return self.mark(out) if self.on_cuda(src) else out
        out = out.clone() if out is src else out  # a move is a copy
        return self.mark(out) if device.type == "cuda" else out


@pytest.fixture
def fake_cuda(monkeypatch):
    """torch sees one (fake) GPU: is_available, synchronize, Module.to(cuda) and tensors."""
    mode = FakeCuda()
    module_to = torch.nn.Module.to

    def to(self, *args, **kwargs):
        device, dtype, _, _ = torch._C._nn._parse_to(*args, **kwargs)
        out = module_to(self, dtype) if dtype is not None else self
        if device is not None and device.type == "cuda":
            for t in [*self.parameters(), *self.buffers()]:
                mode.mark(t)
        return out

    monkeypatch.setattr(torch.cuda, "is_available", lambda: True)
    monkeypatch.setattr(torch.cuda, "synchronize", lambda device=None: None)
    monkeypatch.setattr(torch.nn.Module, "to", to)
    with mode:
        yield mode


class Recorder(torch.nn.Module):
    """Wraps a stage's model: each forward logs the devices of its tensor inputs and of the
    model's parameters under the stage's name; attributes fall through to the model."""

    def __init__(self, inner: torch.nn.Module, stage: str, log: dict[str, dict[str, set]]):
        super().__init__()
        self.inner, self.stage, self.log = inner, stage, log

    def __getattr__(self, name: str) -> Any:
        try:
            return super().__getattr__(name)
        except AttributeError:
            return getattr(self.inner, name)

    def forward(self, *args, **kwargs):
        leaves = tree_flatten((args, kwargs))[0]
        entry = self.log[self.stage]
        entry["inputs"] |= {t.device.type for t in leaves if isinstance(t, torch.Tensor)}
        entry["params"] |= {p.device.type for p in self.inner.parameters()}
        return self.inner(*args, **kwargs)


def _full_tiny_bundle(directory: Path) -> Path:
    """detector + reid + fpointnet + fusion, each as small as its builder allows."""
    torch.manual_seed(0)
    det_cfg = {
        "family": "yolo",
        "weights": None,
        "input_size": [64, 64],
        "score_thresh": 0.0,
        "max_detections": 4,
    }
    reid_cfg = {"backbone": "mobilenet_v2", "num_classes": 0, "num_stripes": 4, "local_dim": 8}
    fp_cfg = {
        "class_names": ["pedestrian"],
        "size_clusters": [[0.6, 0.6, 1.7]],
        "num_object_points": 64,
        "feature_dim": 32,
        "width": 0.25,
        "in_channels": 4,
    }
    reid = build_model("reid", reid_cfg).eval()
    with torch.no_grad():
        dim_2d = int(reid(torch.zeros(1, 3, 64, 32)).global_features.shape[1])
    fusion_cfg = {"dim_2d": dim_2d, "dim_3d": 32, "hidden": [16, 16], "out_dim": 8}
    models: dict[str, tuple[dict[str, Any], torch.nn.Module, dict[str, Any]]] = {
        "detector": (det_cfg, build_model("detector", det_cfg), {"tiling": {"tile_width": 240}}),
        "reid": (reid_cfg, reid, {"input_hw": [64, 32]}),
        "fpointnet": (fp_cfg, build_model("fpointnet", fp_cfg), {"num_points": 128}),
        "fusion": (fusion_cfg, build_model("fusion", fusion_cfg), {}),
    }
    artifacts = [
        ExportArtifact(kind, kind, cfg, model.state_dict(), norm, ("pedestrian",), {})
        for kind, (cfg, model, norm) in models.items()
    ]
    return write_bundle(directory, artifacts)


@pytest.fixture(scope="module")
def bundle_dir(tmp_path_factory) -> Path:
    return _full_tiny_bundle(tmp_path_factory.mktemp("device") / "bundle")


def _frame() -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(0)
    # people-sized clumps all around the robot, so that most 2D boxes hold enough points
    points = np.column_stack(
        [rng.uniform(-6, 6, (20000, 2)), rng.uniform(-0.5, 1.5, 20000), rng.uniform(0, 255, 20000)]
    )
    image = rng.integers(0, 255, (CAMERA.height, CAMERA.width, 3), dtype=np.uint8)
    return image, points


def _run_recorded(block) -> tuple[dict[str, dict[str, set]], Any]:
    log: dict[str, dict[str, set]] = defaultdict(lambda: {"inputs": set(), "params": set()})
    block.detector.model = Recorder(block.detector.model, "detector", log)
    block.appearance_encoder.model = Recorder(block.appearance_encoder.model, "reid", log)
    block.box_estimator.model = Recorder(block.box_estimator.model, "fpointnet", log)
    block.fusion.model = Recorder(block.fusion.model, "fusion", log)
    image, points = _frame()
    out = block(image, points, CAMERA, StageTimer(), where="device", frame=0)
    return dict(log), out


def _assert_every_stage_on(log: dict[str, dict[str, set]], device: str, out) -> None:
    assert set(log) == {"detector", "reid", "fpointnet", "fusion"}
    for stage, seen in log.items():
        assert seen == {"inputs": {device}, "params": {device}}, stage
    assert len(out.boxes2d) > 0 and np.isfinite(out.boxes3d).all(axis=1).any()
    for arr in (out.boxes2d, out.boxes3d, out.features):
        assert isinstance(arr, np.ndarray)


def test_every_stage_runs_on_the_cpu(bundle_dir):
    block = build_block(bundle_dir, device="cpu", score_threshold=0.0)
    log, out = _run_recorded(block)
    _assert_every_stage_on(log, "cpu", out)


def test_every_stage_runs_on_the_gpu_it_is_given(bundle_dir, fake_cuda):
    block = build_block(bundle_dir, device=torch.device("cuda"), score_threshold=0.0)
    log, out = _run_recorded(block)
    _assert_every_stage_on(log, "cuda", out)
    assert out.features.dtype == np.float32


def test_auto_picks_the_gpu_torch_sees(fake_cuda):
    assert resolve_device("auto") == CUDA


def test_fake_cuda_catches_a_forgotten_move_and_a_numpy_of_a_gpu_tensor(fake_cuda):
    # the emulator itself: without these the placement tests above could not fail
    layer = torch.nn.Linear(3, 2).to(CUDA)
    assert next(layer.parameters()).device == CUDA
    with torch.no_grad():
        with pytest.raises(RuntimeError, match="same device"):
            layer(torch.zeros(4, 3))
        y = layer(torch.zeros(4, 3).to(CUDA))
        assert y.device == CUDA and y.float().permute(1, 0).is_cuda
        with pytest.raises(TypeError, match="numpy"):
            y.numpy()
        assert y.cpu().device == CPU and y.cpu().numpy().shape == (4, 2)


JRDB_RECIPES = sorted(p.stem for p in (CONF_DIR / "experiment").glob("jrdb_*.yaml"))


def test_there_are_jrdb_recipes():
    assert len(JRDB_RECIPES) >= 6 and "jrdb_reid" in JRDB_RECIPES


@pytest.mark.parametrize("recipe", JRDB_RECIPES)
def test_jrdb_recipe_takes_the_gpu_when_present_else_the_cpu(tmp_path, recipe):
    cfg = compose_config(tmp_path, [f"experiment={recipe}"])
    assert cfg.trainer.accelerator == "auto" and cfg.trainer.devices == 1
    assert "precision" not in cfg.trainer  # 32-bit unless trainer=gpu asks for 16-mixed
    gpu = compose_config(tmp_path, [f"experiment={recipe}", "trainer=gpu"])
    assert (gpu.trainer.accelerator, gpu.trainer.precision) == ("auto", "16-mixed")
    ddp = compose_config(tmp_path, [f"experiment={recipe}", "trainer=ddp"])
    assert (ddp.trainer.strategy, ddp.trainer.devices, ddp.trainer.precision) == (
        "ddp",
        4,
        "16-mixed",
    )
    forced = compose_config(tmp_path, [f"experiment={recipe}", "trainer.accelerator=cpu"])
    assert forced.trainer.accelerator == "cpu"
    trainer = instantiate(
        cfg.trainer,
        logger=False,
        enable_checkpointing=False,
        enable_progress_bar=False,
        enable_model_summary=False,
    )
    expected = CUDAAccelerator if torch.cuda.is_available() else CPUAccelerator
    assert isinstance(trainer.accelerator, expected) and trainer.num_devices == 1

"""models.weights.read_state_dict: the one reader of weights files (offline, tiny tensors)."""

from __future__ import annotations

import pytest
import torch
from safetensors.torch import save_file

from models.fpointnet import build_fpointnet
from models.fusion import build_fusion
from models.weights import WeightsError, read_state_dict


def _state() -> dict[str, torch.Tensor]:
    return {"a.weight": torch.arange(6.0).view(2, 3), "a.bias": torch.tensor([1, 2])}


def _same(got: dict[str, torch.Tensor], want: dict[str, torch.Tensor]) -> None:
    assert sorted(got) == sorted(want)
    for key, value in want.items():
        assert torch.equal(got[key], value), key


def test_every_format_gives_the_same_state_dict(tmp_path) -> None:
    state = _state()
    save_file(state, str(tmp_path / "w.safetensors"))
    torch.save(state, tmp_path / "w.pt")
    torch.save(state, tmp_path / "w.pth")
    # a Lightning checkpoint nests the module's state dict beside plain bookkeeping
    torch.save({"epoch": 3, "global_step": 7, "state_dict": state}, tmp_path / "w.ckpt")
    torch.save({"model": state, "epoch": 1}, tmp_path / "release.pt")
    for name in ("w.safetensors", "w.pt", "w.pth", "w.ckpt", "release.pt"):
        _same(read_state_dict(tmp_path / name), state)


def test_bad_files_name_the_file(tmp_path) -> None:
    with pytest.raises(FileNotFoundError, match=r"absent\.pt: weights file not found"):
        read_state_dict(tmp_path / "absent.pt")
    (tmp_path / "junk.safetensors").write_bytes(b"not safetensors")
    with pytest.raises(WeightsError, match=r"junk\.safetensors: not a readable safetensors"):
        read_state_dict(tmp_path / "junk.safetensors")
    (tmp_path / "junk.pt").write_bytes(b"not a torch file")
    with pytest.raises(WeightsError, match=r"junk\.pt: not a torch state dict"):
        read_state_dict(tmp_path / "junk.pt")
    torch.save([torch.zeros(1)], tmp_path / "list.pt")
    with pytest.raises(WeightsError, match=r"list\.pt: expected a state dict, got list"):
        read_state_dict(tmp_path / "list.pt")
    torch.save({"w": torch.zeros(1), "step": 3}, tmp_path / "mixed.pt")
    with pytest.raises(
        WeightsError, match=r"mixed\.pt: 1 entries are not tensors, e.g. \['step'\]"
    ):
        read_state_dict(tmp_path / "mixed.pt")


class _Pickled:
    pass


def test_arbitrary_pickles_are_refused(tmp_path) -> None:
    torch.save({"state_dict": {"w": torch.zeros(1)}, "extra": _Pickled()}, tmp_path / "full.ckpt")
    with pytest.raises(WeightsError, match=r"full\.ckpt: .*weights_only=True.*jrmot-export"):
        read_state_dict(tmp_path / "full.ckpt")


def test_builders_load_through_it(tmp_path) -> None:
    torch.manual_seed(0)
    fusion = build_fusion(dim_2d=4, dim_3d=3, hidden=(8, 8), out_dim=5)
    save_file(fusion.state_dict(), str(tmp_path / "fusion.safetensors"))
    torch.save({"state_dict": fusion.state_dict()}, tmp_path / "fusion.ckpt")
    for name in ("fusion.safetensors", "fusion.ckpt"):
        again = build_fusion(dim_2d=4, dim_3d=3, hidden=(8, 8), out_dim=5, weights=tmp_path / name)
        _same(again.state_dict(), fusion.state_dict())
    args = {"class_names": ["pedestrian"], "size_clusters": [[0.5, 0.5, 1.7]], "width": 0.25}
    fpn = build_fpointnet(**args)
    torch.save(fpn.state_dict(), tmp_path / "fpn.pt")
    _same(build_fpointnet(**args, weights=tmp_path / "fpn.pt").state_dict(), fpn.state_dict())
    with pytest.raises(FileNotFoundError, match=r"nope\.pt"):
        build_fpointnet(**args, weights=tmp_path / "nope.pt")


def test_sha256_of_matches_hashlib_on_a_multi_chunk_file(tmp_path) -> None:
    import hashlib

    from models.weights import sha256_of

    data = bytes(range(256)) * 9000  # over two 1 MiB chunks
    (tmp_path / "blob").write_bytes(data)
    assert sha256_of(tmp_path / "blob") == hashlib.sha256(data).hexdigest()

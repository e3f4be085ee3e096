"""The layer contract of docs/ARCHITECTURE.md, read off the source: every import statement in
the project's four packages (module level and inside functions alike) points to its own layer or
a lower one, and each layer stays inside its third-party budget."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
# lower index = lower floor; a module may import its own floor and the ones below it
LAYERS = ("tracking", "models", "datamodules", "jrmot_train")
# third-party packages a floor may not import (nor may any floor below it)
FORBIDDEN = {
    "tracking": {"torch", "torchvision", "lightning", "hydra", "omegaconf", "safetensors"},
    "models": {"lightning", "hydra", "omegaconf"},
    "datamodules": {"hydra", "omegaconf"},
    "jrmot_train": set(),
}


def imports_of(path: Path, root: Path = ROOT) -> list[tuple[int, str]]:
    """(line, absolute module name) of every import in the file; relative imports resolved."""
    tree = ast.parse(path.read_text(), filename=str(path))
    package = path.relative_to(root).with_suffix("").parts[:-1]
    out: list[tuple[int, str]] = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out += [(node.lineno, a.name) for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package[: len(package) - node.level + 1]
                out.append((node.lineno, ".".join([*base, node.module or ""]).rstrip(".")))
            elif node.module:
                out.append((node.lineno, node.module))
    return out


def violations(root: Path = ROOT) -> list[str]:
    found = []
    for floor, layer in enumerate(LAYERS):
        banned = set().union(*(FORBIDDEN[lay] for lay in LAYERS[floor:]))
        for path in sorted((root / layer).rglob("*.py")):
            for line, mod in imports_of(path, root):
                top = mod.split(".")[0]
                where = f"{path.relative_to(root)}:{line} imports {mod}"
                if top in LAYERS and LAYERS.index(top) > floor:
                    found.append(f"{where} (layer {top} is above {layer})")
                elif top in banned:
                    found.append(f"{where} ({layer} may not depend on {top})")
    return found


def test_imports_run_one_way():
    assert violations() == []


def test_the_check_catches_an_upward_and_a_banned_import(tmp_path):
    for layer in LAYERS:
        (tmp_path / layer).mkdir()
    (tmp_path / "tracking" / "a.py").write_text("def f():\n    from models.bundle import x\n")
    (tmp_path / "models" / "b.py").write_text("import lightning.pytorch as pl\n")
    (tmp_path / "datamodules" / "c.py").write_text("from tracking.io import kitti\nimport torch\n")
    got = violations(tmp_path)
    assert got == [
        "tracking/a.py:2 imports models.bundle (layer models is above tracking)",
        "models/b.py:1 imports lightning.pytorch (models may not depend on lightning)",
    ]


@pytest.mark.parametrize("layer", LAYERS)
def test_every_layer_is_a_package(layer):
    assert (ROOT / layer / "__init__.py").is_file()

"""List the functions longer than a limit in the four packages (for the one-job-per-part review).

    python scripts/long_functions.py [LIMIT]      # default 80 lines, longest first

Lines are counted from ``def`` to the function's last line, docstring and comments included;
nested functions and methods are listed under their dotted name.
"""

from __future__ import annotations

import ast
import sys
from pathlib import Path

PACKAGES = ("tracking", "models", "datamodules", "jrmot_train")


def long_functions(root: Path, limit: int) -> list[tuple[int, str, str]]:
    """(lines, "path:line", qualified name) of each function over ``limit`` lines."""
    rows = []

    def walk(node: ast.AST, path: Path, prefix: str) -> None:
        for child in ast.iter_child_nodes(node):
            if isinstance(child, ast.FunctionDef | ast.AsyncFunctionDef):
                n = (child.end_lineno or child.lineno) - child.lineno + 1
                if n > limit:
                    rows.append((n, f"{path}:{child.lineno}", prefix + child.name))
                walk(child, path, prefix + child.name + ".")
            elif isinstance(child, ast.ClassDef):
                walk(child, path, prefix + child.name + ".")

    for pkg in PACKAGES:
        for path in sorted((root / pkg).rglob("*.py")):
            walk(ast.parse(path.read_text(), str(path)), path.relative_to(root), "")
    return sorted(rows, reverse=True)


if __name__ == "__main__":
    limit = int(sys.argv[1]) if len(sys.argv) > 1 else 80
    for n, where, name in long_functions(Path(__file__).resolve().parents[1], limit):
        print(f"{n:4d}  {where:50s} {name}")

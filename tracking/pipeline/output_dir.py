"""A ``jrmot-track`` run's output folder: staged beside ``--out``, swapped in whole at the end.

A run writes into a fresh staging folder next to ``--out`` (``.<name>.staging-<random>``, the
same filesystem, so the final rename is atomic) together with ``run_manifest.json``: the
command line, every setting, the tracker preset, the bundle (path and the sha256 of its
``manifest.json``), the versions and the times. Only once the whole run has succeeded is the
staging folder renamed to ``--out``, replacing an earlier run there. So ``--out`` always holds
exactly one run's results, never old and new files mixed:

* a failed run leaves ``--out`` as it was; its partial results stay in the staging folder
  (named in the log, manifest ``"status": "failed"``), or the staging folder is removed when
  nothing but the manifest was written;
* an existing ``--out`` is replaced only when it is empty or an earlier ``jrmot-track`` output
  (its ``run_manifest.json`` says so); any other non-empty folder is refused before the run
  starts, so a mistyped ``--out`` never deletes someone's files.
"""

from __future__ import annotations

import argparse
import contextlib
import hashlib
import json
import logging
import os
import platform
import shlex
import shutil
import sys
import tempfile
from collections.abc import Callable, Sequence
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

log = logging.getLogger(__name__)

MANIFEST_NAME = "run_manifest.json"
TOOL = "jrmot-track"

OUT_HELP = (
    "output folder. The run is written to a staging folder beside it and swapped in whole "
    "once it has succeeded (with run_manifest.json: command line, settings, preset, bundle "
    "sha256, versions, times); an earlier jrmot-track output there is replaced, any other "
    "non-empty folder is refused, and a failed run leaves it untouched"
)


class OutputDirError(ValueError):
    """An ``--out`` that cannot take this run's results (names the folder and why)."""


def run_record(mode: str, argv: Sequence[str], args: argparse.Namespace) -> dict[str, Any]:
    """What ``run_manifest.json`` records of a run, before its times and status."""
    settings = {k: _jsonable(v) for k, v in sorted(vars(args).items())}
    bundle = getattr(args, "bundle", None)
    return {
        "tool": TOOL,
        "mode": mode,
        "argv": list(argv),
        "command_line": f"{TOOL} {mode} {shlex.join(argv)}".strip(),
        "process_argv": list(sys.argv),
        "cwd": os.getcwd(),
        "settings": settings,
        "preset": settings.get("preset"),
        "overrides": settings.get("set", []),
        "bundle": None if bundle is None else _bundle_record(Path(bundle)),
        "versions": _versions(),
    }


def run_into_out(
    args: argparse.Namespace,
    argv: Sequence[str],
    mode: str,
    run: Callable[[argparse.Namespace], int],
) -> int:
    """``run(args)`` with ``args.out`` pointing at a staging folder; on success the staging folder
    replaces the real ``--out`` (``args.out`` is restored either way). Returns ``run``'s code."""
    out = Path(args.out)
    with staged_output(out, run_record(mode, argv, args)) as staging:
        # args.final_out: where the results will be, for messages that name a file there
        args.out, args.final_out = staging, out
        try:
            code = run(args)
        finally:
            args.out = out
    print(f"results in {out} ({MANIFEST_NAME} records the run)")
    return code


@contextlib.contextmanager
def staged_output(out: Path, record: dict[str, Any]):
    """Yield a fresh staging folder beside ``out``; swap it in as ``out`` when the block
    succeeds, keep ``out`` untouched when it raises (see the module docstring)."""
    out = Path(os.path.abspath(out))
    require_replaceable(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    staging = Path(tempfile.mkdtemp(prefix=f".{out.name}.staging-", dir=out.parent))
    os.chmod(staging, 0o777 & ~_umask())  # mkdtemp's 0700 -> what a plain mkdir gives
    manifest = {**record, "output": str(out), "started_utc": _now(), "status": "running"}
    _write_manifest(staging, manifest)
    try:
        yield staging
    except BaseException as err:
        manifest.update(status="failed", finished_utc=_now(), error=f"{type(err).__name__}: {err}")
        _write_manifest(staging, manifest)
        if [p.name for p in staging.iterdir()] == [MANIFEST_NAME]:
            shutil.rmtree(staging, ignore_errors=True)
        else:
            log.warning("run failed: %s left untouched, partial results in %s", out, staging)
        raise
    manifest.update(status="complete", finished_utc=_now())
    _write_manifest(staging, manifest)
    swap_in(staging, out)


def require_replaceable(out: Path) -> None:
    """``OutputDirError`` unless ``out`` is absent, an empty folder or an earlier jrmot-track
    output (a folder whose ``run_manifest.json`` names the tool)."""
    if not out.exists():
        return
    if not out.is_dir():
        raise OutputDirError(f"{out}: --out is a file, not a folder")
    if not any(out.iterdir()):
        return
    manifest = out / MANIFEST_NAME
    try:
        tool = json.loads(manifest.read_text()).get("tool")
    except (OSError, ValueError, AttributeError):
        tool = None
    if tool != TOOL:
        raise OutputDirError(
            f"{out}: --out is a non-empty folder that is not an earlier {TOOL} output "
            f"(no {MANIFEST_NAME} naming {TOOL}); refusing to replace it: choose a new or "
            "empty --out, or remove the folder"
        )


def swap_in(staging: Path, out: Path) -> None:
    """Rename ``staging`` to ``out``; an existing ``out`` is first renamed aside, then deleted
    (a crash between the renames leaves both folders whole beside ``out``)."""
    old = None
    if out.exists():
        old = Path(tempfile.mkdtemp(prefix=f".{out.name}.old-", dir=out.parent))
        os.rmdir(old)
        os.replace(out, old)
    os.replace(staging, out)
    if old is not None:
        shutil.rmtree(old, ignore_errors=True)


def _write_manifest(folder: Path, manifest: dict[str, Any]) -> None:
    tmp = folder / f".{MANIFEST_NAME}.tmp"
    tmp.write_text(json.dumps(manifest, indent=2, sort_keys=False) + "\n")
    os.replace(tmp, folder / MANIFEST_NAME)


def _bundle_record(bundle: Path) -> dict[str, Any]:
    manifest = bundle / "manifest.json"
    sha = hashlib.sha256(manifest.read_bytes()).hexdigest() if manifest.is_file() else None
    return {"path": str(bundle.absolute()), "manifest_sha256": sha}


def _versions() -> dict[str, str | None]:
    from importlib.metadata import PackageNotFoundError, version

    out: dict[str, str | None] = {"python": platform.python_version()}
    for name in ("jrmot", "numpy", "torch", "lightning"):
        module = sys.modules.get(name)
        try:
            out[name] = version(name)
        except PackageNotFoundError:
            out[name] = getattr(module, "__version__", None)
    return out


def _jsonable(value: Any) -> Any:
    if value is None or isinstance(value, bool | int | float | str):
        return value
    if isinstance(value, list | tuple):
        return [_jsonable(v) for v in value]
    return str(value)


def _umask() -> int:
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def _now() -> str:
    return datetime.now(UTC).isoformat(timespec="seconds")

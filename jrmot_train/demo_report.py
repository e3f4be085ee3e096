"""The demo's report: the tables ``jrmot-demo`` prints once its stages have run.

Stages and their status, the bundle's validation metrics, the tracking metrics of each variant
and the full pipeline's latency per frame, read from the run folder (``jrmot_train.demo``).
Each table is built by its own function; ``print_report`` prints those the run has data for.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from rich.table import Table

    from jrmot_train.demo import Demo

TRACKING_COLUMNS = ("HOTA", "DetA", "AssA", "MOTA", "IDF1", "IDSW")


def _bundle_metrics(d: Demo) -> dict[str, dict]:
    try:
        from models.bundle import load_bundle

        b = load_bundle(d.bundle)
        return {n: dict(b.entry(n).metrics) for n in b.names}
    except Exception:  # no bundle yet: the table says so
        return {}


def stages_table(d: Demo, stages: Sequence[str]) -> Table:
    """Each stage's status and wall-clock seconds (blank when it did not run)."""
    from rich.table import Table

    t = Table(title="stages")
    for col in ("stage", "status", "seconds"):
        t.add_column(col)
    for name in stages:
        t.add_row(
            name,
            d.status.get(name, "-"),
            f"{d.seconds[name]:.0f}" if name in d.seconds else "",
        )
    return t


def models_table(metrics: dict[str, dict]) -> Table:
    """The validation metrics each bundle entry carries."""
    from rich.table import Table

    t = Table(title="models (validation metrics from the bundle)")
    t.add_column("model")
    t.add_column("metrics")
    for name, m in metrics.items():
        t.add_row(
            name,
            ", ".join(f"{k}={v:.3f}" if isinstance(v, float) else f"{k}={v}" for k, v in m.items()),
        )
    return t


def tracking_table(tracking: dict[str, dict], split: str) -> Table:
    """JRDB 3D metrics per tracked variant."""
    from rich.table import Table

    t = Table(title=f"tracking, {split} split, JRDB 3D mode")
    t.add_column("variant")
    for c in TRACKING_COLUMNS:
        t.add_column(c, justify="right")
    for name, m in tracking.items():
        t.add_row(
            name,
            *(
                f"{m[c]:.2f}" if isinstance(m.get(c), float) else str(m.get(c, ""))
                for c in TRACKING_COLUMNS
            ),
        )
    return t


def latency_table(timings: dict) -> Table:
    """Per pipeline stage: the call-weighted mean over sequences of each sequence's mean latency,
    and the median of the sequences' medians (ms per frame), from ``timings.json``."""
    from rich.table import Table

    t = Table(title="latency per frame (ms, full pipeline)")
    t.add_column("stage")
    t.add_column("mean", justify="right")
    t.add_column("median", justify="right")
    seqs = timings["sequences"]
    stages = sorted({s for r in seqs for s in r["latency_ms"]})
    for s in stages:
        vals = [r["latency_ms"][s] for r in seqs if s in r["latency_ms"]]
        mean = sum(v["mean_ms"] * v["calls"] for v in vals) / max(sum(v["calls"] for v in vals), 1)
        med = sorted(v["median_ms"] for v in vals)[len(vals) // 2]
        t.add_row(s, f"{mean:.1f}", f"{med:.1f}")
    return t


def print_report(d: Demo, console, stages: Sequence[str]) -> None:
    """The results tables of a demo run (``stages``: the stage names, in run order), then where
    its outputs lie. A table the run has nothing for is left out."""
    console.print(stages_table(d, stages))
    metrics = _bundle_metrics(d)
    if metrics:
        console.print(models_table(metrics))
    tracking = d.results.get("tracking")
    if tracking:
        console.print(tracking_table(tracking, d.cfg["track"]["split"]))
    full = d.out / "tracks" / "jrmot"  # the full pipeline's variant
    timings_path = full / "timings.json"
    if timings_path.exists():
        timings = json.loads(timings_path.read_text())
        console.print(latency_table(timings))
        console.print(
            f"end to end: {timings['total']['fps']:.2f} frames/s over "
            f"{timings['total']['frames']} frames"
        )
    _print_locations(d.out, full / "pictures", console)


def _print_locations(out: Path, pictures: Path, console) -> None:
    console.print(f"TensorBoard: tensorboard --logdir {out / 'train'}")
    if pictures.exists():
        console.print(f"pictures: {pictures}")
    console.print(f"everything: {out}")

"""The demo's report: the tables ``jrmot-demo`` prints once its stages have run.

Stages and their status, the bundle's validation metrics, the tracking metrics of each variant
and the full pipeline's latency per frame, read from the run folder (``jrmot_train.demo``).
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from jrmot_train.demo import Demo


def _bundle_metrics(d: Demo) -> dict[str, dict]:
    try:
        from models.bundle import load_bundle

        b = load_bundle(d.bundle)
        return {n: dict(b.entry(n).metrics) for n in b.names}
    except Exception:  # no bundle yet: the table says so
        return {}


def print_report(d: Demo, console, stages: Sequence[str]) -> None:
    """The results tables of a demo run (``stages``: the stage names, in run order)."""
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
    console.print(t)
    metrics = _bundle_metrics(d)
    if metrics:
        t = Table(title="models (validation metrics from the bundle)")
        t.add_column("model")
        t.add_column("metrics")
        for name, m in metrics.items():
            t.add_row(
                name,
                ", ".join(
                    f"{k}={v:.3f}" if isinstance(v, float) else f"{k}={v}" for k, v in m.items()
                ),
            )
        console.print(t)
    tracking = d.results.get("tracking")
    if tracking:
        cols = ("HOTA", "DetA", "AssA", "MOTA", "IDF1", "IDSW")
        t = Table(title=f"tracking, {d.cfg['track']['split']} split, JRDB 3D mode")
        t.add_column("variant")
        for c in cols:
            t.add_column(c, justify="right")
        for name, m in tracking.items():
            t.add_row(
                name,
                *(
                    f"{m[c]:.2f}" if isinstance(m.get(c), float) else str(m.get(c, ""))
                    for c in cols
                ),
            )
        console.print(t)
    timings = d.out / "tracks" / "jrmot" / "timings.json"
    if timings.exists():
        body = json.loads(timings.read_text())
        t = Table(title="latency per frame (ms, full pipeline)")
        t.add_column("stage")
        t.add_column("mean", justify="right")
        t.add_column("median", justify="right")
        seqs = body["sequences"]
        stages = sorted({s for r in seqs for s in r["latency_ms"]})
        for s in stages:
            vals = [r["latency_ms"][s] for r in seqs if s in r["latency_ms"]]
            mean = sum(v["mean_ms"] * v["calls"] for v in vals) / max(
                sum(v["calls"] for v in vals), 1
            )
            med = sorted(v["median_ms"] for v in vals)[len(vals) // 2]
            t.add_row(s, f"{mean:.1f}", f"{med:.1f}")
        console.print(t)
        console.print(
            f"end to end: {body['total']['fps']:.2f} frames/s over {body['total']['frames']} frames"
        )
    console.print(f"TensorBoard: tensorboard --logdir {d.out / 'train'}")
    pics = d.out / "tracks" / "jrmot" / "pictures"
    if pics.exists():
        console.print(f"pictures: {pics}")
    console.print(f"everything: {d.out}")

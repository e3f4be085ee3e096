"""``jrmot-eval --mode jrdb3d`` with the toolkit's conventions reproduces the JRDB toolkit's own
3D tracking evaluation (its converter + TrackEval ``JRDB3DBox``), run once outside the project on
inputs this test recreates from their seeds: tests/data/jrdb_toolkit_oracle.json ("how" says how).

Every number the toolkit printed (TrackEval's ``1.5g``) is matched at that precision, per
sequence and COMBINED; only OSPA, which jrmot does not compute, is left out.
"""

from __future__ import annotations

import hashlib
import importlib.util
import json
from pathlib import Path

import pytest

from tracking.evaluation.cli import main

DATA = Path(__file__).parent / "data"
ORACLE = json.loads((DATA / "jrdb_toolkit_oracle.json").read_text())
NOT_COMPUTED = {"OSPA", "OSPA_CARD", "OSPA_LOC"}


def _make_inputs(out: Path) -> None:
    spec = importlib.util.spec_from_file_location(
        "make_jrdb_toolkit_oracle_inputs", DATA / "make_jrdb_toolkit_oracle_inputs.py"
    )
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    mod.make_inputs(out)


def _rounded(value, digits: int = 12):
    """``value`` (parsed JSON) with every float rounded to ``digits`` significant digits."""
    if isinstance(value, float):
        return float(f"{value:.{digits}g}")
    if isinstance(value, dict):
        return {k: _rounded(v, digits) for k, v in value.items()}
    if isinstance(value, list):
        return [_rounded(v, digits) for v in value]
    return value


def rounded_sha256(path: Path) -> str:
    """sha256 of a file; for JSON, of its content with floats rounded to 12 significant digits.

    The generator's float maths goes through numpy's SIMD kernels, which differ in the last bit
    between CPU levels (X86_V3 vs X86_V4 / AVX-512: label boxes move by up to 2e-15 m), so the
    raw bytes of the label files are not the same on every machine; rounded, they are."""
    if path.suffix != ".json":
        return hashlib.sha256(path.read_bytes()).hexdigest()
    canon = json.dumps(_rounded(json.loads(path.read_text())), sort_keys=True)
    return hashlib.sha256(canon.encode()).hexdigest()


def test_rounding_keeps_what_differs_beyond_the_last_bits(tmp_path):
    a, b, c = (tmp_path / f"{n}.json" for n in "abc")
    a.write_text(json.dumps({"x": [0.1 + 0.2], "n": 85}))
    b.write_text(json.dumps({"x": [0.3], "n": 85}))  # 0.30000000000000004 vs 0.3: last bits
    c.write_text(json.dumps({"x": [0.3000001], "n": 85}))
    assert rounded_sha256(a) == rounded_sha256(b)
    assert rounded_sha256(a) != rounded_sha256(c)
    assert hashlib.sha256(a.read_bytes()).digest() != hashlib.sha256(b.read_bytes()).digest()


@pytest.fixture(scope="module")
def inputs(tmp_path_factory) -> Path:
    """The oracle's inputs, regenerated from their seeds and checked to be the same content
    (floats to 12 significant digits; ``inputs_sha256`` are the raw bytes the toolkit read)."""
    root = tmp_path_factory.mktemp("jrdb_toolkit_oracle") / "in"
    _make_inputs(root)
    hashes = {
        str(p.relative_to(root)): rounded_sha256(p) for p in sorted(root.rglob("*")) if p.is_file()
    }
    assert hashes == ORACLE["inputs_rounded_sha256"]
    return root


def _jrmot_eval(inputs: Path, out: Path, flags: list[str]) -> dict:
    code = main(
        ["--mode", "jrdb3d", "--root", str(inputs / "root"), "--split", "val"]
        + ["--results", str(inputs / "results"), "--out", str(out), "--no-progress", *flags]
    )
    assert code == 0
    return json.loads(out.read_text())["per_sequence"]


@pytest.fixture(scope="module")
def ours(inputs, tmp_path_factory) -> dict:
    """jrmot-eval's per-sequence metrics with the oracle's flags."""
    out = tmp_path_factory.mktemp("jrdb_toolkit_eval") / "m.json"
    return _jrmot_eval(inputs, out, ORACLE["jrmot_eval_flags"])


def _toolkit_view(m: dict) -> dict[str, float]:
    """jrmot's metrics under the toolkit's names and conventions (the oracle's "conventions")."""
    view = dict(m)
    view["RHOTA"] = m["OWTA"]
    view["MOTP"] = 100.0 - m["MOTP"]
    tp, fn = m["CLR_TP"], m["CLR_FN"]
    sim_sum = tp * (1.0 - m["MOTP"] / 100.0)
    view["sMOTA"] = 100.0 * (sim_sum - m["CLR_FP"] - m["IDSW"]) / max(1.0, tp + fn)
    return view


def _printed(value: float) -> str:
    """TrackEval's printed form of a value (its summary and table use ``{:1.5g}``)."""
    return f"{value:1.5g}"


def test_oracle_has_the_sequences_and_metrics():
    assert list(ORACLE["metrics"]) == ["sample-000_0", "sample-001_0", "sample-002_0", "COMBINED"]
    comb = ORACLE["metrics"]["COMBINED"]
    # a tracker with misses, false positives and id switches: nothing is trivial
    assert 0 < comb["IDSW"] and 0 < comb["CLR_FP"] and 0 < comb["CLR_FN"] and comb["HOTA"] < 60


@pytest.mark.parametrize("sequence", list(ORACLE["metrics"]))
def test_jrdb3d_reproduces_the_toolkit(ours, sequence):
    want = ORACLE["metrics"][sequence]
    got = _toolkit_view(ours[sequence])
    diffs = {
        k: (v, got[k])
        for k, v in want.items()
        if k not in NOT_COMPUTED and _printed(got[k]) != _printed(v)
    }
    assert diffs == {}
    assert set(want) - NOT_COMPUTED <= set(got)


def test_the_jrdb_toolkit_flag_is_the_oracle_flags(inputs, ours, tmp_path):
    assert _jrmot_eval(inputs, tmp_path / "m.json", ["--jrdb-toolkit"]) == ours


@pytest.mark.parametrize(
    "flags",
    [
        ["--max-distance", "inf"],  # a true 3D IoU
        ["--jrdb-vertical-union", "--max-distance", "inf"],  # the union, on the true sizes
        ["--jrdb-size-order", "converter", "--max-distance", "inf"],  # the sizes, a true IoU
    ],
)
def test_each_toolkit_convention_is_needed(inputs, tmp_path, flags):
    """Leave out either flag and the numbers move: both quirks are what makes the match."""
    got = _jrmot_eval(inputs, tmp_path / "m.json", flags)["COMBINED"]
    want = ORACLE["metrics"]["COMBINED"]
    assert abs(got["HOTA"] - want["HOTA"]) > 5.0 and abs(got["IDF1"] - want["IDF1"]) > 5.0

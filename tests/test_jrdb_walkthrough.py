"""docs/jrdb.md's walkthrough, run end to end on a twin of the JRDB download.

Every command of a block marked ``<!-- walkthrough -->`` in docs/jrdb.md runs here, in order,
with ``/datasets/jrdb`` (and the twin's ``/tmp/jrdb_twin``) replaced by a generated twin
(``jrmot-generate --layout jrdb-download``): check the download, train the four ``jrdb_*``
recipes (shortened to one batch on the CPU, from scratch), a fusion sweep, export, track the test
root into leaderboard files, track and score val. So the doc cannot drift from what works.

Each command runs as its console script's ``[project.scripts]`` entry point of this checkout
(``MODULE:main`` with ``sys.argv`` set to the command), all in one child process with PYTHONPATH
at the repository (a process per command would spend most of the test importing torch): the
venv's installed scripts may point at another checkout; tests/test_installed.py covers the
installed wheel's entry points themselves.
"""

from __future__ import annotations

import json
import os
import re
import shlex
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

from datamodules.sample.generate import DOWNLOAD_TEST_SEQUENCES, DOWNLOAD_TRAIN_SEQUENCES
from tracking.io.jrdb import JRDBDataset
from tracking.io.jrdb.leaderboard import TRACKER_FOLDER
from tracking.io.jrdb.results import read_jrdb_tracking_file
from tracking.io.jrdb.sequences import JRDB_TEST_SEQUENCES, JRDB_VAL_SEQUENCES, sequence_index

ROOT = Path(__file__).resolve().parents[1]
DOC = ROOT / "docs" / "jrdb.md"
RUN = "<!-- walkthrough -->"
COVERED = "<!-- covered:"
DOC_ROOT = "/datasets/jrdb"
DOC_TWIN = "/tmp/jrdb_twin"

# One batch of training and validation on the CPU per recipe, with small batches; COCO and
# ImageNet weights are not fetched in tests (model.net.weights=null: from scratch).
SHORT_TRAINING = [
    "trainer.accelerator=cpu",
    "trainer.max_epochs=1",
    "+trainer.limit_train_batches=1",
    "+trainer.limit_val_batches=1",
    "~callbacks.rich_progress_bar",
    "print_config=false",
]
SMALL = {
    "jrdb_detector": ["model.net.weights=null", "data.batch_size=2", "data.num_workers=0"],
    "jrdb_reid": [
        "model.net.weights=null", "data.p=2", "data.k=2", "data.num_workers=0",
        "data.val_batch_size=4",
    ],
    "jrdb_fpointnet": ["data.batch_size=4", "data.num_workers=0", "data.val_batch_size=4"],
    "jrdb_fusion": [
        "data.p=2", "data.k=2", "data.frame_stride=1", "data.max_frames=2", "data.val_batch_size=8",
    ],
}  # fmt: skip
# The tracking runs: as the doc says (the twin has three frames a sequence), two torch threads.
SHORT_TRACKING = ["--threads", "2", "--no-progress"]


def doc_blocks(text: str) -> list[tuple[str, list[str]]]:
    """(marker line before the fence, or "", the block's lines) for every fenced block."""
    lines = text.splitlines()
    blocks, i = [], 0
    while i < len(lines):
        if lines[i].startswith("```"):
            j = i + 1
            while j < len(lines) and not lines[j].startswith("```"):
                j += 1
            marker = lines[i - 1].strip() if i > 0 else ""
            blocks.append((marker, lines[i + 1 : j]))
            i = j + 1
        else:
            i += 1
    return blocks


def walkthrough_commands(text: str) -> list[list[str]]:
    """The argv of every command line in the marked blocks, in document order (comments cut)."""
    out = []
    for marker, body in doc_blocks(text):
        if marker == RUN:
            out += [argv for line in body if (argv := shlex.split(line, comments=True))]
    return out


def test_every_command_block_of_the_doc_is_run_or_said_to_be_covered() -> None:
    blocks = doc_blocks(DOC.read_text(encoding="utf-8"))
    for marker, body in blocks:
        commands = [ln for ln in body if re.match(r"\s*(jrmot-|pip |export |python )", ln)]
        if commands:
            assert marker == RUN or marker.startswith(COVERED), (marker, commands[0])
    argv = walkthrough_commands(DOC.read_text(encoding="utf-8"))
    programs = [a[0] for a in argv]
    # the path of the issue, in this order
    for want in ["jrmot-generate", "jrmot-check-data", "jrmot-train", "jrmot-export",
                 "jrmot-track", "jrmot-eval"]:  # fmt: skip
        assert want in programs
    assert programs.index("jrmot-generate") < programs.index("jrmot-check-data")
    assert programs.index("jrmot-train") < programs.index("jrmot-export")
    assert max(i for i, p in enumerate(programs) if p == "jrmot-export") < programs.index(
        "jrmot-track"
    )
    assert programs[-1] == "jrmot-eval"
    assert {f"experiment={e}" for e in SMALL} <= {a for c in argv for a in c}


def _entry_points() -> dict[str, str]:
    scripts = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))
    return scripts["project"]["scripts"]


def _for_the_twin(argv: list[str], twin: Path) -> list[str]:
    """The doc's command with the twin substituted and the test's shortening added."""
    argv = [a.replace(DOC_TWIN, str(twin)).replace(DOC_ROOT, str(twin)) for a in argv]
    prog = argv[0]
    if prog == "jrmot-check-data":
        # the twin is a partial download: check-data expects every official sequence unless
        # told which ones are there (its documented --sequences)
        names = (
            list(DOWNLOAD_TEST_SEQUENCES)
            if "--expect" in argv and argv[argv.index("--expect") + 1] == "test"
            else [*DOWNLOAD_TRAIN_SEQUENCES, *DOWNLOAD_TEST_SEQUENCES]
        )
        argv += ["--sequences", ",".join(names)]
    elif prog == "jrmot-train":
        argv = ["trainer=default" if a == "trainer=gpu" else a for a in argv]
        experiment = next(a.split("=", 1)[1] for a in argv if a.startswith("experiment="))
        argv += [*SHORT_TRAINING, *SMALL[experiment]]
    elif prog == "jrmot-track":
        argv += SHORT_TRACKING
    elif prog == "jrmot-eval":
        argv += ["--no-progress"]
    return argv


# The child process: each command's entry point in turn, its stdout and stderr to its own files;
# stops at the first command that fails. Writes one "seconds rc" line per command to times.txt.
DRIVER = """
import contextlib, importlib, json, logging, sys, time
commands = json.loads(open(sys.argv[1]).read())
for k, (entry, argv) in enumerate(commands):
    module, _, func = entry.partition(":")
    sys.argv = list(argv)
    logging.root.handlers.clear()  # each command configures its own logging, as its own process
    start = time.perf_counter()
    with open(f"cmd{k}.out", "w") as out, open(f"cmd{k}.err", "w") as err:
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            try:
                rc = getattr(importlib.import_module(module), func)()
            except SystemExit as exc:
                rc = exc.code
    rc = 0 if rc is None else rc
    with open("times.txt", "a") as times:
        times.write(f"{time.perf_counter() - start:.1f} {rc}\\n")
    if rc != 0:
        sys.exit(1)
"""


def _run_all(commands: list[list[str]], cwd: Path) -> list[str]:
    """Run every command in one child process (see ``DRIVER``); returns each one's stdout.
    Fails naming the first command that exits non-zero, with its output's tail."""
    entry = _entry_points()
    (cwd / "commands.json").write_text(json.dumps([(entry[c[0]], c) for c in commands]))
    env = {**os.environ, "PYTHONPATH": str(ROOT), "HYDRA_FULL_ERROR": "1", "JRMOT_LOGS": "logs"}
    env.pop("JRMOT_JRDB", None)
    done = subprocess.run(
        [sys.executable, "-c", DRIVER, "commands.json"],
        cwd=cwd, env=env, capture_output=True, text=True, timeout=600,
    )  # fmt: skip
    log = cwd / "times.txt"
    times = [tuple(row.split()) for row in log.read_text().splitlines()] if log.is_file() else []
    for (t, rc), c in zip(times, commands[: len(times)], strict=True):
        print(f"{t:>6} s  rc {rc}  {shlex.join(c)}")
    if done.returncode != 0:
        k = len(times) - 1 if times and times[-1][1] != "0" else len(times)
        tail = ""
        for ext in ("out", "err"):
            if (cwd / f"cmd{k}.{ext}").is_file():
                tail += (cwd / f"cmd{k}.{ext}").read_text()[-4000:]
        failed = shlex.join(commands[k]) if k < len(commands) else "?"
        pytest.fail(f"{failed} failed\n{tail}\n{done.stderr[-3000:]}")
    return [(cwd / f"cmd{k}.out").read_text() for k in range(len(commands))]


@pytest.mark.slow  # 90-175 s on 2 shared cores: the twin, four trainings, a sweep, tracking
def test_the_walkthrough_runs_on_a_twin_of_the_download(tmp_path: Path) -> None:
    twin, work = tmp_path / "jrdb", tmp_path / "work"
    work.mkdir()
    doc = walkthrough_commands(DOC.read_text(encoding="utf-8"))
    # beyond the doc: one-batch models detect nobody, so val is also tracked with the labels as
    # the 2D detector (the oracle of jrmot-track raw) and scored, for tracks to score
    train_root = twin / "train_dataset_with_activity"
    oracle = [
        ["jrmot-track", "raw", "--root", str(train_root), "--split", "val", "--bundle", "bundle",
         "--detector", "labels", "--out", "runs/track_val_oracle",
         *SHORT_TRACKING],
        ["jrmot-eval", "--mode", "jrdb3d", "--gt-dir", str(train_root),
         "--results", "runs/track_val_oracle/jrdb",
         "--seqmap", "runs/track_val_oracle/evaluate_tracking.seqmap",
         "--out", "runs/track_val_oracle/metrics.json", "--no-progress"],
    ]  # fmt: skip
    stdout = _run_all([*(_for_the_twin(argv, twin) for argv in doc), *oracle], work)
    outputs = {shlex.join(argv): out for argv, out in zip(doc, stdout, strict=False)}

    # the twin: the download's layout, no splits.json, no labels in the test root
    train_root, test_root = (
        twin / "train_dataset_with_activity",
        twin / "test_dataset_without_labels",
    )
    assert not (train_root / "splits.json").exists() and not (test_root / "labels").exists()
    checks = [out for cmd, out in outputs.items() if cmd.startswith("jrmot-check-data")]
    assert len(checks) == 2 and all("OK: nothing missing or wrong" in out for out in checks)

    # four trainings and a two-job sweep, each with its checkpoint; the bundle holds all four
    for recipe in SMALL:
        assert (work / "runs" / recipe / "checkpoints" / "last.ckpt").is_file()
    for job in ("0", "1"):
        assert (work / "runs" / "sweep_fusion" / job / "checkpoints" / "last.ckpt").is_file()
    manifest = json.loads((work / "bundle" / "manifest.json").read_text())
    assert {e["kind"] for e in manifest["models"].values()} == {
        "detector", "reid", "fpointnet", "fusion",
    }  # fmt: skip

    # test root: the twin's test sequences tracked, the leaderboard complete (27 files each)
    track_test = work / "runs" / "track_test"
    tracked = sorted(p.stem for p in (track_test / "jrdb").glob("*.txt"))
    assert tracked == sorted(DOWNLOAD_TEST_SEQUENCES)
    for task in ("3d", "2d"):
        data = track_test / "leaderboard" / task / TRACKER_FOLDER / "data"
        files = sorted(p.name for p in data.iterdir())
        assert files == [f"{i:04d}.txt" for i in range(len(JRDB_TEST_SEQUENCES))]
        for name in JRDB_TEST_SEQUENCES:
            text = (data / f"{sequence_index(name):04d}.txt").read_text()
            if name not in DOWNLOAD_TEST_SEQUENCES:
                assert text == ""
                continue
            ours = read_jrdb_tracking_file(track_test / "jrdb" / f"{name}.txt")
            rows = [line.split() for line in text.splitlines()]
            if task == "3d":  # one row per (frame, track) of our own result file
                assert [(int(r[0]), int(r[1])) for r in rows] == sorted(
                    zip(ours.frame.tolist(), ours.track_id.tolist(), strict=True)
                )
            assert all(len(r) == 18 and r[2] == "Pedestrian" for r in rows)

    # val: the official val sequences the twin has, tracked and scored
    track_val = work / "runs" / "track_val"
    val_here = [n for n in JRDB_VAL_SEQUENCES if n in DOWNLOAD_TRAIN_SEQUENCES]
    seqmap = (track_val / "evaluate_tracking.seqmap").read_text().split("\n")
    assert [row.split()[0] for row in seqmap if row] == val_here
    assert sorted(p.stem for p in (track_val / "jrdb").glob("*.txt")) == sorted(val_here)
    labels = sum(
        len(boxes)
        for name in val_here
        for boxes in JRDBDataset(train_root).sequence(name).labels_3d().values()
    )
    for run in ("track_val", "track_val_oracle"):
        written = json.loads((work / "runs" / run / "metrics.json").read_text())
        assert written.get("missing_sequences", []) == []
        scores = written["pedestrian"]  # percentages
        assert 0 < scores["GT_Dets"] <= labels
        assert scores["CLR_TP"] + scores["CLR_FN"] == scores["GT_Dets"]
        assert 0.0 <= scores["HOTA"] <= 100.0
        rows = sum(
            len(read_jrdb_tracking_file(p).frame)
            for p in (work / "runs" / run / "jrdb").glob("*.txt")
        )
        assert scores["Dets"] == rows
        if run == "track_val_oracle":  # the labels as detections: tracks to score
            assert rows > 0 and scores["IDs"] > 0 and scores["HOTA"] > 0.0

"""The product as it is installed: a wheel built from this tree holds every module, config and
preset; installed into a fresh venv, every console script answers ``--help`` from a temporary
folder, and (slow) ``jrmot-train experiment=sample_reid debug=fast_dev_run`` trains there on a
generated sample set.

The fresh venv gets the wheel only (``pip install --no-deps``); the third-party dependencies come
from this interpreter's site-packages through a ``.pth`` file (installing torch again would take
minutes and the network). Nothing of the checkout is on its path: the scripts run with no
PYTHONPATH, from a temporary folder.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import sysconfig
import tomllib
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("conf", "jrmot_train", "datamodules", "models", "tracking")
SHIPPED_SUFFIXES = {".py", ".yaml", ".json"}  # pyproject's package-data plus the modules
HYDRA_SCRIPTS = {"jrmot-train", "jrmot-evaluate", "jrmot-export"}


def project_scripts() -> dict[str, str]:
    with open(ROOT / "pyproject.toml", "rb") as fh:
        return dict(tomllib.load(fh)["project"]["scripts"])


def package_files(root: Path = ROOT) -> list[str]:
    """Every file of the five packages (relative, '/'-separated), bytecode caches left out."""
    return sorted(
        p.relative_to(root).as_posix()
        for name in PACKAGES
        for p in (root / name).rglob("*")
        if p.is_file() and "__pycache__" not in p.parts and p.name != ".gitkeep"
    )


def run(argv: list[str], cwd: Path, timeout: float = 300) -> subprocess.CompletedProcess:
    """``argv`` in ``cwd`` with an environment that points at no checkout and no data folder."""
    env = {
        k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "JRMOT_DATA", "JRMOT_LOGS")
    }
    return subprocess.run(
        argv, cwd=cwd, env=env, capture_output=True, text=True, timeout=timeout, check=False
    )


@pytest.fixture(scope="module")
def wheel(tmp_path_factory) -> Path:
    """A wheel built offline from a copy of this tree (a build inside the checkout would leave
    build/ and *.egg-info behind, and a stale build/ can leak into later wheels)."""
    base = tmp_path_factory.mktemp("wheel")
    src = base / "src"
    src.mkdir()
    for name in ("pyproject.toml", "README.md"):
        shutil.copy2(ROOT / name, src / name)
    for name in PACKAGES:
        shutil.copytree(ROOT / name, src / name, ignore=shutil.ignore_patterns("__pycache__"))
    argv = [sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation"]
    done = run([*argv, "--no-index", "-w", str(base / "dist"), str(src)], cwd=base)
    assert done.returncode == 0, done.stdout + done.stderr
    (built,) = (base / "dist").glob("jrmot-*.whl")
    return built


@pytest.fixture(scope="module")
def venv(wheel, tmp_path_factory) -> Path:
    """A fresh venv holding the wheel; its dependencies seen through this interpreter's
    site-packages. Returns the venv's bin folder."""
    home = tmp_path_factory.mktemp("venv") / "venv"
    subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(home)], check=True)
    python = home / "bin" / "python"
    install = [sys.executable, "-m", "pip", "--python", str(python), "install", "--no-deps"]
    done = run([*install, "--no-index", "--quiet", str(wheel)], cwd=home)
    assert done.returncode == 0, done.stdout + done.stderr
    site = run(
        [str(python), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"], home
    )
    deps = {sysconfig.get_paths()["purelib"], sysconfig.get_paths()["platlib"]}
    (Path(site.stdout.strip()) / "_jrmot_test_dependencies.pth").write_text("\n".join(deps) + "\n")
    return home / "bin"


def test_the_wheel_holds_every_module_config_and_preset(wheel):
    in_wheel = set(zipfile.ZipFile(wheel).namelist())
    expected = package_files()
    odd = [f for f in expected if Path(f).suffix not in SHIPPED_SUFFIXES]
    assert odd == [], f"files the wheel would leave out (add their suffix to package-data): {odd}"
    assert [f for f in expected if f not in in_wheel] == []
    assert {"conf/__init__.py", "conf/train.yaml", "conf/experiment/jrdb_reid.yaml",
            "conf/hydra/launcher/submitit_slurm.yaml", "tracking/presets/jrdb.yaml",
            "conf/demo/default.yaml"} <= in_wheel  # fmt: skip
    # and nothing else: no tests, scripts or stray top-level folders
    tops = {name.split("/")[0] for name in in_wheel}
    assert tops == {*PACKAGES, "jrmot-0.1.0.dist-info"}


def test_the_wheel_declares_every_console_script(wheel):
    with zipfile.ZipFile(wheel) as z:
        text = z.read("jrmot-0.1.0.dist-info/entry_points.txt").decode()
    declared = dict(
        (k.strip(), v.strip())
        for line in text.split("[console_scripts]")[1].strip().splitlines()
        if "=" in line
        for k, v in [line.split("=", 1)]
    )
    assert declared == project_scripts()


def test_installed_code_and_data_come_from_the_venv(venv, tmp_path):
    code = (
        "import conf, jrmot_train, tracking\n"
        "from jrmot_train.demo import DEFAULT_CONFIG\n"
        "from tracking.config import PRESET_DIR, load_preset\n"
        "load_preset('jrdb')\n"
        "assert DEFAULT_CONFIG.is_file() and (conf.CONF_DIR / 'train.yaml').is_file()\n"
        "print(conf.__file__, jrmot_train.__file__, tracking.__file__, DEFAULT_CONFIG, PRESET_DIR)\n"
    )
    done = run([str(venv / "python"), "-c", code], cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    paths = done.stdout.split()
    assert len(paths) == 5
    assert all(Path(p).is_relative_to(venv.parent) for p in paths), paths


@pytest.mark.parametrize("script", sorted(project_scripts()))
def test_every_console_script_answers_help_from_any_folder(venv, script, tmp_path):
    done = run([str(venv / script), "--help"], cwd=tmp_path)
    assert done.returncode == 0, done.stdout[-2000:] + done.stderr[-4000:]
    if script in HYDRA_SCRIPTS:
        assert done.stdout.startswith(f"{script}: jrmot's Hydra entry point")
        groups = done.stdout.split("== Configuration groups ==")[1]
        experiments = next(line for line in groups.splitlines() if line.startswith("experiment:"))
        assert "jrdb_reid" in experiments and "sample_reid" in experiments
    else:
        assert done.stdout.startswith(f"usage: {script}")
    assert list(tmp_path.iterdir()) == []  # --help writes nothing


@pytest.mark.slow
def test_installed_jrdb_recipe_trains_on_a_jrdb_download_twin(venv, tmp_path):
    """The JRDB user's first step, installed: a folder laid out as the JRDB download (no
    splits.json: the official split), one key for its root, a fast_dev_run of jrdb_reid."""
    gen = run([str(venv / "jrmot-generate"), "--layout", "jrdb-download", "--out", "twin",
               "--quiet"], cwd=tmp_path)  # fmt: skip
    assert gen.returncode == 0, gen.stderr[-4000:]
    done = run(
        [str(venv / "jrmot-train"), "experiment=jrdb_reid", f"paths.jrdb_root={tmp_path / 'twin'}",
         "debug=fast_dev_run", "model.net.weights=null"],
        tmp_path,
        timeout=900,
    )  # fmt: skip
    assert done.returncode == 0, done.stdout[-2000:] + done.stderr[-4000:]
    out = done.stdout + done.stderr
    assert "`Trainer.fit` stopped: `max_steps=1` reached." in out and "val/mAP" in out
    # the run folder lands under the launch folder: logs/<task_name: debug>/train/<time>/
    assert len(list(tmp_path.glob("logs/debug/train/*/train.log"))) == 1


def test_installed_track_names_a_sequence_that_came_out_without_tracks(venv, tmp_path):
    """``jrmot-track npz`` as installed, on one sequence whose detections all score under the
    birth rule and one that tracks: exit 0 with both result files, a warning naming the silent
    sequence and the rule, and summary.json listing it (an empty file is never silent)."""
    import json

    import numpy as np

    from tracking.runners.npz import write_detections_npz
    from tracking.types import Detections3D, FrameInput

    dets = tmp_path / "dets"
    dets.mkdir()
    for name, score in (("quiet-000", 0.3), ("loud-001", 0.9)):
        box = lambda f: np.array([[5.0 + 0.1 * f, 1, 0, 0.8, 0.6, 1.7, 0.0]])  # noqa: E731
        frames = [FrameInput(f, Detections3D(box(f), np.array([score]))) for f in range(6)]
        write_detections_npz(dets / f"{name}.npz", frames)
    out = tmp_path / "out"
    rule = ["--set", "lifecycle.birth_min_score=0.5"]
    done = run([str(venv / "jrmot-track"), "npz", "--detections", str(dets), "--out", str(out),
                *rule], cwd=tmp_path)  # fmt: skip
    assert done.returncode == 0, done.stderr[-3000:]
    assert (
        "warning: no track written for 1 of 2 sequences with 3D detections (quiet-000; "
        in done.stdout
    ), done.stdout
    assert "quiet-000: no track reported from 6 3D detections in 6 frames" in done.stderr
    assert (
        "lifecycle.birth_min_score=0.5" in done.stderr and "loud-001: no track" not in done.stderr
    )
    summary = json.loads((out / "summary.json").read_text())
    assert list(summary["sequences_without_tracks"]) == ["quiet-000"]
    assert (out / "jrdb" / "quiet-000.txt").read_text() == ""
    assert (out / "jrdb" / "loud-001.txt").read_text() != ""


def test_installed_track_fits_a_second_detectors_scores_and_tracks_the_same(venv, tmp_path):
    """``jrmot-track npz --fit-scores`` as installed, on one detector's files and on a second
    detector's (the same boxes, scores on another scale: 8 s - 2, logits rather than
    probabilities): tracked with each one's own fit (``--scores``), a rank rule keeps the same
    boxes, so the result files are identical; with the first detector's table the second one's
    scores are named off scale."""
    import json

    import numpy as np

    from tracking.runners.npz import write_detections_npz
    from tracking.types import Detections3D, FrameInput

    rng = np.random.default_rng(7)
    level = np.array([0.2, 0.35, 0.6, 0.8, 0.95])  # each person's mean score
    for det, scale in (("a", lambda s: s), ("b", lambda s: 8.0 * s - 2.0)):
        folder = tmp_path / det
        folder.mkdir()
        for seq in ("hall-000", "hall-001"):
            frames = []
            for f in range(20):
                boxes = np.zeros((5, 7))
                boxes[:, 0], boxes[:, 1] = 6.0 + 0.05 * f, 3.0 * np.arange(5)
                boxes[:, 3:6] = [0.6, 0.6, 1.7]
                s = np.clip(level + rng.normal(0, 0.03, 5), 0.1, 1.0)
                frames.append(FrameInput(f, Detections3D(boxes, scale(s))))
            write_detections_npz(folder / f"{seq}.npz", frames)
        rng = np.random.default_rng(7)  # the same scores for the second detector
    track = [str(venv / "jrmot-track"), "npz", "--formats", "jrdb"]
    rule = ["--set", "lifecycle.birth_min_score=0.5", "--set", "lifecycle.n_init=1"]

    def npz(det: str, out: str, *extra: str) -> subprocess.CompletedProcess:
        argv = [*track, "--detections", str(tmp_path / det), "--out", str(tmp_path / out)]
        return run([*argv, *extra], cwd=tmp_path)

    for det in ("a", "b"):
        fit = npz(det, f"fit_{det}", "--fit-scores", f"yolo_{det}")
        assert fit.returncode == 0, fit.stderr[-3000:]
        assert "Pedestrian: 200 3D detections in 2 files" in fit.stdout
        assert f"wrote {tmp_path / f'fit_{det}' / 'scores.yaml'}" in fit.stdout
        done = npz(
            det, f"out_{det}", "--scores", str(tmp_path / f"fit_{det}" / "scores.yaml"), *rule
        )
        assert done.returncode == 0, done.stderr[-3000:]
        assert "SCORE SCALE MISMATCH" not in done.stderr
    for seq in ("hall-000", "hall-001"):
        a = (tmp_path / "out_a" / "jrdb" / f"{seq}.txt").read_text()
        assert a and a == (tmp_path / "out_b" / "jrdb" / f"{seq}.txt").read_text()
    # the rank rule keeps the top half of the people: 3 of 5 tracks a sequence (ids 1-3)
    ids = {line.split()[1] for line in a.splitlines()}
    assert ids == {"1", "2", "3"}, ids
    wrong = npz("b", "out_w", "--scores", str(tmp_path / "fit_a" / "scores.yaml"), *rule)
    assert wrong.returncode == 0 and "SCORE SCALE MISMATCH" in wrong.stderr, wrong.stderr[-3000:]
    assert (
        "warning: the 3D scores of 2 of 2 sequences (hall-000, hall-001) do not look like those "
        "of detector 'yolo_a'" in wrong.stdout
    ), wrong.stdout
    summary = json.loads((tmp_path / "out_w" / "summary.json").read_text())
    assert summary["sequences_off_score_scale"] == ["hall-000", "hall-001"]
    right = json.loads((tmp_path / "out_b" / "summary.json").read_text())
    assert right["sequences_off_score_scale"] == []

"""sweeps.archive: a sweep's finished runs kept in the repository and restored into a fresh
sweep directory, so that the rerun sweep skips them."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from cagelearn.datasets import SHIPPED_DATASETS
from cagelearn.report.__main__ import write_report
from cagelearn.report.runs import read_sweep
from sweeps.archive import ArchiveConflict, archive_dir_of, job_order, main, sync

ROOT = Path(__file__).resolve().parents[1]


def sweep_command(sweep_dir: Path) -> list[str]:
    """A tiny 2-seed cage_ratio sweep on the shipped PC-band into ``sweep_dir``."""
    return [sys.executable, str(ROOT / "train.py"), "-m", "+sweep=cage_ratio",
            f"data.root={SHIPPED_DATASETS['pc_band']}", "model=multires", "data.cage_ratio=0.1",
            "seed=0,1", "trainer.max_steps=4", "trainer.val_check_interval=2",
            "+trainer.limit_val_batches=2", "+trainer.limit_test_batches=2", "data.n_objects=4",
            "data.batch_size=32", "model.width=2", "num_threads=1", "logger=csv",
            "calibrate=false", f"hydra.sweep.dir={sweep_dir}"]


@pytest.fixture(scope="module")
def finished_sweep(tmp_path_factory) -> Path:
    """A finished 2-job sweep in a named directory ``.../sweep_cage_ratio/tiny``."""
    sweep_dir = tmp_path_factory.mktemp("outputs") / "multirun" / "sweep_cage_ratio" / "tiny"
    subprocess.run(sweep_command(sweep_dir), check=True, cwd=ROOT, capture_output=True,
                   timeout=600)
    return sweep_dir


def test_archive_dir_follows_the_named_sweep_directory(tmp_path):
    assert archive_dir_of(tmp_path / "sweep_mask_objects" / "medium", tmp_path / "a") == (
        tmp_path / "a" / "sweep_mask_objects" / "medium")


def test_jobs_sort_by_number_and_jobs_named_by_overrides_by_name():
    names = ["10", "data.n_objects=1000,seed=1", "2", "data.n_objects=1000,seed=0", "0"]
    assert sorted(names, key=job_order) == [
        "0", "2", "10", "data.n_objects=1000,seed=0", "data.n_objects=1000,seed=1"]


def test_archived_runs_restore_into_a_fresh_sweep_that_then_skips_them(finished_sweep,
                                                                       tmp_path):
    work = tmp_path / "multirun" / "sweep_cage_ratio" / "tiny"
    shutil.copytree(finished_sweep, work)
    archive = tmp_path / "archive"
    first = sync(work, archive)
    assert first.archived == ["0", "1"] and not first.restored
    # the archive is small, holds no machine path, and is a report input on its own
    files = [p for p in archive.rglob("*") if p.is_file()]
    assert not any(p.suffix in {".ckpt", ".log"} for p in files)
    assert all(str(tmp_path) not in p.read_text() for p in files)
    runs, missing = read_sweep(archive)
    assert sorted(r.config["seed"] for r in runs) == [0, 1] and not missing
    assert "## Over seeds" in write_report(archive, tmp_path / "report")["md"].read_text()
    before = {j: (work / j / "metrics.json").read_text() for j in ("0", "1")}
    # a later session: the sweep directory is gone; sync restores it, the rerun skips both
    shutil.rmtree(tmp_path / "multirun")
    assert sync(work, archive).restored == ["0", "1"]
    rerun = subprocess.run(sweep_command(work), cwd=ROOT, capture_output=True, text=True,
                           timeout=600)
    assert rerun.returncode == 0, rerun.stderr[-3000:]
    log = rerun.stdout + rerun.stderr
    assert log.count("finished run at") == 2 and "resuming from" not in log
    assert not (work / "0" / "checkpoints").exists()  # nothing was trained again
    for job, text in before.items():
        restored = json.loads((work / job / "metrics.json").read_text())
        original = json.loads(text)
        assert restored["test/mse"] == original["test/mse"]
    assert sync(work, archive).unchanged == ["0", "1"]


def test_a_job_whose_numbers_differ_from_its_archived_copy_is_refused(finished_sweep,
                                                                      tmp_path, capsys):
    archive = tmp_path / "archive"
    sync(finished_sweep, archive)
    metrics = json.loads((archive / "1" / "metrics.json").read_text())
    metrics["test/mse"] += 0.01
    metrics["perf/train_samples_per_s"] = 1.0  # timings are not compared
    metrics["test/figure_of_other_code"] = 0.5  # a key one copy lacks is not a difference
    (archive / "1" / "metrics.json").write_text(json.dumps(metrics))
    with pytest.raises(ArchiveConflict, match=r"job 1: .* differ in test/mse: the same config"):
        sync(finished_sweep, archive)
    assert main([str(finished_sweep), "--archive", str(archive)]) == 1
    assert "differ in test/mse" in capsys.readouterr().err


def test_restoring_over_an_unfinished_run_of_another_config_is_refused(finished_sweep,
                                                                       tmp_path):
    archive = tmp_path / "archive"
    sync(finished_sweep, archive)
    work = tmp_path / "sweep"
    (work / "0").mkdir(parents=True)
    (work / "0" / "run_config.yaml").write_text("seed: 7\n")
    with pytest.raises(ArchiveConflict, match="unfinished run of another config"):
        sync(work, archive)


def test_nothing_to_sync_is_a_clear_error(tmp_path, capsys):
    assert main([str(tmp_path / "sweep_x" / "medium")]) == 1
    assert "no finished job" in capsys.readouterr().err

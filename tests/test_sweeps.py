"""Ablation sweeps (conf/sweep) through Hydra multirun and their reports (cagelearn.report)."""

from __future__ import annotations

import csv
import json
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from cagelearn.datasets import SHIPPED_DATASETS
from cagelearn.report.__main__ import main as report_main
from cagelearn.report.__main__ import write_report
from cagelearn.report.runs import read_sweep

ROOT = Path(__file__).resolve().parents[1]
TINY_RUN = [
    "trainer.max_steps=4", "trainer.val_check_interval=2", "+trainer.limit_val_batches=2",
    "+trainer.limit_test_batches=2", "data.n_objects=4", "data.batch_size=32", "model.width=2",
    "num_threads=1", "logger=csv",
]


@pytest.fixture(scope="module")
def cage_ratio_sweep(tmp_path_factory) -> Path:
    """A real 4-job cage_ratio sweep on the shipped PC-band, two jobs at a time (joblib)."""
    sweep_dir = tmp_path_factory.mktemp("sweep") / "cage_ratio"
    subprocess.run(
        [sys.executable, str(ROOT / "train.py"), "-m", "+sweep=cage_ratio",
         f"data.root={SHIPPED_DATASETS['pc_band']}", *TINY_RUN,
         "data.cage_ratio=0.1,0.2",  # replaces the sweep's 4 ratios
         "hydra/launcher=joblib", "hydra.launcher.n_jobs=2", f"hydra.sweep.dir={sweep_dir}"],
        check=True, cwd=ROOT, capture_output=True, timeout=600,
    )
    return sweep_dir


def test_sweep_runs_every_point_of_the_grid(cage_ratio_sweep):
    runs, missing = read_sweep(cage_ratio_sweep)
    assert not missing
    points = sorted((r.arch, r.cage_ratio) for r in runs)
    assert points == [("multires", 0.1), ("multires", 0.2), ("singleres", 0.1), ("singleres", 0.2)]
    assert {r.sweep_name for r in runs} == {"cage_ratio"}
    for run in runs:
        assert {"test/auroc", "test/ap", "test/mse"} <= run.metrics.keys()
        assert len(run.curves["thresholds"]) == len(run.curves["f1"]) == 101


def test_report_sets_the_papers_numbers_beside_ours(cage_ratio_sweep, tmp_path):
    paths = write_report(cage_ratio_sweep, tmp_path)
    with paths["csv"].open() as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 4
    paper = {(r["arch"], r["cage ratio"]): r["paper MSE"] for r in rows}
    assert paper[("multires", "0.1")] == "0.0634" and paper[("singleres", "0.1")] == "0.155"
    assert paper[("multires", "0.2")] == "0.072" and paper[("singleres", "0.2")] == ""
    ours = {(r["arch"], r["cage ratio"]): float(r["test MSE"]) for r in rows}
    runs, _ = read_sweep(cage_ratio_sweep)
    assert ours == {(r.arch, str(r.cage_ratio)): r.metrics["test/mse"] for r in runs}
    page = paths["md"].read_text()
    assert page.count("\n| multires |") == 2 and "Fig. 10" in page
    assert paths["png"].stat().st_size > 10_000


def fake_job(job_dir: Path, sweep: str, data: str, arch: str, n_objects, metrics: dict,
             seed: int = 0) -> None:
    """A job directory laid out as train.py writes one (its config, choices and metrics)."""
    (job_dir / ".hydra").mkdir(parents=True)
    config = {"task_name": f"sweep_{sweep}", "seed": seed, "model": {"arch": arch},
              "data": {"cage_ratio": 0.1, "n_objects": n_objects}}
    (job_dir / ".hydra" / "config.yaml").write_text(yaml.safe_dump(config))
    choices = {"hydra": {"runtime": {"choices": {"data": data, "model": arch}}}}
    (job_dir / ".hydra" / "hydra.yaml").write_text(yaml.safe_dump(choices))
    (job_dir / "metrics.json").write_text(json.dumps(metrics))


def test_mask_objects_report_matches_table_1(tmp_path):
    sweep = tmp_path / "sweep"
    sweep.mkdir()
    (sweep / "multirun.yaml").write_text("{}")
    for i, (data, n) in enumerate([("pc_general", 1), ("pc_general", None), ("pc_band", 100)]):
        fake_job(sweep / str(i), "mask_objects", data, "multires", n,
                 {"test/auroc": 0.5 + i / 10, "test/ap": 0.4, "test/f1": 0.3, "test/acc": 0.2})
    (sweep / "3" / ".hydra").mkdir(parents=True)  # a job that has not finished
    paths = write_report(sweep, tmp_path / "out")
    with paths["csv"].open() as f:
        rows = {(r["dataset"], r["training objects"]): r for r in csv.DictReader(f)}
    assert rows[("pc_general", "1")]["paper AUC"] == "0.92"
    assert rows[("pc_general", "all")]["paper AP"] == "1.0"
    assert rows[("pc_band", "100")]["paper AUC"] == "0.92"
    assert float(rows[("pc_band", "100")]["test AUROC"]) == pytest.approx(0.7)
    assert "Not finished (left out): 3" in paths["md"].read_text()


def test_clearance_report_lists_interval_errors_in_order(tmp_path):
    sweep = tmp_path / "sweep"
    sweep.mkdir()
    (sweep / "multirun.yaml").write_text("{}")
    metrics = {"test/mse": 0.01, "test/mae": 0.05, "test/mse_q8-12": 0.3, "test/mse_q0-1": 0.1,
               "test/mse_q2-4": 0.2}
    for i, arch in enumerate(("multires", "singleres")):
        fake_job(sweep / str(i), "clearance_objects", "pc_band", arch, 10, metrics)
    paths = write_report(sweep, tmp_path / "out")
    header = paths["csv"].read_text().splitlines()[0].split(",")
    assert header[-3:] == ["mse_q0-1", "mse_q2-4", "mse_q8-12"]


def test_bad_sweep_directories_give_clear_errors(tmp_path, capsys):
    assert report_main([str(tmp_path)]) == 1
    assert "not a Hydra multirun directory" in capsys.readouterr().err
    (tmp_path / "multirun.yaml").write_text("{}")
    assert report_main([str(tmp_path)]) == 1
    assert "no finished job" in capsys.readouterr().err


def test_killed_sweep_resumes_skipping_finished_runs(tmp_path):
    """SIGKILL a named sweep while its second run trains; the same command then skips the
    first run and resumes the second from its last checkpoint."""
    import os
    import signal
    import time

    sweep_dir = tmp_path / "sweep"
    cmd = [sys.executable, str(ROOT / "train.py"), "-m", "+sweep=cage_ratio",
           f"data.root={SHIPPED_DATASETS['pc_band']}", "model=multires", "data.cage_ratio=0.1",
           "seed=0,1", "trainer.max_steps=400", "trainer.val_check_interval=20",
           "+trainer.limit_val_batches=1", "+trainer.limit_test_batches=2", "data.n_objects=4",
           "data.batch_size=16", "model.width=2", "num_threads=1", "logger=csv", "calibrate=false",
           "callbacks.early_stopping=null",
           f"hydra.sweep.dir={sweep_dir}"]
    proc = subprocess.Popen(cmd, cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            start_new_session=True)
    second = sweep_dir / "1" / "checkpoints" / "last.ckpt"
    deadline = time.time() + 300
    while not second.is_file() and time.time() < deadline and proc.poll() is None:
        time.sleep(0.2)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    assert second.is_file() and not (sweep_dir / "1" / "metrics.json").exists()
    first = (sweep_dir / "0" / "metrics.json").read_text()
    rerun = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert rerun.returncode == 0, rerun.stderr[-3000:]
    log = rerun.stdout + rerun.stderr
    assert "finished run at" in log and "resuming from" in log
    assert (sweep_dir / "0" / "metrics.json").read_text() == first
    runs, missing = read_sweep(sweep_dir)
    assert not missing and sorted(int(r.config["seed"]) for r in runs) == [0, 1]
    assert all(r.metrics["global_step"] == 400 for r in runs)
    assert {r.metrics["run/num_threads"] for r in runs} == {1}
    # the report aggregates the two seeds of the one configuration
    page = write_report(sweep_dir, tmp_path / "report")["md"].read_text()
    assert "## Over seeds" in page and "\n| multires | 0.1 | 2 | " in page
    # a rerun with another grid into the same directory is refused, naming what differs
    other = subprocess.run([*cmd[:-1], "data.cage_ratio=0.2", cmd[-1]], cwd=ROOT,
                           capture_output=True, text=True, timeout=600)
    assert other.returncode != 0
    assert "data.cage_ratio" in other.stdout + other.stderr


def test_a_seed_list_with_a_repeated_seed_is_refused(tmp_path):
    run = subprocess.run(
        [sys.executable, str(ROOT / "train.py"), "-m", "seed=0,1,1", "debug=fast_dev_run",
         f"hydra.sweep.dir={tmp_path}"], cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert run.returncode == 2
    assert "bad seed list [0, 1, 1]: seed(s) [1] repeat" in run.stderr
    assert not any(p.is_dir() for p in tmp_path.iterdir())

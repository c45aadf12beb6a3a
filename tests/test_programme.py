"""``python -m sweeps.programme``: sweeps restored, run and archived one after another, and
stopped as a whole process group."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from cagelearn.datasets import SHIPPED_DATASETS
from sweeps.programme import train_commands

ROOT = Path(__file__).resolve().parents[1]
TINY_RUN = [f"data.root={SHIPPED_DATASETS['pc_band']}", "model=multires", "data.cage_ratio=0.1",
            "trainer.val_check_interval=2", "+trainer.limit_val_batches=1",
            "+trainer.limit_test_batches=1", "data.n_objects=4", "data.batch_size=16",
            "model.width=2", "num_threads=1", "logger=csv", "calibrate=false",
            "callbacks.early_stopping=null"]


def programme(tmp_path: Path, *extra: str) -> list[str]:
    """The programme command of one tiny cage_ratio run (seed 0) under ``tmp_path``."""
    return [sys.executable, "-m", "sweeps.programme", "cage_ratio", "--scale", "smoke",
            "--seeds", "0", "--jobs", "1", "--log-dir", str(tmp_path / "out"),
            "--archive-root", str(tmp_path / "archive"), "--", *TINY_RUN, *extra]


@pytest.mark.slow  # tests/test_archive.py covers the archive and restore on every run
def test_a_programme_runs_archives_and_then_skips_its_sweep(tmp_path):
    command = programme(tmp_path, "trainer.max_steps=4")
    first = subprocess.run(command, cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert first.returncode == 0, first.stderr[-3000:]
    archived = tmp_path / "archive" / "sweep_cage_ratio" / "smoke" / "0" / "metrics.json"
    assert archived.is_file()
    log = tmp_path / "out" / "logs" / "programme" / "cage_ratio.log"
    assert "+sweep=cage_ratio" in log.read_text()
    # a fresh sweep directory (a new machine): restored from the archive, nothing trained
    sweep_dir = tmp_path / "out" / "multirun" / "sweep_cage_ratio" / "smoke"
    subprocess.run(["rm", "-r", str(sweep_dir)], check=True)
    again = subprocess.run(command, cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert again.returncode == 0, again.stderr[-3000:]
    assert "restored 1" in again.stdout and "unchanged 1" in again.stdout
    assert "finished run at" in log.read_text()


def test_stopping_a_programme_stops_its_whole_sweep(tmp_path):
    """SIGTERM while two runs train side by side (joblib workers): the programme exits, and no
    process of the sweep's process group goes on training."""
    command = programme(tmp_path, "trainer.max_steps=100000")
    command[command.index("--seeds") + 1], command[command.index("--jobs") + 1] = "0,1", "2"
    proc = subprocess.Popen(command, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)
    sweep_dir = tmp_path / "out" / "multirun" / "sweep_cage_ratio" / "smoke"
    deadline = time.time() + 300
    while time.time() < deadline and proc.poll() is None and not all(
            (sweep_dir / job / "checkpoints" / "last.ckpt").is_file() for job in "01"):
        time.sleep(0.5)
    leader = [int(pid) for pid in _pids() if "train.py" in _cmdline(pid)
              and str(tmp_path) in _cmdline(pid)]
    assert len(leader) == 1, proc.stderr.read() if proc.poll() is not None else leader
    group = os.getpgid(leader[0])
    assert len([p for p in _pids() if _pgid(p) == group]) >= 3  # the leader and two workers
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130 and "the same command resumes" in err
    time.sleep(1)
    assert [p for p in _pids() if _pgid(p) == group and _alive(p)] == []


def _pids() -> list[str]:
    return [pid for pid in os.listdir("/proc") if pid.isdigit()]


def _alive(pid: str) -> bool:
    """Not exited: a zombie waits only for its (re)parent to reap it."""
    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:
        return False


def _pgid(pid: str) -> int | None:
    try:
        return os.getpgid(int(pid))
    except OSError:
        return None


def _cmdline(pid: str) -> str:
    try:
        return Path(f"/proc/{pid}/cmdline").read_bytes().replace(b"\0", b" ").decode()
    except OSError:
        return ""


def train_command(name: str, scale: str, seeds: str, jobs: int, overrides: list[str]
                  ) -> list[str]:
    """The one multirun of a sweep at a scale that makes one."""
    (command,) = train_commands(name, scale, seeds, jobs, overrides)
    return command


def test_the_train_command_seeds_every_sweep_but_the_vae_and_self_seeded_ones():
    assert "seed=0,1,2" in train_command("cage_ratio", "medium", "0,1,2", 2, [])
    assert not any(a.startswith("seed=") for a in train_command("vae", "medium", "0,1", 2, []))
    threads = train_command("threads", "medium", "0,1,2", 2, [])
    assert not any(a.startswith("seed=") for a in threads)  # its grid sweeps seed itself


def test_runs_go_side_by_side_unless_the_sweep_varies_the_thread_count():
    assert "hydra.launcher.n_jobs=2" in train_command("cage_ratio", "medium", "0,1,2", 2, [])
    assert not any("launcher" in a for a in train_command("cage_ratio", "medium", "0", 1, []))
    # threads runs at 2 threads a run: two side by side would share the 2 cores
    assert not any("launcher" in a for a in train_command("threads", "medium", "0,1,2", 2, []))

"""``python eval.py task=noise``: Table 3 and Fig. 20 on the shipped data (Hamming; few
rotations and levels)."""

import json
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_table3(tmp_path):
    run = subprocess.run(
        [sys.executable, str(ROOT / "eval.py"), "task=noise", f"hydra.run.dir={tmp_path}",
         "num_threads=1", "task.metrics=[hamming]", "task.n_queries=2", "task.n_rotations=12",
         "task.salt_pepper=[0.1]", "task.blur=[21]"],
        capture_output=True, text=True, cwd=ROOT, timeout=300,
    )
    assert run.returncode == 0, run.stderr[-3000:]
    results = json.loads((tmp_path / "results.json").read_text())
    table = results["table3"]
    assert set(table) == {"no disturbance", "S&P 0.1", "blur 21x21"}
    for row in table.values():
        assert 0 <= row["hamming"]["cf_top1"] <= 100
        assert row["hamming"]["cage_top1"] in (0.0, 50.0, 100.0)
    markdown = (tmp_path / "noise_table3.md").read_text().splitlines()
    assert markdown[0].startswith("| disturbance | hamming C_free (%)") and len(markdown) == 5
    assert (tmp_path / "noise_fig20.png").stat().st_size > 5_000


def test_bad_blur_kernel_exits_nonzero(tmp_path):
    run = subprocess.run(
        [sys.executable, str(ROOT / "eval.py"), "task=noise", f"hydra.run.dir={tmp_path}",
         "task.metrics=[hamming]", "task.blur=[10]"],
        capture_output=True, text=True, cwd=ROOT, timeout=300,
    )
    assert run.returncode != 0 and "odd" in run.stdout + run.stderr

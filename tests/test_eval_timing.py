"""``python eval.py task=timing``: pipeline latency and throughput, labeller time per config."""

import time

import pytest
from eval_run import run_eval

from cagelearn.evaluation.timing import median_seconds


def test_median_seconds_of_a_known_sleep():
    assert 0.009 < median_seconds(lambda: time.sleep(0.01), repeats=3) < 0.05


def test_timing_table(tmp_path, tiny_checkpoints):
    r = run_eval("timing", tmp_path, tiny_checkpoints, "task.batch=40", "task.singles=10",
                 "task.repeats=1", "task.grid_configs=10", "task.cage_configs=2",
                 "task.rrt_configs=1", "task.rrt_iterations=500")
    assert 0 < r["pipeline_single_p50_ms"] <= r["pipeline_single_p95_ms"]
    for key in ("pipeline_batch_configs_per_s", "mask_net_configs_per_s", "render_configs_per_s",
                "grid_mix_ms_per_config", "grid_cage_ms_per_config", "rrt_cage_s_per_config"):
        assert r[key] > 0, key
    paper = r["rrt_cage_s_per_config"] * 4_000_000 / 500 / 60  # linear in the cap
    assert r["rrt_cage_paper_cap_min_per_config"] == pytest.approx(paper)
    table = (tmp_path / "timing.md").read_text().splitlines()
    assert table[2] == "| measure | here | paper |" and len(table) == 16
    assert "< 6 ms (GTX 1080)" in table[4] and table[-1].endswith("| minutes |")

"""cagelearn.report.reproduction: the verdict page from archived sweeps and eval results."""

from __future__ import annotations

import json
from pathlib import Path

import yaml

from cagelearn.report.findings import DOES_NOT_HOLD, HOLDS, INCONCLUSIVE
from cagelearn.report.reproduction import (
    SUPERSEDED,
    acquisition_rows,
    build,
    compute_text,
    escape_rows,
    vae_sweep_rows,
    verdict_of,
)
from cagelearn.report.runs import read_sweep
from cagelearn.report.sweeps import CAGE_RATIO_CLAIM


def write_job(job_dir: Path, seed: int, arch: str, ratio: float, mse: float) -> None:
    """A finished cage_ratio job as train.py (or sweeps.archive) leaves one."""
    (job_dir / ".hydra").mkdir(parents=True)
    config = {"task_name": "sweep_cage_ratio", "seed": seed, "num_threads": 1,
              "model": {"arch": arch}, "data": {"cage_ratio": ratio, "n_objects": None}}
    (job_dir / ".hydra" / "config.yaml").write_text(yaml.safe_dump(config))
    choices = {"hydra": {"runtime": {"choices": {"data": "pc_band", "model": arch}}}}
    (job_dir / ".hydra" / "hydra.yaml").write_text(yaml.safe_dump(choices))
    metrics = {"test/mse": mse, "test/auroc": 0.9, "test/ap": 0.9, "perf/wall_s": 600.0,
               "run/num_threads": 1}
    (job_dir / "metrics.json").write_text(json.dumps(metrics))


def test_page_gathers_sweep_escape_and_acquisition_verdicts(tmp_path):
    runs = tmp_path / "runs"
    sweep = runs / "sweep_cage_ratio" / "medium"
    job = 0
    for ratio, (multi, single) in ((0.1, (0.06, 0.15)), (0.2, (0.10, 0.10))):
        for seed in range(3):
            write_job(sweep / str(job), seed, "multires", ratio, multi + 0.001 * seed)
            write_job(sweep / str(job + 1), seed, "singleres", ratio, single + 0.002 * seed)
            job += 2
    (sweep / "multirun.yaml").write_text("{}")
    results = tmp_path / "results"
    (results / "reproduction").mkdir(parents=True)
    escape = {"trials": 30, "engine": "box2d", "escape_tests": ["hull", "separated"],
              "objects": {"clench": {
        "configs": 300, "by_test": {
            "hull": {"pearson_q_cl": 0.2, "pearson_q_cl_ci95": [0.09, 0.31]},
            "separated": {"pearson_q_cl": -0.5, "pearson_q_cl_ci95": [-0.6, -0.4]}}}}}
    (results / "reproduction" / "escape_full.json").write_text(json.dumps(escape))
    page, summary = build(runs, results, "medium")
    rows = {r["finding"]: r for r in summary["rows"]}
    row = rows[CAGE_RATIO_CLAIM]
    assert row["verdict"] == f"mixed: {HOLDS} (cage ratio 10%); {INCONCLUSIVE} (cage ratio 20%)"
    assert row["compute"] == "12 of 24 runs, 2.0 run-hours at 1 thread(s)"  # conf/sweep's grid
    clench = rows["escape time falls as Q_cl rises: clench (Fig. 17)"]
    assert clench["verdict"] == f"mixed: {HOLDS} (separated test); {DOES_NOT_HOLD} (hull test)"
    assert clench["paper"] == "r = -0.462"
    # the sweep's own report is written beside the page, and missing sources are listed
    assert (results / "reproduction" / "cage_ratio" / "cage_ratio.md").is_file()
    assert "[cage_ratio](reproduction/cage_ratio/cage_ratio.md)" in page
    assert any("sweep `mask_objects`" in m for m in summary["missing"])
    assert any("`acquisition`" in m for m in summary["missing"])


def test_compute_counts_runs_at_added_seeds_apart_from_the_plan(tmp_path):
    sweep = tmp_path / "sweep"
    for job, seed in enumerate((0, 1, 2, 3, 4)):
        write_job(sweep / str(job), seed, "multires", 0.1, 0.05)
    (sweep / "multirun.yaml").write_text("{}")
    runs, _ = read_sweep(sweep)
    assert compute_text(runs, 24) == (
        "3 of 24 runs + 2 at added seeds 3, 4, 0.8 run-hours at 1 thread(s)")
    assert compute_text(runs[:3], 24) == "3 of 24 runs, 0.5 run-hours at 1 thread(s)"


def test_acquisition_rows_read_paired_differences_either_way():
    paired = [  # a - b with its interval, as task=acquisition writes them
        {"a": "vae", "b": "hausdorff", "column": "cf_top1", "difference": 10.0, "low": 4.0,
         "high": 16.0},
        {"a": "hamming", "b": "vae", "column": "cf_top1", "difference": -3.0, "low": -9.0,
         "high": 2.0},  # the claim asks vae - hamming: read flipped
        {"a": "hausdorff", "b": "vae", "column": "cage_top1", "difference": 1.0, "low": -5.0,
         "high": 6.0},
    ]
    rows = {r.finding: r for r in acquisition_rows(
        {"table2_paired": paired, "bootstrap": {"n_queries": 30}}, "cmd")}
    cf = rows["the VAE finds the most collision-free placements (Table 2)"]
    assert cf.verdict == f"mixed: {HOLDS} (vae − hausdorff, collision-free top 1 (%)); " \
                         f"{INCONCLUSIVE} (vae − hamming, collision-free top 1 (%))"
    assert "vae − hamming, collision-free top 1 (%): +3 [-2, +9]" in cf.ours
    same = rows["no significant difference between Hausdorff and the VAE (Table 2)"]
    assert same.verdict == f"**{HOLDS}**" and "n = 30 query objects" in same.ours


def test_vae_sweep_rows_judge_the_vae_chosen_on_val():
    def vae(job, cf_low):
        return {"job": job, "training": {"wall_s": 1800.0}, "paired": [
            {"a": "vae", "b": "hausdorff", "column": "cf_top1", "difference": cf_low + 5,
             "low": cf_low, "high": cf_low + 10},
            {"a": "vae", "b": "hausdorff", "column": "cage_top1", "difference": 0.0,
             "low": -8.0, "high": 8.0}]}

    table = {"vaes": [vae("0_shipped", -20.0), vae("1_mix", 2.0)], "selected": "1_mix",
             "bootstrap": {"n_queries": 30}, "run/wall_s": 600.0}
    rows = {r.finding: r for r in vae_sweep_rows(table, "cmd")}
    cf = rows["the VAE finds the most collision-free placements (Table 2); VAE sweep: 1_mix, "
              "chosen on val among 2"]
    assert cf.verdict == f"**{HOLDS}**" and "+7 [+2, +12]" in cf.ours  # 1_mix's, not 0's
    assert cf.compute == "2 VAEs, 1.0 run-hours; 10 min wall"
    assert vae_sweep_rows({**table, "selected": None}, "cmd") == []


def test_verdict_of_one_kind_is_that_kind():
    assert verdict_of([("a", HOLDS), ("b", HOLDS)]) == f"**{HOLDS}**"
    escape = {"trials": 10, "engine": "box2d", "objects": {"disk": {
        "configs": 5, "pearson_q_cl": -0.6, "pearson_q_cl_ci95": [-0.8, -0.3]}}}
    rows = escape_rows(escape, "cmd")
    assert rows[0].verdict == f"**{HOLDS}**" and "hull: r = -0.60" in rows[0].ours
    # made on the old physics (no engine recorded): superseded, whatever its r
    old = escape_rows({k: v for k, v in escape.items() if k != "engine"}, "cmd")
    assert old[0].verdict == SUPERSEDED and old[0].ours == rows[0].ours


def test_a_mixed_verdict_keeps_contexts_with_commas_apart():
    verdicts = [("pc_band, multires", HOLDS), ("pc_band, singleres", HOLDS),
                ("pc_general, multires", INCONCLUSIVE)]
    assert verdict_of(verdicts) == (f"mixed: {HOLDS} (pc_band, multires / pc_band, singleres); "
                                    f"{INCONCLUSIVE} (pc_general, multires)")


def test_page_has_a_section_for_the_sweeps_on_the_paper_size_datasets(tmp_path):
    runs = tmp_path / "runs"
    sweep = runs / "sweep_clearance_objects" / "medium_paper"
    for arch, mse in (("multires", 0.01), ("singleres", 0.02)):
        for seed in range(3):
            # jobs named by their overrides (conf/scale/medium_paper.yaml), not numbered
            job_dir = sweep / f"data.n_objects=1000,data=pc_general,model={arch},seed={seed}"
            (job_dir / ".hydra").mkdir(parents=True)
            config = {"task_name": "sweep_clearance_objects", "seed": seed, "num_threads": 1,
                      "scale_name": "medium_paper", "model": {"arch": arch},
                      "data": {"cage_ratio": 0.1, "n_objects": 1000}}
            (job_dir / ".hydra" / "config.yaml").write_text(yaml.safe_dump(config))
            choices = {"hydra": {"runtime": {"choices": {"data": "pc_general", "model": arch}}}}
            (job_dir / ".hydra" / "hydra.yaml").write_text(yaml.safe_dump(choices))
            metrics = {"test/mse": mse + 0.001 * seed, "test/mae": 0.1, "perf/wall_s": 300.0,
                       "run/num_threads": 1, "data/train_objects": 1000}
            (job_dir / "metrics.json").write_text(json.dumps(metrics))
    (sweep / "multirun.yaml").write_text("{}")
    results = tmp_path / "results"
    page, summary = build(runs, results, "medium")
    (gain,) = [r for r in summary["paper_size_rows"] if r["finding"].startswith("multi-res beats")]
    assert gain["verdict"] == f"**{HOLDS}**" and "pc_general, 1000 objects" in gain["ours"]
    assert gain["compute"].startswith("6 of 54 runs")  # (5 + 4) cells x 2 archs x 3 seeds
    assert "data=pc_general data.n_objects=1000,null,100,10,1" in gain["command"]
    assert "## At the paper's dataset sizes" in page
    assert not any(r["finding"].startswith("multi-res beats") for r in summary["rows"])
    report = results / "reproduction" / "clearance_objects-medium_paper" / "clearance_objects.md"
    assert report.is_file()
    assert any("sweep `mask_objects` at scale medium_paper" in m for m in summary["missing"])

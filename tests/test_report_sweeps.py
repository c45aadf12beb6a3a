"""Sweep reports over seeds: error bars, one table row per configuration, findings' verdicts."""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import pytest
import yaml
from matplotlib.collections import PolyCollection
from matplotlib.container import ErrorbarContainer

from cagelearn.report.__main__ import write_report
from cagelearn.report.findings import (
    DOES_NOT_HOLD,
    HOLDS,
    INCONCLUSIVE,
    Finding,
    best_of,
    read_findings,
)
from cagelearn.report.runs import Run, read_sweep
from cagelearn.report.seeds import summarize, t_interval
from cagelearn.report.sweeps import (
    BEST_RATIO_CLAIM,
    CAGE_RATIO_CLAIM,
    FEW_OBJECTS_CLAIM,
    GAIN_CLAIM,
    NO_GAIN_CLAIM,
    cage_ratio,
    clearance_intervals,
    clearance_objects,
    mask_objects,
    thread_spread,
    threads,
)

SEEDS = (0, 1, 2)


def make_run(sweep: str, seed: int, metrics: dict[str, float], *, data: str = "pc_band",
             arch: str = "multires", ratio: float = 0.1, n_objects: int | None = None,
             scale: str = "medium", curves: dict[str, list[float]] | None = None,
             num_threads: int = 1) -> Run:
    """A run as :func:`~cagelearn.report.runs.read_run` gives one."""
    config = {"task_name": f"sweep_{sweep}", "seed": seed, "scale_name": scale,
              "num_threads": num_threads,
              "model": {"arch": arch},  # data.root: the same interpolation for every dataset
              "data": {"root": "${paths.log_dir}/datasets/${hydra:runtime.choices.data}-cpu",
                       "cage_ratio": ratio, "n_objects": n_objects}}
    return Run(job_dir=Path(f"{sweep}/{data}-{arch}-{ratio}-{n_objects}-{num_threads}-{seed}"),
               sweep_name=sweep, choices={"data": data, "model": arch}, config=config,
               metrics=metrics, curves=curves)


def cage_ratio_runs() -> list[Run]:
    """3 seeds of multires / singleres at 10 % and 20 %: test MSE of seed s is ``mse[s]``,
    AUROC ``base + 0.01 * s``, F1 curves ``0.5 + 0.1 * s`` at every threshold."""
    cells = {  # (arch, ratio): (mse per seed, auroc base)
        ("multires", 0.1): ((0.10, 0.11, 0.12), 0.80),  # beats singleres on MSE, not on AUROC
        ("singleres", 0.1): ((0.30, 0.31, 0.32), 0.90),
        # the per-seed differences to singleres at 20 % and to itself at 10 % straddle 0
        ("multires", 0.2): ((0.14, 0.10, 0.18), 0.85),
        ("singleres", 0.2): ((0.15, 0.12, 0.18), 0.85),
    }
    runs = []
    for (arch, ratio), (mse, auroc) in cells.items():
        for s in SEEDS:
            curves = {"thresholds": [0.0, 0.5, 1.0], "f1": [0.5 + 0.1 * s] * 3,
                      "accuracy": [0.6] * 3}
            runs.append(make_run("cage_ratio", s, {"test/mse": mse[s],
                                                   "test/auroc": auroc + 0.01 * s,
                                                   "test/ap": 0.9, "test/f1": 0.8,
                                                   "test/acc": 0.7},
                                 arch=arch, ratio=ratio, curves=curves))
    return runs


def errorbars(ax) -> list[ErrorbarContainer]:
    return [c for c in ax.containers if isinstance(c, ErrorbarContainer)]


def by_claim(findings: list[Finding], claim: str, context: str, metric: str) -> Finding:
    (found,) = [f for f in findings
                if (f.claim, f.context, f.metric) == (claim, context, metric)]
    return found


def test_cage_ratio_plots_seed_means_with_intervals_and_bands():
    report = cage_ratio(cage_ratio_runs())
    mse_ax, f1_ax, _ = report.figure.axes
    bars = errorbars(mse_ax)
    assert len(bars) == 2  # multires, singleres
    line, caps, _ = bars[0].lines
    assert list(line.get_ydata()) == pytest.approx([0.11, 0.14])  # multires at 10 %, 20 %
    assert caps  # capsize: the interval is drawn with caps
    assert "mean ± 95 % t interval over 3 seeds" in report.figure.get_suptitle()
    assert len(f1_ax.lines) == 4  # one seed-mean curve per configuration, not per run
    assert list(f1_ax.lines[0].get_ydata()) == pytest.approx([0.6] * 3)
    bands = [c for c in f1_ax.collections if isinstance(c, PolyCollection)]
    assert len(bands) == 4
    low, high = t_interval([0.5, 0.6, 0.7])[2:]
    ys = bands[0].get_paths()[0].vertices[:, 1]
    assert ys.min() == pytest.approx(low) and ys.max() == pytest.approx(high)


def test_cage_ratio_table_has_one_row_per_configuration():
    runs = cage_ratio_runs()
    report = cage_ratio(runs)
    assert report.table_columns[:4] == ["arch", "cage ratio", "n", "test MSE"]
    assert len(report.table_rows) == 4
    row = {(r[0], r[1]): r for r in report.table_rows}[("multires", "0.1")]
    mse = summarize([r for r in runs if (r.arch, r.cage_ratio) == ("multires", 0.1)], "test/mse")
    assert row[2] == "3" and row[3] == mse.text(with_n=False) and row[3].startswith("0.11 ± ")
    assert row[4] == "0.0634"  # the paper's column
    assert report.columns[0] == "seed" and len(report.rows) == 12
    assert [r[0] for r in report.rows[:3]] == [0, 1, 2]


def test_cage_ratio_findings_verdicts():
    findings = cage_ratio(cage_ratio_runs()).findings
    mse10 = by_claim(findings, CAGE_RATIO_CLAIM, "cage ratio 10%", "test/mse")
    assert (mse10.a, mse10.b, mse10.expected, mse10.observed) == (
        "multires", "singleres", "a < b", "a < b")
    assert mse10.verdict == HOLDS
    assert mse10.a_value.mean == pytest.approx(0.11) and mse10.b_value.mean == pytest.approx(0.31)
    assert by_claim(findings, CAGE_RATIO_CLAIM, "cage ratio 10%", "test/auroc").verdict == (
        DOES_NOT_HOLD)  # singleres's AUROC is clearly higher
    assert by_claim(findings, CAGE_RATIO_CLAIM, "cage ratio 20%", "test/mse").verdict == (
        INCONCLUSIVE)
    multi = by_claim(findings, BEST_RATIO_CLAIM, "multires", "test/mse")
    assert multi.verdict == INCONCLUSIVE and "best by mean: 10%, not separated" in multi.note
    single = by_claim(findings, BEST_RATIO_CLAIM, "singleres", "test/mse")
    assert (single.a, single.b, single.verdict) == ("10%", "20%", DOES_NOT_HOLD)
    assert "best by mean: 20%, separated" in single.note


def test_best_of_needs_separation_from_every_other_value():
    def value(*xs: float):
        return summarize([make_run("x", s, {"m": x}) for s, x in enumerate(xs)], "m")

    low, mid, wide = value(1.0, 1.1, 1.2), value(2.0, 2.1, 2.2), value(0.0, 2.0, 4.0)
    holds = best_of("x", "c", "", "m", {"a": low, "b": mid}, "a", "a < b")
    assert (holds.verdict, holds.b) == (HOLDS, "b")
    assert best_of("x", "c", "", "m", {"a": low, "b": mid, "c": wide}, "a",
                   "a < b").verdict == INCONCLUSIVE  # "c" overlaps "a"
    assert best_of("x", "c", "", "m", {"a": mid, "b": low, "c": wide}, "a",
                   "a < b").b == "b"  # the value that separates the other way
    one_seed = value(0.0)
    assert best_of("x", "c", "", "m", {"a": one_seed, "b": mid}, "a",
                   "a < b").verdict == INCONCLUSIVE
    assert best_of("x", "c", "", "m", {"b": mid}, "a", "a < b") is None


def test_clearance_intervals_error_bars_and_low_qcl_finding():
    runs = []
    for data, errors in (("pc_general", (0.5, 0.1, 0.2)),   # lowest Q_cl clearly largest
                         ("pc_band", (0.05, 0.3, 0.06))):   # a higher interval clearly larger
        for s in SEEDS:
            q = [e + 0.01 * s for e in errors]
            runs.append(make_run("clearance_intervals", s, {
                "test/mse": 0.1, "test/mae": 0.2, "test/mse_q0-1": q[0], "test/mse_q1-2": q[1],
                "test/mse_q2-4": q[2]}, data=data))
    report = clearance_intervals(runs)
    (ax,) = report.figure.axes
    bars = errorbars(ax)
    assert len(bars) == 2 and "over 3 seeds" in ax.get_title()
    heights = [p.get_height() for p in ax.containers[0]]  # the bars of pc_band
    assert heights == pytest.approx([0.06, 0.31, 0.07])
    segments = bars[0].lines[2][0].get_segments()  # their error bars: the t intervals
    low, high = t_interval([0.05, 0.06, 0.07])[2:]
    assert segments[0][:, 1].tolist() == pytest.approx([low, high])
    verdicts = {f.context.split(",")[0]: f for f in report.findings}
    assert verdicts["pc_general"].verdict == HOLDS and verdicts["pc_general"].a == "Q_cl 0–1"
    assert verdicts["pc_band"].verdict == DOES_NOT_HOLD and verdicts["pc_band"].b == "Q_cl 1–2"
    assert [r[:4] for r in report.table_rows] == [
        ["pc_band", "multires", "all", "3"], ["pc_general", "multires", "all", "3"]]


def test_mask_objects_trend_and_dataset_findings():
    runs = [make_run("mask_objects", s, {"test/auroc": auroc + 0.01 * s, "test/ap": 0.8},
                     data=data, n_objects=n)
            for data, n, auroc in (("pc_general", 1, 0.60), ("pc_general", None, 0.95),
                                   ("pc_band", 1, 0.61), ("pc_band", None, 0.94))
            for s in SEEDS]
    report = mask_objects(runs)
    assert len(errorbars(report.figure.axes[0])) == 2 and len(report.table_rows) == 4
    trend = [f for f in report.findings if f.metric == "test/auroc" and f.context == "pc_band"]
    assert [(f.a, f.b, f.verdict) for f in trend] == [("1 object", "all objects", HOLDS)]
    general = {f.metric: f for f in report.findings if f.context == "1 object"}
    # AUROC 0.61 vs 0.62: the intervals overlap, but every seed is 0.01 lower on PC-general
    auroc = general["test/auroc"]
    assert auroc.unpaired.direction == "unresolved" and auroc.paired.direction == "a < b"
    assert auroc.verdict == DOES_NOT_HOLD
    assert general["test/ap"].verdict == INCONCLUSIVE  # AP equal


def test_clearance_objects_claims_follow_the_object_count():
    runs = [make_run("clearance_objects", s, {"test/mse": mse + 0.001 * s, "test/mae": 0.1},
                     data="pc_general", arch=arch, n_objects=n, scale=scale)
            for scale in ("medium", "paper")
            for arch, n, mse in (("multires", 10, 0.2), ("singleres", 10, 0.21),
                                 ("multires", None, 0.01), ("singleres", None, 0.02))
            for s in SEEDS]
    medium = clearance_objects([r for r in runs if r.config["scale_name"] == "medium"])
    paper = clearance_objects([r for r in runs if r.config["scale_name"] == "paper"])
    assert by_claim(medium.findings, NO_GAIN_CLAIM, "pc_general, all objects",
                    "test/mse").verdict == DOES_NOT_HOLD  # 240 objects: multires better
    assert by_claim(paper.findings, GAIN_CLAIM, "pc_general, all objects",
                    "test/mse").verdict == HOLDS  # 3,048 objects
    trend = [f for f in paper.findings if f.claim.startswith("MSE falls")]
    assert [f.verdict for f in trend] == [HOLDS, HOLDS]
    assert len(errorbars(paper.figure.axes[0])) == 2


def test_the_recorded_training_objects_decide_where_multires_should_gain():
    def runs(scale, n_objects, recorded):
        return [make_run("clearance_objects", s, {"test/mse": mse + 0.001 * s,
                                                  "data/train_objects": recorded},
                         data="pc_general", arch=arch, n_objects=n_objects, scale=scale)
                for arch, mse in (("multires", 0.01), ("singleres", 0.02)) for s in SEEDS]

    paper_size = clearance_objects(runs("medium_paper", None, 3048) + runs("medium_paper", 1000,
                                                                           1000))
    assert by_claim(paper_size.findings, GAIN_CLAIM, "pc_general, all (3,048) objects",
                    "test/mse").verdict == HOLDS
    assert by_claim(paper_size.findings, GAIN_CLAIM, "pc_general, 1000 objects",
                    "test/mse").verdict == HOLDS
    # "all" of the cpu preset is 240 objects: below the paper's ~1,000
    small = clearance_objects(runs("medium", None, 240))
    assert by_claim(small.findings, NO_GAIN_CLAIM, "pc_general, all (240) objects",
                    "test/mse").verdict == DOES_NOT_HOLD


def test_the_papers_1000_objects_stand_beside_our_1000_row_where_there_is_one():
    def report(counts):
        return mask_objects([make_run("mask_objects", s, {"test/auroc": 0.9, "test/ap": 0.9},
                                      data="pc_general", n_objects=n)
                             for n in counts for s in SEEDS])

    def paper_auc(rep):
        col = rep.table_columns.index("paper AUC")
        return {row[1]: row[col] for row in rep.table_rows}

    assert paper_auc(report([1000, None])) == {"1000": "1", "all": ""}
    assert paper_auc(report([100, None])) == {"100": "0.97", "all": "1"}


def test_few_objects_finding_asks_the_lowest_interval_to_be_worst():
    runs = [make_run("clearance_objects", s, {"test/mse": 0.1, "test/mse_q0-1": q0 + 0.001 * s,
                                              "test/mse_q1-2": 0.02 + 0.001 * s},
                     data="pc_general", arch=arch, n_objects=n)
            for arch, n, q0 in (("multires", 10, 0.5), ("singleres", 10, 0.5),
                                ("multires", None, 0.01), ("singleres", None, 0.01))
            for s in SEEDS]
    (few,) = [f for f in clearance_objects(runs).findings if f.claim == FEW_OBJECTS_CLAIM]
    assert few.context == "pc_general, multires, 10 objects" and few.verdict == HOLDS
    assert (few.a, few.b) == ("Q_cl 0–1", "Q_cl 1–2")


def test_thread_spread_sets_thread_differences_beside_the_seed_spread():
    runs = [make_run("threads", s, {"test/mse": 0.1 + 0.01 * s + 0.002 * (t - 1),
                                    "test/auroc": 0.9, "test/ap": 0.9}, num_threads=t)
            for t in (1, 2) for s in SEEDS]
    spread = thread_spread(runs, "test/mse")
    assert spread.differences == pytest.approx([0.002] * 3)
    assert spread.seed_sd == pytest.approx(0.01)
    assert sorted(spread.by_threads) == [1, 2] and spread.by_threads[2].mean == pytest.approx(0.112)
    report = threads(runs)
    assert [r[:2] for r in report.table_rows] == [["1", "3"], ["2", "3"]]
    assert "mean 0.002" in report.notes and "sd over seeds 0.01" in report.notes
    assert len(report.figure.axes[0].lines) == 2  # one line over seeds per thread count


def fake_job(job_dir: Path, seed: int, arch: str, ratio: float, metrics: dict) -> None:
    """A finished cage_ratio job directory as train.py writes one."""
    (job_dir / ".hydra").mkdir(parents=True)
    config = {"task_name": "sweep_cage_ratio", "seed": seed, "model": {"arch": arch},
              "data": {"cage_ratio": ratio, "n_objects": None}}
    (job_dir / ".hydra" / "config.yaml").write_text(yaml.safe_dump(config))
    choices = {"hydra": {"runtime": {"choices": {"data": "pc_band", "model": arch}}}}
    (job_dir / ".hydra" / "hydra.yaml").write_text(yaml.safe_dump(choices))
    (job_dir / "metrics.json").write_text(json.dumps(metrics))


def test_written_report_holds_findings_md_csv_and_json(tmp_path):
    sweep = tmp_path / "sweep"
    sweep.mkdir()
    (sweep / "multirun.yaml").write_text("{}")
    jobs = [(arch, s) for arch in ("multires", "singleres") for s in SEEDS]
    for i, (arch, s) in enumerate(jobs):
        mse = (0.1 if arch == "multires" else 0.3) + 0.01 * s
        fake_job(sweep / str(i), s, arch, 0.1, {"test/mse": mse, "test/auroc": 0.9})
    fake_job(sweep / "6", 0, "multires", 0.2, {"test/mse": 0.2, "test/auroc": 0.9})  # one seed
    paths = write_report(sweep, tmp_path / "out")
    with paths["csv"].open() as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 7 and [r["seed"] for r in rows[:3]] == ["0", "1", "2"]
    page = paths["md"].read_text()
    assert "\n| multires | 0.1 | 3 | 0.11 ± " in page and "\n| multires | 0.2 | 1 | 0.2 |" in page
    assert "## Findings" in page and "**holds**" in page
    findings = read_findings(paths["findings"])
    expected = cage_ratio(read_sweep(sweep)[0]).findings
    assert [f.to_dict() for f in findings] == [f.to_dict() for f in expected]
    best = next(f for f in findings if f.claim == BEST_RATIO_CLAIM and f.context == "multires")
    assert best.b_value.n == 1 and math.isnan(best.b_value.low)  # NaN survives the JSON
    data = json.loads(paths["findings"].read_text())
    assert data["sweep"] == "cage_ratio" and "Student-t" in data["interval"]
    assert {f["verdict"] for f in data["findings"]} <= {HOLDS, DOES_NOT_HOLD, INCONCLUSIVE}

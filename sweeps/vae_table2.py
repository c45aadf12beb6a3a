"""``python -m sweeps.vae_table2 SWEEP_DIR [--data-root ROOT] [--out DIR] [OVERRIDE ...]``:
Table 2's retrieval rows for every finished VAE of a VAE sweep (``conf/sweep/vae.yaml``).

``python eval.py task=acquisition`` (no re-ranking, no planner; the known objects are
``ROOT``'s train split, the novel queries its test split) runs once with the rows
``[hausdorff, hamming]`` into ``DIR/baselines`` and once per VAE with ``task.vae=<its run
dir>`` and the row ``[vae]`` into ``DIR/<job>_<variant>``; the task gives each row its
bootstrap intervals over the queries. The paired differences VAE − Hausdorff and VAE − Hamming
(collision-free top 1, C_cage top 1) are bootstrapped from the runs' per-query sums
(``acquisition_table2_per_query.csv``) by :func:`cagelearn.acquisition.bootstrap.paired_table`
on the task's resamples (its seed and count: the queries, checked equal, are resampled alike),
as one run holding all three rows would. The VAE to compare is chosen without looking at the
test queries: each VAE also runs on the validation objects as queries (``task.query_split=val``,
into ``DIR/val/<job>_<variant>``) and the one with the highest collision-free top 1 there (then
in C_cage top 1, then the lower job) is ``selected``. An evaluation made before with the same
overrides is reused. Writes ``DIR/vae_table2.md`` and ``.json``. Trailing ``OVERRIDE``s go to
every ``eval.py`` (e.g. ``num_threads=1 task.n_queries=100``).
"""

from __future__ import annotations

import argparse
import json
import math
import subprocess
import sys
from pathlib import Path
from typing import Any

import yaml

from cagelearn.acquisition.bootstrap import Interval, paired_table, resample_indices
from cagelearn.acquisition.tables import (
    TABLE2_COLUMNS,
    column_digits,
    markdown_table,
    read_per_query,
)
from cagelearn.report.reproduction import PAPER_TABLE2
from cagelearn.report.runs import Run, read_sweep

ROOT = Path(__file__).resolve().parents[1]
DEFAULT_DATA_ROOT = "outputs/datasets/pc_band-cpu"
BASELINES = ("hausdorff", "hamming")
COMPARED = ("cf_top1", "cage_top1")
"""Columns whose paired differences VAE − baseline are bootstrapped."""
SHOWN = ("cf_top1", "cage_top1", "qcl_top1")
"""Columns shown with their intervals for each row."""
HEADERS = dict(TABLE2_COLUMNS)
BASELINE_DIR = "baselines"
VAL_DIR = "val"
SELECTION = ("cf_top1", "cage_top1")
"""The validation columns that choose the VAE, in order (highest first)."""
PER_QUERY_FILE = "acquisition_table2_per_query.csv"


def eval_overrides(metrics: list[str], data_root: Path, out_dir: Path, extra: list[str],
                   vae: Path | None = None) -> list[str]:
    """The ``eval.py`` overrides of Table 2's ``metrics`` rows (module docstring)."""
    return ["task=acquisition", f"data_root={data_root}", f"task.metrics=[{','.join(metrics)}]",
            *([f"task.vae={vae}"] if vae else []), "task.rerank=[]", "task.planner=false",
            f"hydra.run.dir={out_dir}", *extra]


def job_name(run: Run) -> str:
    """``<job number>_<variant>`` (the job number alone without a ``vae_variant``)."""
    variant = run.choices.get("vae_variant")
    return f"{run.job_dir.name}_{variant}" if variant else run.job_dir.name


def evaluate(out_dir: Path, overrides: list[str]) -> dict[str, Any]:
    """``eval.py``'s ``results.json`` in ``out_dir`` (with ``per_query``: its rows' per-query
    sums), made unless ``out_dir`` holds one made with the same overrides (Hydra's
    ``.hydra/overrides.yaml``)."""
    recorded = out_dir / ".hydra" / "overrides.yaml"
    results = out_dir / "results.json"
    task_overrides = [o for o in overrides if not o.startswith("hydra.")]  # what Hydra records
    if not (results.is_file() and recorded.is_file()
            and yaml.safe_load(recorded.read_text()) == task_overrides):
        print(f"Table 2 rows -> {out_dir}", flush=True)
        subprocess.run([sys.executable, str(ROOT / "eval.py"), *overrides], check=True,
                       cwd=ROOT)
    queries, per_query = read_per_query(out_dir / PER_QUERY_FILE)
    return {**json.loads(results.read_text()), "queries": queries, "per_query": per_query}


def interval(cell: dict[str, Any], n_resamples: int) -> Interval:
    """An :class:`Interval` back from its ``results.json`` form (None: NaN)."""
    def number(x: float | None) -> float:
        return math.nan if x is None else float(x)

    return Interval(number(cell["value"]), number(cell["low"]), number(cell["high"]),
                    int(cell["undefined"]), n_resamples)


def paired_with_baselines(vae: dict[str, Any], baselines: dict[str, Any]
                          ) -> list[dict[str, Any]]:
    """VAE − each baseline in each of :data:`COMPARED`, paired on the task's resamples of the
    queries; ``ValueError`` unless both evaluations judged the same queries alike."""
    for key in ("queries", "bootstrap"):
        if vae[key] != baselines[key]:
            raise ValueError(f"the VAE's and the baselines' evaluations differ in {key}: make "
                             "them with the same data root and overrides")
    boot = baselines["bootstrap"]
    indices = resample_indices(boot["n_queries"], boot["seed"], boot["n_resamples"])
    rows = {"vae": vae["per_query"]["vae"],
            **{b: baselines["per_query"][b] for b in BASELINES}}
    return [p.as_dict(column_digits(p.column))
            for p in paired_table(rows, COMPARED, indices, boot["confidence"]) if p.a == "vae"]


def selected_job(val_rows: dict[str, dict[str, float]]) -> str | None:
    """The job whose validation Table 2 row is best in :data:`SELECTION` (then the first)."""
    def key(job: str) -> tuple[float, ...]:
        row = val_rows[job]
        return tuple(-math.inf if row.get(c) is None else float(row[c]) for c in SELECTION)

    return max(val_rows, key=key, default=None)


def collect(runs: list[Run], evaluated: dict[str, dict[str, Any]], baselines: dict[str, Any],
            validated: dict[str, dict[str, Any]], sweep_dir: Path, data_root: Path
            ) -> dict[str, Any]:
    """The JSON table: per VAE its training numbers, validation and test Table 2 rows, test
    intervals and paired differences against the baselines; the VAE chosen on validation; the
    baselines' rows; the paper's rows; the evaluations' summed wall time."""
    rows = []
    val_rows = {job: results["table2"]["vae"] for job, results in validated.items()}
    for run in runs:
        results = evaluated[job_name(run)]
        m = run.metrics
        rows.append({
            "job": job_name(run), "job_dir": str(run.job_dir),
            "variant": run.choices.get("vae_variant"),
            "training": {"global_step": m["global_step"], "early_stopped": m["early_stopped"],
                         "wall_s": m.get("perf/wall_s"),
                         "best_val_loss": m["best/val/loss"], "test_loss": m["test/loss"],
                         "test_active_dims": m.get("test/active_dims")},
            "val_table2": val_rows[job_name(run)],
            "table2": results["table2"]["vae"],
            "intervals": results["table2_intervals"]["vae"],
            "paired": paired_with_baselines(results, baselines),
        })
    return {
        "sweep_dir": str(sweep_dir), "data_root": str(data_root),
        "n_queries": baselines["n_queries"], "n_known": baselines["n_known"],
        "bootstrap": baselines["bootstrap"],
        "baselines": {row: {"table2": baselines["table2"][row],
                            "intervals": baselines["table2_intervals"][row]}
                      for row in BASELINES},
        "vaes": rows,
        "selected": selected_job(val_rows),
        "selection": "the highest collision-free top 1 on the validation objects as queries "
                     "(then in C_cage top 1)",
        "paper": {row: PAPER_TABLE2[row] for row in ("vae", *BASELINES)},
        "run/wall_s": sum(float(r.get("run/wall_s", 0.0)) for r in
                          (baselines, *evaluated.values(), *validated.values())),
    }


def markdown(table: dict[str, Any]) -> str:
    """The Markdown page of :func:`collect`'s table."""
    boot = table["bootstrap"]
    n = boot["n_resamples"]
    pairs = [(b, c) for c in COMPARED for b in BASELINES]
    header = (["row", "steps", "best val/loss", "test/loss"]
              + [f"val: {HEADERS[c]}" for c in SELECTION] + [HEADERS[c] for c in SHOWN]
              + [f"vae − {b}, {HEADERS[c].split(' (')[0]} (pp)" for b, c in pairs])

    def cells(intervals: dict[str, Any]) -> list[str]:
        return [interval(intervals[c], n).text(column_digits(c)) for c in SHOWN]

    lines = []
    for vae in table["vaes"]:
        t = vae["training"]
        paired = {(p["b"], p["column"]): p["text"] for p in vae["paired"]}
        chosen = " **(selected on val)**" if vae["job"] == table["selected"] else ""
        lines.append([f"vae {vae['job']}{chosen}", str(t["global_step"]) + (" (early stop)"
                      if t["early_stopped"] else ""), f"{t['best_val_loss']:.0f}",
                      f"{t['test_loss']:.0f}",
                      *[f"{vae['val_table2'][c]:.{column_digits(c)}f}" for c in SELECTION],
                      *cells(vae["intervals"]), *[paired[pair] for pair in pairs]])
    blank = [""] * len(SELECTION)
    for row, base in table["baselines"].items():
        lines.append([row, "", "", "", *blank, *cells(base["intervals"]), *[""] * len(pairs)])
    for row, paper in table["paper"].items():
        lines.append([f"paper {row}", "", "", "", *blank,
                      *[f"{paper[c]:.{column_digits(c)}f}" if c in paper else "—" for c in SHOWN],
                      *[""] * len(pairs)])
    level = f"{100 * boot['confidence']:g} %"
    return "\n".join([
        f"# Table 2 per VAE: `{table['sweep_dir']}`", "",
        f"{table['n_queries']} novel queries (the test objects of `{table['data_root']}`) "
        f"against {table['n_known']} known objects. Cells: value [low, high], the {level} "
        f"percentile bootstrap interval over the queries ({n} resamples, seed {boot['seed']}); "
        "the differences are paired (both rows on the same resamples): resolved when the "
        "interval excludes 0. The paper's rows are over its 500 novel objects. The VAE to "
        f"compare is chosen on validation, not on these queries: {table['selection']}.", "",
        markdown_table(header, lines),
    ])


def main(argv: list[str] | None = None) -> dict[str, Any]:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("sweep_dir", type=Path, help="a VAE sweep's multirun directory")
    parser.add_argument("--data-root", type=Path, default=Path(DEFAULT_DATA_ROOT),
                        help=f"the dataset of the known and query objects ({DEFAULT_DATA_ROOT})")
    parser.add_argument("--out", type=Path, default=None,
                        help="where the evaluations and the table go (SWEEP_DIR/table2)")
    parser.add_argument("overrides", nargs="*", help="more eval.py overrides for every run")
    args = parser.parse_intermixed_args(argv)
    runs, unfinished = read_sweep(args.sweep_dir)
    if unfinished:
        print(f"left out, not finished: {', '.join(str(p) for p in unfinished)}", flush=True)
    out = (args.out or args.sweep_dir / "table2").resolve()
    data_root = args.data_root.resolve()
    baselines = evaluate(out / BASELINE_DIR, eval_overrides(
        list(BASELINES), data_root, out / BASELINE_DIR, args.overrides))
    evaluated, validated = {}, {}
    for run in runs:
        job = job_name(run)
        evaluated[job] = evaluate(out / job, eval_overrides(
            ["vae"], data_root, out / job, args.overrides, run.job_dir.resolve()))
        validated[job] = evaluate(out / VAL_DIR / job, eval_overrides(
            ["vae"], data_root, out / VAL_DIR / job, [*args.overrides, "task.query_split=val"],
            run.job_dir.resolve()))
    table = collect(runs, evaluated, baselines, validated, args.sweep_dir, args.data_root)
    (out / "vae_table2.json").write_text(json.dumps(table, indent=1) + "\n")
    page = markdown(table)
    (out / "vae_table2.md").write_text(page)
    print(page)
    return table


if __name__ == "__main__":
    main()
